# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Framed, pickled messages over a pipe between a process and the child it started.

A child that works for its parent (``Child``: ``bag_process``, the sweep's figure helper in
``trials.drawing``) reads orders from its standard input and answers on a descriptor of its own.
Each message is its length (4 bytes, little-endian) and its pickle. The pipe is the parent's
alone, nobody else can write to it: unpickling what comes through it is safe.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import struct
import subprocess
import sys
from typing import IO, Self

_LENGTH = struct.Struct('<I')
Message = tuple[object, ...]
"""An order or an answer: its kind (a str), then what it carries."""


def send(pipe: IO[bytes], message: Message) -> None:
    body = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    pipe.write(_LENGTH.pack(len(body)))
    pipe.write(body)
    pipe.flush()


def receive(pipe: IO[bytes]) -> Message | None:
    """Return the next message, or None at the end of the pipe (or a cut one)."""
    head = pipe.read(_LENGTH.size)
    if len(head) < _LENGTH.size:
        return None
    (length,) = _LENGTH.unpack(head)
    body = pipe.read(length)
    if len(body) < length:
        return None
    message = pickle.loads(body)  # noqa: S301 - the parent's own pipe, nobody else's
    assert isinstance(message, tuple)
    return message


def child_answers() -> IO[bytes]:
    """
    Return the child's answer pipe (its standard output as it was); stdout goes to stderr.

    A library that prints to stdout can then not garble the answers.
    """
    answers = os.fdopen(os.dup(sys.stdout.fileno()), 'wb')
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    return answers


class Child:
    """
    A child Python process running ``module``: orders on its stdin, answers on a pipe.

    It ends at the end of its orders (``close``), and so with this process, whatever ends
    that: its stdin then reaches its end.
    """

    def __init__(self, module: str) -> None:
        self._child = subprocess.Popen([sys.executable, '-m', module],
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        assert self._child.stdin is not None and self._child.stdout is not None
        self._orders: IO[bytes] = self._child.stdin
        self._answers: IO[bytes] = self._child.stdout

    @property
    def pid(self) -> int:
        """Return the child's process ID."""
        return self._child.pid

    def close(self, timeout: float = 30.0) -> None:
        """End the child: the end of its orders, then, if it has not ended in ``timeout``, KILL."""
        if self._child.poll() is None:
            with contextlib.suppress(BrokenPipeError):
                self._orders.close()
            try:
                self._child.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self._child.kill()
                self._child.wait()
        self._answers.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
