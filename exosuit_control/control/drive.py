# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The cable drive: the requested elbow torque τ_a → a motor torque τ_m = G⁻¹·τ_a, within limits.

The cable's physics (h(θ), r(θ), G(θ, θ̇_m), the sign convention) is ``exosuit_sim.cable``; this
is what the drive computes from it: the inverse map, tension only, the rate and torque limits
and the slack check.
"""

from __future__ import annotations

from dataclasses import dataclass

from exosuit_sim.cable import CableParams, gain, motor_velocity


def motor_torque_for(assist: float, angle: float, motor_speed: float,
                     cable: CableParams) -> float:
    """Inverse map τ_m = τ_a / G (N·m); zero for a non-positive request or moment arm."""
    if assist <= 0.0:
        return 0.0
    g = gain(angle, motor_speed, cable)
    if g <= 0.0:
        return 0.0
    return assist / g


@dataclass(frozen=True)
class DriveLimits:
    """What the cable drive never exceeds."""

    max_motor_torque: float = 2.0
    """N·m at the motor."""
    max_torque_rate: float = 500.0
    """N·m/s: the largest rise of the motor torque; ``inf`` disables the limit."""
    slack_tolerance: float = 10.0
    """rad/s of motor speed the motor may pay out beyond what the elbow explains."""
    slack_samples: int = 3
    """Consecutive samples the motor must pay out beyond the tolerance before the cable counts
    as slack. What the elbow explains comes from the measured θ̇ times N·r(θ)/R_m (≈ 40–90):
    a rate gyro's white noise of 0.03 rad/s (``harsh``) is 1.3–2.6 rad/s at the motor, so a
    single sample beyond 10 rad/s comes about once a trial. A slack cable pays out on every
    sample until it is caught: three in a row (3 ms at 1 kHz) before it trips."""


@dataclass(frozen=True)
class DriveOutput:
    motor_torque: float
    """τ_m to send (N·m)."""
    limited: bool
    """The torque limit cut the request."""
    rate_limited: bool
    """The rate limit cut the request."""
    slack: bool
    """Slack detected: the output is zero."""


class CableDrive:
    """
    τ_a request → τ_m: inverse map, tension only, rate limit, torque limit, slack check.

    The rate limit holds back rises only: less tension is the safe direction, and a request
    for zero (a controller that tripped) must reach the motor at once. It starts from the torque
    the motor *applied* over the last step, as the joint state reports it, not from the last
    command sent: after a step the motor applied as zero (a missed command, a fault), the next
    command ramps up from zero, and two commands computed from the same sample (interleaved
    stamps) cannot add their steps up.
    """

    def __init__(self, cable: CableParams, limits: DriveLimits) -> None:
        self.cable = cable
        self.limits = limits
        self.paying_out = 0
        """Consecutive samples, up to this one, at which the motor paid out beyond what the
        elbow explains (with tension commanded)."""

    def command(self, assist: float, angle: float, velocity: float, motor_speed: float,
                dt: float, applied: float) -> DriveOutput:
        """
        Return the motor torque τ_m that delivers ``assist``, within the drive limits.

        τ_m for the request ``assist`` (N·m at the elbow) at the joint state (θ, θ̇, θ̇_m)
        whose motor torque over the last step was ``applied``; ``dt`` the step (s). One call
        per sample: the slack check counts calls.
        """
        lim = self.limits
        # A reading: trusted no further than the limits (and a non-number as zero).
        previous = (min(applied, lim.max_motor_torque) if applied > 0.0 else 0.0)
        request = motor_torque_for(assist, angle, motor_speed, self.cable)
        ceiling = previous + lim.max_torque_rate * dt
        rate_limited = min(request, lim.max_motor_torque) > ceiling
        limited = request > lim.max_motor_torque
        tau = min(request, ceiling, lim.max_motor_torque)
        explained = motor_velocity(angle, velocity, self.cable)
        if tau > 0.0 and motor_speed < explained - lim.slack_tolerance:
            self.paying_out += 1
        else:
            self.paying_out = 0
        is_slack = self.paying_out >= lim.slack_samples
        if is_slack:
            tau = 0.0
        return DriveOutput(tau, limited, rate_limited, is_slack)
