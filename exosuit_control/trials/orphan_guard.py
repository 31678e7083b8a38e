# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Run a command that dies with the process that started it.

``python -S orphan_guard.py PARENT_PID -- CMD [ARG...]`` asks the kernel for SIGTERM when the
parent goes (``prctl(PR_SET_PDEATHSIG)``), then checks that its parent is still ``PARENT_PID``
and execs ``CMD``: the request survives ``execve`` (except into a set-user-ID program). The
check closes the race with a parent that died before the request was made: the child has then
already been handed to another process, and ``getppid()`` says so; it exits at once, status
``EXIT_ORPHANED``, without running the command.

``NodeGraph`` starts every process through this, instead of making the request in a
``preexec_fn``: that runs between fork and exec in a child of a process whose other threads
(rclpy's, DDS's) may hold locks the child then waits on forever (Python's ``subprocess`` docs).

The signal comes when the *thread* that forked the child ends, not the whole process: start the
processes from a thread that lives as long as they should (the main thread, in ours).

Standard library only, and run with ``-S`` (no ``site``, so no ROS bootstrap re-exec and no
package imports): a few milliseconds per process.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
EXIT_ORPHANED = 1
EXIT_USAGE = 2
EXIT_NOT_RUN = 127  # as a shell says it


def request_death_signal(sig: int = signal.SIGTERM) -> bool:
    """Ask for ``sig`` when the parent thread ends; False where there is no ``prctl``."""
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # not Linux
        return False
    if prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
        errno = ctypes.get_errno()
        raise OSError(errno, f'prctl(PR_SET_PDEATHSIG): {os.strerror(errno)}')
    return True


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] != '--' or not argv[0].isdigit():
        print('usage: orphan_guard.py PARENT_PID -- CMD [ARG...]', file=sys.stderr)
        return EXIT_USAGE
    parent, cmd = int(argv[0]), argv[2:]
    request_death_signal()
    if os.getppid() != parent:
        print(f'orphan_guard: parent {parent} is gone, not starting {cmd[0]}', file=sys.stderr)
        return EXIT_ORPHANED
    try:
        os.execvp(cmd[0], cmd)
    except OSError as exc:
        print(f'orphan_guard: cannot run {cmd[0]}: {exc}', file=sys.stderr)
    return EXIT_NOT_RUN


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
