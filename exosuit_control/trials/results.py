# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A sweep's results from its trials' recordings: summary.json, summary.csv and the figures.

``exosuit-sweep`` passes the recordings its trial observer made live, ``exosuit-report`` the ones
it reads back from the bags; both end here, in ``write_results``, so the two agree exactly when
the bags hold every message the observer saw. Trials are ordered and described from their own
configurations only (never from command-line arguments), for the same reason.
"""

from __future__ import annotations

from collections.abc import Sequence
import csv
from dataclasses import dataclass
import functools
import json
import math
from pathlib import Path
from typing import Any, TYPE_CHECKING

from exosuit_control.control.controllers import MODES
from exosuit_control.control.estimators import ESTIMATOR_KINDS
from exosuit_control.data.bags import read_bag
from exosuit_control.ros.recording import Recording, recording_from_bag, trial_metadata
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.metrics import reduction_percent
from exosuit_control.trials.paper import PAPER_FIG_8_HIGH_PAYLOAD, PAPER_TABLE_5
from exosuit_control.trials.summary import summarise, TrialSummary
from exosuit_sim.plant_backend import PLANT_MODELS, true_arm

if TYPE_CHECKING:
    from exosuit_control.trials.drawing import Drawn, Helpers

LABELS = {'none': 'unassisted', 'gc': 'GC', 'agc': 'AGC'}


@dataclass
class TrialData:
    name: str
    """The trial's bag directory name, e.g. ``agc_least_squares_3kg``."""
    config: TrialConfig
    recording: Recording
    known: TrialSummary | None = None
    """``summarise(config, recording)`` if already made (a sweep's trial: its summary without
    the run); None: made when asked (``summary``)."""

    @property
    def summary(self) -> TrialSummary:
        """Return what the recording says (``summary.summarise``), made once."""
        if self.known is None:
            self.known = summarise(self.config, self.recording)
        return self.known

    @functools.cached_property
    def series(self) -> Series:
        """Return its time series for the figures (``trial_series``), made once."""
        return trial_series(self.config, self.recording)


def trial_name(config: TrialConfig) -> str:
    """
    Return the trial's bag name, e.g. ``agc_least_squares_3kg``, ``gc_5kg_realistic_arm+20pct``.

    The sensor preset and what GC is told wrong are in it when they are not the defaults.
    """
    payload = f'{config.payload_kg:g}kg'
    name = (f'agc_{config.estimator}_{payload}' if config.controller == 'agc'
            else f'{config.controller}_{payload}')
    if config.sensors != 'ideal':
        name += f'_{config.sensors}'
    if config.plant_model != PLANT_MODELS[0]:
        name += f'_{config.plant_model}'
    if config.controller == 'gc':
        if config.gc_error:
            name += f'_arm{100.0 * config.gc_error:+g}pct'
        if config.gc_payload is not None:
            name += f'_told{config.gc_payload:g}kg'
    return name


Condition = tuple[str, float, float | None]
"""What a trial measured and what GC was told: (sensor preset, GC's arm error, the payload
GC was told or None for the true one)."""


def condition(config: TrialConfig) -> Condition:
    """Return the trial's condition; unassisted and AGC trials do not depend on GC's."""
    if config.controller != 'gc':
        return config.sensors, 0.0, None
    return config.sensors, config.gc_error, config.gc_payload


def primary(trials: Sequence[TrialData]) -> list[TrialData]:
    """
    Return the trials of one condition: the paper's table and figures are of those.

    Ideal sensors (else the first preset there is), and GC told the truth (else GC's first
    condition under that preset).
    """
    chosen = primary_condition([t.config for t in trials])
    return [t for t in trials if of_condition(t.config, chosen)]


