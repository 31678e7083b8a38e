# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A trial's summary: its figures, from what its observer recorded (live or from a bag).

``summarise`` gives a ``TrialSummary`` from a ``Recording``; a live trial adds how it ran
(``TrialRun``: deployment, exit codes, processes, bag) once its processes have stopped. The
JSON form (``to_json``: the summary of ``exosuit-trial --summary-json`` and of a sweep's
``summary.json``) is flat, a key per figure, the payload step's transient first and the run's
facts last; ``from_json`` reads it back (a ``null`` float, as ``summary.json`` writes NaN, is
NaN again). ``comparison`` gives the paper's reductions from the three trials at one payload.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
import json
import math
from pathlib import Path
from typing import Any

from exosuit_control.control.safety import InputLimits
from exosuit_control.data.bags import read_metadata
from exosuit_control.ros.recording import RECORDER_METADATA_KEY, Recording
from exosuit_control.trials.config import TrialConfig, TrialError
from exosuit_control.trials.metrics import (
    convergence_time,
    peak,
    reduction_percent,
    relative_error,
    rms,
)
from exosuit_control.trials.paper import PAPER_FIG_8_HIGH_PAYLOAD, PAPER_TABLE_5
from exosuit_control.trials.procstat import ProcessUsage
from exosuit_sim.energy import ENERGY_NAMES
from exosuit_sim.plant_backend import PLANT_MODELS, true_arm

Theta = tuple[float, float, float]
"""Θ = [I (kg·m²), b (N·m·s/rad), σ (kg·m)]."""


@dataclass(frozen=True)
class LoopHealth:
    """
    How a real-time trial's loop kept time: the plant's report (absent in lockstep).

    ``skipped_ticks``: ticks its timer never fired (the sample stamps stay on the clock; the
    simulated arm advanced one step per tick that did fire); ``late_ticks``: fired more than
    half a period late; the rest over the samples a next tick followed (``looptiming``).
    """

    skipped_ticks: int
    late_ticks: int
    missed_commands: int
    """Ticks at which no command had come for the current sample (zero applied)."""
    on_time_pct: float
    """Share of samples whose command came back before the next tick."""
    unanswered: int
    latency_p50_ms: float
    latency_p99_ms: float
    latency_max_ms: float
    tick_jitter_p99_ms: float
    tick_jitter_max_ms: float
    stamp_span_s: float
    """Last sample's stamp − the first's: the trial's wall time by the plant's clock."""

    @classmethod
    def of(cls, plant: Mapping[str, str]) -> LoopHealth:
        """Read it from the plant's final diagnostics values."""
        def number(key: str) -> float:
            return _float(plant.get(key))
        return cls(skipped_ticks=int(plant.get('skipped_ticks', -1)),
                   late_ticks=int(plant.get('late_ticks', -1)),
                   missed_commands=int(plant.get('missed_commands', -1)),
                   on_time_pct=number('on_time_pct'),
                   unanswered=int(float(plant.get('unanswered', -1))),
                   latency_p50_ms=number('latency_p50_ms'),
                   latency_p99_ms=number('latency_p99_ms'),
                   latency_max_ms=number('latency_max_ms'),
                   tick_jitter_p99_ms=number('tick_jitter_p99_ms'),
                   tick_jitter_max_ms=number('tick_jitter_max_ms'),
                   stamp_span_s=(int(plant['last_stamp']) - int(plant['first_stamp'])) * 1e-9
                   if 'last_stamp' in plant and 'first_stamp' in plant else math.nan)


@dataclass(frozen=True)
class PayloadStepTransient:
    """What a payload change mid-trial did: σ̂ relearning, the human torque in the second after."""

    time_s: float
    payload_kg: float
    """The payload from ``time_s`` on."""
    sigma_true_after: float
    sigma_error_1s_after: float
    """|σ̂ − σ|/σ one second after the change."""
    sigma_settle_time_s: float
    """From the change until σ̂ stays within 5 % of the new σ."""
    peak_human_torque_1s_after_nm: float
    rms_human_torque_1s_after_nm: float


@dataclass(frozen=True)
class BagInfo:
    """A recorded trial's bag, from its metadata: size and the recorder's loss check."""

    path: str
    storage: str
    messages: int
    size_bytes: int
    complete: bool
    """Every message the nodes reported publishing is in the bag."""
    lost: int
    """Messages missing from the bag (-1: the recorder made no check)."""


