# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A study's population figures and summary, from its table alone (matplotlib, Agg; no ROS).

* ``study_human_torque.png``: RMS τ_h per controller across wearers, one box-and-points
  distribution per controller and payload;
* ``study_metabolic_reduction.png``: metabolic reduction against the same wearer unassisted
  (%), per controller and payload (with ``none`` in the study; else the metabolic energy);
* ``study_agc_minus_gc.png``: AGC's RMS τ_h minus GC's, per wearer, against how far the
  wearer's gravity moment is from the average arm GC is told ((σ − σ̄)/σ̄, %);
* ``study_sigma_error.png``: AGC's final |σ̂ − σ|/σ per sensor preset, as distributions;
* ``study_summary.csv`` and ``study_summary.md``: per controller, payload and preset: trials,
  failed, median and 10th/90th percentiles of each figure.

Only rows with status ``ok`` enter a figure; failed ones are counted in the summary.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
import csv
import math
from pathlib import Path
from typing import Any

from exosuit_control.trials.study_engine import StudyTable, SWEEP_SPEC, TABLE
import matplotlib
from matplotlib.axes import Axes

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

Row = dict[str, Any]
LAW_ORDER = ('none', 'gc', 'agc')
LAW_LABELS = {'none': 'unassisted', 'gc': 'GC', 'agc': 'AGC'}
SUMMARY_FIGURES = {
    'rms_human_torque_nm': 'RMS τ_h (N·m)',
    'metabolic_energy_j': 'metabolic energy (J)',
    'metabolic_reduction_pct': 'metabolic reduction (%)',
    'sigma_error_final': 'final σ̂ error, (σ̂ − σ)/σ in magnitude',
}


def is_study(path: Path) -> bool:
    """
    Return whether ``path`` is a study's DIR: a table, and not a sweep's.

    An exosuit-sweep's DIR has a table too, and ``sweep.yaml``: its report is the paper's,
    from its bags.
    """
    return (path / TABLE).is_file() and not (path / SWEEP_SPEC).is_file()


def _match(row: Row) -> tuple[object, ...]:
    """Return what makes two rows the same wearer, load and conditions (controller aside)."""
    return (row['wearer'], row['payload_kg'], row['sensors'], row['seed'], row['reference'],
            row['duration_s'], row['rate_hz'])


def with_reductions(rows: Sequence[Row]) -> list[Row]:
    """Return the rows with ``metabolic_reduction_pct`` against the same wearer unassisted."""
    unassisted = {_match(r): r for r in rows if r['controller'] == 'none'
                  and r['status'] == 'ok'}
    out = []
    for row in rows:
        base = unassisted.get(_match(row))
        reduction = math.nan
        if base is not None and row['status'] == 'ok' and base['metabolic_energy_j'] > 0:
            reduction = 100.0 * (1.0 - row['metabolic_energy_j'] / base['metabolic_energy_j'])
        out.append({**row, 'metabolic_reduction_pct': reduction})
    return out


