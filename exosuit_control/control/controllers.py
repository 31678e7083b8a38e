"""Assistive torque laws: none, gravity compensation (GC) and adaptive GC (AGC).

GC (paper Eq. gc_law) knows σ = m_e·l_c + M·(l_e + l_w) and asks for τ_a = σ·g·sin θ; AGC (Eq.
grav_cont) asks for τ_a = σ̂·g·sin θ with σ̂ the third entry of the online estimate Θ̂. The
cable transmission turns τ_a into τ_m = G⁻¹·τ_a; the paper's τ_m = G⁻¹·Y·σ̂ is the two together.

The estimator runs in every mode (estimating needs no assistance), so GC and unassisted trials
report Θ̂ too; only AGC feeds it back. A cable only pulls, so requests are clipped to
[0, max_assist]. Any measurement floats give a request in that range: the estimator skips
non-finite samples (see ``estimators``), and a non-finite θ asks for 0.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Literal

from exosuit_control.control.estimators import Estimator, EstimatorParams, make_estimator, Vector3
from exosuit_sim.arm import ArmParams, GRAVITY

Mode = Literal['none', 'gc', 'agc']
MODES: tuple[str, ...] = ('none', 'gc', 'agc')


@dataclass(frozen=True)
class Measurement:
    """One synchronised sample of the arm, as the controller sees it.

    The torques are those applied over the step that ended at this sample and the acceleration
    is the one they produced, so I·θ̈ + b·θ̇ + σ·g·sin θ = τ_h + τ_a holds sample by sample.
    """

    angle: float
    velocity: float
    acceleration: float
    human_torque: float
    assist_torque: float

    def regressor(self) -> Vector3:
        """Z = [θ̈, θ̇, g·sin θ]; g·sin θ is NaN for a non-finite θ (the estimator skips it)."""
        gravity = GRAVITY * math.sin(self.angle) if math.isfinite(self.angle) else math.nan
        return (self.acceleration, self.velocity, gravity)


@dataclass(frozen=True)
class ControlOutput:
    assist_torque: float
    """Requested τ_a (N·m), ≥ 0."""
    estimate: Vector3
    """Θ̂ = [I, b, σ] after this sample."""
    prediction_error: float
    """ξ = τ_h + τ_a − Z·Θ̂ before this sample's update (N·m)."""


class AssistController:
    """Computes the requested elbow torque from one measurement at a time."""

    def __init__(self, mode: str, known_arm: ArmParams, estimator: str,
                 estimator_params: EstimatorParams, max_assist: float) -> None:
        if mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {mode!r}')
        self.mode = mode
        self.known_arm = known_arm
        self.max_assist = max_assist
        self.estimator: Estimator = make_estimator(estimator, estimator_params)

    def update(self, m: Measurement, dt: float) -> ControlOutput:
        regressor = m.regressor()
        error = self.estimator.update(regressor, m.human_torque + m.assist_torque, dt)
        estimate = self.estimator.estimate
        if self.mode == 'gc':
            request = self.known_arm.sigma * regressor[2]
        elif self.mode == 'agc':
            request = estimate[2] * regressor[2]
        else:
            request = 0.0
        if not math.isfinite(request):  # θ was not finite: no gravity to compensate is known
            request = 0.0
        return ControlOutput(min(max(request, 0.0), self.max_assist), estimate, error)

    def reset(self) -> None:
        self.estimator.reset()

    def forget(self) -> None:
        """Back to Θ̂(0), keeping the estimator's counts: what it learnt may have come from a
        spoofed stream (relearning from the prior is the safe direction: little assistance)."""
        est = self.estimator
        counts = {k: getattr(est, k) for k in ('resets', 'faults') if hasattr(est, k)}
        est.reset()
        for key, value in counts.items():
            setattr(est, key, value)
