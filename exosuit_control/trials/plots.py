# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The paper's figures from a sweep's series (matplotlib, Agg; no ROS).

* ``fig6_<payload>kg.png``: (a) elbow trajectory and reference under AGC, (b) human torque
  unassisted / GC / AGC, (c) metabolic energy, (d) assistive torque τ_a and (e) motor torque τ_m
  GC vs AGC, (f) AGC parameter error Θ̃ = Θ̂ − Θ.
* ``fig7_parameter_error.png``: ‖Θ̃(t)‖₂ per payload (AGC).
* ``fig8_metabolic_reduction.png``: % metabolic reduction against unassisted vs payload, with the
  level the paper's Fig. 8 settles at.
* ``fig9_metabolic_cost.png``: metabolic energy since the start, unassisted / GC / AGC, one panel
  per payload.

On a suit's measured signals (``tools/run_results.py --only sensors lifts``, issue 11):

* ``sensors_reduction.png``: RMS τ_h reduction of GC, GC told the wrong arm, AGC with each
  estimator, against the sensor preset, one panel per payload;
* ``sensors_sigma_error.png``: |σ̂ − σ|/σ against time, AGC with each estimator, one panel per
  payload and preset; ``lifts_sigma_error.png`` the same over 60 s of repeated lifts;
* ``sensors_excitation.png``: the ``filtered`` estimator's excitation (the smallest eigenvalue
  of R̄) against time under each preset, and its freezing threshold.

GC and AGC are told apart by line style and marker as well as colour: where both are near the
truth their lines lie on top of each other.

Energy is the cumulative metabolic energy (J) the monitor publishes. Files carry no software
version or date, so the same series always give the same bytes.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from pathlib import Path
from typing import Any, Protocol, TYPE_CHECKING, TypedDict

from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.estimation import EstimationRun
from exosuit_control.trials.paper import PAPER_FIG_8_HIGH_PAYLOAD
import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    import numpy as np
    import numpy.typing as npt


class TrialSeries(Protocol):
    """What the figures read of a trial's series (``results.Series``; SI units, angles rad)."""

    @property
    def time(self) -> Sequence[float]: ...
    @property
    def angle(self) -> Sequence[float]: ...
    @property
    def reference(self) -> Sequence[float]: ...
    @property
    def human_torque(self) -> Sequence[float]: ...
    @property
    def assist_torque(self) -> Sequence[float]: ...
    @property
    def motor_torque(self) -> Sequence[float]: ...
    @property
    def energy(self) -> Sequence[float]: ...
    @property
    def parameter_error(self) -> Sequence[tuple[float, float, float]]: ...
    @property
    def parameter_error_norm(self) -> Sequence[float]: ...


Trials = Sequence[tuple[TrialConfig, TrialSeries]]


COLOURS = {'none': 'tab:gray', 'gc': 'tab:blue', 'agc': 'tab:red'}
LABELS = {'none': 'unassisted', 'gc': 'GC', 'agc': 'AGC'}
ESTIMATOR_STYLES = {'least_squares': '--', 'gradient': '-.', 'filtered': ':'}
"""AGC's line style per estimator; GC and unassisted are solid. GC and AGC often lie on top
of each other (both near the truth): the style and marker tell them apart where the colour
cannot be seen."""
MARKERS = {'none': 'D', 'gc': 's', 'least_squares': 'o', 'gradient': '^', 'filtered': 'v'}
"""Markers: GC and unassisted by controller, AGC by estimator."""
MARKS_PER_LINE = 10
"""Time series carry this many markers (spread over the line)."""
DPI = 100
_METADATA = {'Software': None}


def _label(config: TrialConfig, several_estimators: bool) -> str:
    label = LABELS[config.controller]
    if config.controller == 'agc' and several_estimators:
        label += f' ({config.estimator.replace("_", " ")})'
    return label


class LineStyle(TypedDict, total=False):
    """A line's look, as matplotlib's ``plot`` keywords."""

    color: str
    linestyle: str
    marker: str
    markevery: float
    markersize: float
    linewidth: float


def _line(controller: str, estimator: str) -> LineStyle:
    """Colour, line style and marker of a controller (and AGC's estimator)."""
    agc = controller == 'agc'
    return {'color': COLOURS[controller],
            'linestyle': ESTIMATOR_STYLES.get(estimator, '-') if agc else '-',
            'marker': MARKERS.get(estimator if agc else controller, 'o')}


def _style(config: TrialConfig) -> LineStyle:
    """Return a time series' style: its line and a few markers along it."""
    return {**_line(config.controller, config.estimator), 'linewidth': 1.2,
            'markevery': 1.0 / MARKS_PER_LINE, 'markersize': 4}


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI, metadata=_METADATA)
    plt.close(fig)
    return path