def bag_info(path: Path) -> BagInfo:
    """Return what the trial reports about its bag, from the bag's metadata alone."""
    meta = read_metadata(path)
    check = json.loads(meta['custom_data'].get(RECORDER_METADATA_KEY, '{}') or '{}')
    return BagInfo(path=str(path), storage=str(meta['storage']), messages=int(meta['messages']),
                   size_bytes=sum(f.stat().st_size for f in path.iterdir() if f.is_file()),
                   complete=bool(check.get('complete', False)), lost=int(check.get('lost', -1)))


@dataclass(frozen=True)
class TrialRun:
    """How a live trial ran (not what it measured): wall-clock facts, known once it stopped."""

    deployment: str
    exit_codes: dict[str, int | None]
    """Each node process's exit status (None: it would not stop); empty in-process."""
    failure_logs: dict[str, str]
    """The end of the log of each process that did not exit with 0."""
    pids: dict[str, int]
    processes: dict[str, ProcessUsage]
    """CPU % and peak RSS of each process over the stepping loop."""
    bag: BagInfo | None = None

    def to_json(self) -> dict[str, object]:
        doc: dict[str, object] = {
            'deployment': self.deployment, 'exit_codes': dict(self.exit_codes),
            'failure_logs': dict(self.failure_logs), 'pids': dict(self.pids),
            'processes': {name: asdict(usage) for name, usage in self.processes.items()}}
        if self.bag is not None:
            doc['bag'] = asdict(self.bag)
        return doc

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> TrialRun:
        bag = doc.get('bag')
        return cls(deployment=str(doc['deployment']), exit_codes=dict(doc['exit_codes']),
                   failure_logs=dict(doc['failure_logs']), pids=dict(doc['pids']),
                   processes={name: ProcessUsage(int(u['pid']), _float(u['cpu_pct']),
                                                 _float(u['peak_rss_mb']))
                              for name, u in doc['processes'].items()},
                   bag=None if bag is None else BagInfo(**bag))


