# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The simulated human ("brain"): computed-torque tracking, the paper's Eq. (fb_law).

    τ_h = I_e·θ̈^r + b_e·θ̇ − I_e·(k_p·e + k_d·ė) [+ σ·g·sin θ],    e = θ − θ^r

With gravity cancelled by the exosuit this gives the error dynamics ë + k_d·ė + k_p·e = 0.
Without assistance the human must also carry the gravity moment, or the unassisted baseline
cannot lift the arm at all: ``gravity_feedforward`` adds the true σ·g·sin θ. By default the
trial turns it on only for the unassisted run and leaves it off when the exosuit assists, as in
the paper.

Default gains: k_p = 900 s⁻², k_d = 60 s⁻¹, i.e. critically damped error dynamics with natural
frequency ω_n = 30 rad/s (≈ 4.8 Hz), far above the 0.25 Hz movement yet a joint stiffness
I_e·k_p ≈ 18 N·m/rad, inside the range measured for the human elbow at moderate co-contraction.
"""

from __future__ import annotations

from dataclasses import dataclass

from exosuit_sim.arm import ArmParams, ArmState, gravity_torque
from exosuit_sim.reference import ReferenceSample


@dataclass(frozen=True)
class HumanParams:
    """Tracking gains and whether the human also supplies the gravity moment."""

    kp: float = 900.0
    """k_p, position gain (1/s²)."""
    kd: float = 60.0
    """k_d, velocity gain (1/s)."""
    gravity_feedforward: bool = False
    """Add the true gravity moment σ·g·sin θ to the human torque."""


def human_torque(state: ArmState, ref: ReferenceSample, arm: ArmParams,
                 human: HumanParams) -> float:
    """Elbow torque τ_h (N·m, flexion positive) the human applies to track ``ref``."""
    inertia = arm.total_inertia
    error = state.angle - ref.angle
    error_rate = state.velocity - ref.velocity
    torque = (inertia * ref.acceleration + arm.damping * state.velocity
              - inertia * (human.kp * error + human.kd * error_rate))
    if human.gravity_feedforward:
        torque += gravity_torque(state.angle, arm)
    return torque
