"""The paper's figures from a sweep's series (matplotlib, Agg; no ROS).

* ``fig6_<payload>kg.png``: (a) elbow trajectory and reference under AGC, (b) human torque
  unassisted / GC / AGC, (c) metabolic energy, (d) assistive torque τ_a and (e) motor torque τ_m
  GC vs AGC, (f) AGC parameter error Θ̃ = Θ̂ − Θ.
* ``fig7_parameter_error.png``: ‖Θ̃(t)‖₂ per payload (AGC).
* ``fig8_metabolic_reduction.png``: % metabolic reduction against unassisted vs payload, with the
  level the paper's Fig. 8 settles at.
* ``fig9_metabolic_cost.png``: metabolic energy since the start, unassisted / GC / AGC, one panel
  per payload.

Energy is the cumulative metabolic energy (J) the monitor publishes. Files carry no software
version or date, so the same series always give the same bytes.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from pathlib import Path
from typing import Any, Protocol

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from exosuit_control.trials.config import TrialConfig  # noqa: E402
from exosuit_control.trials.paper import PAPER_FIG_8_HIGH_PAYLOAD  # noqa: E402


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
ESTIMATOR_STYLES = {'least_squares': '-', 'gradient': '--'}
DPI = 100
_METADATA = {'Software': None}


def _label(config: TrialConfig, several_estimators: bool) -> str:
    label = LABELS[config.controller]
    if config.controller == 'agc' and several_estimators:
        label += f' ({config.estimator.replace("_", " ")})'
    return label


def _style(config: TrialConfig) -> dict[str, Any]:
    return {'color': COLOURS[config.controller], 'linewidth': 1.2,
            'linestyle': ESTIMATOR_STYLES.get(config.estimator, '-')
            if config.controller == 'agc' else '-'}


def _save(fig: Any, path: Path) -> Path:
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
                           color=f'C{k}', linestyle=style['linestyle'], linewidth=1.2)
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
                linestyle=ESTIMATOR_STYLES.get(config.estimator, '-'), linewidth=1.2)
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
                    [r['metabolic_reduction_pct'][controller] for r in rows], marker='o',
                    color=COLOURS[controller], label=label,
                    linestyle=ESTIMATOR_STYLES.get(estimator, '-') if controller == 'agc'
                    else '-')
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


def write_figures(out: Path, trials: Trials,
                  table: Sequence[dict[str, Any]]) -> list[Path]:
    files = []
    for payload in sorted({c.payload_kg for c, _ in trials}):
        files.append(figure_6(payload, [(c, s) for c, s in trials if c.payload_kg == payload],
                              out / f'fig6_{payload:g}kg.png'))
    files.append(figure_7(trials, out / 'fig7_parameter_error.png'))
    files.append(figure_8(table, out / 'fig8_metabolic_reduction.png'))
    files.append(figure_9(trials, out / 'fig9_metabolic_cost.png'))
    return files
