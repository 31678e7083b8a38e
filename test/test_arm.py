# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Arm dynamics (Eq. 1), reference trajectories and the simulated human."""

import math

from exosuit_control.control.drive import motor_torque_for
from exosuit_sim.arm import acceleration, ArmParams, ArmState, GRAVITY, gravity_torque, rk4_step
from exosuit_sim.cable import CableParams
from exosuit_sim.human import human_torque, HumanParams
from exosuit_sim.plant import PlantModel
from exosuit_sim.reference import Reference, ReferenceSample
import pytest


def test_sigma_from_table_2():
    assert ArmParams().sigma == pytest.approx(1.5343 * 0.1815, rel=1e-12)
    assert ArmParams(payload_mass=3.0).sigma == pytest.approx(1.5343 * 0.1815 + 3 * 0.32)


def test_payload_inertia_is_optional():
    assert ArmParams(payload_mass=10.0).total_inertia == 0.0201
    assert ArmParams(payload_mass=10.0, payload_inertia=True).total_inertia == pytest.approx(
        0.0201 + 10 * 0.32 ** 2)


def test_acceleration_balances_eq_1():
    arm = ArmParams(payload_mass=5.0, damping=0.3)
    state = ArmState(0.7, -0.4)
    torque = 4.2
    qdd = acceleration(state, torque, arm)
    lhs = arm.inertia * qdd + arm.damping * state.velocity + arm.sigma * GRAVITY * math.sin(0.7)
    assert lhs == pytest.approx(torque, rel=1e-12)


def test_rk4_matches_the_free_pendulum_energy_and_small_angle_solution():
    # Small oscillation about θ = 0: θ(t) = θ₀·cos(√(σg/I)·t).
    arm = ArmParams()
    theta0 = 1e-4
    omega = math.sqrt(arm.sigma * GRAVITY / arm.inertia)
    state, dt = ArmState(theta0, 0.0), 1e-3
    for _ in range(1000):
        state = rk4_step(state, 0.0, arm, dt)
    assert state.angle == pytest.approx(theta0 * math.cos(omega * 1.0), abs=1e-9)


def test_rk4_is_fourth_order():
    arm = ArmParams(payload_mass=3.0)
    start = ArmState(1.0, 0.0)

    def run(dt):
        state = start
        for _ in range(round(0.5 / dt)):
            state = rk4_step(state, 2.0, arm, dt)
        return state.angle

    exact = run(1e-4)
    e1, e2 = abs(run(1e-2) - exact), abs(run(5e-3) - exact)
    assert 12 < e1 / e2 < 20  # 2⁴ = 16


@pytest.mark.parametrize('t', [0.0, 0.5, 1.0, 2.0, 3.3])
def test_flex_reference_values_and_derivatives(t):
    ref = Reference('flex', math.pi / 2, math.pi / 2)
    s = ref.sample(t)
    assert s.angle == pytest.approx(math.pi / 4 * (1 - math.cos(math.pi / 2 * t)))
    h = 1e-5
    assert s.velocity == pytest.approx(
        (ref.sample(t + h).angle - ref.sample(t - h).angle) / (2 * h), rel=1e-6, abs=1e-9)
    assert s.acceleration == pytest.approx(
        (ref.sample(t + h).velocity - ref.sample(t - h).velocity) / (2 * h), rel=1e-6, abs=1e-8)


def test_flex_goes_zero_to_ninety_to_zero_in_four_seconds():
    ref = Reference()
    assert ref.sample(0.0).angle == 0.0
    assert ref.sample(2.0).angle == pytest.approx(math.pi / 2)
    assert ref.sample(4.0).angle == pytest.approx(0.0, abs=1e-12)


def test_lifts_repeat_the_flex_cycle_with_rests_between():
    ref, flex = Reference('lifts', rest=2.0), Reference('flex')
    for t in (0.0, 1.0, 2.0, 3.9):
        assert ref.sample(t) == flex.sample(t)  # the first lift is flex itself
        assert ref.sample(t + 6.0).angle == pytest.approx(flex.sample(t).angle, abs=1e-9)
        assert ref.sample(t + 36.0).velocity == pytest.approx(
            flex.sample(t).velocity, abs=1e-8)
    for t in (4.0, 4.7, 5.99, 10.5, 58.0):  # at rest, the arm hanging
        assert (ref.sample(t).angle, ref.sample(t).velocity) == (0.0, 0.0)
    assert ref.sample(8.0).angle == pytest.approx(math.pi / 2)  # the second lift's top


def test_paper_sine_hyperextends():
    ref = Reference('paper_sine')
    assert ref.sample(3.0).angle == pytest.approx(-math.pi / 2)
    assert ref.sample(0.0).velocity == pytest.approx(math.pi / 2 * math.pi / 2)


def test_unknown_reference_is_refused():
    with pytest.raises(ValueError, match='flex'):
        Reference('square')  # type: ignore[arg-type]


def test_human_computed_torque_law():
    arm = ArmParams(payload_mass=3.0, damping=0.2)
    ref = ReferenceSample(angle=1.0, velocity=0.5, acceleration=-2.0)
    state = ArmState(0.9, 0.7)
    human = HumanParams(kp=100.0, kd=20.0)
    expected = 0.0201 * -2.0 + 0.2 * 0.7 - 0.0201 * (100.0 * -0.1 + 20.0 * 0.2)
    assert human_torque(state, ref, arm, human) == pytest.approx(expected)
    with_gravity = HumanParams(kp=100.0, kd=20.0, gravity_feedforward=True)
    assert human_torque(state, ref, arm, with_gravity) == pytest.approx(
        expected + arm.sigma * GRAVITY * math.sin(0.9))


@pytest.mark.parametrize('speed_sign', [1.0, -1.0])
def test_gc_exactly_cancels_gravity_in_the_plant(speed_sign):
    """τ_m = G⁻¹·σ·g·sin θ makes the plant's net torque equal the human's alone."""
    arm, cable = ArmParams(payload_mass=5.0), CableParams()
    plant = PlantModel(arm=arm, cable=cable)
    start = plant.initial()
    # Put the arm at 60° moving either way, then hand it the GC motor torque.
    from dataclasses import replace

    from exosuit_sim.cable import motor_velocity
    angle, velocity = math.radians(60), 0.8 * speed_sign
    sample = replace(start, angle=angle, velocity=velocity,
                     motor_velocity=motor_velocity(angle, velocity, cable))
    tau_m = motor_torque_for(gravity_torque(angle, arm), angle, sample.motor_velocity, cable)
    nxt = plant.step(sample, tau_m, 1e-3)
    assert nxt.assist_torque == pytest.approx(gravity_torque(angle, arm), rel=1e-12)


def test_plant_sample_satisfies_eq_1_exactly():
    plant = PlantModel(arm=ArmParams(payload_mass=3.0))
    sample = plant.initial()
    for _ in range(200):
        sample = plant.step(sample, 0.1, 1e-3)
    arm = plant.arm
    lhs = (arm.inertia * sample.acceleration + arm.damping * sample.velocity
           + gravity_torque(sample.angle, arm))
    assert lhs == pytest.approx(sample.human_torque + sample.assist_torque, abs=1e-12)
