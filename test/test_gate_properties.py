# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Property-based tests of the safety gates and the nodes' decisions: any input, no escape.

Whatever stamps, floats, publisher counts and times come in, in any order: no exception
escapes, every torque sent is within its limits, zero while a fault holds, and the state stays
bounded. Deterministic (``derandomize``): CI tries exactly the examples a local run tried.
"""

from __future__ import annotations

import math

from exosuit_control.control.controllers import AssistController
from exosuit_control.control.drive import CableDrive, DriveLimits
from exosuit_control.control.estimators import EstimatorParams
from exosuit_control.control.motor import MotorGuard, MotorLimits
from exosuit_control.control.safety import (
    Fault,
    NEW,
    REJECTED,
    REPEAT,
    RESYNC,
    SourceGate,
    STALE_STAMP,
    StampGate,
    StampRules,
    Watchdog,
)
from exosuit_control.control.supervision import (
    CableSupervisor,
    ControllerSupervisor,
    LoopTiming,
    WatchdogSettings,
)
from exosuit_control.harness.offline import JointValues
from exosuit_sim.arm import ArmParams
from exosuit_sim.cable import CableParams
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st

MS_NS = 1_000_000
SETTINGS = settings(derandomize=True, deadline=None, max_examples=300,
                    suppress_health_check=[HealthCheck.too_slow])

any_float = st.floats(allow_nan=True, allow_infinity=True)
stamps = st.integers(min_value=-(2**63), max_value=2**63 - 1)
near_stamps = st.integers(min_value=-5, max_value=60).map(lambda k: k * MS_NS) | stamps
sources = st.tuples(st.integers(0, 4), st.integers(0, 6))


@SETTINGS
@given(st.lists(stamps, max_size=60),
       st.sampled_from([StampRules(step_ns=MS_NS), StampRules(max_jump_ns=1000 * MS_NS),
                        StampRules(clock_tolerance_ns=100 * MS_NS)]))
def test_stamp_gate_takes_any_stamps(sequence, rules):
    gate = StampGate(rules)
    for stamp in sequence:
        previous, changes = gate.newest, gate.clock_changes
        verdict = gate.check(stamp, clock_ns=stamp // 2)
        assert verdict in (NEW, REPEAT, RESYNC, STALE_STAMP, REJECTED)
        if verdict in (NEW, RESYNC):
            assert gate.newest == stamp
        elif gate.clock_changes == changes:
            assert gate.newest == previous
        else:  # the clock went back behind the newest: forgotten, never kept
            assert gate.newest is None and rules.clock_tolerance_ns is not None
        if rules.clock_tolerance_ns is not None and gate.newest is not None:
            # No newest is ever farther ahead of the clock than the tolerance.
            assert gate.newest - stamp // 2 <= rules.clock_tolerance_ns


@SETTINGS
@given(st.integers(0, 40), st.lists(stamps, min_size=1, max_size=1), st.integers(1, 40))
def test_one_forged_stamp_never_refuses_a_real_sample(start, forged, after):
    """
    Check that one forged stamp never refuses a real sample.

    The real plant's samples, one forged stamp in between: no real sample is refused; a forgery
    before the first real sample (nothing to compare it with yet) costs one.
    """
    gate = StampGate(StampRules(step_ns=MS_NS))
    real = [k * MS_NS for k in range(start + after)]
    verdicts = [gate.check(s) for s in real[:start]]
    gate.check(forged[0])
    verdicts += [gate.check(s) for s in real[start:]]
    if start == 0:
        assert set(verdicts[2:]) <= {NEW}
        assert set(verdicts[:2]) <= {NEW, REPEAT, REJECTED, RESYNC}
    else:
        assert set(verdicts) <= {NEW, REPEAT}  # REPEAT: the forgery guessed the next stamp


@SETTINGS
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 5),
                          st.sampled_from([None, 'malformed', 'rival_publisher'])),
                max_size=80),
       st.integers(1, 5), st.integers(0, 5))
def test_watchdog_keeps_the_first_reason_and_bounded_counts(events, timeout, hold):
    dog, now = Watchdog(timeout, hold), 0.0
    first = None
    for advance, _, kind in events:
        now += advance
        was_tripped = dog.tripped
        dog.feed(now, None if kind is None else Fault(kind, f'{kind} at {now}'))
        tripped = dog.check(now)
        if tripped and not was_tripped:
            first = dog.reason
        if tripped:
            assert dog.reason == first
        assert set(dog.later) <= {'malformed', 'rival_publisher', 'stale'}


@SETTINGS
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 8)), max_size=60))
def test_source_gate_faults_whenever_there_is_more_than_one(events):
    gate = SourceGate('/joint_states')
    for publishers, matches in events:
        fault = gate.check(publishers, matches)
        if publishers > 1:
            assert fault is not None and fault.kind == 'rival_publisher'


@SETTINGS
@given(st.lists(st.tuples(st.one_of(st.none(), any_float), st.floats(0.0, 0.05),
                          sources, st.booleans()), max_size=100),
       st.floats(0.0, 20.0), st.floats(0.0, 1e4), st.floats(0.0, 1.0))
def test_motor_guard_never_exceeds_its_limits(steps, max_torque, rate, hold):
    limits = MotorLimits(max_torque=max_torque, max_torque_rate=rate, source_hold=hold)
    guard, now, applied = MotorGuard(limits), 0.0, 0.0
    guard.reset(now)
    for command, elapsed, (publishers, matches), trusted in steps:
        now += elapsed
        refused = guard.source(publishers, matches, trusted, now)
        out = guard.apply(command, now)
        assert 0.0 <= out <= max_torque
        assert out <= applied + rate * elapsed + 1e-12 * max(1.0, out)
        if refused is not None or command is None or not command > 0.0:
            assert out == 0.0
        applied = out


def joint_values(stamp, angle, velocity, motor_velocity, motor_torque, assist):
    return JointValues(stamp, angle, velocity, assist, 0.0, motor_velocity, motor_torque)


samples = st.tuples(near_stamps, any_float, any_float, any_float, any_float, any_float)


@SETTINGS
@given(st.lists(st.tuples(st.sampled_from(['joint', 'accel', 'human', 'malformed', 'tick']),
                          samples, sources, st.floats(0.0, 0.5)), max_size=80),
       st.sampled_from(['none', 'gc', 'agc']), st.sampled_from(['least_squares', 'gradient']),
       st.booleans())
def test_controller_supervisor_takes_anything(events, mode, estimator, lockstep):
    timing = LoopTiming(lockstep=lockstep)
    sup = ControllerSupervisor(
        AssistController(mode, ArmParams(payload_mass=3.0), estimator, EstimatorParams(), 80.0),
        timing, WatchdogSettings(recovery_steps=2, recovery_hold=0.01))
    wall = 0.0
    for kind, (stamp, a, b, c, d, e), source, elapsed in events:
        wall += elapsed
        if kind == 'joint':
            out = sup.offer('joint', stamp, joint_values(stamp, a, b, c, d, e), wall,
                            stamp, source)
        elif kind == 'malformed':
            out = sup.malformed('human', 'bad', stamp, wall, stamp)
        elif kind == 'tick':
            out = sup.tick(wall, stamp)
        else:
            out = sup.offer(kind, stamp, a, wall, stamp, source)
        if out is not None:
            assert 0.0 <= out.torque <= 80.0
            if sup.watchdog.tripped:
                assert out.torque == 0.0
        theta = sup.controller.estimator.estimate
        assert all(math.isfinite(v) for v in theta)
    assert len(sup._join._pending) <= 4096


@SETTINGS
@given(st.lists(st.tuples(st.sampled_from(['joint', 'assist', 'malformed', 'tick', 'rival']),
                          samples, sources, st.floats(0.0, 2.0)), max_size=80),
       st.floats(0.0, 20.0), st.booleans())
def test_cable_supervisor_never_sends_more_than_its_limit(events, max_motor, lockstep):
    limits = DriveLimits(max_motor_torque=max_motor)
    sup = CableSupervisor(CableDrive(CableParams(), limits), LoopTiming(lockstep=lockstep),
                          WatchdogSettings(recovery_steps=2, recovery_hold=0.01))
    wall = 0.0
    for kind, (stamp, a, b, c, d, e), source, elapsed in events:
        wall += elapsed
        if kind == 'joint':
            out = sup.on_joint(stamp, joint_values(stamp, a, b, c, d, e), wall, stamp, source)
        elif kind == 'assist':
            out = sup.on_assist(stamp, a, wall, stamp, source)
        elif kind == 'malformed':
            out = sup.malformed('joint', 'bad', stamp, wall, stamp)
        elif kind == 'rival':
            out = sup.rival_on_output(wall)
        else:
            out = sup.tick(wall, stamp)
        if out is not None:
            assert 0.0 <= out.torque <= max_motor
            if sup.watchdog.tripped:
                assert out.torque == 0.0


@SETTINGS
@given(st.lists(st.tuples(st.sampled_from(['ok', 'ok', 'ok', 'malformed_joint', 'no_command',
                                           'negative']), st.floats(0.0, 30.0)),
                min_size=1, max_size=150),
       st.integers(0, 20))
def test_cable_answers_do_not_depend_on_which_message_of_a_sample_came_first(steps, hold):
    """
    Check that the cable answers do not depend on which message of a sample came first.

    Lockstep: a sample's joint state and its command may reach the cable in either order; the first
    command for each sample (what the motor applies) must be the same.
    """
    def run(command_first: bool) -> list[float | None]:
        sup = CableSupervisor(CableDrive(CableParams(), DriveLimits()), LoopTiming(),
                              WatchdogSettings(recovery_steps=hold))
        first: list[float | None] = []
        for k, (kind, assist) in enumerate(steps):
            stamp = k * MS_NS
            joint = joint_values(stamp, 1.0, 0.0, 1.0, 0.0, 0.0)
            command = None if kind == 'no_command' else (-1.0 if kind == 'negative' else assist)

            def deliver_command(stamp=stamp, command=command):
                return None if command is None else sup.on_assist(stamp, command, 0.0)

            def deliver_joint(stamp=stamp, joint=joint, kind=kind):
                if kind == 'malformed_joint':
                    return sup.malformed('joint', 'bad', stamp, 0.0)
                return sup.on_joint(stamp, joint, 0.0)

            events = [deliver_command, deliver_joint]
            if not command_first:
                events.reverse()
            answers = [out for out in (event() for event in events) if out is not None]
            first.append(next((a.torque for a in answers if a.stamp == stamp), None))
        return first

    assert run(True) == run(False)
