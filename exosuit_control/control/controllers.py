# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Assistive torque laws: none, gravity compensation (GC) and adaptive GC (AGC).

GC (paper Eq. gc_law) knows σ = m_e·l_c + M·(l_e + l_w) and asks for τ_a = σ·g·sin θ; AGC (Eq.
grav_cont) asks for τ_a = σ̂·g·sin θ with σ̂ the third entry of the online estimate Θ̂. The
cable transmission turns τ_a into τ_m = G⁻¹·τ_a; the paper's τ_m = G⁻¹·Y·σ̂ is the two together.

The estimator runs in every mode (estimating needs no assistance), so GC and unassisted trials
report Θ̂ too; only AGC feeds it back. A cable only pulls, so requests are clipped to
[0, max_assist]. Any measurement floats give a request in that range: the estimator skips
non-finite samples (see ``estimators``), and a non-finite θ asks for 0.

A τ_h that is known to come ``delay_steps`` samples late (an estimate from EMG or a torque
observer) is regressed with the Z and τ_a of that many samples earlier: a ring buffer holds
them, so the estimator sees the on-time samples, later; the request uses the current θ. With
0 nothing is buffered and the law is exactly the undelayed one. Without an acceleration input
(``ACCELERATION_INPUTS``) θ̈ is NaN and only ``filtered`` can learn (``acceleration_joined``).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
from typing import Literal

from exosuit_control.control.estimators import (
    Estimator,
    EstimatorParams,
    make_estimator,
    NEEDS_ACCELERATION,
    Vector3,
)
from exosuit_sim.arm import ArmParams, GRAVITY

Mode = Literal['none', 'gc', 'agc']
NOT_MONITORED = -1.0
"""``ControlOutput.excitation`` of an estimator without an excitation monitor."""
MAX_DELAY_STEPS = 100000
"""Longest delay alignment, in samples (100 s at 1 kHz): the ring buffer's bound."""
MODES: tuple[str, ...] = ('none', 'gc', 'agc')


ACCELERATION_INPUTS: tuple[str, ...] = ('topic', 'none')
"""Where θ̈ comes from: the /elbow/acceleration topic, or nowhere (``filtered`` only)."""


def acceleration_joined(acceleration_input: str, estimator: str) -> bool:
    """
    Return whether the controller joins an acceleration stream.

    Refuses (ValueError) an estimator that needs θ̈ without one. Differentiating θ̇ instead would
    feed the θ̈-based laws a noise-amplified derivative they were never tuned for: ``filtered`` is
    the estimator for that case, and asking for it is a deliberate choice.
    """
    if acceleration_input not in ACCELERATION_INPUTS:
        raise ValueError(f'acceleration_input must be one of {ACCELERATION_INPUTS}, '
                         f'got {acceleration_input!r}')
    if acceleration_input == 'none' and estimator in NEEDS_ACCELERATION:
        raise ValueError(f'estimator {estimator!r} regresses on θ̈ and cannot run without '
                         "an acceleration input (acceleration_input 'none'): use 'filtered'")
    return acceleration_input == 'topic'


def delay_steps(delay: float, rate_hz: float) -> int:
    """Return the delay alignment in samples: ``delay`` (s) at ``rate_hz``, rounded."""
    if not (0.0 <= delay < math.inf and 0.0 < rate_hz < math.inf):
        raise ValueError(f'delay must be >= 0 s and the rate > 0 Hz, got {delay} and {rate_hz}')
    steps = round(delay * rate_hz)
    if steps > MAX_DELAY_STEPS:
        raise ValueError(f'delay {delay} s is {steps} samples at {rate_hz:g} Hz, more than '
                         f'{MAX_DELAY_STEPS}')
    return steps


@dataclass(frozen=True)
class Measurement:
    """
    One synchronised sample of the arm, as the controller sees it.

    The torques are those applied over the step that ended at this sample and the acceleration
    is the one they produced, so I·θ̈ + b·θ̇ + σ·g·sin θ = τ_h + τ_a holds sample by sample.
    """

    angle: float
    velocity: float
    acceleration: float
    human_torque: float
    assist_torque: float

    def regressor(self) -> Vector3:
        """
        Return the regressor Z = [θ̈, θ̇, g·sin θ].

        g·sin θ is NaN for a non-finite θ (the estimator skips it).
        """
        gravity = GRAVITY * math.sin(self.angle) if math.isfinite(self.angle) else math.nan
        return (self.acceleration, self.velocity, gravity)


@dataclass(frozen=True)
class ControlOutput:
    assist_torque: float
    """Requested τ_a (N·m), ≥ 0."""
    estimate: Vector3
    """Θ̂ = [I, b, σ] after this sample."""
    prediction_error: float
    """ξ = τ_h + τ_a − Z·Θ̂ before this sample's update (N·m); ``filtered``: ξ_f."""
    excitation: float = NOT_MONITORED
    """The estimator's excitation measure (``filtered``: smallest eigenvalue of R̄), or
    ``NOT_MONITORED`` for an estimator that has none."""


class AssistController:
    """Computes the requested elbow torque from one measurement at a time."""

    def __init__(self, mode: str, known_arm: ArmParams, estimator: str,
                 estimator_params: EstimatorParams, max_assist: float,
                 delay_steps: int = 0) -> None:
        if mode not in MODES:
            raise ValueError(f'mode must be one of {MODES}, got {mode!r}')
        if not 0 <= delay_steps <= MAX_DELAY_STEPS:
            raise ValueError(f'delay_steps must be in [0, {MAX_DELAY_STEPS}], got {delay_steps}')
        self.mode = mode
        self.known_arm = known_arm
        self.max_assist = max_assist
        self.estimator: Estimator = make_estimator(estimator, estimator_params)
        self.delay_steps = delay_steps
        self._delayed: deque[tuple[Vector3, float, float]] = deque()
        """(Z, τ_a, dt) of the last ``delay_steps`` samples, oldest first."""

    def update(self, m: Measurement, dt: float) -> ControlOutput:
        regressor = m.regressor()
        if self.delay_steps == 0:
            error = self.estimator.update(regressor, m.human_torque + m.assist_torque, dt)
        else:
            # τ_h comes delay_steps samples late: it belongs with the Z and τ_a of then.
            delayed = self._delayed
            delayed.append((regressor, m.assist_torque, dt))
            error = 0.0
            if len(delayed) > self.delay_steps:
                then, assist, then_dt = delayed.popleft()
                error = self.estimator.update(then, m.human_torque + assist, then_dt)
        estimate = self.estimator.estimate
        if self.mode == 'gc':
            request = self.known_arm.sigma * regressor[2]
        elif self.mode == 'agc':
            request = estimate[2] * regressor[2]
        else:
            request = 0.0
        if not math.isfinite(request):  # θ was not finite: no gravity to compensate is known
            request = 0.0
        return ControlOutput(min(max(request, 0.0), self.max_assist), estimate, error,
                             getattr(self.estimator, 'excitation', NOT_MONITORED))

    def reset(self) -> None:
        self.estimator.reset()
        self._delayed.clear()

    def forget(self) -> None:
        """
        Go back to Θ̂(0), keeping the estimator's counts.

        What it learnt may have come from a spoofed stream (relearning from the prior is the safe
        direction: little assistance).
        """
        est = self.estimator
        counts = {k: getattr(est, k) for k in ('resets', 'faults', 'frozen', 'dead_zone_samples')
                  if hasattr(est, k)}
        est.reset()
        self._delayed.clear()
        for key, value in counts.items():
            setattr(est, key, value)
