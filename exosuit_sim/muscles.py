# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The six elbow muscles of OpenSim's arm26: parameters, path geometry and Hill-type force.

Data come from ``exosuit_sim/data/arm26_elbow.json``, which ``tools/derive_arm26.py``
regenerates from an arm26 ``.osim`` file: per muscle the model's parameters and, on a 1° grid
of elbow angles θ over 0–130°, the musculotendon length l_MT(θ) and the elbow moment arm r(θ)
that OpenSim computes along the muscle's path (via points and wrapping surfaces), the shoulder
held at 0. r > 0 for a flexor; ideally r = −∂l_MT/∂θ.

Between grid points l_MT is the cubic Hermite interpolant through the tabulated lengths with
slopes −r, and r is interpolated linearly (a wrapping surface puts kinks in r, e.g. BRA's at
45°). Musculotendon velocity is v_MT = −r·θ̇, as OpenSim computes it, so the muscles' power
balances the joint's exactly: Σ F·v_MT = −Σ F·r·θ̇. OpenSim's path lengths themselves are not
quite consistent with its moment arms where a path wraps (−∂l_MT/∂θ differs from r by up to
1.5e-4 m for BRA near full extension); the lengths matter here only through the fibre length,
the moment arms through torque and velocity. Outside the grid the path is extended linearly,
r held at its end value.