def figure_6(payload: float, trials: Trials, path: Path) -> Path:
    several = len({c.estimator for c, _ in trials if c.controller == 'agc'}) > 1
    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharex=True)
    (traj, human), (energy, assist), (motor, error) = axes
    for config, s in trials:
        label, style = _label(config, several), _style(config)
        if config.controller == 'agc':
            traj.plot(s.time, [math.degrees(a) for a in s.angle], label=f'θ, {label}', **style)
            if config.estimator == next(c.estimator for c, _ in trials
                                        if c.controller == 'agc'):
                traj.plot(s.time, [math.degrees(a) for a in s.reference], color='k',
                          linestyle=':', linewidth=1.0, label='θ^r, reference')
            for k, name in enumerate(('I', 'b', 'σ')):
                error.plot(s.time, [e[k] for e in s.parameter_error],
                           label=f'{name}̃' + (f', {label}' if several else ''),
                           color=f'C{k}', linestyle=style['linestyle'], linewidth=1.2,
                           marker=style['marker'], markevery=style['markevery'],
                           markersize=4)
        human.plot(s.time, s.human_torque, label=label, **style)
        energy.plot(s.time, s.energy, label=label, **style)
        if config.controller != 'none':
            assist.plot(s.time, s.assist_torque, label=label, **style)
            motor.plot(s.time, s.motor_torque, label=label, **style)
    titles = ('(a) elbow trajectory under AGC', '(b) human elbow torque τ_h',
              '(c) metabolic energy', '(d) assistive torque τ_a at the elbow',
              '(e) motor torque τ_m', '(f) AGC parameter error Θ̂ − Θ')
    units = ('angle (deg)', 'τ_h (N·m)', 'energy (J)', 'τ_a (N·m)', 'τ_m (N·m)',
             'error (SI units)')
    for ax, title, unit in zip(axes.flat, titles, units):
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel('time (s)')
    fig.suptitle(f'Simulation results, payload {payload:g} kg (cf. Fig. 6 of the paper)')
    fig.tight_layout()
    return _save(fig, path)


def figure_7(trials: Trials, path: Path) -> Path:
    agc = [(c, s) for c, s in trials if c.controller == 'agc']
    several = len({c.estimator for c, _ in agc}) > 1
    payloads = sorted({c.payload_kg for c, _ in agc})
    fig, ax = plt.subplots(figsize=(8, 5))
    for config, s in agc:
        colour = f'C{payloads.index(config.payload_kg)}'
        label = f'{config.payload_kg:g} kg' + (
            f', {config.estimator.replace("_", " ")}' if several else '')
        ax.plot(s.time, s.parameter_error_norm, color=colour, label=label,
                linestyle=ESTIMATOR_STYLES.get(config.estimator, '-'), linewidth=1.2,
                marker=MARKERS.get(config.estimator, 'o'), markevery=1.0 / MARKS_PER_LINE,
                markersize=4)
    ax.set_yscale('log')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('‖Θ̃(t)‖₂')
    ax.set_title('AGC parameter estimation error with varying payload (cf. Fig. 7 of the paper)')
    ax.grid(True, which='both', alpha=0.3)
    if agc:
        ax.legend()
    fig.tight_layout()
    return _save(fig, path)


def figure_8(table: Sequence[dict[str, Any]], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 5))
    estimators = sorted({row['estimator'] for row in table})
    for controller, paper in zip(('gc', 'agc'), PAPER_FIG_8_HIGH_PAYLOAD):
        for estimator in (estimators if controller == 'agc' else estimators[:1]):
            rows = [r for r in table if r['estimator'] == estimator
                    and r['metabolic_reduction_pct'].get(controller) is not None]
            if not rows:
                continue
            label = LABELS[controller] + (f' ({estimator.replace("_", " ")})'
                                          if controller == 'agc' and len(estimators) > 1
                                          else '')
            ax.plot([r['payload_kg'] for r in rows],
                    [r['metabolic_reduction_pct'][controller] for r in rows], label=label,
                    fillstyle='none', **_line(controller, estimator))
        ax.axhline(paper, color=COLOURS[controller], linestyle=':', linewidth=1.0,
                   label=f'paper, {LABELS[controller]} at high payloads ({paper:g} %)')
    ax.set_xlabel('payload (kg)')
    ax.set_ylabel('metabolic energy reduction vs unassisted (%)')
    ax.set_title('% reduction in metabolic cost with GC and AGC (cf. Fig. 8 of the paper)')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def figure_9(trials: Trials, path: Path) -> Path:
    payloads = sorted({c.payload_kg for c, _ in trials})
    columns = 2 if len(payloads) > 1 else 1
    rows = math.ceil(len(payloads) / columns)
    several = len({c.estimator for c, _ in trials if c.controller == 'agc'}) > 1
    fig, axes = plt.subplots(rows, columns, figsize=(6 * columns, 4 * rows), squeeze=False)
    for ax, payload in zip(axes.flat, payloads):
        for config, s in trials:
            if config.payload_kg == payload:
                ax.plot(s.time, s.energy, label=_label(config, several), **_style(config))
        ax.set_title(f'{payload:g} kg', fontsize=10)
        ax.set_xlabel('time (s)')
        ax.set_ylabel('metabolic energy (J)')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[len(payloads):]:
        ax.set_visible(False)
    fig.suptitle('Metabolic cost, unassisted / GC / AGC (cf. Fig. 9 of the paper)')
    fig.tight_layout()
    return _save(fig, path)


