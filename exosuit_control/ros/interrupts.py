# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Ctrl-C and SIGTERM for the command-line tools: ``KeyboardInterrupt``, never inside rclpy.

Python runs a signal handler at the next bytecode of the main thread. While an rclpy executor
waits, that is inside whichever subscription callback the executor calls next from C++, and a
``KeyboardInterrupt`` raised there reaches the tool as pybind11's ``RuntimeError: Unable to
convert call argument '0' to Python object`` instead (seen in CI with the EventsExecutor). So
inside :func:`deferred` the handler only notes the signal (and calls the block's ``wake``, which
can end the spin early), and the ``KeyboardInterrupt`` is raised when the block is left;
everywhere else it is raised at once, as Python's default does.

The first signal starts the shutdown, and every later one is ignored: a second SIGINT or SIGTERM
is what ``ros2 launch`` (without a terminal), ``timeout`` and supervisors send while a node is
still destroying itself, and a ``KeyboardInterrupt`` raised then, inside rclpy's C++ destroy or
shutdown code, aborts the process (``terminate called after throwing an instance of
'pybind11::error_already_set'``). ``shutting_down`` starts the same state without a signal (a
node process that ends for another reason, before it destroys its nodes).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
import signal
from types import FrameType

_wakes: list[Callable[[], None] | None] = []
"""One entry per open :func:`deferred` block, innermost last."""
_pending = False
_stopping = False
"""A signal came (or ``shutting_down``): later ones change nothing."""


def _handler(signum: int, frame: FrameType | None) -> None:
    global _pending
    if _stopping:
        return
    shutting_down()
    if not _wakes:
        raise KeyboardInterrupt
    _pending = True
    wake = _wakes[-1]
    if wake is not None:
        wake()


def install() -> None:
    """SIGINT and SIGTERM raise ``KeyboardInterrupt`` (outside :func:`deferred` blocks)."""
    global _pending, _stopping
    _pending = _stopping = False
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _handler)


def shutting_down() -> None:
    """
    Ignore every signal from now on: the process is destroying its nodes and ending.

    Ignored by the kernel, not only by the handler: Python's finalisation puts a handler back to
    the default (which ends the process with the signal, exit -2), an ignored signal it leaves.
    """
    global _stopping
    _stopping = True
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


@contextlib.contextmanager
def deferred(wake: Callable[[], None] | None = None) -> Iterator[None]:
    """
    Defer signals to the end of a block (an executor's spin), not to interrupt it midway.

    ``wake``, if given, is called (from the handler) when a signal arrives inside the block,
    e.g. to complete the future an executor spins on.
    """
    global _pending
    _wakes.append(wake)
    try:
        yield
    finally:
        _wakes.pop()
    if _pending and not _wakes:
        _pending = False
        raise KeyboardInterrupt