@dataclass(frozen=True)
class TrialSummary:
    """A trial's figures (SI units; torques N·m, angles rad, energy J)."""

    controller: str
    payload_kg: float
    duration_s: float
    rate_hz: float
    reference: str
    estimator: str
    human_gravity_feedforward: bool
    steps: int
    samples_observed: int
    rms_human_torque_nm: float
    peak_human_torque_nm: float
    rms_tracking_error_rad: float
    max_tracking_error_rad: float
    sigma_true: float
    """σ at the end (after a payload step: the new payload's)."""
    sigma_hat_final: float
    sigma_error_final: float
    sigma_error_at_1s: float
    """|σ̂ − σ|/σ at 1 s, against the starting payload's σ."""
    sigma_convergence_time_s: float
    """Until σ̂ stays within 5 % of the starting payload's σ (NaN: never)."""
    theta_true: Theta
    theta_hat_final: Theta
    missed_commands: int
    """The plant's counts (-1: it never reported them)."""
    stale_commands: int
    resends: int
    metabolic_energy_j: float
    metabolic_terms_j: dict[str, float]
    """The monitor's energy terms (``exosuit_sim.energy.ENERGY_NAMES``), ``total`` included."""
    lockstep_steps_per_s: float
    """Wall-clock speed of the plant's stepping loop (NaN: not reported)."""
    sensors: str = 'ideal'
    """The plant's sensor preset (what the controller measured; the figures are of the
    truth)."""
    sensor_seed: int = 0
    """The seed of the sensor noise."""
    refused_samples: int = 0
    """Samples the metabolic monitor refused because the true state was implausible
    (``safety.InputLimits``: the arm beyond the joint's range or speed, a torque beyond any
    elbow's): a safety refusal, not a loss. The energy over them is the next accepted sample's
    rate held over the gap (``EnergyAccumulator``)."""
    unestimated_samples: int = 0
    """Samples without an estimate: the controller refused their measurements as implausible
    (it reported so) and went to zero assistance; σ̂ is held over them."""
    peak_velocity_rad_s: float = math.nan
    """The largest true |θ̇| (NaN in summaries written before it)."""
    timing: str = 'lockstep'
    plant_model: str = PLANT_MODELS[0]
    """The plant's dynamics back end; ``sigma_true`` and ``theta_true`` are its own (arm26's
    mass properties with the payload for ``opensim_arm26``)."""
    probe_metabolic_energy_j: float = math.nan
    """The energy the simulated muscles really spent: OpenSim's Umberger 2010 probe integrated
    over the trial, beside the monitor's estimate ``metabolic_energy_j`` (NaN: the back end has
    no muscles, as ``rigid_1dof``)."""
    dynamics_faults: int = 0
    """Steps whose plant dynamics failed (integrator error, non-finite state): each started the
    back end again from the last good state, with zero motor torque over the next step."""
    dynamics_fault: str = ''
    """What the last of them was ('' : none)."""
    payload_step: PayloadStepTransient | None = None
    loop: LoopHealth | None = None
    """Real time: how the loop kept time (skipped and late ticks, on-time share, latency)."""
    run: TrialRun | None = None
    """How it ran; None for a summary of a recording alone (``summarise``)."""

    def to_json(self) -> dict[str, object]:
        """Return the flat JSON form (key order: the transient, the figures, the run's facts)."""
        doc: dict[str, object] = {}
        if self.payload_step is not None:
            doc['payload_step'] = asdict(self.payload_step)
        if self.loop is not None:
            doc['loop'] = asdict(self.loop)
        for f in fields(self):
            if f.name not in _NESTED:
                value = getattr(self, f.name)
                doc[f.name] = (list(value) if isinstance(value, tuple)
                               else dict(value) if isinstance(value, dict) else value)
        if self.run is not None:
            doc.update(self.run.to_json())
        return doc

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> TrialSummary:
        """Read the summary ``to_json`` gave, or a sweep's ``summary.json`` holds (NaN as null)."""
        values: dict[str, Any] = {}
        for f in fields(cls):
            if f.name in _NESTED or (f.name not in doc and f.name in _ADDED):
                continue  # a summary written before the field existed: its default
            value = doc[f.name]
            if f.type == 'float':
                value = _float(value)
            elif f.type == 'Theta':
                value = (_float(value[0]), _float(value[1]), _float(value[2]))
            elif f.type == 'dict[str, float]':
                value = {k: _float(v) for k, v in value.items()}
            values[f.name] = value
        step = doc.get('payload_step')
        if step is not None:
            values['payload_step'] = PayloadStepTransient(
                **{k: _float(v) for k, v in step.items()})
        loop = doc.get('loop')
        if loop is not None:
            health: dict[str, Any] = {
                f.name: _float(loop[f.name]) if f.type == 'float' else int(loop[f.name])
                for f in fields(LoopHealth)}
            values['loop'] = LoopHealth(**health)
        if 'deployment' in doc:
            values['run'] = TrialRun.from_json(doc)
        return cls(**values)


_NESTED = ('payload_step', 'loop', 'run')
_ADDED = ('sensors', 'sensor_seed', 'refused_samples', 'unestimated_samples',
          'peak_velocity_rad_s', 'timing', 'plant_model', 'probe_metabolic_energy_j',
          'dynamics_faults', 'dynamics_fault')
"""Fields summaries written before them lack (they ran with the defaults)."""


def _float(value: float | str | None) -> float:
    return math.nan if value is None else float(value)


def _implausible(rec: Recording, stamp: int, limits: InputLimits) -> bool:
    """Return whether the metabolic monitor refuses the sample: a true state no elbow has."""
    joint = rec.joints[stamp]
    return bool(limits.angle(joint.angle) or limits.velocity(joint.velocity)
                or limits.torque(rec.human_torque[stamp], 'human torque'))


def _controller_refused(rec: Recording) -> bool:
    """Return whether the controller reported refusing measurements as implausible."""
    counts = rec.diagnostics.get('agc_controller', {})
    return int(counts.get('implausible', '0') or 0) > 0