def primary_condition(configs: Sequence[TrialConfig]) -> tuple[str, Condition | None]:
    """Return the sensor preset and GC's condition ``primary`` keeps of trials of ``configs``."""
    if not configs:
        return 'ideal', None
    presets = [c.sensors for c in configs]
    preset = 'ideal' if 'ideal' in presets else presets[0]
    told = [condition(c) for c in configs if c.controller == 'gc' and c.sensors == preset]
    truth: Condition = (preset, 0.0, None)
    return preset, truth if truth in told else (told[0] if told else None)


def of_condition(config: TrialConfig, chosen: tuple[str, Condition | None]) -> bool:
    """Return whether a trial of ``config`` is one ``primary`` keeps (``primary_condition``)."""
    preset, gc = chosen
    return config.sensors == preset and (config.controller != 'gc' or condition(config) == gc)


def _order(trial: TrialData) -> tuple[float, int, int]:
    c = trial.config
    estimator = ESTIMATOR_KINDS.index(c.estimator) if c.estimator in ESTIMATOR_KINDS else 99
    return (c.payload_kg, MODES.index(c.controller), estimator)


@dataclass(frozen=True)
class Series:
    """One trial's time series for the figures (SI units; angles in rad)."""

    time: list[float]
    angle: list[float]
    reference: list[float]
    human_torque: list[float]
    assist_torque: list[float]
    """τ_a applied at the elbow (what the cable delivered)."""
    motor_torque: list[float]
    energy: list[float]
    """Metabolic energy since the start, J."""
    parameter_error: list[tuple[float, float, float]]
    """Θ̃ = Θ̂ − Θ (I, b, σ)."""

    @property
    def parameter_error_norm(self) -> list[float]:
        return [math.sqrt(math.fsum(e * e for e in err)) for err in self.parameter_error]


def trial_series(config: TrialConfig, rec: Recording) -> Series:
    stamps = sorted(rec.joints)
    theta = true_arm(config.plant_model, config.arm()).theta
    return Series(
        time=[s * 1e-9 for s in stamps],
        angle=[rec.joints[s].angle for s in stamps],
        reference=[rec.reference[s] for s in stamps],
        human_torque=[rec.human_torque[s] for s in stamps],
        assist_torque=[rec.joints[s].assist_torque for s in stamps],
        motor_torque=[rec.joints[s].motor_torque for s in stamps],
        energy=[rec.energy[s][-1] for s in stamps],
        parameter_error=[(rec.estimates[s][0] - theta[0], rec.estimates[s][1] - theta[1],
                          rec.estimates[s][2] - theta[2]) for s in stamps])