ESTIMATOR_COLOURS = {'filtered': 'tab:red', 'least_squares': 'tab:orange',
                     'gradient': 'tab:brown'}
"""In figures of AGC alone, a colour per estimator (style and marker as ``ESTIMATOR_STYLES``
and ``MARKERS``)."""
SENSOR_PRESET_ORDER = ('ideal', 'realistic', 'harsh')


def _estimator_line(estimator: str) -> LineStyle:
    return {'color': ESTIMATOR_COLOURS.get(estimator, 'tab:red'),
            'linestyle': ESTIMATOR_STYLES.get(estimator, '-'),
            'marker': MARKERS.get(estimator, 'o'), 'markevery': 1.0 / MARKS_PER_LINE,
            'markersize': 4, 'linewidth': 1.2}


def _grid(rows: int, columns: int) -> tuple[Figure, npt.NDArray[np.object_]]:
    fig, axes = plt.subplots(rows, columns, figsize=(max(5 * columns, 8), 3.6 * rows),
                             squeeze=False, sharex=True)
    return fig, axes


def sigma_error_figure(runs: Sequence[EstimationRun], path: Path, title: str) -> Path:
    """
    Plot |σ̂ − σ|/σ (%, log scale) against time, a line per AGC estimator.

    A panel per payload (rows) and preset (columns).
    """
    agc = [r for r in runs if r.controller == 'agc']
    payloads = sorted({r.payload_kg for r in agc})
    presets = [p for p in SENSOR_PRESET_ORDER if any(r.sensors == p for r in agc)]
    fig, axes = _grid(len(payloads), len(presets))
    for i, payload in enumerate(payloads):
        for j, preset in enumerate(presets):
            ax = axes[i][j]
            for r in agc:
                if r.payload_kg == payload and r.sensors == preset:
                    style = _estimator_line(r.estimator)
                    if ', ' in r.label:  # a variant ('AGC least_squares, reset at once')
                        style.update({'color': 'tab:olive', 'marker': 'P', 'linestyle': '-'})
                    ax.plot(r.time, [max(100.0 * abs(e), 1e-6) for e in r.sigma_error],
                            label=r.label.replace('_', ' '), **style)
            ax.set_yscale('log')
            ax.set_title(f'{payload:g} kg, {preset} sensors', fontsize=10)
            ax.set_ylabel('|σ̂ − σ|/σ (%)')
            ax.axhline(2.0, color='k', linestyle=':', linewidth=0.8)
            ax.grid(True, which='both', alpha=0.3)
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel('time (s)')
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


def excitation_figure(runs: Sequence[EstimationRun], path: Path, threshold: float) -> Path:
    """
    Plot the ``filtered`` estimator's excitation against time, a line per preset.

    A panel per payload, with the threshold at or below which a direction is frozen.
    """
    filtered = [r for r in runs if r.controller == 'agc' and r.excitation]
    payloads = sorted({r.payload_kg for r in filtered})
    fig, axes = _grid(1, len(payloads))
    styles = {'ideal': ('-', 'o'), 'realistic': ('--', 's'), 'harsh': (':', '^')}
    for ax, payload in zip(axes[0], payloads):
        for r in filtered:
            if r.payload_kg == payload:
                line, marker = styles.get(r.sensors, ('-', 'o'))
                ax.plot(r.time[:len(r.excitation)], [max(e, 1e-12) for e in r.excitation],
                        label=f'{r.sensors} sensors', linestyle=line, marker=marker,
                        markevery=1.0 / MARKS_PER_LINE, markersize=4, linewidth=1.2)
        ax.axhline(threshold, color='k', linestyle=':', linewidth=0.8,
                   label=f'frozen at or below ({threshold:g})')
        ax.set_yscale('log')
        ax.set_title(f'{payload:g} kg', fontsize=10)
        ax.set_xlabel('time (s)')
        ax.set_ylabel('excitation λ_min(R̄) (units of Z_f²)')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle('filtered estimator: excitation λ_min(R̄) on measured signals (4 s flex)')
    fig.tight_layout()
    return _save(fig, path)


