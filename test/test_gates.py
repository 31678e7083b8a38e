# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The safety gates and the nodes' decision logic, without ROS: hand-made cases.

``test_gate_properties.py`` throws arbitrary input at the same pieces; the fault catalogue
(``test_attacks.py``, ``test_faults.py``) checks them inside the real node processes.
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
import pytest

MS_NS = 1_000_000
RIVAL = Fault('rival_publisher', '2 publishers on /assist_torque_cmd')


# -- watchdog ----------------------------------------------------------------------------------
def test_the_first_reason_stays_and_what_follows_is_counted():
    dog = Watchdog(timeout=2, hold=3)
    dog.start(0)
    dog.feed(1, RIVAL)
    dog.feed(2, Fault('malformed', 'malformed joint state'))
    dog.feed(3, Fault('malformed', 'malformed joint state'))
    assert dog.check(10) and dog.reason == RIVAL.message
    dog.check(11)
    assert dog.later == {'malformed': 2, 'stale': 1}  # staying stale is one fault, not many
    for now in (11, 12, 13):
        dog.feed(now)
        assert dog.check(now) == (now < 14)
    dog.feed(14)
    assert not dog.check(14) and dog.reason == '' and dog.later == {}
    assert dog.trips == 1


def test_a_restart_of_the_input_measures_from_the_new_time():
    dog = Watchdog(timeout=2, hold=0)
    dog.feed(1000)
    dog.restart(5)  # the stamps went back
    assert not dog.check(6)
    assert dog.check(8) and dog.reason == 'input stale'


# -- stamps ------------------------------------------------------------------------------------
LOCKSTEP = StampRules(step_ns=MS_NS)


def test_lockstep_takes_only_the_next_step_and_resends():
    gate = StampGate(LOCKSTEP)
    assert [gate.check(s) for s in (5 * MS_NS, 5 * MS_NS, 6 * MS_NS)] == [NEW, REPEAT, NEW]
    assert gate.check(6 * MS_NS + 1) == REJECTED and gate.newest == 6 * MS_NS
    assert 'not the next sample (expected 0.007000 s)' in gate.reason


@pytest.mark.parametrize('outlier', [10**15, 7 * MS_NS + 1, 3 * MS_NS, 0, -5])
def test_one_outlier_stamp_never_locks_the_stream_out(outlier):
    gate = StampGate(LOCKSTEP)
    verdicts = [gate.check(k * MS_NS) for k in range(5)]
    assert gate.check(outlier) == REJECTED
    verdicts += [gate.check(k * MS_NS) for k in range(5, 10)]
    assert verdicts == [NEW] * 10


def test_a_restarted_plant_is_followed_after_two_samples():
    gate = StampGate(LOCKSTEP)
    for k in range(100):
        gate.check(k * MS_NS)
    assert gate.check(0) == REJECTED  # a lone stamp going back: not yet
    assert gate.check(1 * MS_NS) == RESYNC and gate.newest == MS_NS
    assert gate.check(2 * MS_NS) == NEW


def test_lost_samples_are_resynced_after_two():
    gate = StampGate(LOCKSTEP)
    gate.check(0)
    assert [gate.check(s) for s in (40 * MS_NS, 40 * MS_NS, 41 * MS_NS, 42 * MS_NS)] == [
        REJECTED, REJECTED, RESYNC, NEW]


def test_real_time_stamps_must_be_near_the_clock():
    gate = StampGate(StampRules(clock_tolerance_ns=100 * MS_NS))
    clock = 1_800_000_000 * 10**9
    assert gate.check(clock - 5 * MS_NS, clock) == NEW
    assert gate.check(clock + 10**15, clock) == REJECTED  # far future: never the newest
    assert gate.newest == clock - 5 * MS_NS and 'from the clock' in gate.reason
    assert gate.check(clock - 7 * MS_NS, clock) == STALE_STAMP
    assert gate.check(clock - 5 * MS_NS, clock) == REPEAT
    assert gate.check(clock, clock) == NEW
    assert gate.check(5 * MS_NS, clock) == REJECTED  # a lockstep stamp in real time


