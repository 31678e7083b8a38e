# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Reference elbow trajectories θ^r(t) that the simulated human tracks.

``flex`` (default): θ^r = (θ_max/2)·(1 − cos ωt), a 0 → θ_max → 0 flexion-extension that starts
at rest with the arm hanging; one full cycle takes 2π/ω (4 s at ω = π/2 rad/s).

``lifts``: repeated lifts, the ``flex`` cycle followed by ``rest`` seconds with the arm hanging
(θ^r = 0), again and again: for trials of 30–60 s that pick a load up and put it down
(``exosuit-trial --reference lifts --duration 60 --payload-step T:KG``), where an estimator must
stay bounded through the rests, when the data say little about Θ.

``paper_sine``: the paper's literal θ^r = θ_max·sin ωt. Over 4 s at ω = π/2 it goes 0 → +90° →
0 → −90° (hyperextension) → 0, and starts with θ̇^r(0) = θ_max·ω ≠ 0 while the arm is at rest.
Below θ = 0 gravity pulls the forearm back towards θ = 0 from the other side and a flexor-only
cable cannot help (τ_a ≥ 0), so assisted and unassisted runs coincide there.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Literal

ReferenceKind = Literal['flex', 'lifts', 'paper_sine']
REFERENCE_KINDS: tuple[str, ...] = ('flex', 'lifts', 'paper_sine')


@dataclass(frozen=True)
class ReferenceSample:
    """Desired angle θ^r (rad), velocity θ̇^r (rad/s) and acceleration θ̈^r (rad/s²)."""

    angle: float
    velocity: float
    acceleration: float


@dataclass(frozen=True)
class Reference:
    """A reference trajectory of the given ``kind``, amplitude θ_max (rad) and ω (rad/s)."""

    kind: ReferenceKind = 'flex'
    amplitude: float = math.pi / 2.0
    frequency: float = math.pi / 2.0
    rest: float = 2.0
    """``lifts``: seconds at rest (θ^r = 0) after each lift."""

    def __post_init__(self) -> None:
        if self.kind not in REFERENCE_KINDS:
            raise ValueError(f'reference kind must be one of {REFERENCE_KINDS}, got {self.kind!r}')

    def sample(self, t: float) -> ReferenceSample:
        w, amp = self.frequency, self.amplitude
        if self.kind == 'lifts':
            lift = 2.0 * math.pi / w if w > 0.0 else math.inf
            phase = math.fmod(t, lift + self.rest) if math.isfinite(lift) else t
            if phase >= lift:
                return ReferenceSample(0.0, 0.0, 0.0)
            t = phase
        if self.kind in ('flex', 'lifts'):
            half = 0.5 * amp
            return ReferenceSample(
                angle=half * (1.0 - math.cos(w * t)),
                velocity=half * w * math.sin(w * t),
                acceleration=half * w * w * math.cos(w * t),
            )
        return ReferenceSample(
            angle=amp * math.sin(w * t),
            velocity=amp * w * math.cos(w * t),
            acceleration=-amp * w * w * math.sin(w * t),
        )
