# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
One-degree-of-freedom forearm with a payload in the hand (the paper's Eq. 1).

    I_e·θ̈ + b_e·θ̇ + σ·g·sin θ = τ_h + τ_a,    σ = m_e·l_c + M·(l_e + l_w)

θ is the elbow flexion angle (0 = forearm hanging straight down, positive = flexion), τ_h the
human muscle torque and τ_a the exosuit's assistive torque, both positive in flexion.

The paper's Eq. 1 keeps I_e fixed whatever the payload. A payload held in the hand also adds
M·(l_e + l_w)² of inertia; ``payload_inertia=True`` includes it (off by default, as in the paper).

The elbow's range of motion (not in the paper's Eq. 1) is a stiff, damped joint limit in the
form of OpenSim's ``CoordinateLimitForce`` (``JointLimit``): a torque τ_l added to the left
side's balance only while θ is outside [θ_lower, θ_upper]; inside, the equation is the paper's,
to the bit (the term is not added, not added as 0.0).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
import math

GRAVITY = 9.81
"""Gravitational acceleration g (m/s²)."""
MAX_PAYLOAD_MASS = 25.0
"""The largest payload the suit is rated for (kg): the plant's ``payload_mass`` bound, and what
the motor stage's elbow-torque cap is derived from."""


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
class JointLimit:
    """
    The elbow's range of motion as a stiff, damped limit (OpenSim's ``CoordinateLimitForce``).

    Beyond the upper limit θ_u the torque is τ_l = −K_u·s(x)·(θ − θ_u) − d·s(x)·θ̇ with
    x = (θ − θ_u)/w, and beyond the lower limit θ_l, τ_l = K_l·s(x)·(θ_l − θ) − d·s(x)·θ̇ with
    x = (θ_l − θ)/w; s is Simbody's smooth step 10x³ − 15x⁴ + 6x⁵ on [0, 1] (1 beyond), so the
    stiffness and the damping both ramp in over the transition w. Within [θ_l, θ_u]: nothing.
    SI units here (OpenSim's properties are per degree); defaults: docs/modelling.md.
    """

    lower: float = math.radians(-10.0)
    """θ_l, the extension limit (rad): 10° of hyperextension."""
    upper: float = math.radians(150.0)
    """θ_u, the flexion limit (rad): 150°."""
    lower_stiffness: float = 2000.0
    """K_l, stiffness beyond the lower limit, once the transition is passed (N·m/rad)."""
    upper_stiffness: float = 2000.0
    """K_u, stiffness beyond the upper limit, once the transition is passed (N·m/rad)."""
    damping: float = 10.0
    """d, damping beyond either limit, once the transition is passed (N·m·s/rad)."""
    transition: float = math.radians(5.0)
    """w, the angle over which stiffness and damping ramp in beyond a limit (rad)."""

    def __post_init__(self) -> None:
        for name in ('lower', 'upper', 'lower_stiffness', 'upper_stiffness', 'damping',
                     'transition'):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f'joint limit {name} must be finite, got {value}')
        if not self.lower < self.upper:
            raise ValueError(f'joint limit lower ({self.lower:g} rad) must be below upper '
                             f'({self.upper:g} rad)')
        if min(self.lower_stiffness, self.upper_stiffness, self.damping) < 0.0:
            raise ValueError('joint limit stiffness and damping must be >= 0')
        if not self.transition > 0.0:
            raise ValueError(f'joint limit transition must be > 0 rad, got {self.transition}')

    def inside(self, angle: float) -> bool:
        """Return whether ``angle`` is within the limits, where the limit exerts nothing."""
        return self.lower <= angle <= self.upper

    def torque(self, angle: float, velocity: float) -> float:
        """τ_l (N·m, flexion positive) at θ = ``angle``, θ̇ = ``velocity``; 0.0 inside."""
        if angle > self.upper:
            ramp = smooth_step((angle - self.upper) / self.transition)
            return -self.upper_stiffness * ramp * (angle - self.upper) - (
                self.damping * ramp * velocity)
        if angle < self.lower:
            ramp = smooth_step((self.lower - angle) / self.transition)
            return self.lower_stiffness * ramp * (self.lower - angle) - (
                self.damping * ramp * velocity)
        return 0.0

    def rate(self, inertia: float) -> float:
        """Return the fastest rate of the limit's dynamics past the ramp, √(K/I) + d/I (1/s)."""
        return (math.sqrt(max(self.lower_stiffness, self.upper_stiffness) / inertia)
                + self.damping / inertia)


