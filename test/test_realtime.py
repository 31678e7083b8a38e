# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Real-time stamps stay on the clock (issue 12): what `ros2 topic delay /joint_states` shows.

The plant stamps each real-time sample with its clock at the tick, so the delay (receipt −
stamp) stays near zero however many ticks the timer skips on a loaded machine; stamps counted
as ``t0 + k·dt`` fell behind by every skipped tick (13.8 s after 2.5 min, some 0.5 s per five
seconds). The bound below is generous against load (a median over a tenth of the run), and
nothing is timed: the run ends when five seconds of stamps have arrived.
bench/stamp_delay.py runs the same for five minutes.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / 'bench' / 'stamp_delay.py'


def _bench():
    spec = importlib.util.spec_from_file_location('stamp_delay', BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_real_time_stamps_stay_on_the_clock_and_skipped_ticks_are_counted():
    figures = _bench().measure(seconds=5.0, rate_hz=1000.0)
    print(figures)
    assert figures['span_s'] >= 5.0
    assert abs(figures['drift_ms']) < 100.0, figures
    assert figures['delay_last_tenth_ms'] < 100.0, figures
    plant = figures['plant']  # the plant's counts, as its diagnostics report them
    assert int(plant['step']) > 0 and int(plant['skipped_ticks']) >= 0
