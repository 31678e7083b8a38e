# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The motor stage's envelope (``control.envelope``) and the elbow's range of motion in the plant.

Expected values are written out from the paper's geometry (a = 0.05 m, b = 0.1 m, N = 25,
R_m = 0.03 m, μ = 0.07, φ = π), never with the code's own expressions: at θ = π/2 the moment arm
is √(a² + b²)·sin(atan(a/b) + π/4) = (a + b)/√2.
"""

from __future__ import annotations

import math
import re

from exosuit_control.control.envelope import (
    DEFAULT_MAX_ELBOW_TORQUE,
    DriverReading,
    ElbowEnvelope,
    EnvelopeLimits,
)
from exosuit_control.control.estimators import EstimatorParams, MEASURED_RESET_TIME
from exosuit_control.control.motor import MotorGuard, MotorLimits
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.params.arm_plant import check_limits
from exosuit_control.params.arm_plant import PARAMETERS as PLANT_PARAMETERS
from exosuit_control.params.table import typed_values
from exosuit_control.params.typed import ArmPlantParameters
from exosuit_control.ros.nodes.arm_plant import ArmPlantNode
from exosuit_control.ros.params import ParameterError
from exosuit_sim.arm import ArmParams, ArmState, JointLimit, rk4_step
from exosuit_sim.cable import CableParams, gain
from exosuit_sim.human import HumanParams
from exosuit_sim.plant import PlantModel
from exosuit_sim.reference import Reference
from exosuit_sim.sensors import SENSOR_PRESETS, Sensors
import pytest
from rclpy.parameter import Parameter

CABLE = CableParams()
FRICTION = math.exp(0.07 * math.pi)  # e^(μφ)
G_90_IN = 25 * (0.15 / math.sqrt(2)) / 0.03 / FRICTION  # reeling in at 90°: 70.9
G_90_OUT = 25 * (0.15 / math.sqrt(2)) / 0.03 * FRICTION  # paying out at 90°: 110.1
G_0_IN = 25 * 0.05 / 0.03 / FRICTION  # r(0) = a


def envelope(**limits) -> ElbowEnvelope:
    return ElbowEnvelope(EnvelopeLimits(**limits), CABLE)


def at(angle: float, velocity: float = 0.0, motor_velocity: float = 0.0) -> DriverReading:
    return DriverReading(angle, velocity, motor_velocity)


# -- the cap -----------------------------------------------------------------------------------
def test_the_default_cap_is_the_largest_payloads_gravity_moment_and_ten_percent():
    # (m_e·l_c + 25 kg·(l_e + l_w))·g = (1.5343·0.1815 + 25·0.32)·9.81 = 81.21 N·m
    assert DEFAULT_MAX_ELBOW_TORQUE == pytest.approx(1.1 * (0.27847545 + 8.0) * 9.81, rel=1e-12)
    assert 89.3 < DEFAULT_MAX_ELBOW_TORQUE < 89.4
    assert EnvelopeLimits().max_elbow_torque == DEFAULT_MAX_ELBOW_TORQUE


@pytest.mark.parametrize('motor_velocity, g', [(0.0, G_90_IN), (3.0, G_90_IN), (-3.0, G_90_OUT)],
                         ids=['still', 'reeling in', 'paying out'])
def test_the_elbow_torque_is_capped_with_the_gain_at_the_measured_angle_and_speed(
        motor_velocity, g):
    env = envelope(max_elbow_torque=50.0)
    allowed = env.limit(2.0, at(math.pi / 2, 0.0, motor_velocity))
    assert allowed == pytest.approx(50.0 / g, rel=1e-12)
    # What the plant's cable then delivers is the cap at most, to the last bit.
    assert gain(math.pi / 2, motor_velocity, CABLE) * allowed <= 50.0
    assert env.counts['elbow_torque'] == 1 and env.trip.kind == 'elbow_torque'
    assert env.largest_request == pytest.approx(2.0 * g, rel=1e-12)
    # Below the cap: through unchanged, the same float.
    small = 0.9 * 50.0 / g
    assert env.limit(small, at(math.pi / 2, 0.0, motor_velocity)) == small
    assert env.trip is None and env.trips == 1


def test_the_cap_never_rounds_above_itself():
    env = envelope(max_elbow_torque=37.3)
    for i in range(400):
        angle, speed = -0.3 + i * 0.007, (-1.0) ** i * (i % 7)
        allowed = env.limit(1.9, at(angle, 0.0, speed))
        g = gain(max(angle, 0.0), speed, CABLE)
        if g * 1.9 > 37.3:
            assert g * allowed <= 37.3, angle
            assert g * allowed > 37.3 * (1 - 1e-12)
        else:
            assert allowed == 1.9


def test_below_the_extension_limit_flexion_is_allowed_with_the_gain_at_the_limit():
    env = envelope(max_elbow_torque=10.0, rom_lower=0.0)
    # Hyperextended: flexion pulls the elbow back into its range, so it is not withheld ...
    assert env.limit(0.1, at(-0.1)) == 0.1
    assert env.trip is None
    # ... but capped with G at θ = 0 (larger than G at −0.1 rad), i.e. at 10 / 33.4 N·m.
    assert env.limit(2.0, at(-0.1)) == pytest.approx(10.0 / G_0_IN, rel=1e-12)
    assert gain(-0.1, 0.0, CABLE) * env.limit(2.0, at(-0.1)) < 10.0


# -- range of motion and speed -----------------------------------------------------------------
def test_no_torque_at_or_beyond_the_flexion_limit():
    env = envelope(rom_upper=2.5)
    assert env.limit(0.5, at(2.4999)) == 0.5
    assert env.limit(0.5, at(2.5)) == 0.0
    assert env.trip.kind == 'range_of_motion' and '2.5 rad' in env.trip.message
    assert env.limit(0.5, at(3.3)) == 0.0
    assert env.counts['range_of_motion'] == 2 and env.trips == 1


@pytest.mark.parametrize('velocity, allowed', [(6.0, 0.5), (-6.0, 0.5), (6.0001, 0.0),
                                               (-7.0, 0.0), (80.0, 0.0)])
def test_zero_torque_above_the_speed_limit(velocity, allowed):
    env = envelope(max_elbow_speed=6.0)
    assert env.limit(0.5, at(1.0, velocity)) == allowed
    assert (env.trip is not None) == (allowed == 0.0)


@pytest.mark.parametrize('reading', [None, at(math.nan), at(1.0, math.inf),
                                     at(1.0, 0.0, -math.inf)])
def test_no_reading_no_torque(reading):
    env = envelope()
    assert env.limit(0.5, reading) == 0.0
    assert env.trip.kind == 'no_reading'


def test_a_trip_keeps_its_first_reason_counts_the_rest_and_clears_by_itself():
    guard = MotorGuard(MotorLimits(max_torque=2.0, max_torque_rate=1000.0),
                       envelope(max_elbow_speed=6.0, rom_upper=2.5))
    env = guard.envelope
    guard.reset(-1e-3)
    assert guard.apply(0.5, 0.0, at(1.0, 1.0)) == 0.5
    assert guard.apply(0.5, 1e-3, at(1.2, 9.0)) == 0.0  # too fast
    assert guard.apply(0.5, 2e-3, at(2.6, 1.0)) == 0.0  # and then beyond the range
    assert env.trip.kind == 'speed' and env.then['range_of_motion'] == 1
    # Nothing asked while the elbow is still beyond its range: still tripped, nothing counted.
    assert guard.apply(0.0, 3e-3, at(2.6, -1.0)) == 0.0
    assert env.trip.kind == 'speed' and env.counts['range_of_motion'] == 1
    # The condition gone: torque again, at once, rising from the zero applied at the motor's
    # own rate (1000 N·m/s × 1 ms), no lock-out and no hold.
    # (1.2 N·m at 1 rad is 74 N·m at the elbow: under the cap.)
    assert guard.apply(1.2, 4e-3, at(1.0, 1.0)) == pytest.approx(1.0)
    assert env.trip is None and env.last.kind == 'speed' and env.trips == 1
    assert guard.apply(1.2, 5e-3, at(1.0, 1.0)) == 1.2
    assert guard.apply(0.5, 6e-3, at(1.0, 7.0)) == 0.0
    assert env.trips == 2 and env.counts == {'no_reading': 0, 'speed': 2,
                                             'range_of_motion': 1, 'elbow_torque': 0}


def test_a_guard_with_an_envelope_and_no_reading_applies_zero():
    guard = MotorGuard(MotorLimits(), envelope())
    guard.reset(-1.0)
    assert guard.apply(1.0, 0.0) == 0.0
    assert guard.apply(1.0, 0.001, at(1.0)) == 1.0


@pytest.mark.parametrize('limits, words', [
    ({'rom_lower': 2.0, 'rom_upper': 1.0}, 'rom_lower'),
    ({'max_elbow_torque': math.nan}, 'max_elbow_torque'),
    ({'max_elbow_speed': -1.0}, 'max_elbow_speed'),
])
def test_bad_envelope_limits_are_refused(limits, words):
    with pytest.raises(ValueError, match=words):
        EnvelopeLimits(**limits)


# -- the joint limit ---------------------------------------------------------------------------
LIMIT = JointLimit()


def test_the_joint_limit_defaults_are_the_human_range_of_motion():
    assert LIMIT.lower == pytest.approx(-10 * math.pi / 180)
    assert LIMIT.upper == pytest.approx(150 * math.pi / 180)
    assert LIMIT.transition == pytest.approx(5 * math.pi / 180)


def test_the_limit_torque_against_hand_computed_values():
    w, k, d = LIMIT.transition, 2000.0, 10.0
    assert LIMIT.torque(1.0, 3.0) == 0.0 and LIMIT.torque(LIMIT.upper, 3.0) == 0.0
    # Half-way through the transition the smooth step is 10/8 − 15/16 + 6/32 = 0.5.
    assert LIMIT.torque(LIMIT.upper + w / 2, 2.0) == pytest.approx(-k * 0.5 * w / 2 - d * 1.0)
    assert LIMIT.torque(LIMIT.lower - w / 2, -2.0) == pytest.approx(k * 0.5 * w / 2 + d * 1.0)
    # A quarter of the way: 10/64 − 15/256 + 6/1024 = 0.103515625.
    assert LIMIT.torque(LIMIT.upper + w / 4, 0.0) == pytest.approx(-k * 0.103515625 * w / 4)
    # Past the transition: the full stiffness and damping.
    assert LIMIT.torque(LIMIT.upper + 2 * w, -1.0) == pytest.approx(-k * 2 * w + d)


def test_inside_the_range_the_step_is_the_papers_bit_for_bit():
    arm = ArmParams(payload_mass=5.0, damping=0.1)
    for i in range(300):
        state = ArmState(-0.15 + i * 0.009, (i % 13 - 6) * 0.2)
        torque = (i % 17) * 3.0
        assert rk4_step(state, torque, arm, 1e-3, LIMIT) == rk4_step(state, torque, arm, 1e-3)


def equilibrium(torque: float, arm: ArmParams) -> float:
    """θ beyond the upper limit where K·(θ − θ_u) = τ − σ·g·sin θ (bisection; past the ramp)."""
    lo, hi = LIMIT.upper + LIMIT.transition, LIMIT.upper + 3.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        excess = torque - arm.sigma * 9.81 * math.sin(mid) - 2000.0 * (mid - LIMIT.upper)
        lo, hi = (mid, hi) if excess > 0 else (lo, mid)
    return lo


@pytest.mark.parametrize('rate_hz', [1000.0, 100.0])
def test_the_largest_cable_torque_cannot_push_the_elbow_far_past_its_limit(rate_hz):
    # 2 N·m at the motor through the largest gain (~116) is ~232 N·m at the elbow.
    arm, torque, dt = ArmParams(), 232.0, 1.0 / rate_hz
    state, top = ArmState(2.0, 0.0), 0.0
    for _ in range(round(3.0 / dt)):
        state = rk4_step(state, torque, arm, dt, LIMIT)
        top = max(top, state.angle)
    expected = equilibrium(torque, arm)
    assert state.angle == pytest.approx(expected, abs=1e-6)
    assert abs(state.velocity) < 1e-6
    # It hits the limit at ~117 rad/s (232 N·m over 0.6 rad of free run) and overshoots the
    # equilibrium (150° + 6.6°) by less than 8°.
    assert top < expected + 0.14 < 5.0


def test_an_elbow_slammed_into_its_limit_at_89_rad_per_s_stops_within_it():
    # The issue's rogue reached 83–89 rad/s; its kinetic energy ½·I·v² = 80 J meets ½·K·x².
    arm, state, top = ArmParams(), ArmState(LIMIT.upper, 89.0), 0.0
    for _ in range(500):
        state = rk4_step(state, 0.0, arm, 1e-3, LIMIT)
        top = max(top, state.angle)
        assert math.isfinite(state.angle)
    assert top - LIMIT.upper < math.sqrt(0.0201 * 89.0 ** 2 / 2000.0) + LIMIT.transition
    assert state.angle < LIMIT.upper + 0.05


def test_no_trial_touches_the_joint_limit_and_no_step_applies_more_than_the_cap():
    """
    Check the paper's trials, GC at 10 kg and lifts.

    The sweep's trials, GC at 10 kg and 14 s of lifts (10 kg, then 3 kg) in the offline loop,
    which the graph reproduces bit for bit: the elbow never leaves [θ_l, θ_u] (so the joint
    limit never acted: the trials are the paper's Eq. 1), the envelope never lowered a torque
    and no step delivered more than the cap.
    """
    cap = EnvelopeLimits().max_elbow_torque
    runs = [LoopConfig(controller=c, arm=ArmParams(payload_mass=m),
                       human=HumanParams(gravity_feedforward=c == 'none'))
            for c in ('none', 'gc', 'agc') for m in (0.0, 3.0, 5.0, 10.0)]
    runs.append(LoopConfig(controller='gc', arm=ArmParams(payload_mass=10.0), duration=14.0,
                           reference=Reference('lifts'), payload_step=(7.0, 3.0)))
    realistic = SENSOR_PRESETS['realistic']
    runs.append(LoopConfig(controller='agc', arm=ArmParams(payload_mass=5.0),
                           sensors=realistic, seed=3,  # what the trial tells the controller
                           estimator_delay=realistic.human_torque_delay,
                           estimator_params=EstimatorParams(reset_time=MEASURED_RESET_TIME)))
    for config in runs:
        record = run_loop(config)
        angles = [s.angle for s in record.samples]
        assert LIMIT.lower < min(angles) and max(angles) < LIMIT.upper, config
        assert record.envelope == {'no_reading': 0, 'speed': 0, 'range_of_motion': 0,
                                   'elbow_torque': 0, 'trips': 0}, config
        assert max(s.assist_torque for s in record.samples) <= cap


def drive_the_motor_flat_out(sensors: str, seconds: float = 3.0, human: bool = True):
    """
    Return the true samples and the torques applied: the motor commanded 2 N·m at every step.

    The motor stage's guard and envelope at their defaults, the plant with the empty arm, the
    human tracking the paper's lift (or not there: kp = kd = 0), measured with ``sensors``.
    """
    dt = 1e-3
    plant = PlantModel(human=HumanParams() if human else HumanParams(kp=0.0, kd=0.0))
    guard = MotorGuard(MotorLimits(), ElbowEnvelope(EnvelopeLimits(), CABLE))
    guard.reset(-dt)
    meter = Sensors(SENSOR_PRESETS[sensors], 5, dt)
    sample, samples, readings, applied = plant.initial(), [], [], []
    for k in range(round(seconds / dt)):
        m = meter.measure(sample)
        readings.append(DriverReading(m.angle, m.velocity, m.motor_velocity))
        applied.append(guard.apply(2.0, k * dt, readings[-1]))
        samples.append(sample)
        sample = plant.step(sample, applied[-1], dt, time=(k + 1) * dt)
    samples.append(sample)
    return samples, readings, applied, guard.envelope


@pytest.mark.parametrize('sensors, human', [('ideal', True), ('ideal', False),
                                            ('realistic', True)])
def test_the_motor_flat_out_is_held_inside_the_envelope(sensors, human):
    samples, readings, applied, env = drive_the_motor_flat_out(sensors, human=human)
    lim = EnvelopeLimits()
    taus = [s.assist_torque for s in samples[1:]]
    top = max(s.angle for s in samples)
    # The speed at which the motor applied torque, and the fastest the arm went at all (the
    # human's tracker pulling it back down from its limit, or, without a human, the forearm
    # swinging down under gravity: ~22 rad/s at the bottom from 2.5 rad, no torque applied).
    driven = max(abs(s.velocity) for s, tau in zip(samples, applied) if tau > 0.0)
    fastest = max(abs(s.velocity) for s in samples)
    print(f'{sensors}, human {human}: max τ_a {max(taus):.6f} N·m '
          f'(cap {lim.max_elbow_torque:.6f}),'
          f' max θ {top:.4f} rad, max |θ̇| with torque {driven:.3f} rad/s (at all {fastest:.3f});'
          f' steps lowered {env.counts}')
    # Each of the three conditions held the motor at some point.
    assert all(env.counts[r] > 0 for r in ('speed', 'range_of_motion', 'elbow_torque'))
    if sensors == 'ideal':
        assert max(taus) <= lim.max_elbow_torque  # exactly: the driver reads the truth
    else:
        # The 14-bit encoder reads θ a count low at most; G changes by at most
        # ½·cot(atan(a/b))·2π/2¹⁴ = 3.8e-4 of itself over a count.
        assert max(taus) <= lim.max_elbow_torque * (1 + 3.9e-4)
    for reading, tau_m in zip(readings, applied):
        if reading.angle >= lim.rom_upper or abs(reading.velocity) > lim.max_elbow_speed:
            assert tau_m == 0.0
    # The human holds the elbow inside the joint's range; without one it coasts past the
    # envelope's 2.5 rad at up to 6 rad/s (0.36 J) into the joint limit, which stops it.
    assert top < (LIMIT.upper if human else LIMIT.upper + 0.1)
    # No torque at a speed above the limit (the readings are the truth or, realistic, within
    # the gyro's noise and bias of it).
    assert driven <= lim.max_elbow_speed + (0.0 if sensors == 'ideal' else 0.1)


@pytest.mark.parametrize('overrides, reason', [
    ({'joint_limit.lower': 1.0, 'joint_limit.upper': 0.9},
     'joint_limit.lower must be below joint_limit.upper, got 1 >= 0.9 rad'),
    ({'initial_angle': -0.5}, 'initial_angle must be within the joint limits'),
    ({'motor.rom_lower': 1.0, 'motor.rom_upper': 0.9},
     'motor.rom_lower must be below motor.rom_upper'),
    ({'motor.rom_upper': 2.7}, 'motor.rom_upper must be at most joint_limit.upper (2.61799 rad)'),
    ({'joint_limit.upper_stiffness': 0.0}, 'joint_limit.upper_stiffness must be within'),
    ({'joint_limit.transition': 0.0}, 'joint_limit.transition must be within'),
    ({'motor.max_elbow_torque': 500.0}, 'motor.max_elbow_torque must be within [0, 200] N·m'),
    ({'motor.max_elbow_speed': math.nan}, 'motor.max_elbow_speed must be finite'),
    ({'motor.rom_upper': 'high'}, 'motor.rom_upper must be a float'),
])
def test_a_plant_with_bad_limits_refuses_to_start_and_says_why(context, overrides, reason):
    with pytest.raises(ParameterError, match=re.escape(reason)):
        ArmPlantNode(context=context, parameter_overrides=[
            Parameter(name, value=value) for name, value in overrides.items()])


def test_the_console_shows_a_trip_with_its_first_reason_and_the_counts():
    from exosuit_control.console.bridge import envelope_status
    plant = {'_message': 'running; envelope: elbow speed 7.1 rad/s beyond 6 rad/s',
             'envelope': 'speed', 'envelope trips': '3', 'envelope speed': '12',
             'envelope range_of_motion': '0', 'envelope elbow_torque': '4',
             'envelope no_reading': '0', 'envelope then elbow_torque': '2',
             'envelope last': 'elbow speed 7.1 rad/s beyond 6 rad/s', 'step': '812'}
    assert envelope_status(plant) == {
        'tripped': True, 'reason': 'speed', 'message': 'elbow speed 7.1 rad/s beyond 6 rad/s',
        'trips': 3, 'last': 'elbow speed 7.1 rad/s beyond 6 rad/s',
        'counts': {'speed': 12, 'range_of_motion': 0, 'elbow_torque': 4, 'no_reading': 0,
                   'then elbow_torque': 2}}
    cleared = {**plant, '_message': 'running', 'envelope': 'clear'}
    assert envelope_status(cleared)['tripped'] is False
    assert envelope_status(cleared)['message'] == ''
    assert envelope_status({'step': '3'}) is None  # a plant that never reported it


def _plant_defaults(model: str, changed: dict[str, float] | None = None) -> ArmPlantParameters:
    """Return the plant's parameters at their defaults on ``model``, as it declares them."""
    values: dict[str, object] = {'plant.model': model}
    for p in PLANT_PARAMETERS[1:]:
        values[p.name] = p.default if p.default_from is None else p.default_from(values)
    return typed_values(ArmPlantParameters, PLANT_PARAMETERS, {**values, **(changed or {})})


def test_on_arm26_the_motor_stops_assisting_before_the_elbow_meets_arm26s_stop():
    """
    arm26's elbow stop is at 130° (2.269 rad), the rigid model's at 150°.

    The envelope's 2.5 rad default would let the motor pull against arm26's stop: on arm26 its
    default is as far below that stop as 2.5 rad is below 150°, and a flexion end beyond the
    stop is refused at start-up with the reason; the rigid plant's are as they were.
    """
    assert PLANT_PARAMETERS[0].name == 'plant.model'
    rigid, arm26 = _plant_defaults('rigid_1dof'), _plant_defaults('opensim_arm26')
    assert rigid.motor_rom_upper == 2.5
    assert arm26.motor_rom_upper == pytest.approx(2.26892803 - (math.radians(150) - 2.5))
    assert check_limits(rigid) is None and check_limits(arm26) is None
    assert check_limits(_plant_defaults('rigid_1dof', {'motor.rom_upper': 2.4})) is None
    reason = check_limits(_plant_defaults('opensim_arm26', {'motor.rom_upper': 2.4}))
    assert reason is not None and "opensim_arm26's flexion stop (2.26893 rad)" in reason