def _finite(value: object) -> Any:
    """JSON has no NaN: None instead, recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def sweep_table(trials: Sequence[tuple[TrialData, TrialSummary]]) -> list[dict[str, object]]:
    """One row per payload and estimator: Table 5 and Fig. 8 measures, σ̂ convergence."""
    by_key = {(t.config.payload_kg, t.config.controller, t.config.estimator): s
              for t, s in trials}
    payloads = sorted({t.config.payload_kg for t, _ in trials})
    estimators = [e for e in ESTIMATOR_KINDS if any(
        t.config.controller == 'agc' and t.config.estimator == e for t, _ in trials)]
    rows = []
    for payload in payloads:
        for estimator in estimators or sorted({t.config.estimator for t, _ in trials}):
            found = {c: by_key.get((payload, c, estimator)) or next(
                (s for (p, c2, _), s in by_key.items() if p == payload and c2 == c), None)
                for c in ('none', 'gc')}
            found['agc'] = by_key.get((payload, 'agc', estimator))
            present = {c: s for c, s in found.items() if s is not None}
            if not present:
                continue
            none = present.get('none')
            paper = PAPER_TABLE_5.get(float(payload))
            agc = present.get('agc')
            row: dict[str, object] = {
                'payload_kg': payload, 'estimator': estimator,
                'rms_human_torque_nm': {c: s.rms_human_torque_nm for c, s in present.items()},
                'metabolic_energy_j': {c: s.metabolic_energy_j for c, s in present.items()},
                'human_torque_reduction_pct': {
                    c: reduction_percent(present[c].rms_human_torque_nm,
                                         none.rms_human_torque_nm)
                    for c in ('gc', 'agc') if c in present and none is not None},
                'metabolic_reduction_pct': {
                    c: reduction_percent(present[c].metabolic_energy_j, none.metabolic_energy_j)
                    for c in ('gc', 'agc') if c in present and none is not None},
                'paper_table_5_pct': {'gc': paper[0], 'agc': paper[1]} if paper else None,
                'sigma_convergence_time_s': agc.sigma_convergence_time_s if agc else None,
                'sigma_error_at_1s': agc.sigma_error_at_1s if agc else None,
                'sigma_error_final': agc.sigma_error_final if agc else None,
                'missed_commands': sum(s.missed_commands for s in present.values()),
            }
            rows.append(row)
    return rows


CSV_COLUMNS = (
    'payload_kg', 'estimator',
    'rms_human_torque_none_nm', 'rms_human_torque_gc_nm', 'rms_human_torque_agc_nm',
    'human_torque_reduction_gc_pct', 'human_torque_reduction_agc_pct',
    'paper_table5_gc_pct', 'paper_table5_agc_pct',
    'metabolic_energy_none_j', 'metabolic_energy_gc_j', 'metabolic_energy_agc_j',
    'metabolic_reduction_gc_pct', 'metabolic_reduction_agc_pct',
    'sigma_convergence_time_s', 'sigma_error_at_1s_pct', 'sigma_error_final_pct',
    'missed_commands',
)


def _csv_row(row: dict[str, Any]) -> dict[str, object]:
    def pct(value: float | None) -> float | None:
        return None if value is None else 100.0 * value

    paper = row['paper_table_5_pct'] or {}
    out = {'payload_kg': row['payload_kg'], 'estimator': row['estimator'],
           'paper_table5_gc_pct': paper.get('gc'), 'paper_table5_agc_pct': paper.get('agc'),
           'sigma_convergence_time_s': row['sigma_convergence_time_s'],
           'sigma_error_at_1s_pct': pct(row['sigma_error_at_1s']),
           'sigma_error_final_pct': pct(row['sigma_error_final']),
           'missed_commands': row['missed_commands']}
    for c in MODES:
        out[f'rms_human_torque_{c}_nm'] = row['rms_human_torque_nm'].get(c)
        out[f'metabolic_energy_{c}_j'] = row['metabolic_energy_j'].get(c)
    for c in ('gc', 'agc'):
        out[f'human_torque_reduction_{c}_pct'] = row['human_torque_reduction_pct'].get(c)
        out[f'metabolic_reduction_{c}_pct'] = row['metabolic_reduction_pct'].get(c)
    return {k: '' if v is None or (isinstance(v, float) and not math.isfinite(v)) else v
            for k, v in out.items()}


def _summary(ordered: Sequence[TrialData]) -> dict[str, Any]:
    """Return summary.json's content of ``ordered`` (by ``_order``)."""
    summaries = [(t, t.summary) for t in ordered]
    doc = _finite({
        'trials': [{'name': t.name, 'bag': t.name, 'config': t.config.to_json(),
                    'summary': s.to_json()} for t, s in summaries],
        'table': sweep_table(summaries),
        'paper': {'table_5_pct': {f'{k:g}': {'gc': v[0], 'agc': v[1]}
                                  for k, v in PAPER_TABLE_5.items()},
                  'fig_8_high_payload_pct': dict(zip(('gc', 'agc'), PAPER_FIG_8_HIGH_PAYLOAD))},
    })
    assert isinstance(doc, dict)
    return doc


