# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Real-time scheduling and locked memory for a node process, where the OS permits.

Only for a process whose nodes run in real time (``timing: realtime``); a lockstep loop's pace is
the plant's, and priorities would only take the CPU from other work.

* ``--sched-fifo N`` (``runner``; default 0: off; a deployment gives 10) asks for
  ``SCHED_FIFO`` at priority N (1-99) for every thread of the process. The nodes are
  event-driven, so they take the CPU only for the work each sample brings; Linux keeps 5 % of
  every second for normal processes whatever happens (``sched_rt_runtime_us``). 10 is low:
  above normal processes, below the kernel's own threads and whatever a deployment runs
  higher. Off by default because what runs beside the nodes at normal priority then gets
  what they leave: on an overloaded machine a test's or a tool's observer falls behind and
  loses samples (``test_realtime.py`` at load 21: 57 of 401 samples unobserved with it, 6
  without), while the loop itself keeps 100 % of its steps (docs/performance.md).
* ``--mlockall`` (default off) locks the process's current and future pages
  (``mlockall(MCL_CURRENT | MCL_FUTURE)``), so that a step never waits for a page to come back
  from swap. Off by default: it pins ~100 MB per node process, which a developer's machine
  running several graphs may not have to spare; a deployment turns it on.

Either needs a privilege (``CAP_SYS_NICE`` or an ``rtprio`` limit; ``CAP_IPC_LOCK`` or a large
enough ``memlock`` limit): where it is refused, one log line says what was asked, what the OS
said and how to allow it, and the node runs on as before.
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
import ctypes
import os

MCL_CURRENT, MCL_FUTURE = 1, 2
DEFAULT_PRIORITY = 0
DEPLOYMENT_PRIORITY = 10
"""What a deployment gives ``--sched-fifo`` (the figures of docs/performance.md)."""


@contextlib.contextmanager
def fifo_threads(priority: int) -> Iterator[str]:
    """
    Run the block with every thread at SCHED_FIFO ``priority``; put them back after.

    For an instrument that must not be starved by what it measures (``bench/overload.py``);
    yields the log line. Threads started within the block go back to normal scheduling.
    """
    before = {}
    for tid in _threads():
        with contextlib.suppress(OSError):
            before[tid] = (os.sched_getscheduler(tid), os.sched_getparam(tid))
    try:
        yield request_fifo(priority)
    finally:
        for tid in _threads():
            policy, param = before.get(tid, (os.SCHED_OTHER, os.sched_param(0)))
            with contextlib.suppress(OSError):
                os.sched_setscheduler(tid, policy, param)


def _threads() -> list[int]:
    """Return the ids of this process's threads (Linux), or [0]: the calling thread."""
    try:
        return sorted(int(tid) for tid in os.listdir('/proc/self/task'))
    except OSError:
        return [0]


def request_fifo(priority: int) -> str:
    """
    Ask for SCHED_FIFO at ``priority`` for every thread; return the log line.

    Every thread, not only the calling one (``sched_setscheduler`` sets one thread): the
    middleware's receive threads, started with the first node, carry each sample to the
    executor, and a sample waiting for a thread at normal priority waits with it. Threads
    started later inherit the policy from the thread that starts them.
    """
    try:
        for tid in _threads():
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError) as exc:
        return (f'real-time scheduling refused (SCHED_FIFO priority {priority}: {exc}); running '
                'at normal priority. Allow it with CAP_SYS_NICE or an rtprio limit '
                '(/etc/security/limits.conf, docker --cap-add SYS_NICE --ulimit rtprio=99)')
    return f'real-time scheduling: SCHED_FIFO priority {priority}'


def request_locked_memory() -> str:
    """Lock current and future pages; return the log line that says how it went."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        failed = libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0
        reason = os.strerror(ctypes.get_errno()) if failed else ''
    except (OSError, AttributeError) as exc:
        failed, reason = True, str(exc)
    if failed:
        return (f'locked memory refused (mlockall: {reason}); pages may be swapped out. Allow '
                'it with CAP_IPC_LOCK or a memlock limit above the process size '
                '(ulimit -l, docker --ulimit memlock=-1)')
    return 'locked memory: mlockall(MCL_CURRENT | MCL_FUTURE)'