def smooth_step(x: float) -> float:
    """Simbody's ``stepUp``: 0 at x ≤ 0, 1 at x ≥ 1, 10x³ − 15x⁴ + 6x⁵ between."""
    if x >= 1.0:
        return 1.0
    if x <= 0.0:
        return 0.0
    return x * x * x * (10.0 + x * (6.0 * x - 15.0))


STAGE_RATE = 0.5
"""Largest (rate × step) of an RK4 (sub)step taken while the joint limit acts (see rk4_step)."""


@dataclass(frozen=True)
class ArmState:
    """Elbow angle θ (rad) and angular velocity θ̇ (rad/s)."""

    angle: float = 0.0
    velocity: float = 0.0


def gravity_torque(angle: float, params: ArmParams) -> float:
    """Gravity moment σ·g·sin θ about the elbow (N·m); the torque that lifts the arm."""
    return params.sigma * GRAVITY * math.sin(angle)


def acceleration(state: ArmState, torque: float, params: ArmParams,
                 limit: JointLimit | None = None) -> float:
    """θ̈ from Eq. 1 for a total applied torque τ_h + τ_a (N·m), and ``limit``'s τ_l outside it."""
    net = torque - params.damping * state.velocity - gravity_torque(state.angle, params)
    if limit is not None and not limit.inside(state.angle):
        net += limit.torque(state.angle, state.velocity)
    return net / params.total_inertia


def rk4_step(state: ArmState, torque: float, params: ArmParams, dt: float,
             limit: JointLimit | None = None) -> ArmState:
    """
    Advance Eq. 1 by ``dt`` seconds with classical RK4, the torque held over the step.

    With a joint ``limit``: if any stage of the step found θ beyond it, the step is taken again
    in n equal substeps, n·STAGE_RATE ≥ dt·(√(K/I) + d/I), so that the stiff limit stays within
    RK4's stable and accurate region at any sample rate. A step that stays inside is the plain
    step, bit for bit.
    """
    # ``acceleration`` inlined, same operations in the same order (it runs four times a step).
    damping, sigma, inertia = params.damping, params.sigma, params.total_inertia
    touched = False

    def accel(angle: float, velocity: float) -> float:
        net = torque - damping * velocity - sigma * GRAVITY * math.sin(angle)
        if limit is not None and not limit.lower <= angle <= limit.upper:
            nonlocal touched
            touched = True
            net += limit.torque(angle, velocity)
        return net / inertia

    th, om = _rk4(state.angle, state.velocity, dt, accel)
    if limit is None or not touched:
        return ArmState(th, om)
    substeps = math.ceil(dt * limit.rate(inertia) / STAGE_RATE)
    if substeps > 1:
        th, om, h = state.angle, state.velocity, dt / substeps
        for _ in range(substeps):
            th, om = _rk4(th, om, h, accel)
    return ArmState(th, om)


def _rk4(th: float, om: float, dt: float,
         accel: Callable[[float, float], float]) -> tuple[float, float]:
    k1_th, k1_om = om, accel(th, om)
    k2_th, k2_om = om + 0.5 * dt * k1_om, accel(th + 0.5 * dt * k1_th, om + 0.5 * dt * k1_om)
    k3_th, k3_om = om + 0.5 * dt * k2_om, accel(th + 0.5 * dt * k2_th, om + 0.5 * dt * k2_om)
    k4_th, k4_om = om + dt * k3_om, accel(th + dt * k3_th, om + dt * k3_om)
    return (th + dt / 6.0 * (k1_th + 2.0 * k2_th + 2.0 * k3_th + k4_th),
            om + dt / 6.0 * (k1_om + 2.0 * k2_om + 2.0 * k3_om + k4_om))