def _observed(config: TrialConfig, rec: Recording) -> tuple[list[int], list[int]]:
    """
    Return the stamps the monitor refused as implausible, and those left without an estimate.

    The latter have no estimate because the controller refused them. Any other sample missing
    (a loss) raises a TrialError.
    """
    expected = config.steps + 1
    lockstep = config.timing == 'lockstep'
    if lockstep:
        every: Sequence[int] = range(0, config.steps * config.dt_ns + 1, config.dt_ns)
    else:  # stamps from the plant's clock: the truth's own, which must be all there
        every = sorted(rec.joints)
        if len(every) != expected:
            raise TrialError(f'{expected - len(every)} of {expected} samples were not observed '
                             "(real time: the plant's true joint states)")
    missing = [s for s in every
               if s not in rec.joints or s not in rec.human_torque or s not in rec.reference]
    refused: list[int] = []
    unestimated: list[int] = []
    if not missing:
        limits = InputLimits()
        refused = [s for s in every if s not in rec.energy]
        missing = [s for s in refused if not _implausible(rec, s, limits)]
        unestimated = [s for s in every if s not in rec.estimates]
        # In real time the controller takes the newest sample: one it never saw (its input
        # queue overran while it was late) has no estimate, and the summary holds the last one.
        if unestimated and not ((_controller_refused(rec) or not lockstep)
                                and unestimated[0] > every[0]):
            missing = sorted({*missing, *unestimated})
    if missing:
        raise TrialError(f'{len(missing)} of {expected} samples were not observed '
                         f'(first missing stamp {missing[0]} ns)')
    return refused, unestimated


def summarise(config: TrialConfig, rec: Recording) -> TrialSummary:
    """
    Return the trial's figures, from what the observer recorded.

    Every sample must be there, except those a node refused for safety and said so: the
    monitor's refusals of an implausible true state (checked against the truth here) and the
    controller's of implausible measurements (σ̂ held over them); they are counted in
    ``refused_samples`` and ``unestimated_samples``. Any other gap is a loss: TrialError.
    """
    refused, unestimated = _observed(config, rec)
    stamps = sorted(rec.joints)
    times = [(s - stamps[0]) * 1e-9 for s in stamps]  # real time: from the first stamp
    # Sample 0 carries no applied torque yet; samples 1..K hold the torques of steps 0..K−1.
    human = [rec.human_torque[s] for s in stamps[1:]]
    errors = [rec.joints[s].angle - rec.reference[s] for s in stamps]
    estimates = _held(rec.estimates, stamps)
    sigma_hat = [e[2] for e in estimates]
    # The plant's arm: the paper's unless its parameters say otherwise, arm26's for OpenSim.
    arm = true_arm(config.plant_model, config.arm())
    sigma_start = sigma = arm.sigma
    per_second = round(1e9 / config.dt_ns)
    final = estimates[-1]
    terms = dict(zip(ENERGY_NAMES, rec.energy[max(rec.energy)]))
    plant = rec.diagnostics.get('arm_plant', {})
    transient = None
    if config.payload_step is not None and round(config.payload_step[0] * per_second) < len(
            stamps) - 1:  # a change at or after the last sample never happened
        at, mass = config.payload_step
        arm = true_arm(config.plant_model, config.arm(mass))
        sigma = arm.sigma
        first = round(at * per_second)
        window = [rec.human_torque[s] for s in stamps[first + 1:first + 1 + per_second]]
        after = stamps[min(first + per_second, len(stamps) - 1)]
        transient = PayloadStepTransient(
            time_s=at, payload_kg=mass, sigma_true_after=sigma,
            sigma_error_1s_after=relative_error(estimates[stamps.index(after)][2], sigma),
            sigma_settle_time_s=convergence_time(times[first:], sigma_hat[first:], sigma,
                                                 0.05) - at,
            peak_human_torque_1s_after_nm=peak(window),
            rms_human_torque_1s_after_nm=rms(window))
    return TrialSummary(
        controller=config.controller,
        payload_kg=config.payload_kg,
        duration_s=config.duration_s,
        rate_hz=config.rate_hz,
        reference=config.reference,
        estimator=config.estimator,
        human_gravity_feedforward=config.human_gravity,
        sensors=config.sensors,
        sensor_seed=config.seed,
        steps=config.steps,
        samples_observed=len(stamps),
        rms_human_torque_nm=rms(human),
        peak_human_torque_nm=peak(human),
        rms_tracking_error_rad=rms(errors),
        max_tracking_error_rad=peak(errors),
        sigma_true=sigma,
        sigma_hat_final=final[2],
        sigma_error_final=relative_error(final[2], sigma),
        sigma_error_at_1s=relative_error(sigma_hat[min(per_second, len(stamps) - 1)],
                                         sigma_start),
        sigma_convergence_time_s=convergence_time(times, sigma_hat, sigma_start, 0.05),
        theta_true=arm.theta,
        theta_hat_final=(final[0], final[1], final[2]),
        missed_commands=int(plant.get('missed_commands', -1)),
        stale_commands=int(plant.get('stale_commands', -1)),
        resends=int(plant.get('resends', -1)),
        metabolic_energy_j=terms['total'],
        metabolic_terms_j=terms,
        lockstep_steps_per_s=float(plant.get('lockstep_steps_per_s', 'nan')),
        payload_step=transient,
        refused_samples=len(refused),
        unestimated_samples=len(unestimated),
        peak_velocity_rad_s=peak([rec.joints[s].velocity for s in stamps]),
        timing=config.timing,
        plant_model=config.plant_model,
        probe_metabolic_energy_j=_probe_energy(rec.metabolic_power),
        dynamics_faults=int(plant.get('dynamics_faults', 0)),
        dynamics_fault=plant.get('dynamics_fault', ''),
        loop=None if config.timing == 'lockstep' else LoopHealth.of(plant),
    )


