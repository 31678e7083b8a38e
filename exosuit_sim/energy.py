# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Metabolic energy of a trial: a model per sample, integrated over sample time (no ROS).

``make_energy_model`` names the models the monitor can run; ``EnergyAccumulator`` adds up the
paper's five terms sample by sample: the power of sample k is held over the step that ended at
sample k (the torque in a sample is the one held over that step), so energy depends only on the
samples, never on how they were delivered.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from exosuit_sim.metabolic_lumped import energy_rates, LumpedParams, TERMS
from exosuit_sim.metabolics import (
    ARM26_MASS,
    ARM26_MINIMUM_ACTIVATION,
    ENERGY_MODELS,
    MetabolicParams,
    MUSCLE_NAMES,
    MuscleMetabolicModel,
)

MODELS: tuple[str, ...] = (*ENERGY_MODELS, 'lumped')
"""``umberger2010`` and ``bhargava2004``: the muscle-level arm26 model (default
``umberger2010``); ``lumped``: the first, joint-level model."""
DEFAULT_BODY_MASS = ARM26_MASS
ENERGY_NAMES: tuple[str, ...] = (*TERMS, 'total')


@dataclass(frozen=True)
class Rates:
    terms: tuple[float, float, float, float, float]
    """Ḃ, Ȧ, Ṁ, Ṡ, Ẇ (W)."""
    activations: tuple[float, ...]
    reserve_torque: float


class EnergyModel(Protocol):
    muscle_names: tuple[str, ...]

    def rates(self, angle: float, velocity: float, human_torque: float) -> Rates:
        ...


class LumpedEnergyModel:
    """``exosuit_sim.metabolic_lumped``: one lumped flexor, one lumped extensor."""

    muscle_names: tuple[str, ...] = ('flexors', 'extensors')

    def __init__(self, body_mass: float) -> None:
        self._params = LumpedParams(body_mass=body_mass)

    def rates(self, angle: float, velocity: float, human_torque: float) -> Rates:
        r = energy_rates(velocity, human_torque, self._params)
        return Rates((r.basal, r.activation, r.maintenance, r.shortening, r.work),
                     (r.flexor_activation, r.extensor_activation), r.reserve_torque)


class MuscleEnergyModel:
    """``exosuit_sim.metabolics``: six arm26 muscles, static optimisation, Umberger/Bhargava."""

    muscle_names: tuple[str, ...] = MUSCLE_NAMES

    def __init__(self, params: MetabolicParams) -> None:
        self._model = MuscleMetabolicModel(params)

    def rates(self, angle: float, velocity: float, human_torque: float) -> Rates:
        s = self._model.sample(angle, velocity, human_torque)
        return Rates((s.basal, s.activation, s.maintenance, s.shortening, s.work),
                     s.activations, s.reserve_torque)


def make_energy_model(kind: str, body_mass: float = DEFAULT_BODY_MASS,
                      minimum_activation: float = ARM26_MINIMUM_ACTIVATION) -> EnergyModel:
    """Return the metabolic model named ``kind`` (one of ``MODELS``)."""
    if kind == 'lumped':
        return LumpedEnergyModel(body_mass)
    if kind in ENERGY_MODELS:
        return MuscleEnergyModel(MetabolicParams(
            model=kind, body_mass=body_mass, minimum_activation=minimum_activation))
    raise ValueError(f'metabolic model must be one of {MODELS}, got {kind!r}')


class EnergyAccumulator:
    """Running energy per term since the first sample."""

    def __init__(self, model: EnergyModel) -> None:
        self.model = model
        self.stamp_ns: int | None = None
        self.energy = [0.0] * len(ENERGY_NAMES)
        self.rates = [0.0] * len(ENERGY_NAMES)
        self.activations: tuple[float, ...] = (0.0,) * len(model.muscle_names)
        self.reserve_torque = 0.0

    def add(self, stamp_ns: int, angle: float, velocity: float, human_torque: float) -> None:
        r = self.model.rates(angle, velocity, human_torque)
        dt = 0.0 if self.stamp_ns is None else (stamp_ns - self.stamp_ns) * 1e-9
        total = sum(r.terms)
        for i, rate in enumerate((*r.terms, total)):
            self.rates[i] = rate
            self.energy[i] += rate * dt
        self.stamp_ns = stamp_ns
        self.activations = r.activations
        self.reserve_torque = r.reserve_torque

    def restart(self) -> None:
        """
        Start again (a new run): the next sample integrates nothing.

        Energy counts on from there.
        """
        self.stamp_ns = None

    @property
    def total(self) -> float:
        return self.energy[-1]


def trial_energy(stamps_ns: Sequence[int], angles: Sequence[float], velocities: Sequence[float],
                 torques: Sequence[float], model: EnergyModel) -> dict[str, float]:
    """Energy per term (J) of a whole recorded trial."""
    acc = EnergyAccumulator(model)
    for stamp, angle, velocity, torque in zip(stamps_ns, angles, velocities, torques):
        acc.add(stamp, angle, velocity, torque)
    return dict(zip(ENERGY_NAMES, acc.energy))