def test_without_timing_a_bounded_jump_is_taken_at_once():
    gate = StampGate(StampRules(max_jump_ns=1000 * MS_NS))
    assert [gate.check(s) for s in (0, 3 * MS_NS, 900 * MS_NS)] == [NEW, NEW, NEW]
    assert gate.check(10**13) == REJECTED and gate.check(910 * MS_NS) == NEW


@pytest.mark.parametrize('rules', [{}, {'step_ns': 1, 'max_jump_ns': 1}, {'step_ns': 0}])
def test_stamp_rules_need_exactly_one_positive_rule(rules):
    with pytest.raises(ValueError):
        StampRules(**rules)


# -- publishers --------------------------------------------------------------------------------
def test_source_gate_follows_one_publisher_the_same_one():
    gate = SourceGate('/joint_states')
    assert gate.check(1, 0) is None  # the first one, its match not counted yet
    assert gate.check(1, 1) is None  # ... and now it is: the same publisher
    assert gate.check(2, 2).kind == 'rival_publisher'
    assert gate.check(1, 2).kind == 'publisher_changed'  # the rival stayed, the plant left
    assert gate.check(1, 2) is None
    assert gate.faults == 2


# -- the motor side ----------------------------------------------------------------------------
def test_motor_guard_limits_what_it_applies_and_rises_at_its_own_rate():
    guard = MotorGuard(MotorLimits(max_torque=2.0, max_torque_rate=1000.0))
    guard.reset(-1e-3)
    assert guard.source(1, 1, True, 0.0) is None
    applied = [guard.apply(50.0, k * 1e-3) for k in range(4)]
    assert applied == pytest.approx([1.0, 2.0, 2.0, 2.0])
    assert guard.apply(None, 4e-3) == 0.0  # a step without a command: zero
    assert guard.apply(2.0, 5e-3) == pytest.approx(1.0)  # and the rise starts from zero
    assert guard.apply(0.3, 6e-3) == 0.3  # falling: at once
    assert guard.apply(-7.0, 7e-3) == 0.0 and guard.apply(math.nan, 8e-3) == 0.0


def test_motor_guard_follows_only_a_single_trusted_unchanged_publisher():
    guard = MotorGuard(MotorLimits(source_hold=0.2))
    guard.reset(0.0)
    assert guard.source(1, 1, True, 0.0) is None
    assert guard.source(1, 2, False, 0.1, 'node /rogue').message == (
        'motor commands from node /rogue')
    assert guard.apply(1.0, 0.1) == 0.0
    assert guard.source(2, 3, True, 0.2).kind == 'rival_publisher'
    assert guard.source(1, 4, True, 0.3).kind == 'publisher_changed'
    assert guard.source(1, 4, True, 0.45).kind == 'source_hold'
    assert guard.source(1, 4, True, 0.5) is None
    assert guard.apply(0.1, 0.5) > 0.0


# -- the nodes' decisions ----------------------------------------------------------------------
def joint(stamp, angle=1.0, velocity=0.0, motor_velocity=0.0, motor_torque=0.0):
    return JointValues(stamp, angle, velocity, 0.0, 0.0, motor_velocity, motor_torque)


def controller(**watch):
    return ControllerSupervisor(
        AssistController('gc', ArmParams(payload_mass=3.0), 'least_squares', EstimatorParams(),
                         80.0), LoopTiming(), WatchdogSettings(**watch))


def offer_sample(sup, stamp, source=(1, 1), **values):
    sup.offer('human', stamp, values.get('human', 0.0), 0.0, source=source)
    sup.offer('accel', stamp, values.get('accel', 0.0), 0.0, source=source)
    return sup.offer('joint', stamp, joint(stamp, values.get('angle', 1.0)), 0.0, source=source)


