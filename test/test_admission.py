# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The parameter services' door without ROS: names, the time source, the rate (issue 17)."""

from __future__ import annotations

import math

from exosuit_control.control.admission import (
    LOCKSTEP_NOT_WALL_TIME,
    MAX_NAME_LENGTH,
    parameter_name_problem,
    ParameterAdmission,
    RateLimit,
    RateSettings,
    Requested,
    TIME_SOURCE_FIXED,
    time_source_problem,
)
import pytest


@pytest.mark.parametrize('name', ['payload_mass', 'gc.payload_mass', 'sensors.gyro.noise',
                                  '_private', 'a1.b_2', 'x' * MAX_NAME_LENGTH])
def test_ros_parameter_names_pass(name):
    assert parameter_name_problem(name) is None


@pytest.mark.parametrize('name', ['', '.', 'a.', '.a', 'a..b', '1abc', 'a.2b', 'a b', ' a',
                                  'a/b', '/a', 'ü', 'a-b', 'a\x00', 'x' * (MAX_NAME_LENGTH + 1)])
def test_invalid_parameter_names_are_refused_with_a_reason(name):
    reason = parameter_name_problem(name)
    assert reason is not None and 'parameter name' in reason


def test_a_declared_name_is_never_refused_for_its_spelling():
    door = ParameterAdmission()
    # rclpy's own QoS-override parameters have slashes in them.
    verdict = door.check(0.0, [Requested('qos_overrides./x.publisher.depth', True),
                               Requested('', False), Requested('a..b', False)])
    assert verdict.whole is None and verdict.each[0] is None
    assert 'empty' in verdict.each[1] and 'a..b' in verdict.each[2]
    assert door.counts['parameter_names_refused'] == 2


def test_changing_the_time_source_is_refused_setting_it_again_is_not():
    door = ParameterAdmission()
    verdict = door.check(0.0, [Requested('use_sim_time', True, changes_time_source=True),
                               Requested('use_sim_time', True)])
    assert verdict.each == (TIME_SOURCE_FIXED, None) and not verdict.admitted
    assert door.counts['time_source_changes_refused'] == 1


def test_the_rate_limit_admits_a_burst_then_its_rate_and_says_when_to_retry():
    limit = RateLimit(RateSettings(rate=10.0, burst=5.0))
    assert [limit.admit(0.0) for _ in range(6)] == [True] * 5 + [False]
    assert limit.retry_after() == pytest.approx(0.1)
    assert 'retry in 0.10 s' in limit.reason()
    assert limit.admit(0.1) and not limit.admit(0.1)  # one token a tenth of a second
    assert limit.admit(10.0, 5) and not limit.admit(10.0)  # full again, never above the burst
    assert math.isinf(limit.retry_after(6)) and 'split the request' in limit.reason(6)
    assert (limit.admitted, limit.refused) == (7, 3)


def test_the_rate_limit_never_refuses_what_people_and_tools_send():
    door = ParameterAdmission()
    # A person: a set a second for a minute; a slider: 30 a second for ten seconds; a
    # `ros2 param load` of a 60-parameter table every two seconds.
    for k in range(60):
        assert door.check(float(k), [Requested('a', True)]).admitted
    for k in range(300):
        assert door.check(100.0 + k / 30.0, [Requested('a', True)]).admitted
    for k in range(10):
        assert door.check(200.0 + 2 * k, [Requested('a', True)] * 60).admitted
    assert door.counts['parameter_requests_refused'] == 0


def test_a_flood_is_refused_down_to_the_rate():
    settings = RateSettings()
    door = ParameterAdmission(settings)
    admitted = sum(door.check(k / 1000.0, [Requested('a', True)]).admitted
                   for k in range(4000))  # 1000 sets a second for 4 s
    expected = settings.burst + 4.0 * settings.rate
    assert expected - 2 <= admitted <= expected + 1
    assert door.counts['parameter_requests_refused'] == 4000 - admitted
    assert door.admitted == admitted  # what a flood test counts the node's answers by


def test_a_refused_real_time_request_says_why_and_how_to_allow_it():
    from exosuit_control.ros import realtime
    line = realtime.request_fifo(100)  # beyond SCHED_FIFO's 1-99: refused by any OS
    assert line.startswith('real-time scheduling refused (SCHED_FIFO priority 100')
    assert 'CAP_SYS_NICE' in line and 'normal priority' in line


@pytest.mark.parametrize('timing, timing_given, use_sim_time, refused', [
    ('lockstep', False, False, True),  # `-p use_sim_time:=false` alone: "real time, please"
    ('lockstep', False, None, False),  # nothing given: lockstep, as ever
    ('lockstep', False, True, False),
    ('lockstep', True, False, False),  # both given, as a param dump of a lockstep node has
    ('realtime', True, False, False),
    ('realtime', True, True, False),  # a real-time node following an outside /clock
])
def test_use_sim_time_false_on_a_node_lockstep_by_default_is_refused(
        timing, timing_given, use_sim_time, refused):
    reason = time_source_problem(timing, timing_given, use_sim_time)
    assert (reason == LOCKSTEP_NOT_WALL_TIME) if refused else reason is None
    if refused:
        assert 'timing:=realtime' in reason and 'timing:=lockstep' in reason
