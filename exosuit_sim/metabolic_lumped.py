# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
First metabolic model: two lumped elbow muscles with Bhargava et al. (2004) heat rates.

What it is, plainly: the human torque τ_h is produced by *one* lumped flexor (standing for
BIClong + BICshort + BRA of arm26) when τ_h > 0 and *one* lumped extensor (TRIlong + TRIlat +
TRImed) when τ_h < 0; the other one is silent. Each lumped muscle has a constant moment arm r,
so its force is F = |τ_h|/r and its fibre shortening speed is v = r·θ̇ (flexor) or −r·θ̇
(extensor); its fibres are taken to sit at optimal length. Activation is a = F/F_max. The
energy rate is the paper's Ė = Ḃ + Ȧ + Ṁ + Ṡ + Ẇ with the terms of Bhargava, Pandy & Anderson
(2004), "A phenomenological model for estimating metabolic energy consumption in muscle
contraction", J. Biomech. 37:81–88:

* Ḃ  basal: 1.2 W/kg × ``body_mass`` (arm26's two bodies, 3.40 kg, by default);
* Ȧ  activation heat: m·(40·(1 − f_FT) + 133·f_FT)·a   (W; excitation = activation);
* Ṁ  maintenance heat: m·(74·(1 − f_FT) + 111·f_FT)·a  (fibres at optimal length);
* Ṡ  shortening heat: (0.16·F_iso + 0.18·F)·v when shortening, 0.157·F·|v| when lengthening,
  with F_iso = a·F_max;
* Ẇ  mechanical work rate F·v when shortening; negative work is not credited (0).

Muscle mass m = ρ·F_max·l_opt/σ with ρ = 1059.7 kg/m³ and σ = 0.25 MPa, the values OpenSim's
metabolic probes use; F_max and l_opt are arm26's summed/weighted values.

It is a joint-level model: it ignores how moment arms and fibre lengths change with θ and how
the load is shared between muscles. The muscle-level model (``exosuit_sim.metabolics``) does not.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

MUSCLE_DENSITY = 1059.7
"""ρ, muscle density (kg/m³)."""
SPECIFIC_TENSION = 0.25e6
"""σ, specific tension (Pa)."""
BASAL_RATE = 1.2
"""Basal metabolic rate per kg of body mass (W/kg)."""

TERMS = ('basal', 'activation', 'maintenance', 'shortening', 'work')


@dataclass(frozen=True)
class LumpedMuscle:
    max_force: float
    """F_max (N)."""
    moment_arm: float
    """r (m), constant."""
    optimal_fiber_length: float
    """l_opt (m), force-weighted mean of the group."""
    fast_twitch_fraction: float = 0.5

    @property
    def mass(self) -> float:
        return MUSCLE_DENSITY * self.max_force * self.optimal_fiber_length / SPECIFIC_TENSION


# arm26: BIClong 624.3 N/0.1157 m, BICshort 435.56 N/0.1321 m, BRA 987.26 N/0.0858 m;
# TRIlong 798.52 N/0.134 m, TRIlat and TRImed 624.3 N/0.1138 m.
FLEXOR = LumpedMuscle(max_force=2047.12, moment_arm=0.035,
                      optimal_fiber_length=(624.3 * 0.1157 + 435.56 * 0.1321
                                            + 987.26 * 0.0858) / 2047.12)
EXTENSOR = LumpedMuscle(max_force=2047.12, moment_arm=0.02,
                        optimal_fiber_length=(798.52 * 0.134 + 2 * 624.3 * 0.1138) / 2047.12)


@dataclass(frozen=True)
class LumpedParams:
    body_mass: float = 1.864572 + 1.534315
    """Mass the basal rate applies to (kg): arm26's humerus and forearm-hand bodies."""
    flexor: LumpedMuscle = FLEXOR
    extensor: LumpedMuscle = EXTENSOR


@dataclass(frozen=True)
class EnergyRates:
    """The paper's five terms (W) and the activations of the two lumped muscles."""

    basal: float
    activation: float
    maintenance: float
    shortening: float
    work: float
    flexor_activation: float
    extensor_activation: float
    reserve_torque: float
    """Torque beyond what the lumped muscle can produce at full activation (N·m)."""

    @property
    def total(self) -> float:
        return self.basal + self.activation + self.maintenance + self.shortening + self.work


def _muscle_rates(muscle: LumpedMuscle, torque: float, shortening_speed: float
                  ) -> tuple[float, float, float, float, float, float]:
    """(Ȧ, Ṁ, Ṡ, Ẇ, activation, reserve) of one lumped muscle producing ``torque`` ≥ 0."""
    force = torque / muscle.moment_arm
    activation = min(force / muscle.max_force, 1.0)
    reserve = max(torque - muscle.max_force * muscle.moment_arm, 0.0)
    force = activation * muscle.max_force
    ft = muscle.fast_twitch_fraction
    m = muscle.mass
    act = m * (40.0 * (1.0 - ft) + 133.0 * ft) * activation
    maint = m * (74.0 * (1.0 - ft) + 111.0 * ft) * activation
    v = shortening_speed
    if v >= 0.0:
        short = (0.16 * activation * muscle.max_force + 0.18 * force) * v
        work = force * v
    else:
        short = 0.157 * force * -v
        work = 0.0
    return act, maint, short, work, activation, reserve


def energy_rates(velocity: float, human_torque: float, params: LumpedParams) -> EnergyRates:
    """Metabolic rates for elbow speed θ̇ (rad/s) and human torque τ_h (N·m)."""
    if not (math.isfinite(velocity) and math.isfinite(human_torque)):
        raise ValueError(f'non-finite input: velocity={velocity}, torque={human_torque}')
    basal = BASAL_RATE * params.body_mass
    if human_torque >= 0.0:
        muscle, speed = params.flexor, params.flexor.moment_arm * velocity
    else:
        muscle, speed = params.extensor, -params.extensor.moment_arm * velocity
    act, maint, short, work, a, reserve = _muscle_rates(muscle, abs(human_torque), speed)
    flexing = human_torque >= 0.0
    return EnergyRates(basal, act, maint, short, work,
                       flexor_activation=a if flexing else 0.0,
                       extensor_activation=0.0 if flexing else a,
                       reserve_torque=reserve if flexing else -reserve)
