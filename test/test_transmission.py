# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Cable transmission against hand-derived values (Table 2: a = 0.05, b = 0.1, R_m = 0.03)."""

import math

from exosuit_control.control.drive import CableDrive, DriveLimits, motor_torque_for
from exosuit_sim.cable import (
    assist_torque,
    CableParams,
    extension,
    gain,
    moment_arm,
    motor_angle,
    motor_velocity,
)
import pytest

CABLE = CableParams()
A, B = 0.05, 0.1
E_MU_PHI = math.exp(0.07 * math.pi)


def test_extension_is_zero_with_the_arm_hanging():
    assert extension(0.0, CABLE) == pytest.approx(0.0, abs=1e-15)


def test_moment_arm_at_zero_is_the_strap_half_width():
    assert moment_arm(0.0, CABLE) == pytest.approx(A, rel=1e-12)


def test_moment_arm_at_ninety_degrees():
    # sin(atan(a/b) + π/4) = (a + b)/(√2·√(a² + b²))  ⇒  r = (a + b)/√2
    assert moment_arm(math.pi / 2, CABLE) == pytest.approx((A + B) / math.sqrt(2), rel=1e-12)


@pytest.mark.parametrize('angle', [0.0, 0.3, 1.0, math.pi / 2, 2.2])
def test_moment_arm_is_minus_the_derivative_of_the_extension(angle):
    step = 1e-6
    derivative = (extension(angle + step, CABLE) - extension(angle - step, CABLE)) / (2 * step)
    assert moment_arm(angle, CABLE) == pytest.approx(-derivative, rel=1e-8)


def test_flexion_reels_cable_in():
    assert extension(1.0, CABLE) < 0.0
    assert motor_angle(1.0, CABLE) > 0.0
    assert motor_velocity(1.0, 0.5, CABLE) > 0.0
    assert motor_velocity(1.0, -0.5, CABLE) < 0.0


def test_motor_velocity_is_the_derivative_of_the_motor_angle():
    angle, rate, step = 0.8, 1.3, 1e-6
    numeric = (motor_angle(angle + rate * step, CABLE)
               - motor_angle(angle - rate * step, CABLE)) / (2 * step)
    assert motor_velocity(angle, rate, CABLE) == pytest.approx(numeric, rel=1e-7)


def test_gain_at_ninety_degrees_both_directions():
    base = 25 * (A + B) / math.sqrt(2) / 0.03  # N·r/R_m = 88.388
    assert gain(math.pi / 2, +1.0, CABLE) == pytest.approx(base / E_MU_PHI, rel=1e-12)
    assert gain(math.pi / 2, -1.0, CABLE) == pytest.approx(base * E_MU_PHI, rel=1e-12)
    assert gain(math.pi / 2, 0.0, CABLE) == gain(math.pi / 2, 1.0, CABLE)  # θ̇_m ≥ 0 branch
    assert gain(math.pi / 2, +1.0, CABLE) == pytest.approx(70.94, abs=0.01)
    assert gain(math.pi / 2, -1.0, CABLE) == pytest.approx(110.13, abs=0.01)


@pytest.mark.parametrize('speed', [1.0, -1.0])
def test_inverse_map_round_trips(speed):
    tau_m = motor_torque_for(12.0, 1.1, speed, CABLE)
    assert assist_torque(tau_m, 1.1, speed, CABLE) == pytest.approx(12.0, rel=1e-12)


def test_cable_only_pulls():
    assert assist_torque(-0.3, 1.0, 1.0, CABLE) == 0.0
    assert motor_torque_for(-5.0, 1.0, 1.0, CABLE) == 0.0
    # Far past the elbow's range the moment arm turns negative: no torque, no command.
    assert moment_arm(-2.0, CABLE) < 0.0
    assert motor_torque_for(5.0, -2.0, 1.0, CABLE) == 0.0
    assert assist_torque(1.0, -2.0, 1.0, CABLE) == 0.0


def explained(angle, velocity):
    return motor_velocity(angle, velocity, CABLE)


def test_drive_limits_torque_and_never_pushes():
    drive = CableDrive(CABLE, DriveLimits(max_motor_torque=2.0, max_torque_rate=math.inf))
    out = drive.command(1000.0, 1.0, 0.5, explained(1.0, 0.5), 1e-3, 0.0)
    assert out.motor_torque == 2.0 and out.limited
    assert drive.command(-1.0, 1.0, 0.5, explained(1.0, 0.5), 1e-3, 2.0).motor_torque == 0.0
    # A reading of the applied torque is not trusted beyond the limit either.
    assert drive.command(1000.0, 1.0, 0.5, explained(1.0, 0.5), 1e-3, 1e9).motor_torque == 2.0


def test_drive_limits_the_torque_rate_from_what_the_motor_applied():
    drive = CableDrive(CABLE, DriveLimits(max_torque_rate=10.0))  # 0.01 N·m per ms
    applied, steps = 0.0, []
    for _ in range(3):
        steps.append(drive.command(20.0, 1.0, 0.0, 0.0, 1e-3, applied))
        applied = steps[-1].motor_torque
    assert [round(s.motor_torque, 12) for s in steps] == [0.01, 0.02, 0.03]
    assert all(s.rate_limited for s in steps)
    # The motor applied zero for a step (a missed command): the ramp starts again from zero,
    # whatever was sent before.
    assert drive.command(20.0, 1.0, 0.0, 0.0, 1e-3, 0.0).motor_torque == pytest.approx(0.01)
    # Two commands from the same sample cannot add their steps up.
    twice = [drive.command(20.0, 1.0, 0.0, 0.0, 1e-3, 0.02) for _ in range(2)]
    assert [s.motor_torque for s in twice] == [pytest.approx(0.03)] * 2


def test_drive_detects_slack_and_sends_nothing():
    drive = CableDrive(CABLE, DriveLimits(slack_tolerance=10.0, max_torque_rate=math.inf,
                                          slack_samples=1))
    taut = drive.command(5.0, 1.0, 0.5, explained(1.0, 0.5) - 9.0, 1e-3, 0.0)
    assert not taut.slack and taut.motor_torque > 0.0
    paying_out = drive.command(5.0, 1.0, 0.5, explained(1.0, 0.5) - 11.0, 1e-3, 0.0)
    assert paying_out.slack and paying_out.motor_torque == 0.0


def test_slack_needs_consecutive_samples_not_one_noisy_one():
    """
    Slack needs, by default, three samples in a row.

    One (a gyro noise spike, read through N·r/R_m) does not trip; a motor that keeps paying
    out does, on its third sample.
    """
    drive = CableDrive(CABLE, DriveLimits(slack_tolerance=10.0, max_torque_rate=math.inf))
    short, fine = explained(1.0, 0.5) - 11.0, explained(1.0, 0.5)
    speeds = [short, fine, short, short, fine, short, short, short, short]
    out = [drive.command(5.0, 1.0, 0.5, s, 1e-3, 0.0).slack for s in speeds]
    assert out == [False, False, False, False, False, False, False, True, True]
