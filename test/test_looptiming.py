# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""LoopTiming and deployment specs: the bookkeeping behind the performance figures (no ROS)."""

import math

from exosuit_control.ros.looptiming import LoopTiming, TickCount
from exosuit_control.trials.deployment import describe, IN_PROCESS, NODES, parse_deployment
import pytest

MS_S = 1e-3


def run_loop(latencies_ms, ticks_ms=None, capacity=100):
    """
    Run a loop of ticks, publishing at each, answering after a latency; return the timing.

    Tick k at ticks_ms[k] (default k ms), publish at the tick, answer after latencies_ms[k] (None:
    never answered).
    """
    timing = LoopTiming(MS_S, capacity)
    ticks = ticks_ms or [float(k) for k in range(len(latencies_ms))]
    for k, (tick, latency) in enumerate(zip(ticks, latencies_ms)):
        timing.tick(k, tick * MS_S)
        timing.published(k, tick * MS_S + 0.01 * MS_S)
        if latency is not None:
            timing.answered(k, (tick + 0.01 + latency) * MS_S)
    return timing


def test_on_time_means_answered_before_the_next_tick():
    # Sample 3 comes back after tick 4, sample 5 never; the last sample has no next tick.
    s = run_loop([0.2, 0.3, 0.2, 1.5, 0.2, None, 0.4, 0.2, 0.2, 0.1]).summary()
    assert s['samples'] == 9
    assert s['on_time_pct'] == pytest.approx(100.0 * 7 / 9)
    assert s['unanswered'] == 1
    assert s['latency_max_ms'] == pytest.approx(1.5)
    assert s['latency_p50_ms'] == pytest.approx(0.2)
    assert s['tick_jitter_max_ms'] == pytest.approx(0.0, abs=1e-9)


def test_only_the_first_answer_counts_and_stale_samples_are_ignored():
    timing = run_loop([0.2, 0.2, 0.2])
    timing.answered(1, 10.0)  # a resend's second answer
    timing.answered(-5, 10.0)
    timing.answered(7, 10.0)
    assert timing.summary()['latency_max_ms'] == pytest.approx(0.2)


def test_tick_jitter_is_the_deviation_from_the_period():
    s = run_loop([0.1] * 6, ticks_ms=[0.0, 1.0, 2.3, 3.0, 4.0, 5.0]).summary()
    # intervals after the first: 1.3, 0.7, 1.0, 1.0 ms
    assert s['tick_jitter_max_ms'] == pytest.approx(0.3)
    assert s['tick_jitter_p50_ms'] == pytest.approx(0.3)  # nearest rank of [0, 0, .3, .3]
    assert s['on_time_pct'] == 100.0


def test_a_ring_keeps_the_last_capacity_samples():
    s = run_loop([5.0] * 10 + [0.1] * 10, capacity=8).summary()
    assert s['samples'] == 7 and s['on_time_pct'] == 100.0


def test_nothing_recorded_gives_nan_not_an_error():
    s = LoopTiming(MS_S, 4).summary()
    assert s['samples'] == 0 and math.isnan(s['on_time_pct'])


def test_tick_count_counts_skipped_and_late_ticks():
    ticks = TickCount(10 * MS_S, start=0.0)
    for at_ms in (10.1, 20.2, 30.0):  # on time
        ticks.tick(at_ms * MS_S)
    assert (ticks.skipped, ticks.late) == (0, 0)
    ticks.tick(46.0 * MS_S)  # tick 4, 6 ms late
    assert (ticks.skipped, ticks.late) == (0, 1)
    ticks.tick(91.0 * MS_S)  # tick 9: ticks 5 to 8 never fired
    assert (ticks.skipped, ticks.late) == (4, 1)
    ticks.tick(92.0 * MS_S)  # a second one within the period: the next tick, early
    ticks.tick(110.5 * MS_S)  # tick 11 on time
    assert (ticks.skipped, ticks.late, ticks.last) == (4, 1, 11)


def test_tick_count_needs_a_period():
    with pytest.raises(ValueError, match='period_s > 0'):
        TickCount(0.0, start=0.0)


@pytest.mark.parametrize('spec, expected', [
    ('separate', (('arm_plant',), ('agc_controller',), ('cable_transmission',),
                  ('metabolic_monitor',))),
    ('board', (('arm_plant',), ('agc_controller', 'cable_transmission'),
               ('metabolic_monitor',))),
    ('one', (NODES,)),
    ('monitor,plant+cable+agc_controller', (('metabolic_monitor',),
                                            ('arm_plant', 'cable_transmission',
                                             'agc_controller'))),
])
def test_deployment_specs(spec, expected):
    assert parse_deployment(spec) == expected


def test_describe_names_processes_by_short_names():
    assert describe(parse_deployment('board')) == 'plant | controller+cable | monitor'


@pytest.mark.parametrize('spec, reason', [
    ('plant,controller,cable', 'leaves out metabolic_monitor'),
    ('plant,plant+controller,cable,monitor', 'twice'),
    ('plant,controller,cable,monitor,brain', 'unknown node'),
    (IN_PROCESS, 'unknown node'),
])
def test_bad_deployment_specs_are_refused(spec, reason):
    with pytest.raises(ValueError, match=reason):
        parse_deployment(spec)
