# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
CPU time and peak memory of a process, from Linux ``/proc`` (no ROS).

``cpu_seconds`` is user + system time of all the process's threads (DDS threads included);
``peak_rss_mb`` is ``VmHWM``, the resident set's high-water mark. Both return NaN when the
process is gone or ``/proc`` is not there.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import time

_TICKS_PER_S = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100


def cpu_seconds(pid: int) -> float:
    try:
        text = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return math.nan
    # The command name (field 2) may hold spaces; fields after its ')' are plain numbers.
    fields = text[text.rindex(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / _TICKS_PER_S  # utime, stime


def peak_rss_mb(pid: int) -> float:
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return math.nan
    for line in status.splitlines():
        if line.startswith('VmHWM:'):
            return int(line.split()[1]) / 1024.0
    return math.nan


@dataclass(frozen=True)
class ProcessUsage:
    """One process over a window: its CPU use (% of one core) and its resident set's peak."""

    pid: int
    cpu_pct: float
    peak_rss_mb: float


class CpuWindow:
    """CPU use of some processes between ``start()`` and ``stop()``, as % of one core."""

    def __init__(self, pids: dict[str, int]) -> None:
        self.pids = dict(pids)
        self._start: dict[str, float] = {}
        self._t0 = math.nan

    def start(self) -> None:
        self._t0 = time.monotonic()
        self._start = {name: cpu_seconds(pid) for name, pid in self.pids.items()}

    def stop(self) -> dict[str, ProcessUsage]:
        """Each process's usage since ``start``; call while the processes still run."""
        wall = time.monotonic() - self._t0
        result = {}
        for name, pid in self.pids.items():
            used = cpu_seconds(pid) - self._start.get(name, math.nan)
            result[name] = ProcessUsage(pid, 100.0 * used / wall if wall > 0 else math.nan,
                                        peak_rss_mb(pid))
        return result