def test_controller_answers_a_sample_and_a_far_future_human_torque_blocks_nothing():
    sup = controller(recovery_steps=3)
    assert offer_sample(sup, 0).torque > 0.0
    assert sup.offer('human', 10**15, 0.0, 0.0) is None  # refused, not the newest
    assert sup.watchdog.reason.startswith('/human_torque: stamp 1000000.000000 s')
    answers = [offer_sample(sup, k * MS_NS).torque for k in range(1, 6)]
    assert answers[:3] == [0.0] * 3 and answers[3] > 0.0  # recovered after 3 valid samples
    assert sup.counts['bad_stamps'] == 1 and sup.counts['samples'] == 6


def test_controller_zeroes_a_sample_once_a_stream_is_more_than_watchdog_steps_behind():
    """
    Check that lockstep zeroes the samples once a stream lags the others by more than 2 steps.

    A stream not heard at all yet is not behind (the join waits for it instead); a stream that
    stopped is, once the others are more than ``watchdog_steps`` (2) samples ahead of it.
    """
    sup = controller()
    for k in range(4):  # no human torque ever: nothing to compare, no stale fault
        assert sup.offer('accel', k * MS_NS, 0.0, 0.0) is None
        assert sup.offer('joint', k * MS_NS, joint(k * MS_NS), 0.0) is None
    assert 'stale' not in (sup.watchdog.reason or '')

    sup = controller()
    for k in range(3):
        assert offer_sample(sup, k * MS_NS).torque > 0.0
    for k in (3, 4):  # the human torque stopped at 2 ms: 1, then 2 steps behind
        assert sup.offer('accel', k * MS_NS, 0.0, 0.0) is None
        assert sup.offer('joint', k * MS_NS, joint(k * MS_NS), 0.0) is None
    command = sup.offer('accel', 5 * MS_NS, 0.0, 0.0)  # 3 steps behind
    assert command is not None and command.stamp == 5 * MS_NS and command.torque == 0.0
    assert sup.watchdog.reason == '/human_torque stale (3 steps behind)'


def test_controller_zeroes_a_second_publisher_and_the_estimator_never_sees_it():
    sup = controller(recovery_steps=2)
    offer_sample(sup, 0)
    before = sup.counts['samples']
    rival = offer_sample(sup, MS_NS, source=(2, 2), human=500.0)
    assert rival.torque == 0.0 and sup.counts['samples'] == before
    assert sup.watchdog.reason == '2 publishers on /human_torque'


def test_cable_rate_limit_starts_from_what_the_motor_applied():
    sup = CableSupervisor(CableDrive(CableParams(), DriveLimits(max_torque_rate=100.0)),
                          LoopTiming(), WatchdogSettings())
    sup.on_joint(0, joint(0, motor_velocity=1.0), 0.0)
    first = sup.on_assist(0, 50.0, 0.0)
    assert first.torque == pytest.approx(0.1)
    # The motor applied zero over that step (the command was missed): 0.1 again, not 0.2.
    sup.on_joint(MS_NS, joint(MS_NS, motor_velocity=1.0, motor_torque=0.0), 0.0)
    assert sup.on_assist(MS_NS, 50.0, 0.0).torque == pytest.approx(0.1)


def test_cable_follows_a_restarted_plant():
    sup = CableSupervisor(CableDrive(CableParams(), DriveLimits()), LoopTiming(),
                          WatchdogSettings(recovery_steps=2))
    for k in range(50):
        sup.on_joint(k * MS_NS, joint(k * MS_NS, motor_velocity=1.0), 0.0)
        sup.on_assist(k * MS_NS, 1.0, 0.0)
    assert not sup.watchdog.tripped
    torques = []
    for k in range(6):  # the plant starts again at 0; so does the controller's answering
        sup.on_joint(k * MS_NS, joint(k * MS_NS, motor_velocity=1.0), 0.0)
        command = sup.on_assist(k * MS_NS, 1.0, 0.0)
        torques.append(command.torque if command is not None else None)
    assert torques[0] is None and 0.0 in torques[1:3] and torques[-1] > 0.0
    assert sup.counts['restarts'] == 1  # the joint stream; commands follow its stamps