def _probe_energy(power: Mapping[int, float]) -> float:
    """
    Return the energy of a sampled metabolic power (J): each sample's over the step before it.

    Sample k's power is the muscles' over the step that ended at it (their excitations held);
    NaN without samples.
    """
    stamps = sorted(power)
    if len(stamps) < 2:
        return math.nan
    return math.fsum(power[b] * (b - a) * 1e-9 for a, b in zip(stamps, stamps[1:]))


def _held(estimates: Mapping[int, list[float]], stamps: list[int]) -> list[list[float]]:
    """
    Return the estimate at each stamp, holding the last one over stamps without one.

    Where the controller published none, the estimate is the last one before it (the first
    sample always has one: ``_observed``).
    """
    held, last = [], estimates[stamps[0]]
    for s in stamps:
        last = estimates.get(s, last)
        held.append(last)
    return held


@dataclass(frozen=True)
class Reduction:
    """Reduction against unassisted, %: the paper's Table 5 and Fig. 8 measures."""

    human_torque_rms_pct: float
    metabolic_pct: float


@dataclass(frozen=True)
class Comparison:
    """Unassisted, GC and AGC at one payload, and what the paper reports there."""

    payload_kg: float
    trials: dict[str, TrialSummary]
    """Controller (``none``, ``gc``, ``agc``) → its trial."""
    reduction: dict[str, Reduction]
    """``gc``, ``agc`` → its reductions against ``none``."""
    paper_table_5_pct: dict[str, float] | None
    """The paper's Table 5 at this payload (None: a payload it did not test)."""
    paper_fig_8_high_payload_pct: dict[str, float]

    def to_json(self) -> dict[str, object]:
        return {'payload_kg': self.payload_kg,
                'trials': {c: s.to_json() for c, s in self.trials.items()},
                'reduction': {c: asdict(r) for c, r in self.reduction.items()},
                'paper_table_5_pct': (None if self.paper_table_5_pct is None
                                      else dict(self.paper_table_5_pct)),
                'paper_fig_8_high_payload_pct': dict(self.paper_fig_8_high_payload_pct)}


def comparison(payload_kg: float, trials: Mapping[str, TrialSummary]) -> Comparison:
    """Return the reductions of GC and AGC against unassisted (``trials`` holds all three)."""
    none = trials['none']
    reductions = {
        c: Reduction(human_torque_rms_pct=reduction_percent(trials[c].rms_human_torque_nm,
                                                            none.rms_human_torque_nm),
                     metabolic_pct=reduction_percent(trials[c].metabolic_energy_j,
                                                     none.metabolic_energy_j))
        for c in ('gc', 'agc')}
    paper = PAPER_TABLE_5.get(float(payload_kg))
    return Comparison(
        payload_kg=payload_kg, trials=dict(trials), reduction=reductions,
        paper_table_5_pct={'gc': paper[0], 'agc': paper[1]} if paper else None,
        paper_fig_8_high_payload_pct=dict(zip(('gc', 'agc'), PAPER_FIG_8_HIGH_PAYLOAD)))
