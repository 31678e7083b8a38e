# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Metabolic power of the elbow muscles from elbow kinematics and the human's elbow torque.

The paper's Eq. mct, Ė = Ḃ + Ȧ + Ṁ + Ṡ + Ẇ, for arm26's six elbow muscles, per sample:

1. musculotendon lengths and moment arms at θ from the packaged arm26 tables, fibre length and
   velocity from θ and θ̇ with a rigid tendon (``exosuit_sim.muscles``);
2. the human torque τ_h shared among the muscles by static optimisation, minimum Σa², with the
   exact water-filling solution (``exosuit_sim.load_sharing``); activation bounds
   [a_min, 1], a_min the model's minimum activation (0.01 in arm26's ``Thelen2003Muscle``);
   torque no activation can produce goes to a reported reserve torque;
3. heat and work rates of each muscle, Umberger 2010 or Bhargava 2004, plus the basal rate of
   the body mass (``exosuit_sim.energetics``). Without activation dynamics the excitation
   equals the activation.

The energy of a trial is Σ total·dt over its samples (``trial_energy``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
import math

from exosuit_sim.energetics import (
    BASAL_COEFFICIENT,
    basal_rate,
    bhargava2004,
    DENSITY,
    HeatOptions,
    HeatRates,
    muscle_mass,
    MuscleInstant,
    SPECIFIC_TENSION,
    umberger2010,
)
from exosuit_sim.load_sharing import share_torque
from exosuit_sim.muscles import (
    active_force_length,
    Arm26Muscles,
    fibre_state,
    force_velocity,
    load_arm26,
    passive_force_length,
)

ENERGY_MODELS: tuple[str, ...] = ('umberger2010', 'bhargava2004')
MUSCLE_NAMES: tuple[str, ...] = ('TRIlong', 'TRIlat', 'TRImed', 'BIClong', 'BICshort', 'BRA')
"""The six arm26 muscles, in the order of every per-muscle tuple here."""

ARM26: Arm26Muscles = load_arm26()
"""The packaged arm26 figures (see ``tools/derive_arm26.py``)."""
if ARM26.names != MUSCLE_NAMES:
    raise RuntimeError(f'packaged arm26 data has muscles {ARM26.names}, expected {MUSCLE_NAMES}')

ARM26_MASS: float = ARM26.model_mass
"""Mass of the arm26 model (kg): upper arm and forearm-hand, 3.40 kg, without payload."""
ARM26_MINIMUM_ACTIVATION: float = min(m.minimum_activation for m in ARM26.muscles)
"""Minimum activation of arm26's muscles (0.01)."""


@dataclass(frozen=True)
class MetabolicParams:
    """
    Settings of the metabolic model; the defaults are those of OpenSim 4.6's probes on arm26.

    Basal rate: Ḃ = basal_coefficient·body_mass^basal_exponent. ``body_mass`` defaults to the
    arm26 model's own mass (3.40 kg, upper arm and forearm), not a whole body, and leaves the
    payload out: a held load does not raise the basal rate. OpenSim's probes use the mass of
    the whole simulated system, which counts a payload welded to the hand; pass
    ``body_mass=ARM26_MASS + payload`` to reproduce that.
    """

    model: str = 'umberger2010'
    """Heat model, one of ``ENERGY_MODELS``."""
    body_mass: float = ARM26_MASS
    """Mass for the basal rate (kg)."""
    basal_coefficient: float = BASAL_COEFFICIENT
    """W/kg (Umberger et al. 2003, standing)."""
    basal_exponent: float = 1.0
    slow_twitch_ratio: tuple[float, ...] = (0.5,) * len(MUSCLE_NAMES)
    """Fraction of slow-twitch fibres per muscle (OpenSim's default, 0.5)."""
    specific_tension: float = SPECIFIC_TENSION
    """σ (Pa), for the muscle masses m = F_max/σ·ρ·l_o."""
    density: float = DENSITY
    """ρ (kg/m³), for the muscle masses."""
    minimum_activation: float = ARM26_MINIMUM_ACTIVATION
    """Lower bound of every activation in the load sharing (arm26's 0.01; 0 is allowed)."""
    heat: HeatOptions = field(default_factory=HeatOptions)
    """Aerobic factor and the probes' switches (see ``HeatOptions``)."""

    def __post_init__(self) -> None:
        if self.model not in ENERGY_MODELS:
            raise ValueError(f'model must be one of {ENERGY_MODELS}, got {self.model!r}')
        for name in ('body_mass', 'basal_coefficient', 'specific_tension', 'density'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0 or (value == 0.0 and name in (
                    'specific_tension', 'density')):
                raise ValueError(f'{name} must be finite and positive, got {value}')
        if not math.isfinite(self.basal_exponent):
            raise ValueError(f'basal_exponent must be finite, got {self.basal_exponent}')
        if len(self.slow_twitch_ratio) != len(MUSCLE_NAMES) or not all(
                0.0 <= f <= 1.0 for f in self.slow_twitch_ratio):
            raise ValueError('slow_twitch_ratio needs one value in [0, 1] per muscle '
                             f'{MUSCLE_NAMES}, got {self.slow_twitch_ratio}')
        if not 0.0 <= self.minimum_activation < 1.0:
            raise ValueError(
                f'minimum_activation must be in [0, 1), got {self.minimum_activation}')
        if not (math.isfinite(self.heat.aerobic_factor) and self.heat.aerobic_factor > 0.0):
            raise ValueError(f'aerobic_factor must be positive, got {self.heat.aerobic_factor}')


@dataclass(frozen=True)
class MetabolicSample:
    """Metabolic power at one instant (W), term by term, and how the torque was shared."""

    basal: float
    activation: float
    maintenance: float
    shortening: float
    work: float
    total: float
    activations: tuple[float, ...]
    """Per muscle, in ``MUSCLE_NAMES`` order."""
    reserve_torque: float
    """Part of the human torque the muscles could not produce (N·m), flexion positive."""


@dataclass(frozen=True)
class MuscleSolution:
    """The muscle-level result behind a ``MetabolicSample`` (tuples in ``MUSCLE_NAMES`` order)."""

    activations: tuple[float, ...]
    reserve_torque: float
    muscle_torque: float
    """Σ r·F_MT (N·m): the torque the muscles produce, τ_h − reserve."""
    instants: tuple[MuscleInstant, ...]
    """The heat models' inputs."""
    rates: tuple[HeatRates, ...]


class MuscleMetabolicModel:
    """Metabolic power of arm26's elbow muscles; ``sample`` is a pure function of its inputs."""

    def __init__(self, params: MetabolicParams) -> None:
        self.params = params
        self._muscles = ARM26.muscles
        self._paths = ARM26.paths
        self._masses = tuple(muscle_mass(m.max_isometric_force, m.optimal_fiber_length,
                                         params.specific_tension, params.density)
                             for m in self._muscles)
        self._basal = basal_rate(params.body_mass, params.basal_coefficient,
                                 params.basal_exponent)
        self._lower = (params.minimum_activation,) * len(self._muscles)
        self._upper = (1.0,) * len(self._muscles)
        self._rates = umberger2010 if params.model == 'umberger2010' else bhargava2004

    @property
    def muscle_masses(self) -> tuple[float, ...]:
        """Mass m = F_max/σ·ρ·l_o of each muscle (kg)."""
        return self._masses

    @property
    def basal(self) -> float:
        """Ḃ (W)."""
        return self._basal

    def solve(self, angle: float, velocity: float, human_torque: float) -> MuscleSolution:
        """Share ``human_torque`` (N·m) at elbow angle ``angle`` (rad) and velocity (rad/s)."""
        if not (math.isfinite(angle) and math.isfinite(velocity)
                and math.isfinite(human_torque)):
            for name, value in (('angle', angle), ('velocity', velocity),
                                ('human_torque', human_torque)):
                if not math.isfinite(value):
                    raise ValueError(f'{name} must be finite, got {value}')
        lengths, arms = self._paths.evaluate(angle)
        gains = []
        passive_torque = 0.0
        fibres = []
        for muscle, length, arm in zip(self._muscles, lengths, arms):
            fibre = fibre_state(muscle, length, -arm * velocity)
            norm_length = fibre.length / muscle.optimal_fiber_length
            norm_velocity = fibre.velocity / muscle.max_fibre_speed
            f_l = active_force_length(norm_length, muscle.active_force_width)
            f_v = force_velocity(norm_velocity, muscle.force_velocity_shape,
                                 muscle.max_lengthening_force)
            f_pe = passive_force_length(norm_length, muscle.passive_force_shape,
                                        muscle.passive_strain_at_max_force)
            torque_per_force = arm * muscle.max_isometric_force * fibre.cos_pennation
            gains.append(torque_per_force * f_l * f_v)
            passive_torque += torque_per_force * f_pe
            fibres.append((fibre, norm_length, f_l, f_v, f_pe))
        share = share_torque(gains, human_torque - passive_torque, self._lower, self._upper)
        instants = []
        rates = []
        muscle_torque = passive_torque
        heat_rates, heat = self._rates, self.params.heat
        for muscle, mass, slow, act, gain, (fibre, norm_length, f_l, f_v, f_pe) in zip(
                self._muscles, self._masses, self.params.slow_twitch_ratio, share.activations,
                gains, fibres):
            active = act * f_l * f_v * muscle.max_isometric_force
            instant = MuscleInstant(  # positional: same fields, a cheaper call
                act, act, norm_length, fibre.velocity, active,
                active + f_pe * muscle.max_isometric_force, f_l, mass, slow,
                muscle.optimal_fiber_length, muscle.max_contraction_velocity)
            instants.append(instant)
            rates.append(heat_rates(instant, heat))
            muscle_torque += gain * act
        return MuscleSolution(share.activations, share.reserve_torque, muscle_torque,
                              tuple(instants), tuple(rates))

    def sample(self, angle: float, velocity: float, human_torque: float) -> MetabolicSample:
        """
        Metabolic power (W) at elbow angle (rad), velocity (rad/s) and human torque (N·m).

        Raises ValueError for a non-finite input and never raises for a finite one; an
        impossible torque shows up as ``reserve_torque``. The sample is finite for any finite
        angle and torque; heat and work grow linearly with speed, so only a velocity beyond
        ~1e300 rad/s overflows them.
        """
        solution = self.solve(angle, velocity, human_torque)
        # fsum is correctly rounded, so summing by columns gives the same bits.
        activation, maintenance, shortening, work = map(math.fsum, zip(*solution.rates))
        total = self._basal + activation + maintenance + shortening + work
        return MetabolicSample(self._basal, activation, maintenance, shortening, work, total,
                               solution.activations, solution.reserve_torque)


ENERGY_TERMS: tuple[str, ...] = ('basal', 'activation', 'maintenance', 'shortening', 'work',
                                 'total')


def trial_energy(samples_of_angle_velocity_torque: Iterable[tuple[float, float, float]],
                 dt: float, params: MetabolicParams = MetabolicParams()) -> dict[str, float]:
    """
    Metabolic energy of a trial (J), Σ power·dt over its samples, term by term.

    Also: ``duration`` (s), ``samples``, ``reserve_impulse`` (Σ|reserve|·dt, N·m·s) and
    ``reserve_peak`` (max |reserve|, N·m).
    """
    model = MuscleMetabolicModel(params)
    sums = dict.fromkeys(ENERGY_TERMS, 0.0)
    count = 0
    reserve_impulse = 0.0
    reserve_peak = 0.0
    for angle, velocity, torque in samples_of_angle_velocity_torque:
        s = model.sample(angle, velocity, torque)
        for name in ENERGY_TERMS:
            sums[name] += getattr(s, name)
        reserve_impulse += abs(s.reserve_torque)
        reserve_peak = max(reserve_peak, abs(s.reserve_torque))
        count += 1
    energy = {name: value * dt for name, value in sums.items()}
    energy.update(duration=count * dt, samples=float(count), reserve_impulse=reserve_impulse * dt,
                  reserve_peak=reserve_peak)
    return energy