def study_rows(trials: Sequence[TrialData]) -> list[dict[str, Any]]:
    """
    Return a row per trial for the study figures: label, payload, sensors, GC's error, summary.

    The labels those figures read (``plots.sensor_reduction_figure``, ``mismatch_figure``):
    ``unassisted``, ``GC`` (told the truth), ``GC told wrong (...)``, ``AGC <estimator>``; and,
    for the mismatch, ``GC told the payload`` / ``GC not told the payload`` in ``told``.
    """
    rows, seen = [], set()
    for t in sorted(trials, key=_order):
        c = t.config
        key = (c.payload_kg, c.controller, c.estimator if c.controller == 'agc' else '',
               condition(c))
        if key in seen:  # an unassisted or AGC trial of another sweep of the same report
            continue
        seen.add(key)
        told = c.gc_payload is None or c.gc_payload == c.payload_kg
        if c.controller == 'none':
            label = 'unassisted'
        elif c.controller == 'agc':
            label = f'AGC {c.estimator}'
        elif told and not c.gc_error:
            label = 'GC'
        else:
            what = [f'arm {100.0 * c.gc_error:+g} %'] if c.gc_error else []
            what += [] if told else [f'told {c.gc_payload:g} kg']
            label = f'GC told wrong ({", ".join(what)})'
        rows.append(_finite({
            'label': label, 'payload_kg': c.payload_kg, 'sensors': c.sensors,
            'gc_error': c.gc_error if c.controller == 'gc' else 0.0,
            'gc_payload': c.gc_payload if c.controller == 'gc' else None,
            'told': ('GC told the payload' if told else 'GC not told the payload')
            if c.controller == 'gc' else label,
            'summary': t.summary.to_json()}))
    return rows


STUDY_COLUMNS = ('payload_kg', 'sensors', 'label', 'gc_error', 'gc_payload',
                 'rms_human_torque_nm', 'metabolic_energy_j', 'human_torque_reduction_pct',
                 'metabolic_reduction_pct', 'sigma_error_final_pct')


def write_study(out: Path, trials: Sequence[TrialData]) -> list[Path]:
    """
    Write study.json, study.csv and the study figures, if the trials span several conditions.

    Reductions are against the unassisted trial at the same payload and sensors. Figures:
    ``sensors_reduction.png`` over the presets (with several), ``mismatch_<payload>kg_<preset>
    .png`` over GC's arm error (with several errors there). Returns the files (none for one
    condition).
    """
    if len({condition(t.config) for t in trials}) < 2:
        return []
    from exosuit_control.trials import plots

    rows = study_rows(trials)
    base = {(r['payload_kg'], r['sensors']): r['summary'] for r in rows
            if r['label'] == 'unassisted'}
    files = [out / 'study.json', out / 'study.csv']
    files[0].write_text(json.dumps(rows, indent=1) + '\n')
    with files[1].open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=STUDY_COLUMNS, lineterminator='\n')
        writer.writeheader()
        for r in rows:
            s, none = r['summary'], base.get((r['payload_kg'], r['sensors']))
            sigma = s['sigma_error_final']
            writer.writerow({
                'payload_kg': r['payload_kg'], 'sensors': r['sensors'], 'label': r['label'],
                'gc_error': r['gc_error'],
                'gc_payload': '' if r['gc_payload'] is None else r['gc_payload'],
                'rms_human_torque_nm': s['rms_human_torque_nm'],
                'metabolic_energy_j': s['metabolic_energy_j'],
                'human_torque_reduction_pct': '' if none is None or r['label'] == 'unassisted'
                else reduction_percent(s['rms_human_torque_nm'], none['rms_human_torque_nm']),
                'metabolic_reduction_pct': '' if none is None or r['label'] == 'unassisted'
                else reduction_percent(s['metabolic_energy_j'], none['metabolic_energy_j']),
                'sigma_error_final_pct': '' if sigma is None or not r['label'].startswith('AGC')
                else 100.0 * sigma})
    if len({r['sensors'] for r in rows}) > 1:
        files.append(plots.sensor_reduction_figure(rows, out / 'sensors_reduction.png'))
    for payload, preset in sorted({(r['payload_kg'], r['sensors']) for r in rows}):
        group = [{**r, 'label': r['told']} for r in rows
                 if (r['payload_kg'], r['sensors']) == (payload, preset)]
        if (len({r['gc_error'] for r in group if r['label'].startswith('GC')}) > 1
                and any(r['label'] == 'unassisted' for r in group)):
            files.append(plots.mismatch_figure(
                group, out / f'mismatch_{payload:g}kg_{preset}.png'))
    return files


