# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
One-degree-of-freedom forearm with a payload in the hand (the paper's Eq. 1).

    I_e·θ̈ + b_e·θ̇ + σ·g·sin θ = τ_h + τ_a,    σ = m_e·l_c + M·(l_e + l_w)

θ is the elbow flexion angle (0 = forearm hanging straight down, positive = flexion), τ_h the
human muscle torque and τ_a the exosuit's assistive torque, both positive in flexion.

The paper's Eq. 1 keeps I_e fixed whatever the payload. A payload held in the hand also adds
M·(l_e + l_w)² of inertia; ``payload_inertia=True`` includes it (off by default, as in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

GRAVITY = 9.81
"""Gravitational acceleration g (m/s²)."""


@dataclass(frozen=True)
class ArmParams:
    """Forearm and payload parameters; defaults are the paper's Table 2."""

    forearm_mass: float = 1.5343
    """m_e, mass of the forearm (kg)."""
    forearm_length: float = 0.28
    """l_e, elbow to end of forearm (m)."""
    com_distance: float = 0.1815
    """l_c, elbow to forearm centre of gravity (m)."""
    wrist_distance: float = 0.04
    """l_w, end of forearm to centre of the wrist, where the payload sits (m)."""
    inertia: float = 0.0201
    """I_e, forearm moment of inertia about the elbow (kg·m²)."""
    damping: float = 0.0
    """b_e, elbow damping (N·m·s/rad)."""
    payload_mass: float = 0.0
    """M, payload held in the hand (kg)."""
    payload_inertia: bool = False
    """Add the payload's point-mass inertia M·(l_e + l_w)² to I_e (not in the paper)."""

    def with_payload(self, payload_mass: float) -> ArmParams:
        return replace(self, payload_mass=payload_mass)

    @property
    def sigma(self) -> float:
        """σ = m_e·l_c + M·(l_e + l_w), the gravity moment per unit g·sin θ (kg·m)."""
        return self.forearm_mass * self.com_distance + self.payload_mass * (
            self.forearm_length + self.wrist_distance)

    @property
    def total_inertia(self) -> float:
        """Inertia the dynamics use (kg·m²): I_e, plus the payload's if ``payload_inertia``."""
        if not self.payload_inertia:
            return self.inertia
        lever = self.forearm_length + self.wrist_distance
        return self.inertia + self.payload_mass * lever * lever

    @property
    def theta(self) -> tuple[float, float, float]:
        """Return the true parameter vector Θ = [I, b, σ] that the AGC estimator looks for."""
        return (self.total_inertia, self.damping, self.sigma)


@dataclass(frozen=True)
class ArmState:
    """Elbow angle θ (rad) and angular velocity θ̇ (rad/s)."""

    angle: float = 0.0
    velocity: float = 0.0


def gravity_torque(angle: float, params: ArmParams) -> float:
    """Gravity moment σ·g·sin θ about the elbow (N·m); the torque that lifts the arm."""
    return params.sigma * GRAVITY * math.sin(angle)


def acceleration(state: ArmState, torque: float, params: ArmParams) -> float:
    """θ̈ from Eq. 1 for a total applied torque τ_h + τ_a (N·m)."""
    return (torque - params.damping * state.velocity
            - gravity_torque(state.angle, params)) / params.total_inertia


def rk4_step(state: ArmState, torque: float, params: ArmParams, dt: float) -> ArmState:
    """Advance Eq. 1 by ``dt`` seconds with classical RK4, the torque held over the step."""
    # ``acceleration`` inlined, same operations in the same order (it runs four times a step).
    damping, sigma, inertia = params.damping, params.sigma, params.total_inertia

    def accel(angle: float, velocity: float) -> float:
        return (torque - damping * velocity - sigma * GRAVITY * math.sin(angle)) / inertia

    th, om = state.angle, state.velocity
    k1_th, k1_om = om, accel(th, om)
    k2_th, k2_om = om + 0.5 * dt * k1_om, accel(th + 0.5 * dt * k1_th, om + 0.5 * dt * k1_om)
    k3_th, k3_om = om + 0.5 * dt * k2_om, accel(th + 0.5 * dt * k2_th, om + 0.5 * dt * k2_om)
    k4_th, k4_om = om + dt * k3_om, accel(th + dt * k3_th, om + dt * k3_om)
    return ArmState(
        angle=th + dt / 6.0 * (k1_th + 2.0 * k2_th + 2.0 * k3_th + k4_th),
        velocity=om + dt / 6.0 * (k1_om + 2.0 * k2_om + 2.0 * k3_om + k4_om),
    )
