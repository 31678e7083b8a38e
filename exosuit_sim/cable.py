# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The cable as physics: motor torque τ_m → elbow torque τ_a through a Bowden sheath.

A single flexor cable through a Bowden sheath (the plant's side; the drive that computes τ_m is
``exosuit_control.control.drive``).

Sign convention (all of it follows from "flexion is positive"):

* θ is elbow flexion; τ_a > 0 flexes the elbow.
* h(θ) is the change of cable length between the upper-arm and forearm straps (paper's extension
  function): h(0) = 0 and h decreases as the elbow flexes, so flexing reels cable in.
* The moment arm is r(θ) = −dh/dθ = √(a² + b²)·sin(atan(a/b) + θ/2): positive in flexion,
  r(0) = a. The paper writes τ_a = (∂h/∂θ)·F₂ with its own sign on h; with r = −dh/dθ a pulling
  cable gives a flexing torque, which is what the hardware does.
* θ_m is the motor angle, positive when reeling in: θ_m = −N·h(θ)/R_m for a taut, inextensible
  cable, hence θ̇_m = N·r(θ)·θ̇/R_m.
* Sheath friction (capstan): reeling in (θ̇_m ≥ 0) the motor drags the cable through the sheath
  and the arm sees F₂ = F₁·e^(−μφ); paying out (θ̇_m < 0) the arm drags it back and sees
  F₂ = F₁·e^(+μφ). F₁ = N·τ_m/R_m is the tension at the spool.
* G(θ, θ̇_m) = N·r(θ)·e^(∓μφ)/R_m and τ_a = G·τ_m. A cable only pulls: τ_m ≥ 0 and τ_a ≥ 0.
"""

from __future__ import annotations

from dataclasses import dataclass
import math


@dataclass(frozen=True)
class CableParams:
    """Cable geometry and drive; defaults are the paper's Table 2."""

    strap_half_width: float = 0.05
    """a, half width of the forearm at the strap (m)."""
    strap_distance: float = 0.1
    """b, distance from the elbow joint to the strap (m)."""
    spool_radius: float = 0.03
    """R_m, radius of the spool (m)."""
    gear_ratio: float = 25.0
    """N, gearbox ratio."""
    friction: float = 0.07
    """μ, cable-sheath friction coefficient."""
    sheath_curvature: float = math.pi
    """φ, total wrap angle of the sheath (rad)."""

    @property
    def friction_factor(self) -> float:
        """e^(μφ), the capstan ratio."""
        return math.exp(self.friction * self.sheath_curvature)


def extension(angle: float, cable: CableParams) -> float:
    """h(θ) = 2√(a² + b²)·cos(atan(a/b) + θ/2) − 2b (m); zero at θ = 0, negative in flexion."""
    a, b = cable.strap_half_width, cable.strap_distance
    return 2.0 * math.hypot(a, b) * math.cos(math.atan2(a, b) + 0.5 * angle) - 2.0 * b


def moment_arm(angle: float, cable: CableParams) -> float:
    """r(θ) = −dh/dθ = √(a² + b²)·sin(atan(a/b) + θ/2) (m); r(0) = a."""
    a, b = cable.strap_half_width, cable.strap_distance
    return math.hypot(a, b) * math.sin(math.atan2(a, b) + 0.5 * angle)


def motor_angle(angle: float, cable: CableParams) -> float:
    """θ_m = −N·h(θ)/R_m (rad), zero with the arm hanging, growing as the cable reels in."""
    return -cable.gear_ratio * extension(angle, cable) / cable.spool_radius


def motor_velocity(angle: float, velocity: float, cable: CableParams) -> float:
    """θ̇_m = N·r(θ)·θ̇/R_m (rad/s), positive when reeling in."""
    return cable.gear_ratio * moment_arm(angle, cable) * velocity / cable.spool_radius


def gain(angle: float, motor_speed: float, cable: CableParams) -> float:
    """
    Return the cable's gain G: N·m of τ_a per N·m of τ_m.

    G(θ, θ̇_m) = N·r(θ)/R_m · e^(−μφ) if θ̇_m ≥ 0 else · e^(+μφ).
    """
    base = cable.gear_ratio * moment_arm(angle, cable) / cable.spool_radius
    return base / cable.friction_factor if motor_speed >= 0.0 else base * cable.friction_factor


def assist_torque(motor_torque: float, angle: float, motor_speed: float,
                  cable: CableParams) -> float:
    """
    Elbow torque τ_a = G·τ_m delivered by a motor torque (N·m); zero if the cable is slack.

    A negative motor torque would push on a cable, which cannot happen: it delivers nothing. So
    does a cable whose moment arm has turned negative (far outside the elbow's range).
    """
    if motor_torque <= 0.0:
        return 0.0
    return max(0.0, gain(angle, motor_speed, cable) * motor_torque)