class EarlyFigures:
    """
    A sweep's Figs. 6, each drawn by a figure helper as soon as its trials are in.

    A payload's Fig. 6 is of that payload's trials alone (of the primary condition, which the
    planned configs already tell): once the last of them comes (``add``), a helper draws it
    while the sweep runs on, on the core the trials leave idle. ``write_results`` takes it as
    drawn (the same file: ``drawing.Figures`` checks it is of the same trials). Without
    helpers nothing is drawn early. A sweep that fails later leaves these figures in its DIR.
    """

    def __init__(self, out: Path, planned: Sequence[TrialConfig], helpers: Helpers) -> None:
        self._out, self._helpers = out, helpers
        chosen = primary_condition(planned)
        self._waiting: dict[float, list[TrialConfig]] = {}
        for config in planned:
            if of_condition(config, chosen):
                self._waiting.setdefault(config.payload_kg, []).append(config)
        self._in: dict[float, list[TrialData]] = {}
        self.drawn: Drawn = {}
        """What waits for each figure given to a helper (``drawing.Figures``' ``drawn``)."""

    def add(self, trial: TrialData) -> None:
        """Take a trial that is in; have its payload's Fig. 6 drawn if it was the last one."""
        payload = trial.config.payload_kg
        waiting = self._waiting.get(payload, [])
        if not self._helpers or trial.config not in waiting:
            return
        waiting.remove(trial.config)
        self._in.setdefault(payload, []).append(trial)
        if not waiting:  # in the order write_results gives them (``_order``)
            from exosuit_control.trials.drawing import figure_6_job

            self._out.mkdir(parents=True, exist_ok=True)
            job = figure_6_job(self._out, payload, [
                (t.config, t.series)
                for t in sorted(self._in.pop(payload), key=_order)])
            self.drawn[(job.path, job.of)] = self._helpers.draw(job)


def write_results(out: Path, trials: Sequence[TrialData], helpers: Helpers | None = None,
                  early: EarlyFigures | None = None) -> list[Path]:
    """
    Write summary.json, summary.csv and the PNG figures into ``out``; return the files.

    ``helpers``: processes that draw the figures (``drawing.FigureHelper``; else drawn here);
    ``early``: the figures they have drawn since their trials came in (``EarlyFigures``).

    With trials of several conditions (sensor presets, GC's errors), the paper's table and
    figures are of the first (``primary``), and ``write_study`` compares them all.
    """
    from exosuit_control.trials.drawing import Figures

    out.mkdir(parents=True, exist_ok=True)
    everything, ordered = trials, sorted(primary(trials), key=_order)
    # The figures of the series alone are drawn (by the helpers) while the table is made.
    figures = Figures(out, [(t.config, t.series) for t in ordered],
                      helpers, None if early is None else early.drawn)
    doc = _summary(ordered)
    files = [out / 'summary.json', out / 'summary.csv']
    files[0].write_text(json.dumps(doc, indent=2, sort_keys=True) + '\n')
    with files[1].open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS, lineterminator='\n')
        writer.writeheader()
        for row in doc['table']:
            writer.writerow(_csv_row(row))
    return files + figures.finish(doc['table']) + write_study(out, everything)


def load_trial(path: Path) -> TrialData:
    bag = read_bag(path)
    if not bag.complete:
        raise ValueError(f'{path} was never closed (its recorder was killed); '
                         'exosuit_control.data.bags.recover reads what it kept')
    return TrialData(path.name, TrialConfig.from_json(trial_metadata(bag)),
                     recording_from_bag(bag))