def mismatch_figure(study: Sequence[dict[str, Any]], path: Path) -> Path:
    """
    Plot GC's and AGC's reductions against unassisted (%) over GC's parameter error.

    Two panels, RMS τ_h and metabolic energy; GC told the payload and GC not told it as lines
    over ``gc_error``, AGC (told nothing, so one trial each) as a level line per estimator
    (``mismatch.json``'s rows: label, gc_error, summary).
    """
    base = next(r['summary'] for r in study if r['label'] == 'unassisted')
    measures = (('rms_human_torque_nm', 'RMS τ_h reduction vs unassisted (%)'),
                ('metabolic_energy_j', 'metabolic reduction vs unassisted (%)'))
    errors = sorted({r['gc_error'] for r in study if r['label'].startswith('GC')})
    fig, axes = _grid(1, len(measures))
    for ax, (key, ylabel) in zip(axes[0], measures):
        def cut(summary: dict[str, Any], key: str = key) -> float:
            return 100.0 * (1.0 - float(summary[key]) / float(base[key]))
        for label, style in (('GC told the payload', LineStyle(color='tab:blue', marker='o',
                                                               linestyle='-')),
                             ('GC not told the payload', LineStyle(color='tab:purple', marker='X',
                                                                   linestyle='-'))):
            rows = sorted((r['gc_error'], cut(r['summary'])) for r in study
                          if r['label'] == label)
            ax.plot([100.0 * e for e, _ in rows], [v for _, v in rows], label=label,
                    fillstyle='none', linewidth=1.2, **style)
        for r in study:
            if r['label'].startswith('AGC'):
                estimator = r['label'].split()[-1]
                level = {k: v for k, v in _estimator_line(estimator).items()
                         if k not in ('markevery', 'marker', 'markersize')}
                ax.axhline(cut(r['summary']), label=f"{r['label']} (told nothing)", **level)
        ax.set_xticks([100.0 * e for e in errors])
        ax.set_xlabel("GC's forearm mass and centre-of-mass error (%)")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    payload, sensors = study[0]['payload_kg'], study[0]['sensors']
    fig.suptitle(f'GC told a wrong arm against AGC ({payload:g} kg, {sensors} sensors)')
    fig.tight_layout()
    return _save(fig, path)


def sensor_reduction_figure(study: Sequence[dict[str, Any]], path: Path) -> Path:
    """
    Plot the RMS τ_h reduction against unassisted (%) per sensor preset.

    A line per controller (GC, GC told wrong, AGC with each estimator), a panel per payload
    (``sensors.json``'s rows).
    """
    payloads = sorted({r['payload_kg'] for r in study})
    labels = list(dict.fromkeys(r['label'] for r in study if r['label'] != 'unassisted'))
    fig, axes = _grid(1, len(payloads))
    for ax, payload in zip(axes[0], payloads):
        rows = {(r['label'], r['sensors']): r.get('summary') for r in study
                if r['payload_kg'] == payload}
        for label in labels:
            xs, ys = [], []
            for k, preset in enumerate(SENSOR_PRESET_ORDER):
                s, base = rows.get((label, preset)), rows.get(('unassisted', preset))
                if s is None or base is None:
                    continue
                xs.append(k)
                ys.append(100.0 * (1.0 - s['rms_human_torque_nm'] / base['rms_human_torque_nm']))
            if not xs:
                continue
            controller = 'agc' if label.startswith('AGC') else 'gc'
            estimator = label.split()[-1] if controller == 'agc' else ''
            style = _line(controller, estimator)
            if 'wrong' in label:
                style = {'color': 'tab:purple', 'linestyle': '-', 'marker': 'X'}
            elif controller == 'agc':
                style['color'] = ESTIMATOR_COLOURS.get(estimator, 'tab:red')
            ax.plot(xs, ys, label=label, fillstyle='none', linewidth=1.2, **style)
        ax.set_xticks(range(len(SENSOR_PRESET_ORDER)), SENSOR_PRESET_ORDER)
        ax.set_title(f'{payload:g} kg', fontsize=10)
        ax.set_xlabel('sensor preset')
        ax.set_ylabel('RMS τ_h reduction vs unassisted (%)')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle('Where AGC beats GC: RMS human-torque reduction on measured signals')
    fig.tight_layout()
    return _save(fig, path)
