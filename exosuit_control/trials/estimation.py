# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
σ̂ on a suit's measured signals, watched sample by sample (issue 11's figures, 60 s check).

What each estimator does under each sensor preset, and whether it stays bounded.

A run is the offline loop (``harness.offline.run_loop``: the node graph's lockstep trial bit
for bit, test_graph.py), told what a trial tells the controller of the sensors (the τ_h delay,
whether θ̈ is measured, the covariance reset time), with the estimator's inner state read
after every sample: the unprojected Θ̂ the RLS laws keep (how far it lies outside the box is
the projection's wind-up), the covariance P, the excitation of ``filtered``. The figures are
the truth's.
No ROS.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math

from exosuit_control.control.controllers import AssistController
from exosuit_control.control.estimators import EstimatorParams, MEASURED_RESET_TIME
from exosuit_control.control.safety import InputLimits
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.trials.metrics import peak, relative_error, rms
from exosuit_sim.arm import ArmParams
from exosuit_sim.reference import Reference, ReferenceKind
from exosuit_sim.sensors import SENSOR_PRESETS

FIRST_LIFT_S = 2.0 * math.pi / Reference().frequency
"""The first 0 → 90° → 0 lift (4 s): σ̂ is learnt there; its error after it is what stays."""


@dataclass(frozen=True)
class EstimationRun:
    """
    One run: its series (every ``every``-th sample) and what they add up to.

    σ̂ figures are NaN for GC (its estimator is a shadow it does not use).
    """

    label: str
    controller: str
    estimator: str
    payload_kg: float
    sensors: str
    seed: int
    duration_s: float
    reference: str
    time: tuple[float, ...]
    sigma_error: tuple[float, ...]
    """(σ̂ − σ)/σ, signed."""
    excitation: tuple[float, ...]
    """``filtered``: the smallest eigenvalue of R̄ (empty for the other estimators)."""
    sigma_error_final: float
    """|σ̂ − σ|/σ at the end."""
    sigma_error_max_after_first_lift: float
    """The largest |σ̂ − σ|/σ from the end of the first lift on (NaN in shorter runs)."""
    time_at_bound_s: float
    """How long σ̂ sat on the box's lower or upper bound of σ."""
    state_outside_box: float
    """The furthest the estimator's own Θ̂ went outside the box, in box widths (0: never):
    the projection's wind-up. ``filtered`` holds it within 1; the gradient law at 0."""
    covariance_trace_max: float
    """The largest trace of P (NaN for the gradient law, which has none)."""
    faults: int
    """States put back to the prior (non-finite or beyond ``ESTIMATE_LIMIT``)."""
    resets: int
    """Covariance resets on a large prediction error (-1: the law has none)."""
    implausible_samples: int
    """Samples whose true state is beyond ``InputLimits`` (the arm flung): what the
    metabolic monitor refuses, and the trial reports as ``refused_samples``."""
    rms_human_torque_nm: float
    peak_velocity_rad_s: float

    def to_json(self, series: bool = False) -> dict[str, object]:
        """Return the figures (NaN as null); with ``series`` the series too."""
        doc = {k: (None if isinstance(v, float) and math.isnan(v) else v)
               for k, v in asdict(self).items()
               if series or k not in ('time', 'sigma_error', 'excitation')}
        return {k: list(v) if isinstance(v, tuple) else v for k, v in doc.items()}


def run_estimation(label: str, controller: str, estimator: str, payload_kg: float,
                   sensors: str, seed: int = 0, duration_s: float = 4.0,
                   reference: ReferenceKind = 'flex', params: EstimatorParams | None = None,
                   every: int = 10) -> EstimationRun:
    """
    Run the loop and watch its estimator (see the module).

    ``params``: the estimator's settings; None: the defaults as a trial sets them (on measured
    signals, covariance resets after ``MEASURED_RESET_TIME``).
    """
    preset = SENSOR_PRESETS[sensors]
    if params is None:
        params = EstimatorParams(
            reset_time=0.0 if sensors == 'ideal' else MEASURED_RESET_TIME)
    arm = ArmParams(payload_mass=payload_kg)
    config = LoopConfig(
        controller=controller, arm=arm, estimator=estimator, estimator_params=params,
        duration=duration_s, reference=Reference(kind=reference),
        sensors=preset, seed=seed, estimator_delay=preset.human_torque_delay,
        acceleration_input='none' if preset.acceleration == 'none' else 'topic')
    dt = 1.0 / config.rate_hz
    lower, upper = params.lower, params.upper
    width = tuple(hi - lo for lo, hi in zip(lower, upper))
    watch: dict[str, float] = {'at_bound': 0.0, 'outside': 0.0, 'trace': -math.inf}
    excitation: list[float] = []
    holder: list[AssistController] = []

    def observe(k: int, ctrl: AssistController) -> None:
        est = ctrl.estimator
        if not holder:
            holder.append(ctrl)
        watch['at_bound'] += est.estimate[2] in (lower[2], upper[2])
        state = est.state
        watch['outside'] = max(watch['outside'], *(
            max(lo - v, v - hi, 0.0) / w if w > 0.0 else 0.0
            for v, lo, hi, w in zip(state, lower, upper, width)))
        covariance = getattr(est, 'covariance', None)
        if covariance is not None:
            watch['trace'] = max(watch['trace'],
                                 covariance[0][0] + covariance[1][1] + covariance[2][2])
        if k % every == 0 and hasattr(est, 'excitation'):
            excitation.append(est.excitation)

    record = run_loop(config, observe)
    est = holder[0].estimator
    sigma = arm.sigma
    errors = [(e[2] - sigma) / sigma for e in record.estimates]
    after = round(FIRST_LIFT_S / dt)
    limits = InputLimits()
    shadow = controller != 'agc'
    nan = math.nan
    return EstimationRun(
        label=label, controller=controller, estimator=estimator, payload_kg=payload_kg,
        sensors=sensors, seed=seed, duration_s=duration_s, reference=reference,
        time=tuple(k * dt for k in range(0, len(errors), every)),
        sigma_error=() if shadow else tuple(errors[::every]),
        excitation=() if shadow else tuple(excitation),
        sigma_error_final=nan if shadow else relative_error(record.estimates[-1][2], sigma),
        sigma_error_max_after_first_lift=(
            nan if shadow or len(errors) <= after else max(abs(e) for e in errors[after:])),
        time_at_bound_s=nan if shadow else watch['at_bound'] * dt,
        state_outside_box=nan if shadow else watch['outside'],
        covariance_trace_max=nan if shadow or watch['trace'] == -math.inf else watch['trace'],
        faults=est.faults, resets=getattr(est, 'resets', -1),
        implausible_samples=sum(
            1 for s in record.samples
            if limits.angle(s.angle) or limits.velocity(s.velocity)
            or limits.torque(s.human_torque, 'human torque')),
        rms_human_torque_nm=rms([s.human_torque for s in record.samples[1:]]),
        peak_velocity_rad_s=peak([s.velocity for s in record.samples]))