def test_cable_recovers_when_the_commands_come_before_their_samples():
    """
    Check that the cable recovers when the commands come before their samples.

    While tripped, a sample whose command came first is still a valid step (the command and the
    sample of one stamp may arrive in either order).
    """
    sup = CableSupervisor(CableDrive(CableParams(), DriveLimits()), LoopTiming(),
                          WatchdogSettings(recovery_steps=5))
    sup.on_joint(0, joint(0, motor_velocity=1.0), 0.0)
    sup.on_assist(0, 1.0, 0.0)
    sup.malformed('joint', 'broken', None, 0.0)
    torques = []
    for k in range(1, 12):
        sup.on_assist(k * MS_NS, 1.0, 0.0)  # the command first, then its sample
        torques.append(sup.on_joint(k * MS_NS, joint(k * MS_NS, motor_velocity=1.0), 0.0).torque)
    assert torques[:4] == [0.0] * 4 and torques[-1] > 0.0


# -- time sources (issue 17) -------------------------------------------------------------------
def test_a_clock_that_goes_back_restarts_stamp_tracking():
    """A hijacked clock withdrawn: its stamps never stay the newest."""
    gate = StampGate(StampRules(clock_tolerance_ns=100 * MS_NS))
    real, hijacked = 1_800_000_000 * 10**9, 2_500_000_000 * 10**9
    assert gate.check(real, real) == NEW
    assert gate.check(hijacked, hijacked) == NEW  # the node's clock itself said so
    # The hijacker gone, the clock is real again: the hijacked stamp is left behind.
    assert gate.check(real + 5 * MS_NS, real + 5 * MS_NS) == NEW
    assert gate.newest == real + 5 * MS_NS and gate.clock_changes == 1
    # Within the tolerance the newest is kept: a resend or an older sample is what it was.
    assert gate.check(real + 5 * MS_NS, real + 50 * MS_NS) == REPEAT
    assert gate.check(real + 4 * MS_NS, real + 50 * MS_NS) == STALE_STAMP
    assert gate.clock_changes == 1


def test_a_stamp_ahead_of_the_clock_holds_the_stream_for_at_most_the_tolerance():
    gate = StampGate(StampRules(clock_tolerance_ns=100 * MS_NS))
    clock = 1_800_000_000 * 10**9
    assert gate.check(clock + 99 * MS_NS, clock) == NEW  # just inside the tolerance
    stale = [gate.check(clock + k * MS_NS, clock + k * MS_NS) for k in range(1, 200, 10)]
    taken = stale.index(NEW)
    assert set(stale[:taken]) == {STALE_STAMP} and (1 + 10 * taken) <= 100 + 99 + 10


def test_controller_resumes_after_a_hijacked_clock_is_withdrawn():
    sup = ControllerSupervisor(AssistController('gc', ArmParams(payload_mass=3.0),
                                                'least_squares', EstimatorParams(), 80.0),
                               LoopTiming(lockstep=False, rate_hz=200.0),
                               WatchdogSettings(watchdog_timeout=0.02, recovery_hold=0.2))
    real, hijacked = 1_800_000_000 * 10**9, 2_500_000_000 * 10**9
    step = 5 * MS_NS

    def sample(k, clock, wall):
        for stream, value in (('human', 1.0), ('accel', 0.0)):
            sup.offer(stream, clock, value, wall, clock)
        return sup.offer('joint', clock, joint(clock, 1.0), wall, clock)

    sup.start(0.0)
    assert sample(0, real, 0.0).torque > 0.0
    for k in range(1, 40):  # 0.2 s on the hijacked clock: the stamps follow it
        sample(k, hijacked + k * step, k * 0.005)
    answers = []
    wall = 0.2
    for k in range(1, 200):  # the hijacker gone: 1 s of real samples
        wall += 0.005
        command = sample(k, real + 40 * step + k * step, wall)
        answers.append((wall, command.torque if command is not None else None))
    resumed = next(w for w, t in answers if t is not None and t > 0.0)
    assert resumed - 0.2 <= 0.2 + 0.02, answers[:60]  # the recovery hold, one sample more
    assert sup.counts['clock_changes'] >= 1