Muscle force, rigid tendon (the tendon is at its slack length l_s), fixed-width pennation
(fibre height l_o·sin α_o is constant, as in OpenSim's ``MuscleFixedWidthPennationModel``):

    l_M = √((l_MT − l_s)² + (l_o·sin α_o)²),   cos α = (l_MT − l_s)/l_M,   v_M = v_MT·cos α
    F_M = F_max·(a·f_L(l̃)·f_V(ṽ) + f_PE(l̃)),   F_MT = F_M·cos α,   τ = r·F_MT

with l̃ = l_M/l_o and ṽ = v_M/(v_max·l_o) (v_max in optimal lengths per second, positive when
lengthening). The curves are Thelen's (2003, J Biomech Eng 125:70-77), the ones arm26's
``Thelen2003Muscle`` uses, with that model's shape parameters:

* active force–length: f_L = exp(−(l̃ − 1)²/γ), γ = ``active_force_width``;
* passive force–length: f_PE = (exp(k_PE·(l̃ − 1)/ε₀) − 1)/(exp(k_PE) − 1) for l̃ > 1,
  else 0 (k_PE = ``passive_force_shape``, ε₀ = ``passive_strain_at_max_force``);
* force–velocity: Thelen's relation gives ṽ from the force; solved for the force at full
  activation on the plateau (a = f_L = 1) it is the Hill hyperbola
  f_V = (1 + ṽ)/(1 − ṽ/A_f) when shortening (0 below ṽ = −1) and
  f_V = (F_len − 1 + c·ṽ·F_len)/(F_len − 1 + c·ṽ), c = 2 + 2/A_f, when lengthening. Thelen also
  scales v_max by (0.25 + 0.75·a); that is left out so that force stays linear in activation,
  which makes load sharing exact (``exosuit_sim.load_sharing``). The two agree at full
  activation; at the trials' peak fibre speed (ṽ ≈ −0.034) and a = 0.2 Thelen's f_V is 18 %
  lower than ours (0.71 against 0.87), at a = 0.5 8 % lower.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
import json
import math
from pathlib import Path
from typing import Any, NamedTuple

ARM26_DATA = 'arm26_elbow.json'
"""Name of the packaged data file in ``exosuit_sim/data``."""

_MAX_EXPONENT = 50.0  # keeps f_PE finite for any finite (however absurd) fibre length


@dataclass(frozen=True)
class MuscleParams:
    """One muscle's parameters, as its ``Thelen2003Muscle`` in the model states them."""

    name: str
    max_isometric_force: float
    """F_max (N)."""
    optimal_fiber_length: float
    """l_o (m)."""
    tendon_slack_length: float
    """l_s (m); with a rigid tendon, the tendon's length."""
    pennation_angle_at_optimal: float
    """α_o (rad), pennation angle at l_M = l_o."""
    max_contraction_velocity: float
    """v_max (optimal fibre lengths per second)."""
    minimum_activation: float
    """Lowest activation the model's muscle reaches."""
    maximum_pennation_angle: float
    """α_max (rad): the fibre does not shorten past this pennation."""
    active_force_width: float
    """γ (Thelen's KshapeActive)."""
    passive_force_shape: float
    """k_PE (Thelen's KshapePassive)."""
    passive_strain_at_max_force: float
    """ε₀ (Thelen's FmaxMuscleStrain): fibre strain at which f_PE = 1."""
    force_velocity_shape: float
    """A_f (Thelen's Af)."""
    max_lengthening_force: float
    """F_len (Thelen's Flen): f_V as ṽ → ∞."""

    # Derived constants, computed once per muscle (they sit on every sample's path).
    @cached_property
    def fibre_height(self) -> float:
        """l_o·sin α_o (m), constant in the fixed-width pennation model."""
        return self.optimal_fiber_length * math.sin(self.pennation_angle_at_optimal)

    @cached_property
    def minimum_fibre_length(self) -> float:
        """Shortest fibre (m): at α_max, and never under 1 % of l_o."""
        height = self.fibre_height
        at_max_pennation = height / math.sin(self.maximum_pennation_angle) if height else 0.0
        return max(at_max_pennation, 0.01 * self.optimal_fiber_length)

    @cached_property
    def minimum_along(self) -> float:
        """l_MT − l_s (m) at which the fibre is at its minimum length."""
        shortest, height = self.minimum_fibre_length, self.fibre_height
        return math.sqrt(shortest * shortest - height * height)

    @cached_property
    def max_fibre_speed(self) -> float:
        """v_max·l_o (m/s), the normalisation of fibre velocity."""
        return self.max_contraction_velocity * self.optimal_fiber_length


def active_force_length(norm_length: float, width: float) -> float:
    """f_L(l̃) = exp(−(l̃ − 1)²/γ) (Thelen 2003)."""
    stretch = norm_length - 1.0
    return math.exp(-stretch * stretch / width)


def passive_force_length(norm_length: float, shape: float, strain_at_max: float) -> float:
    """f_PE(l̃) (Thelen 2003): 0 up to l̃ = 1, 1 at l̃ = 1 + ε₀."""
    if norm_length <= 1.0:
        return 0.0
    exponent = min(shape * (norm_length - 1.0) / strain_at_max, _MAX_EXPONENT)
    return math.expm1(exponent) / math.expm1(shape)


def force_velocity(norm_velocity: float, shape: float, max_lengthening: float) -> float:
    """
    f_V(ṽ), Thelen's (2003) force–velocity relation solved for the force at a = f_L = 1.

    ṽ is the fibre velocity in maximum contraction velocities, negative when shortening.
    """
    if norm_velocity <= 0.0:
        if norm_velocity <= -1.0:
            return 0.0
        return (1.0 + norm_velocity) / (1.0 - norm_velocity / shape)
    slope = (2.0 + 2.0 / shape) * norm_velocity
    excess = max_lengthening - 1.0
    return (excess + slope * max_lengthening) / (excess + slope)


class FibreState(NamedTuple):
    """A muscle's fibre at one instant, rigid tendon."""

    length: float
    """l_M (m)."""
    velocity: float
    """v_M (m/s), positive when lengthening."""
    cos_pennation: float
    """cos α."""


def fibre_state(muscle: MuscleParams, mt_length: float, mt_velocity: float) -> FibreState:
    """
    Fibre length, velocity and pennation from the musculotendon's (rigid tendon).

    A path shorter than the shortest fibre plus the tendon holds the fibre at its minimum
    length, where it cannot shorten further (as OpenSim clamps it).
    """
    height = muscle.fibre_height
    along = mt_length - muscle.tendon_slack_length
    shortest = muscle.minimum_fibre_length
    shortest_along = muscle.minimum_along
    if along <= shortest_along:
        cos_pennation = shortest_along / shortest
        velocity = max(mt_velocity, 0.0) * cos_pennation
        return FibreState(shortest, velocity, cos_pennation)
    length = math.hypot(along, height)
    cos_pennation = along / length
    return FibreState(length, mt_velocity * cos_pennation, cos_pennation)


@dataclass(frozen=True)
class ElbowPathTable:
    """l_MT(θ) and r(θ) of each muscle on a uniform grid of elbow angles (rad, m)."""

    angle_min: float
    """θ of the first grid point (rad)."""
    angle_step: float
    """Grid spacing (rad)."""
    lengths: tuple[tuple[float, ...], ...]
    """lengths[i][k]: l_MT of muscle i at grid point k (m)."""
    moment_arms: tuple[tuple[float, ...], ...]
    """moment_arms[i][k]: r of muscle i at grid point k (m), flexion positive."""

    def __post_init__(self) -> None:
        counts = {len(row) for row in (*self.lengths, *self.moment_arms)}
        if len(counts) != 1 or len(self.lengths) != len(self.moment_arms) or counts == {1}:
            raise ValueError('path table rows must all have the same length, at least 2')

    def evaluate(self, angle: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(l_MT, r) of every muscle at elbow angle θ (rad)."""
        last = len(self.lengths[0]) - 1
        h = self.angle_step
        position = (angle - self.angle_min) / h
        if position <= 0.0 or position >= last:
            k = 0 if position <= 0.0 else last
            offset = angle - (self.angle_min + k * h)
            return (tuple(row[k] - arm[k] * offset
                          for row, arm in zip(self.lengths, self.moment_arms)),
                    tuple(arm[k] for arm in self.moment_arms))
        k = min(int(position), last - 1)
        s = position - k
        s2, s3 = s * s, s * s * s
        # Cubic Hermite basis for values (p0, p1) and slopes (−r0·h, −r1·h) on [k, k + 1].
        b_p0, b_m0, b_p1, b_m1 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, 3 * s2 - 2 * s3, s3 - s2
        lengths = []
        arms = []
        for row, arm in zip(self.lengths, self.moment_arms):
            r0, r1 = arm[k], arm[k + 1]
            lengths.append(b_p0 * row[k] + b_p1 * row[k + 1] - h * (b_m0 * r0 + b_m1 * r1))
            arms.append(r0 + s * (r1 - r0))
        return tuple(lengths), tuple(arms)


@dataclass(frozen=True)
class Arm26Muscles:
    """Everything ``exosuit_sim`` takes from the arm26 model."""

    muscles: tuple[MuscleParams, ...]
    paths: ElbowPathTable
    model_mass: float
    """Total mass of the arm26 model (kg): humerus and forearm-hand, no payload."""
    source: Mapping[str, object]
    """Provenance of the figures (model name, file hash, OpenSim version, fixed coordinates)."""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.muscles)


def _muscle_from_json(entry: Mapping[str, Any]) -> MuscleParams:
    fields = {name: entry[name] for name in MuscleParams.__dataclass_fields__}
    return MuscleParams(**fields)


def arm26_from_dict(data: Mapping[str, Any]) -> Arm26Muscles:
    """Build the muscle set from the JSON structure ``tools/derive_arm26.py`` writes."""
    entries: Sequence[Mapping[str, Any]] = data['muscles']
    table = ElbowPathTable(
        angle_min=math.radians(data['angle_min_deg']),
        angle_step=math.radians(data['angle_step_deg']),
        lengths=tuple(tuple(float(v) for v in e['musculotendon_length']) for e in entries),
        moment_arms=tuple(tuple(float(v) for v in e['moment_arm']) for e in entries),
    )
    return Arm26Muscles(
        muscles=tuple(_muscle_from_json(e) for e in entries),
        paths=table,
        model_mass=float(data['model_mass']),
        source=dict(data['source']),
    )


def load_arm26(path: str | Path | None = None) -> Arm26Muscles:
    """Return the packaged arm26 figures, or those in the JSON file at ``path``."""
    if path is None:
        text = (resources.files('exosuit_sim') / 'data' / ARM26_DATA).read_text()
    else:
        text = Path(path).read_text()
    return arm26_from_dict(json.loads(text))
