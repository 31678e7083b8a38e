# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Wall-clock figures of a free-running control loop (no ROS): on-time share, latency, jitter.

A plant that steps on a wall timer publishes sample k right after tick k and needs the command
answering sample k before tick k + 1. ``LoopTiming`` records, per sample, when its tick fired,
when the sample went out and when its command came back, into arrays allocated once up front
(nothing is allocated per step), and summarises them at the end:

* ``on_time_pct``: share of samples whose command came back before the next tick;
* ``latency_*_ms``: sample published → its command received (late commands included, samples
  never answered counted in ``unanswered``);
* ``tick_jitter_*_ms``: |interval between two ticks − the period|.

``TickCount`` counts the ticks a wall timer skipped (due while an earlier one still ran, or
while the process was not scheduled) and those it fired late (more than half a period after
they were due).

Times are seconds from any monotonic clock (the caller's, e.g. ``time.perf_counter``).
"""

from __future__ import annotations

from array import array
import math

_NAN = math.nan


def _percentile(ordered: list[float], fraction: float) -> float:
    """Nearest-rank percentile of an ascending list; NaN if empty."""
    if not ordered:
        return _NAN
    rank = max(1, math.ceil(fraction * len(ordered)))
    return ordered[rank - 1]


class TickCount:
    """
    Skipped and late ticks of a timer due every ``period_s`` from ``start``.

    Tick k (k ≥ 1) is due at ``start + k·period_s``. A tick that fires when tick n is the
    newest due one stands for tick n: the ticks between the last one counted and n were
    skipped, and it is late if it fires more than half a period after n was due. Two ticks
    firing within one period both count (the second stands for the next due tick, early).
    """

    def __init__(self, period_s: float, start: float) -> None:
        if period_s <= 0.0:
            raise ValueError(f'need period_s > 0, got {period_s}')
        self.period_s, self.start = period_s, start
        self.last = 0
        """The tick counted last (0: the start)."""
        self.skipped = 0
        self.late = 0

    def tick(self, now: float) -> None:
        """Count a tick that fired at ``now``."""
        since = (now - self.start) / self.period_s
        due = int(since)
        self.skipped += max(0, due - self.last - 1)
        if due > self.last and since - due > 0.5:
            self.late += 1
        self.last = max(due, self.last + 1)


class LoopTiming:
    """Per-sample tick, publish and answer times of the last ``capacity`` samples."""

    def __init__(self, period_s: float, capacity: int) -> None:
        if period_s <= 0.0 or capacity < 1:
            raise ValueError(f'need period_s > 0 and capacity >= 1, got {period_s}, {capacity}')
        self.period_s = period_s
        self.capacity = capacity
        self._tick = array('d', [_NAN]) * capacity
        self._published = array('d', [_NAN]) * capacity
        self._answered = array('d', [_NAN]) * capacity
        self.samples = 0
        """Samples published so far (sample k is the k-th, from 0)."""

    def tick(self, sample: int, now: float) -> None:
        """Tick ``sample`` fired (sample 0: the start)."""
        self._tick[sample % self.capacity] = now

    def published(self, sample: int, now: float) -> None:
        slot = sample % self.capacity
        self._published[slot] = now
        self._answered[slot] = _NAN
        self.samples = max(self.samples, sample + 1)

    def answered(self, sample: int, now: float) -> None:
        """Note that the command for ``sample`` arrived; only the first arrival counts."""
        if not 0 <= self.samples - 1 - sample < self.capacity:
            return
        slot = sample % self.capacity
        if math.isnan(self._answered[slot]):
            self._answered[slot] = now

    def summary(self) -> dict[str, float]:
        """Figures over the recorded samples that have a next tick (all but the last)."""
        first = max(0, self.samples - self.capacity)
        last = self.samples - 1  # its next tick never came
        on_time = unanswered = 0
        latencies: list[float] = []
        jitter: list[float] = []
        for k in range(first, last):
            slot, nxt = k % self.capacity, (k + 1) % self.capacity
            answered, next_tick = self._answered[slot], self._tick[nxt]
            if math.isnan(answered):
                unanswered += 1
            else:
                latencies.append(answered - self._published[slot])
                on_time += answered < next_tick
            if k > first + 1:  # tick first + 1 follows the start, not another tick
                jitter.append(abs(self._tick[slot] - self._tick[(k - 1) % self.capacity]
                                  - self.period_s))
        latencies.sort()
        jitter.sort()
        counted = last - first
        ms = 1e3
        return {
            'samples': float(max(counted, 0)),
            'on_time_pct': 100.0 * on_time / counted if counted > 0 else _NAN,
            'unanswered': float(unanswered),
            'latency_p50_ms': _percentile(latencies, 0.50) * ms,
            'latency_p99_ms': _percentile(latencies, 0.99) * ms,
            'latency_max_ms': (latencies[-1] if latencies else _NAN) * ms,
            'tick_jitter_p50_ms': _percentile(jitter, 0.50) * ms,
            'tick_jitter_p99_ms': _percentile(jitter, 0.99) * ms,
            'tick_jitter_max_ms': (jitter[-1] if jitter else _NAN) * ms,
        }