def percentiles(values: Iterable[float]) -> tuple[int, float, float, float]:
    """Return (n, median, 10th, 90th percentile) of the finite values (NaN if none)."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return 0, math.nan, math.nan, math.nan
    p10, p50, p90 = np.percentile(finite, [10.0, 50.0, 90.0])
    return len(finite), float(p50), float(p10), float(p90)


def summary_rows(rows: Sequence[Row]) -> list[Row]:
    """One row per controller, payload and sensor preset: counts and percentiles."""
    groups: dict[tuple[str, float, str], list[Row]] = {}
    for row in rows:
        groups.setdefault((row['controller'], row['payload_kg'], row['sensors']), []).append(row)
    out = []
    order = sorted(groups, key=lambda g: (g[2], g[1], LAW_ORDER.index(g[0])))
    for law, payload, preset in order:
        members = groups[(law, payload, preset)]
        ok = [r for r in members if r['status'] == 'ok']
        entry: Row = {'controller': law, 'payload_kg': payload, 'sensors': preset,
                      'trials': len(members), 'failed': len(members) - len(ok),
                      'wearers': len({r['wearer'] for r in members})}
        for name in SUMMARY_FIGURES:
            _, median, low, high = percentiles(r[name] for r in ok)
            entry.update({f'{name}_median': median, f'{name}_p10': low, f'{name}_p90': high})
        out.append(entry)
    return out


def _write_summary(out: Path, summary: Sequence[Row]) -> list[Path]:
    if not summary:
        return []
    csv_path, md_path = out / 'study_summary.csv', out / 'study_summary.md'
    with csv_path.open('w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=list(summary[0]), lineterminator='\n')
        writer.writeheader()
        writer.writerows(summary)
    lines = ['| controller | payload (kg) | sensors | trials | failed | '
             + ' | '.join(f'{label}: median [p10, p90]' for label in SUMMARY_FIGURES.values())
             + ' |', '|' + ' --- |' * (5 + len(SUMMARY_FIGURES))]
    for s in summary:
        cells = [LAW_LABELS[s['controller']], f'{s["payload_kg"]:g}', s['sensors'],
                 str(s['trials']), str(s['failed'])]
        for name in SUMMARY_FIGURES:
            median = s[f'{name}_median']
            cells.append('–' if not math.isfinite(median) else
                         f'{median:.4g} [{s[f"{name}_p10"]:.4g}, {s[f"{name}_p90"]:.4g}]')
        lines.append('| ' + ' | '.join(cells) + ' |')
    md_path.write_text('\n'.join(lines) + '\n')
    return [csv_path, md_path]


def _distributions(ax: Axes, groups: Sequence[tuple[str, list[float]]], ylabel: str) -> None:
    """Box plots with every value as a point beside (not only means: the spread is the point)."""
    data = [values or [math.nan] for _, values in groups]
    ax.boxplot(data, showfliers=False)
    jitter = np.random.default_rng(0)  # the same figure for the same table
    for k, values in enumerate(data, start=1):
        ax.plot(k + jitter.uniform(-0.15, 0.15, len(values)), values, '.', alpha=0.5,
                color='tab:blue', markersize=4)
    ax.set_xticks(range(1, len(groups) + 1), [label for label, _ in groups])
    ax.set_ylabel(ylabel)
    ax.grid(True, axis='y', alpha=0.3)


def _per_law_figure(out: Path, rows: Sequence[Row], name: str, ylabel: str,
                    file: str, laws: Callable[[str], bool] = lambda _law: True) -> Path | None:
    ok = [r for r in rows if r['status'] == 'ok' and math.isfinite(r[name]) and laws(
        r['controller'])]
    if not ok:
        return None
    payloads = sorted({r['payload_kg'] for r in ok})
    fig, axes = plt.subplots(1, len(payloads), figsize=(3.2 * len(payloads) + 1.0, 3.6),
                             squeeze=False, sharey=True)
    for ax, payload in zip(axes[0], payloads):
        groups = []
        for law in LAW_ORDER:
            for preset in sorted({r['sensors'] for r in ok}):
                values = [r[name] for r in ok if r['controller'] == law
                          and r['payload_kg'] == payload and r['sensors'] == preset]
                if values:
                    suffix = '' if len({r['sensors'] for r in ok}) == 1 else f'\n{preset}'
                    groups.append((f'{LAW_LABELS[law]}{suffix}', values))
        _distributions(ax, groups, ylabel if ax is axes[0][0] else '')
        ax.set_title(f'{payload:g} kg')
    fig.suptitle(f'{ylabel} across wearers')
    fig.tight_layout()
    path = out / file
    fig.savefig(path, dpi=110, metadata={'Software': None})
    plt.close(fig)
    return path


def _agc_minus_gc(out: Path, rows: Sequence[Row]) -> Path | None:
    ok = [r for r in rows if r['status'] == 'ok']
    first_estimator = next((r['estimator'] for r in ok if r['controller'] == 'agc'), None)
    gc = {_match(r): r for r in ok if r['controller'] == 'gc' and r['gc_error'] == 0.0}
    pairs = [(r, gc[_match(r)]) for r in ok if r['controller'] == 'agc'
             and r['estimator'] == first_estimator and _match(r) in gc]
    if not pairs:
        return None
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for payload in sorted({a['payload_kg'] for a, _ in pairs}):
        mine = [(a, g) for a, g in pairs if a['payload_kg'] == payload]
        ax.plot([100.0 * a['sigma_distance'] for a, _ in mine],
                [a['rms_human_torque_nm'] - g['rms_human_torque_nm'] for a, g in mine],
                'o', alpha=0.7, label=f'{payload:g} kg')
    ax.axhline(0.0, color='k', linewidth=0.8)
    ax.set_xlabel('wearer from the average arm GC is told: (σ − σ̄)/σ̄ (%)')
    ax.set_ylabel('AGC − GC, RMS τ_h (N·m)\n(below 0: AGC leaves the wearer less)')
    ax.set_title('AGC minus GC per wearer')
    ax.grid(True, alpha=0.3)
    ax.legend(title='payload')
    fig.tight_layout()
    path = out / 'study_agc_minus_gc.png'
    fig.savefig(path, dpi=110, metadata={'Software': None})
    plt.close(fig)
    return path


def _sigma_error(out: Path, rows: Sequence[Row]) -> Path | None:
    ok = [r for r in rows if r['status'] == 'ok' and r['controller'] == 'agc'
          and math.isfinite(r['sigma_error_final'])]
    if not ok:
        return None
    presets = list(dict.fromkeys(r['sensors'] for r in ok))
    fig, ax = plt.subplots(figsize=(1.6 * len(presets) + 2.5, 3.6))
    _distributions(ax, [(p, [r['sigma_error_final'] for r in ok if r['sensors'] == p])
                        for p in presets], 'final |σ̂ − σ|/σ')
    ax.set_xlabel('sensor preset')
    ax.set_title("AGC's σ̂ error across wearers, payloads and seeds")
    fig.tight_layout()
    path = out / 'study_sigma_error.png'
    fig.savefig(path, dpi=110, metadata={'Software': None})
    plt.close(fig)
    return path


def write_report(directory: Path, out: Path | None = None) -> list[Path]:
    """Draw the population figures and write the summary of the study in ``directory``."""
    out = directory if out is None else out
    out.mkdir(parents=True, exist_ok=True)
    rows = with_reductions(StudyTable(directory).rows())
    files = _write_summary(out, summary_rows(rows))
    has_unassisted = any(r['controller'] == 'none' for r in rows)
    drawn = [
        _per_law_figure(out, rows, 'rms_human_torque_nm', 'RMS τ_h (N·m)',
                        'study_human_torque.png'),
        _per_law_figure(out, rows, 'metabolic_reduction_pct', 'metabolic reduction (%)',
                        'study_metabolic_reduction.png', lambda law: law != 'none')
        if has_unassisted else
        _per_law_figure(out, rows, 'metabolic_energy_j', 'metabolic energy (J)',
                        'study_metabolic_reduction.png'),
        _agc_minus_gc(out, rows),
        _sigma_error(out, rows),
    ]
    return files + [p for p in drawn if p is not None]
