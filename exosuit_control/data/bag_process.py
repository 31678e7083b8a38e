# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A ``BagWriter`` in a child process: the bag is written on another core than the caller's.

A recorder that runs in the control loop's own process (a trial in-process) would otherwise
serialise every message into MCAP or sqlite3 records in the loop's thread, under its GIL
(about 8 µs a message, 13 messages a step). ``BagProcess`` starts one child Python process,
which writes the bags it is given one after the other; ``BagProcess.new_bag`` returns a
``ChildBag``, which takes a ``BagWriter``'s calls (``add_topic``, ``write``, ``flush``,
``close``, ``counts``) and hands them over in batches through a pipe.

What the caller pays per message is a list append; the batch goes when it holds ``BATCH``
messages and at every ``flush``. ``flush`` keeps ``BagWriter``'s promise one step later: the
child makes everything it was sent durable (an MCAP chunk, an sqlite3 commit) as soon as it
reads the order. ``close`` waits until the child has closed the bag (index, summary,
``metadata.yaml``), so that the bag is whole when it returns, and raises what the child could
not do. If the caller dies, even by SIGKILL, the child reads the end of its pipe, flushes what
it was sent and exits: the bag is left unfinished, as a killed recorder's is, and readable up
to its last message (``bags.read_bag``, ``recover``).

The pipe is the parent's alone (``framing``): nothing else can write to it. The child ignores
SIGINT, which a terminal sends the whole process group: it ends when its parent tells it or is
gone.
"""

from __future__ import annotations

from collections.abc import Mapping
import contextlib
from pathlib import Path
import select
import signal
import sys
import time
from typing import cast, IO, TYPE_CHECKING

from exosuit_control.data.framing import Child, child_answers, Message, receive, send
from exosuit_control.data.storages import STORAGES

if TYPE_CHECKING:
    from exosuit_control.data.bags import Topic

BATCH = 512
"""Messages held before they go to the child (about 60 KiB of samples: one pipe's buffer)."""
CLOSE_TIMEOUT = 60.0
"""s the child may take to close a bag (~0.1 s for a trial's 52 000 messages)."""


class BagProcessError(RuntimeError):
    """The child process could not do what it was told, or is gone."""


class BagProcess(Child):
    """The child process that writes bags; ``new_bag`` starts one, ``close`` ends the child."""

    def __init__(self) -> None:
        super().__init__(__name__)
        self._bag: ChildBag | None = None

    def new_bag(self, path: Path | str, storage: str = 'mcap',
                custom_data: Mapping[str, str] | None = None) -> ChildBag:
        """Start a bag at ``path``, as ``BagWriter(path, storage, custom_data)``: one at a time."""
        if storage not in STORAGES:
            raise ValueError(f'storage must be one of {", ".join(STORAGES)}, got {storage!r}')
        path = Path(path)
        if path.exists():
            raise FileExistsError(f'{path} exists; a bag is never overwritten')
        if self._bag is not None and not self._bag.closed:
            raise BagProcessError(f'{self._bag.path} is still open')
        self._order('open', str(path), storage, dict(custom_data or {}))
        self._answer(f'open {path}')
        self._bag = ChildBag(self, path, storage)
        return self._bag

    def _order(self, *order: object) -> None:
        try:
            send(self._orders, order)
        except (BrokenPipeError, ValueError):  # ValueError: the pipe closed on our side
            raise BagProcessError(
                f'the bag writer process is gone (exit status {self._child.poll()})') from None

    def _answer(self, what: str, timeout: float = CLOSE_TIMEOUT) -> Message:
        deadline = time.monotonic() + timeout
        while not select.select([self._answers], [], [], 0.1)[0]:
            if self._child.poll() is not None:
                break
            if time.monotonic() > deadline:
                self._child.kill()
                raise BagProcessError(f'the bag writer process did not {what} in {timeout:g} s')
        answer = receive(self._answers)
        if answer is None:
            raise BagProcessError(f'the bag writer process exited (status '
                                  f'{self._child.wait()}) before it could {what}')
        if answer[0] == 'error':
            raise BagProcessError(f'could not {what}: {answer[1]}')
        return answer

    def close(self, timeout: float = CLOSE_TIMEOUT) -> None:
        """End the child: an open bag is left unfinished (flushed), as a killed writer's is."""
        super().close(timeout)


class ChildBag:
    """One bag the child writes, with ``BagWriter``'s calls (see the module)."""

    def __init__(self, process: BagProcess, path: Path, storage: str) -> None:
        self._process = process
        self.path = path
        self.storage = storage
        self.counts: dict[str, int] = {}
        self._pending: list[tuple[str, int, bytes]] = []
        self.closed = False

    def add_topic(self, topic: Topic) -> None:
        self._send_pending()
        self._process._order('topic', topic)
        self.counts[topic.name] = 0

    def write(self, topic: str, timestamp: int, data: bytes | memoryview) -> None:
        self._pending.append((topic, timestamp, bytes(data)))
        self.counts[topic] += 1
        if len(self._pending) >= BATCH:
            self._send_pending()

    def _send_pending(self) -> None:
        if self._pending:
            pending, self._pending = self._pending, []
            self._process._order('write', pending)

    def flush(self) -> None:
        """Have the child make everything written so far durable (as soon as it reads this)."""
        self._send_pending()
        self._process._order('flush')

    def close(self, custom_data: Mapping[str, str] | None = None) -> None:
        """Finish the bag (``custom_data`` added); return once it is whole on disk."""
        if self.closed:
            return
        self.closed = True
        self._send_pending()
        self._process._order('close', dict(custom_data or {}))
        self._process._answer(f'close {self.path}')


def serve(orders: IO[bytes], answers: IO[bytes]) -> None:
    """
    Carry out ``orders`` until the pipe ends: the child's loop.

    Every ``open`` and ``close`` gets one answer; a write, flush or topic that fails leaves the
    bag as it is and is said at its ``close`` (what came after it is dropped).
    """
    from exosuit_control.data.bags import BagWriter

    writer: BagWriter | None = None
    failed: str | None = None
    while (order := receive(orders)) is not None:
        kind, *carried = order
        try:
            if kind == 'open':
                writer, failed = None, None
                path, storage, custom_data = carried
                writer = BagWriter(cast(str, path), cast(str, storage),
                                   cast('dict[str, str]', custom_data))
                send(answers, ('opened',))
            elif kind == 'close':
                done, writer = writer, None
                if failed is None and done is not None:
                    done.close(cast('dict[str, str]', carried[0]))
                send(answers, ('closed',) if failed is None else ('error', failed))
            elif writer is None:  # failed: the bag stays as it was at the failure
                continue
            elif kind == 'write':
                write = writer.write
                for topic, timestamp, data in cast('list[tuple[str, int, bytes]]', carried[0]):
                    write(topic, timestamp, data)
            elif kind == 'flush':
                writer.flush()
            elif kind == 'topic':
                writer.add_topic(cast('Topic', carried[0]))
        except Exception as exc:  # noqa: BLE001 - said to the parent, which raises it
            text = f'{kind} failed: {type(exc).__name__}: {exc}'
            print(f'bag writer: {text}', file=sys.stderr)
            if kind in ('open', 'close'):
                send(answers, ('error', text))
            elif writer is not None:  # what came before it kept, if the bag can still take it
                with contextlib.suppress(Exception):
                    writer.flush()
                writer, failed = None, text
    if writer is not None:  # the parent is gone: what it sent is kept, the bag unfinished
        writer.flush()


def _child() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    serve(sys.stdin.buffer, child_answers())


if __name__ == '__main__':
    _child()
