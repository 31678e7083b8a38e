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
import json
import math
from pathlib import Path

import pytest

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
    plant = figures['plant']  # the plant's counts, from a report made after the last sample
    # Every tick of the stamps' span either fired (a step) or was skipped (counted).
    ticks = int(plant['step']) + int(plant['skipped_ticks'])
    assert ticks >= math.floor(figures['span_s'] * figures['rate_hz']) - 1, figures


def test_a_real_time_trial_counts_a_stall_in_its_summary():
    """
    Check that a real-time trial's summary counts the ticks a stalled plant skipped.

    The plant's process is stopped (SIGSTOP) for half a second mid-trial: its timer skips about
    100 ticks at 200 Hz, whatever the load (a loaded machine only adds more), the stamps jump
    by the stall (they are the clock's, not ``t0 + k·dt``), and the summary says so.
    """
    import signal
    import time

    from exosuit_control.trials.config import TrialConfig
    from exosuit_control.trials.live import LiveTrial
    from exosuit_control.trials.summary import summarise, TrialSummary

    config = TrialConfig(controller='gc', payload_kg=3.0, duration_s=2.0, rate_hz=200.0,
                         timing='realtime')
    with LiveTrial(config) as trial:
        trial.start()
        trial.spin_until(lambda: len(trial.recording.joints) > 100, 'a hundred samples')
        plant = next(p for p in trial.graph.processes if p.name == 'arm_plant')
        plant.signal(signal.SIGSTOP)
        try:
            time.sleep(0.5)  # the stall injected, not a wait for something
        finally:
            plant.signal(signal.SIGCONT)
        trial.wait_finished()
        summary = summarise(config, trial.recording)
        trial.stop()
    stamps = sorted(trial.recording.joints)
    loop = summary.loop
    print(loop)
    assert summary.timing == 'realtime' and loop is not None
    assert summary.samples_observed == config.steps + 1
    assert loop.skipped_ticks >= 90, loop
    assert max(b - a for a, b in zip(stamps, stamps[1:])) >= 0.45e9
    assert loop.stamp_span_s >= config.duration_s + 0.45, loop
    # The ticks of the stamps' span: each one fired (a step) or was skipped, none counted twice
    # (to a tick, give or take one at the ends).
    assert config.steps + loop.skipped_ticks == pytest.approx(
        loop.stamp_span_s * config.rate_hz, abs=2.0), loop
    # A sample not answered before the next tick is a tick with no command for it: the on-time
    # share and the missed commands are two counts of the same event (looptiming and the node).
    assert loop.on_time_pct == pytest.approx(
        100.0 * (config.steps - loop.missed_commands) / config.steps, abs=1e-3), loop
    assert loop.latency_p50_ms > 0.0
    assert math.isfinite(summary.rms_human_torque_nm)
    assert TrialSummary.from_json(json.loads(json.dumps(summary.to_json()))).loop == loop


def test_the_opensim_arm26_plant_runs_in_real_time_at_1khz(arm26_model):
    """
    Check that the OpenSim back end runs in real time at 1 kHz (issue 18), not only in lockstep.

    1 s of a GC trial at 3 kg through the node processes on ``opensim_arm26``. Whether each
    step (OpenSim's forward dynamics of arm26) fits a 1 ms tick depends on the machine's load
    (at a load of 30 here the plant made 28 steps a second and skipped the other ticks): what
    is checked is that the loop runs — every sample goes out, commands come back for them,
    OpenSim's dynamics do not fault, each tick of the stamps' span fired or was counted as
    skipped. How many commands came in time, and the torque applied, are printed, not asserted.
    The trial's deadline is long for that reason (a deadline, not a wait).
    """
    from exosuit_control.trials.config import TrialConfig
    from exosuit_control.trials.live import record_trial

    config = TrialConfig(controller='gc', payload_kg=3.0, duration_s=1.0, rate_hz=1000.0,
                         timing='realtime', plant_model='opensim_arm26', timeout_s=600.0)
    result = record_trial(config)
    summary, loop = result.summary, result.summary.loop
    applied = sum(j.motor_torque > 0.0 for j in result.recording.joints.values())
    print(f'opensim_arm26 real time at 1 kHz, 1 s: {loop}; missed commands '
          f'{summary.missed_commands} of {config.steps}, stale {summary.stale_commands}; '
          f'torque applied on {applied} samples; RMS e {summary.rms_tracking_error_rad:.4f} '
          f'rad; probe {summary.probe_metabolic_energy_j:.2f} J')
    assert summary.timing == 'realtime' and summary.plant_model == 'opensim_arm26'
    assert loop is not None
    assert summary.samples_observed == config.steps + 1
    assert summary.dynamics_faults == 0 and summary.dynamics_fault == ''
    assert config.steps + loop.skipped_ticks == pytest.approx(
        loop.stamp_span_s * config.rate_hz, abs=2.0), loop
    # Commands came back: in time for their sample, or late (stale: the plant had moved on).
    assert config.steps - summary.missed_commands + summary.stale_commands > 0, loop
    assert math.isfinite(summary.rms_tracking_error_rad)
    assert summary.probe_metabolic_energy_j > 0.0  # the muscles' truth went out too
