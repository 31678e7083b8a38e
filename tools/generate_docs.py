# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Regenerate config/<node>.yaml and every generated table in docs/, from committed sources.

* docs/parameters.md: the nodes' parameter tables (and config/*.yaml);
* README.md: the table of nodes, from ``exosuit_control/params/registry.py``; its example
  output, from ``docs/results/readme_example.json`` (a real run:
  ``tools/run_results.py --only readme``);
* docs/safety.md: the fault catalogue, from ``docs/results/fault_catalogue.json``, the
  tried/survived counts a full test run wrote to ``build/fault_catalogue.json`` (``--faults``
  takes them over);
* docs/results.md: the results, payload-step, sensor, GC-mismatch and 60 s lift tables, from
  ``docs/results/sweep.csv``, ``payload_step.json``, ``sensors.json``, ``mismatch.json`` and
  ``lifts.json``; the OpenSim arm26 tables from ``sweep_opensim.csv``,
  ``sweep_opensim_trials.json``, ``passive_ablation.json`` and ``tendon_ablation.json``
  (``tools/run_results.py`` writes them all);
* docs/performance.md: the bench tables, rendered by ``bench/perf.py`` from the raw results its
  section names (``bench/perf.py --write-docs`` writes the section and names them).

    python tools/generate_docs.py          # rewrite the files
    python tools/generate_docs.py --faults build/fault_catalogue.json   # after ./scripts/test
    python tools/generate_docs.py --check  # exit 1 if they are out of date (the tests run this)
"""

from __future__ import annotations

import argparse
import csv
import io
import json
from pathlib import Path
import re
import shutil
import statistics
import sys
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from exosuit_control.params.registry import NODES, TABLES  # noqa: E402
from exosuit_control.params.table import markdown_table, typed_module  # noqa: E402
from exosuit_control.trials.cli import format_progress, format_swept, format_trial  # noqa: E402
from exosuit_control.trials.config import TrialConfig  # noqa: E402
from exosuit_control.trials.graph import parameter_yaml  # noqa: E402
from exosuit_control.trials.paper import PAPER_FIG_8_HIGH_PAYLOAD, PAPER_TABLE_5  # noqa: E402
from exosuit_control.trials.summary import BagInfo, TrialSummary  # noqa: E402
from exosuit_sim.arm import ArmParams, GRAVITY  # noqa: E402

BEGIN, END = '<!-- parameters:begin -->', '<!-- parameters:end -->'
RESULTS = ROOT / 'docs' / 'results'
CATALOGUE = RESULTS / 'fault_catalogue.json'


def fault_table(counts: dict[str, dict[str, int]]) -> str:
    """Return the catalogue as a table, with its totals: what the tests tried and what survived."""
    lines = ['| fault | tried | survived |', '|---|---|---|']
    lines += [f'| {name} | {c["tried"]} | {c["survived"]} |' for name, c in counts.items()]
    tried = sum(c['tried'] for c in counts.values())
    survived = sum(c['survived'] for c in counts.values())
    lines.append(f'| **total** | **{tried}** | **{survived}** |')
    return '\n'.join(lines)


def _g(value: str, digits: int = 2) -> str:
    return f'{float(value):.{digits}g}'


def results_table(csv_text: str) -> str:
    """Return the results table (docs/results.md), from the sweep's own summary.csv."""
    rows = list(csv.DictReader(io.StringIO(csv_text)))
    order = {'least_squares': 0, 'gradient': 1}
    rows.sort(key=lambda r: (order.get(r['estimator'], 2), float(r['payload_kg'])))
    lines = ['| payload | estimator | RMS τ_h none / GC / AGC (N·m) | RMS τ_h reduction GC / AGC '
             '(paper, Table 5) | AGC σ̂ error at 1 s / at 4 s | σ̂ within 5 % from | metabolic '
             'energy none / GC / AGC (J) | metabolic reduction GC / AGC |',
             '|---|---|---|---|---|---|---|---|']
    for r in rows:
        converged = (f'{float(r["sigma_convergence_time_s"]):.3f} s'
                     if r['sigma_convergence_time_s'] else 'never')
        lines.append(
            f'| {float(r["payload_kg"]):g} kg | {r["estimator"]} | '
            f'{float(r["rms_human_torque_none_nm"]):.3f} / '
            f'{float(r["rms_human_torque_gc_nm"]):.3f} / '
            f'{float(r["rms_human_torque_agc_nm"]):.3f} | '
            f'{float(r["human_torque_reduction_gc_pct"]):.1f} / '
            f'{float(r["human_torque_reduction_agc_pct"]):.1f} % '
            f'({float(r["paper_table5_gc_pct"]):g} / {float(r["paper_table5_agc_pct"]):g} %) | '
            f'{_g(r["sigma_error_at_1s_pct"])} / {_g(r["sigma_error_final_pct"])} % | '
            f'{converged} | '
            f'{float(r["metabolic_energy_none_j"]):.1f} / '
            f'{float(r["metabolic_energy_gc_j"]):.1f} / '
            f'{float(r["metabolic_energy_agc_j"]):.1f} | '
            f'{float(r["metabolic_reduction_gc_pct"]):.1f} / '
            f'{float(r["metabolic_reduction_agc_pct"]):.1f} % |')
    missed = sum(int(r['missed_commands']) for r in rows)
    lines += ['', f'Every trial ran 4 s at 1 kHz in lockstep ({missed} missed commands in all); '
              'metabolic energy from the default muscle-level model (Umberger 2010). The '
              "paper's Fig. 8 levels off at 67 % (GC) and 63 % (AGC) metabolic reduction at "
              'high payloads.']
    return '\n'.join(lines)


def _trial_key(s: dict[str, Any]) -> tuple[str, str, float]:
    return (s['controller'], s['estimator'] if s['controller'] == 'agc' else '', s['payload_kg'])


def _cut(value: float, base: float) -> float:
    return 100.0 * (1.0 - value / base)


def _pair(gc: float, agc: float) -> str:
    return f'{gc:.1f} / {agc:.1f} %'


def backends_table(rigid_csv: str, opensim_csv: str, trials: list[dict[str, Any]]) -> str:
    """
    Return Table 5 / Fig. 8 for both plant back ends beside the paper (docs/results.md).

    From the two sweeps' summary.csv (docs/results/sweep.csv, sweep_opensim.csv) and the
    OpenSim sweep's trial summaries (the probe's energy, which the table of a sweep omits).
    """
    rigid = {(r['estimator'], float(r['payload_kg'])): r
             for r in csv.DictReader(io.StringIO(rigid_csv))}
    arm26 = {(r['estimator'], float(r['payload_kg'])): r
             for r in csv.DictReader(io.StringIO(opensim_csv))}
    by = {_trial_key(s): s for s in trials}
    lines = ['| payload | estimator | RMS τ_h reduction GC / AGC: rigid_1dof | opensim_arm26 | '
             'paper (Table 5) | metabolic reduction GC / AGC: rigid_1dof | opensim_arm26, '
             "the monitor's estimate | opensim_arm26, OpenSim's Umberger probe |",
             '|---|---|---|---|---|---|---|---|']
    for key in sorted(arm26, key=lambda k: ({'least_squares': 0, 'gradient': 1}.get(k[0], 2),
                                            k[1])):
        estimator, payload = key
        r, o = rigid.get(key), arm26[key]
        base = by[('none', '', payload)]['probe_metabolic_energy_j']
        probe = [_cut(by[k]['probe_metabolic_energy_j'], base)
                 for k in (('gc', '', payload), ('agc', estimator, payload))]

        def reductions(row: dict[str, str] | None, what: str) -> str:
            return ('–' if row is None else
                    _pair(float(row[f'{what}_gc_pct']), float(row[f'{what}_agc_pct'])))
        lines.append(
            f'| {payload:g} kg | {estimator} | {reductions(r, "human_torque_reduction")} | '
            f'{reductions(o, "human_torque_reduction")} | '
            f'{float(o["paper_table5_gc_pct"]):g} / {float(o["paper_table5_agc_pct"]):g} % | '
            f'{reductions(r, "metabolic_reduction")} | {reductions(o, "metabolic_reduction")} | '
            f'{_pair(*probe)} |')
    paper = [v for pair in PAPER_TABLE_5.values() for v in pair]

    def span(rows: dict[tuple[str, float], dict[str, str]], column: str) -> str:
        values = [float(r[column]) for r in rows.values()]
        return f'{min(values):.1f}–{max(values):.1f} %'
    top = max(p for _, p in arm26)
    probe_gc = _cut(by[('gc', '', top)]['probe_metabolic_energy_j'],
                    by[('none', '', top)]['probe_metabolic_energy_j'])
    monitor_gc = float(arm26[('least_squares', top)]['metabolic_reduction_gc_pct'])
    lines += ['', f'GC removes {span(arm26, "human_torque_reduction_gc_pct")} of the RMS τ_h on '
              f'arm26, {span(rigid, "human_torque_reduction_gc_pct")} on the rigid plant; the '
              f"paper's Table 5 has {min(paper):g}–{max(paper):g} % (GC and AGC). The paper's "
              f'Fig. 8 levels off at {PAPER_FIG_8_HIGH_PAYLOAD[0]:g} % (GC) and '
              f'{PAPER_FIG_8_HIGH_PAYLOAD[1]:g} % (AGC) metabolic reduction at high payloads; '
              f"at {top:g} kg GC saves {monitor_gc:.1f} % of arm26's energy by the monitor, "
              f"{probe_gc:.1f} % by OpenSim's probe."]
    return '\n'.join(lines)


def arm26_table(trials: list[dict[str, Any]]) -> str:
    """
    Return the OpenSim sweep's trials (docs/results.md): σ̂ against arm26's σ, energy by both.

    σ is arm26's own m_e·l_c + M·(l_e + l_w) about its elbow axis (``true_arm``); the energy
    the metabolic monitor estimates (it sees θ, θ̇ and τ_h) against the energy OpenSim's
    Umberger 2010 probe says the simulated muscles spent.
    """
    lines = ['| payload | controller | RMS τ_h (N·m) | RMS angle error (rad) | σ of arm26 '
             '(kg·m) | σ̂ at 4 s (error) | energy: monitor / OpenSim probe (J) | monitor − '
             'probe | dynamics faults |', '|---|---|---|---|---|---|---|---|---|']
    for s in trials:
        name = {'none': 'unassisted', 'gc': 'GC'}.get(s['controller'], f'AGC {s["estimator"]}')
        sigma = (f'{s["sigma_hat_final"]:.4f} ({100.0 * s["sigma_error_final"]:.2g} %)'
                 if s['controller'] == 'agc' else '')
        monitor, probe = s['metabolic_energy_j'], s['probe_metabolic_energy_j']
        lines.append(
            f'| {s["payload_kg"]:g} kg | {name} | {s["rms_human_torque_nm"]:.3f} | '
            f'{s["rms_tracking_error_rad"]:.2g} | {s["sigma_true"]:.4f} | {sigma} | '
            f'{monitor:.1f} / {probe:.1f} | {100.0 * (monitor / probe - 1.0):+.1f} % | '
            f'{s["dynamics_faults"]} |')
    return '\n'.join(lines)


def passive_table(runs: list[dict[str, Any]], rigid_csv: str,
                  trials: list[dict[str, Any]]) -> str:
    """
    Return the passive-fibre-force ablation (docs/results.md), from passive_ablation.json.

    A row per condition, with and without the passive force side by side; then what the
    numbers say about σ̂, τ_h and the energy, as sentences from the same numbers.
    """
    on = {(r['label'], r['payload_kg']): r for r in runs if r['passive_fibre_force']}
    off = {(r['label'], r['payload_kg']): r for r in runs if not r['passive_fibre_force']}
    lines = ['| payload | controller | RMS τ_h (N·m): with / without passive force | monitor '
             'energy (J) | OpenSim probe energy (J) | σ̂ error at 4 s | passive moment mean / '
             'RMS (N·m) | its fit a + c·sin θ (N·m) |', '|---|---|---|---|---|---|---|---|']
    for key in on:
        a, b = on[key], off[key]
        agc = a['controller'] == 'agc'
        fit = a['passive_moment_fit_nm']
        lines.append(
            f'| {key[1]:g} kg | {key[0]} | {a["rms_human_torque_nm"]:.3f} / '
            f'{b["rms_human_torque_nm"]:.3f} | {a["metabolic_energy_j"]:.1f} / '
            f'{b["metabolic_energy_j"]:.1f} | {a["probe_metabolic_energy_j"]:.1f} / '
            f'{b["probe_metabolic_energy_j"]:.1f} | '
            + (f'{_pct(a["sigma_error_final"])} / {_pct(b["sigma_error_final"])} | ' if agc
               else '| ')
            + f'{a["passive_moment_mean_nm"]:+.2f} / {a["passive_moment_rms_nm"]:.2f} | '
            f'{fit["constant"]:+.2f} {fit["sin_theta"]:+.2f}·sin θ |')
    lines += ['', _passive_text(on, off, rigid_csv, trials)]
    return '\n'.join(lines)


def _passive_text(on: dict[tuple[str, float], dict[str, Any]],
                  off: dict[tuple[str, float], dict[str, Any]], rigid_csv: str,
                  trials: list[dict[str, Any]]) -> str:
    """Return what the ablation and the two sweeps show, as sentences from their numbers."""
    payloads = sorted({k[1] for k in on})
    rigid = {float(r['payload_kg']): float(r['rms_human_torque_gc_nm'])
             for r in csv.DictReader(io.StringIO(rigid_csv))}
    # arm26's inertia about the elbow with each payload (the sweep's trial summaries), the
    # paper's arm's (the rigid plant's, Table 2: no payload inertia).
    arm26 = {s['payload_kg']: s['theta_true'][0] for s in trials if s['controller'] == 'gc'}
    paper = {p: ArmParams(payload_mass=p).theta[0] for p in payloads}
    out = []
    residual = '; '.join(
        f'{p:g} kg: I = {arm26[p]:.4f} against {paper[p]:.4f} kg·m², so '
        f'{arm26[p] / paper[p]:.3g} × the {rigid[p]:.3f} N·m on the rigid plant = '
        f'{arm26[p] / paper[p] * rigid[p]:.3f} N·m expected; '
        f'{off[("GC", p)]["rms_human_torque_nm"]:.3f} N·m measured without passive force, '
        f'{on[("GC", p)]["rms_human_torque_nm"]:.3f} N·m with it' for p in payloads)
    out.append(
        '**What GC leaves on arm26.** GC cancels σ·g·sin θ, so the human is left with the '
        "arm's inertia I·θ̈ on the same lift; arm26's forearm and the payload in its hand have "
        "far more inertia about the elbow than the paper's I_e (Table 2, no payload inertia), "
        f'and the RMS τ_h that GC leaves scales with it — {residual}.')
    agc = [k for k in on if on[k]['controller'] == 'agc']

    def shift(k: tuple[str, float]) -> float:
        return abs(on[k]['sigma_hat_final'] - off[k]['sigma_hat_final']) / on[k]['sigma_true']
    rls = [k for k in agc if on[k]['estimator'] == 'least_squares']
    slow = [k for k in agc if on[k]['estimator'] == 'gradient']
    fits = [on[k]['passive_moment_fit_nm']['sin_theta'] / (on[k]['sigma_true'] * GRAVITY)
            for k in agc]
    errors = ', '.join(f'{k[0]} at {k[1]:g} kg {_pct(on[k]["sigma_error_final"])} with, '
                       f'{_pct(off[k]["sigma_error_final"])} without' for k in agc)
    out.append(
        f'**σ̂ and the passive moment.** The passive moment is not small — its sin θ part is '
        f'{100.0 * min(fits):+.0f} … {100.0 * max(fits):+.0f} % of σ·g·sin θ in the AGC runs '
        f"— yet switching it off moves the RLS estimate's final σ̂ by at most "
        f"{100.0 * max(map(shift, rls)):.2g} % of arm26's σ = m_e·l_c + M·(l_e + l_w); the "
        f"gradient law's, which has not converged in 4 s, by up to "
        f'{100.0 * max(map(shift, slow)):.2g} % (σ̂ error: {errors}). The published τ_h is '
        "the muscles' net moment, passive force included, so the passive moment is not a term "
        'the 1-DOF regression τ_h + τ_a = I·θ̈ + b·θ̇ + σ·g·sin θ misses: it is part of the '
        'measured human torque, and changes what the muscles do rather than what a converged '
        'σ̂ is.')

    def saving(runs: dict[tuple[str, float], dict[str, Any]], p: float, key: str) -> float:
        return _cut(runs[('GC', p)][key], runs[('unassisted', p)][key])
    probe = '; '.join(f'{p:g} kg: {saving(on, p, "probe_metabolic_energy_j"):.1f} % with, '
                      f'{saving(off, p, "probe_metabolic_energy_j"):.1f} % without'
                      for p in payloads)
    monitor = '; '.join(f'{p:g} kg: {saving(on, p, "metabolic_energy_j"):.1f} % with, '
                        f'{saving(off, p, "metabolic_energy_j"):.1f} % without'
                        for p in payloads)
    out.append(
        "**Metabolic cost.** GC's saving by OpenSim's Umberger probe (the energy arm26's "
        f'muscles spent): {probe}. By the metabolic monitor (its own muscle model with rigid '
        f'tendons and its own load sharing, fed θ, θ̇ and τ_h): {monitor}.')
    return '\n\n'.join(out)


TENDON_VARIANTS = ('Thelen 2003, elastic', 'Millard 2012, elastic', 'Millard 2012, rigid')
"""The tendon ablation's three arm26s, in the table's order (``_tendon_variants``)."""


def _tendon_variants(tendons: list[dict[str, Any]], passive: list[dict[str, Any]]) -> list[
        dict[tuple[str, float], dict[str, Any]]]:
    """Return the runs per variant of TENDON_VARIANTS, keyed (label, payload)."""
    thelen = {(r['label'], r['payload_kg']): r for r in passive if r['passive_fibre_force']}
    return [thelen] + [{(r['label'], r['payload_kg']): r for r in tendons
                        if r['rigid_tendons'] == rigid} for rigid in (False, True)]


def _monitor_gap(run: dict[str, Any]) -> float:
    """Return how far the monitor's energy is from the probe's (%; +: the monitor's more)."""
    return 100.0 * (run['metabolic_energy_j'] / run['probe_metabolic_energy_j'] - 1.0)


def tendon_table(tendons: list[dict[str, Any]], passive: list[dict[str, Any]]) -> str:
    """
    Return the tendon ablation (docs/results.md), from tendon_ablation.json.

    Beside each condition's run on arm26 as it is (passive_ablation.json's runs with passive
    force); then what the numbers say, as sentences from the same numbers.
    """
    variants = _tendon_variants(tendons, passive)
    lines = ['| payload | controller | RMS τ_h (N·m) | RMS angle error (rad) | monitor energy (J) '
             '| OpenSim probe energy (J) | monitor − probe | σ̂ error at 4 s | passive moment '
             'RMS (N·m) | dynamics faults |', '|---|---|---|---|---|---|---|---|---|---|']

    def each(key: tuple[str, float], show: Any) -> str:
        return ' / '.join(show(v[key]) for v in variants)
    for key in variants[0]:
        agc = key[0].startswith('AGC')
        lines.append(
            f'| {key[1]:g} kg | {key[0]} | '
            + ' | '.join([
                each(key, lambda r: f'{r["rms_human_torque_nm"]:.3f}'),
                each(key, lambda r: f'{r["rms_tracking_error_rad"]:.2g}'),
                each(key, lambda r: f'{r["metabolic_energy_j"]:.1f}'),
                each(key, lambda r: f'{r["probe_metabolic_energy_j"]:.1f}'),
                each(key, lambda r: f'{_monitor_gap(r):+.1f} %'),
                each(key, lambda r: _pct(r['sigma_error_final'])) if agc else '',
                each(key, lambda r: f'{r["passive_moment_rms_nm"]:.2f}'),
                each(key, lambda r: str(r['dynamics_faults']))]) + ' |')
    lines += ['', f'Each cell: {" / ".join(TENDON_VARIANTS)}.', '',
              _tendon_text(variants)]
    return '\n'.join(lines)


def _tendon_text(variants: list[dict[tuple[str, float], dict[str, Any]]]) -> str:
    """Return what the tendon ablation shows, as sentences from its numbers."""
    payloads = sorted({k[1] for k in variants[0]})
    paper = [gc for gc, _ in PAPER_TABLE_5.values()]

    def cut(runs: dict[tuple[str, float], dict[str, Any]], p: float, key: str,
            who: str = 'GC') -> float:
        return _cut(runs[(who, p)][key], runs[('unassisted', p)][key])

    def three(show: Any) -> str:
        return '; '.join(f'{p:g} kg: ' + ' / '.join(show(v, p) for v in variants)
                         for p in payloads)
    torque = three(lambda v, p: f'{cut(v, p, "rms_human_torque_nm"):.1f} %')
    left = three(lambda v, p: f'{v[("GC", p)]["rms_human_torque_nm"]:.3f}')
    probe = three(lambda v, p: f'{cut(v, p, "probe_metabolic_energy_j"):.1f} %')
    monitor = three(lambda v, p: f'{cut(v, p, "metabolic_energy_j"):.1f} %')
    gaps = '; '.join(
        f'{who} at {p:g} kg: '
        + ' / '.join(f'{_monitor_gap(v[(who, p)]):+.1f} %' for v in variants)
        for p in payloads for who in ('unassisted', 'GC'))
    thelen, elastic, rigid = variants

    def moved(a: dict[tuple[str, float], dict[str, Any]],
              b: dict[tuple[str, float], dict[str, Any]], key: str) -> float:
        return max(abs(cut(a, p, key) - cut(b, p, key)) for p in payloads)
    top = payloads[-1]
    gap_rigid, gap_thelen = _monitor_gap(rigid[('GC', top)]), _monitor_gap(thelen[('GC', top)])
    kept = abs(gap_rigid) > 0.5 * abs(gap_thelen)
    removed = [cut(v, p, 'rms_human_torque_nm') for v in variants for p in payloads]
    reading = (
        "**What it says.** Rigid against elastic tendons moves GC's RMS τ_h reduction by at "
        f'most {moved(rigid, elastic, "rms_human_torque_nm"):.1f} points and its saving by the '
        f'probe by at most {moved(rigid, elastic, "probe_metabolic_energy_j"):.1f} points '
        '(Thelen against elastic Millard curves: '
        f'{moved(thelen, elastic, "rms_human_torque_nm"):.1f} and '
        f'{moved(thelen, elastic, "probe_metabolic_energy_j"):.1f}). With rigid tendons, the '
        f"monitor's own assumption, its energy is still {gap_rigid:+.1f} % off the probe's "
        f"with GC at {top:g} kg ({gap_thelen:+.1f} % on arm26 as it is): the tendons' "
        f'elasticity is {"not" if kept else "most of"} what separates the two. GC removes '
        f'{min(removed):.1f}–{max(removed):.1f} % of the RMS τ_h on the three arm26s, the '
        f"paper's Table 5 {min(paper):g}–{max(paper):g} %.")
    worst = max(r['rms_tracking_error_rad'] for v in variants for r in v.values())
    faults = sum(r['dynamics_faults'] for v in variants for r in v.values())
    order = ' / '.join(TENDON_VARIANTS)
    return '\n\n'.join([
        f'**RMS τ_h.** GC removes ({order}) {torque} of the unassisted RMS τ_h (it leaves '
        f"{left} N·m): rigid against elastic Millard tendons is what the tendons' "
        'elasticity does, Thelen against elastic Millard what the change of muscle curves '
        f"alone does. The paper's Table 5 has {min(paper):g}–{max(paper):g} % for GC.",
        f"**Metabolic cost.** GC's saving by OpenSim's Umberger probe ({order}): {probe}; by "
        f'the metabolic monitor: {monitor}. The monitor (fed θ, θ̇ and τ_h) models rigid '
        f"tendons; its energy against the probe's (monitor − probe, same order): {gaps}.",
        reading,
        f'Every run tracked its reference within {worst:.2g} rad RMS; {faults} dynamics '
        'faults in all.'])


def payload_step_table(summaries: list[dict[str, Any]]) -> str:
    """Return the payload-step table (docs/results.md), from the trials' summaries."""
    lines = ['| controller | payload | σ̂ error 1 s after the step | σ̂ within 5 % after | '
             'human torque in the second after: peak / RMS (N·m) |', '|---|---|---|---|---|']
    for s in summaries:
        step = s['payload_step']
        lines.append(
            f'| {s["controller"]} | {s["payload_kg"]:g} → {step["payload_kg"]:g} kg at '
            f'{step["time_s"]:g} s | {100.0 * step["sigma_error_1s_after"]:.2g} % | '
            f'{step["sigma_settle_time_s"]:.3f} s | {step["peak_human_torque_1s_after_nm"]:.2f} '
            f'/ {step["rms_human_torque_1s_after_nm"]:.2f} |')
    return '\n'.join(lines)


def sensors_table(study: list[dict[str, Any]]) -> str:
    """
    Return the sensor-preset table (docs/results.md), from docs/results/sensors.json.

    Its rows: RMS human torque and metabolic energy of each controller, their reductions against
    unassisted at the same payload and sensors, and AGC's σ̂ error at the end.
    """
    unassisted = {(r['payload_kg'], r['sensors']): r['summary'] for r in study
                  if r['label'] == 'unassisted' and 'summary' in r}
    lines = ['| payload | sensors | controller | RMS τ_h (N·m) | τ_h reduction | metabolic '
             'reduction | σ̂ error at 4 s | safety refusals |',
             '|---|---|---|---|---|---|---|---|']
    for r in study:
        head = f'| {r["payload_kg"]:g} kg | {r["sensors"]} | {r["label"]} |'
        if 'summary' not in r:
            lines.append(f'{head} failed: {r["failed"].split(" (")[0]} | | | | |')
            continue
        s, base = r['summary'], unassisted.get((r['payload_kg'], r['sensors']))
        cut = ('' if base is None or r['label'] == 'unassisted' else
               f'{100.0 * (1.0 - s["rms_human_torque_nm"] / base["rms_human_torque_nm"]):.1f} %')
        energy = ('' if base is None or r['label'] == 'unassisted' else
                  f'{100.0 * (1.0 - s["metabolic_energy_j"] / base["metabolic_energy_j"]):.1f} %')
        sigma = (f'{100.0 * s["sigma_error_final"]:.2g} %' if s['controller'] == 'agc' else '')
        refused = s.get('refused_samples', 0)
        note = (f'arm flung to {s["peak_velocity_rad_s"]:.0f} rad/s: {refused} samples refused'
                if refused else '')
        lines.append(f'{head} {s["rms_human_torque_nm"]:.3f} | {cut} | {energy} | {sigma} | '
                     f'{note} |')
    return '\n'.join(lines)


def mismatch_table(study: list[dict[str, Any]]) -> str:
    """
    Return the GC-mismatch table (docs/results.md), from docs/results/mismatch.json.

    A row per GC parameter error: the reductions against unassisted of GC told the payload and
    not told it; then AGC's, which is told nothing.
    """
    base = next(r['summary'] for r in study if r['label'] == 'unassisted')

    def cut(s: dict[str, Any]) -> str:
        torque = 100.0 * (1.0 - s['rms_human_torque_nm'] / base['rms_human_torque_nm'])
        energy = 100.0 * (1.0 - s['metabolic_energy_j'] / base['metabolic_energy_j'])
        return f'{torque:.1f} % | {energy:.1f} %'
    told = {r['gc_error']: r['summary'] for r in study if r['label'] == 'GC told the payload'}
    untold = {r['gc_error']: r['summary'] for r in study
              if r['label'] == 'GC not told the payload'}
    lines = ['| controller | GC parameter error | τ_h reduction, told the payload | metabolic | '
             'τ_h reduction, not told | metabolic |', '|---|---|---|---|---|---|']
    for error in sorted(told):
        lines.append(f'| GC | {100.0 * error:+.0f} % | {cut(told[error])} | '
                     f'{cut(untold[error])} |')
    for r in study:
        if r['label'].startswith('AGC'):
            lines.append(f'| {r["label"]} | (told nothing) | {cut(r["summary"])} | | |')
    return '\n'.join(lines)


def _pct(value: float | None) -> str:
    return '' if value is None else f'{100.0 * value:.2g} %'


def lifts_table(runs: list[dict[str, Any]]) -> str:
    """Return the 60 s harsh-sensor table (docs/results.md), from docs/results/lifts.json."""
    lines = ['| payload | controller | σ̂ error at 60 s / largest after the first lift | σ̂ on '
             'its bound | own Θ̂ outside the box (box widths) | largest trace P | faults / '
             'covariance resets | arm beyond the monitor (samples, peak θ̇) | RMS τ_h (N·m) |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in runs:
        agc = r['controller'] == 'agc'
        sigma = (f'{_pct(r["sigma_error_final"])} / {_pct(r["sigma_error_max_after_first_lift"])}'
                 if agc else '')
        bound = f'{r["time_at_bound_s"]:.1f} s' if agc else ''
        outside = f'{r["state_outside_box"]:.3g}' if agc else ''
        trace = ('' if not agc or r['covariance_trace_max'] is None
                 else f'{r["covariance_trace_max"]:.3g}')
        counts = (f'{r["faults"]} / {r["resets"] if r["resets"] >= 0 else "–"}' if agc else '')
        flung = (f'{r["implausible_samples"]} ({r["peak_velocity_rad_s"]:.0f} rad/s)'
                 if r['implausible_samples'] else f'0 ({r["peak_velocity_rad_s"]:.1f} rad/s)')
        lines.append(f'| {r["payload_kg"]:g} kg | {r["label"]} | {sigma} | {bound} | {outside} '
                     f'| {trace} | {counts} | {flung} | {r["rms_human_torque_nm"]:.3f} |')
    return '\n'.join(lines)


def performance_section(text: str) -> str:
    """
    Return ``text`` with its performance tables rendered again by bench/perf.py.

    The tables of docs/performance.md: each section is rendered from the raw results it names
    (``<!-- performance:begin sources=A,B -->``).
    """
    sys.path.insert(0, str(ROOT / 'bench'))
    import perf  # bench/perf.py: its own renderer, so the check cannot drift from it

    def render(match: re.Match[str]) -> str:
        sources = match.group(1).split(',')
        raw = perf.pool([json.loads((ROOT / source).read_text()) for source in sources])
        return f'{match.group(0).split("-->")[0]}-->\n{perf.report(raw)}\n<!-- performance:end -->'

    return re.sub(r'<!-- performance:begin sources=(\S+) -->.*?<!-- performance:end -->',
                  render, text, flags=re.S)


def replace_between(text: str, name: str, content: str) -> str:
    begin, end = f'<!-- {name}:begin -->', f'<!-- {name}:end -->'
    return re.sub(f'{re.escape(begin)}.*?{re.escape(end)}',
                  lambda _: f'{begin}\n{content}\n{end}', text, flags=re.S)


def nodes_table() -> str:
    """Return README's table of the node executables, from ``params.registry.NODES``."""
    return '\n'.join(['| executable | does |', '|---|---|',
                      *(f'| `{n.name}` | {n.description} |' for n in NODES)])


def expected() -> dict[Path, str]:
    files: dict[Path, str] = {}
    for node, table in TABLES.items():
        header = (f'# Default parameters of {node}, generated by tools/generate_docs.py from\n'
                  f'# exosuit_control/params/{node}.py. Use: ros2 run exosuit_control {node} '
                  f'--ros-args --params-file <this file>\n')
        derived = [p.name for p in table if p.default_from is not None]
        if derived:  # a value here would override the value they derive from
            header += (f'# Left out, as their default derives from another parameter: '
                       f'{", ".join(derived)}.\n')
        files[ROOT / 'config' / f'{node}.yaml'] = header + parameter_yaml(
            node, {p.name: p.default for p in table if p.default_from is None})
    files[ROOT / 'exosuit_control' / 'params' / 'typed.py'] = typed_module(
        [(n.typed_class, n.name, n.table) for n in NODES if n.table])
    docs = ROOT / 'docs'
    tables = '\n\n'.join(markdown_table(node, table) for node, table in TABLES.items())
    parameters = docs / 'parameters.md'
    files[parameters] = re.sub(f'{re.escape(BEGIN)}.*?{re.escape(END)}',
                               lambda _: f'{BEGIN}\n{tables}\n{END}', parameters.read_text(),
                               flags=re.S)
    safety = docs / 'safety.md'
    files[safety] = replace_between(safety.read_text(), 'faults',
                                    fault_table(json.loads(CATALOGUE.read_text())))
    results = docs / 'results.md'
    text = replace_between(results.read_text(), 'results',
                           results_table((RESULTS / 'sweep.csv').read_text()))
    text = replace_between(text, 'payload-step', payload_step_table(
        json.loads((RESULTS / 'payload_step.json').read_text())))
    text = replace_between(text, 'sensors', sensors_table(
        json.loads((RESULTS / 'sensors.json').read_text())))
    text = replace_between(text, 'mismatch', mismatch_table(
        json.loads((RESULTS / 'mismatch.json').read_text())))
    text = replace_between(text, 'lifts', lifts_table(
        json.loads((RESULTS / 'lifts.json').read_text())))
    trials = json.loads((RESULTS / 'sweep_opensim_trials.json').read_text())
    opensim_csv = (RESULTS / 'sweep_opensim.csv').read_text()
    text = replace_between(text, 'backends', backends_table(
        (RESULTS / 'sweep.csv').read_text(), opensim_csv, trials))
    text = replace_between(text, 'results-opensim', results_table(opensim_csv))
    text = replace_between(text, 'arm26-trials', arm26_table(trials))
    passive = json.loads((RESULTS / 'passive_ablation.json').read_text())
    text = replace_between(text, 'passive', passive_table(
        passive, (RESULTS / 'sweep.csv').read_text(), trials))
    files[results] = replace_between(text, 'tendons', tendon_table(
        json.loads((RESULTS / 'tendon_ablation.json').read_text()), passive))
    performance = docs / 'performance.md'
    files[performance] = replace_between(
        performance_section(performance.read_text()), 'sweep-times',
        sweep_times_table(json.loads((RESULTS / 'sweep_times.json').read_text())))
    files[performance] = replace_between(files[performance], 'trial-phases', trial_phases_table(
        json.loads((RESULTS / 'trial_overhead.json').read_text())))
    readme = ROOT / 'README.md'
    files[readme] = replace_between(replace_between(
        readme_examples(readme.read_text(),
                        json.loads((RESULTS / 'readme_example.json').read_text())),
        'nodes', nodes_table()), 'sweep-times',
        sweep_times(json.loads((RESULTS / 'sweep_times.json').read_text())))
    return files


def median_runs(found: dict[str, Any]) -> dict[str, tuple[dict[str, Any], list[float]]]:
    """Return each command's median run of bench/sweep_times.py's (by wall time), all walls."""
    by_command: dict[str, list[dict[str, Any]]] = {}
    for run in found['runs']:
        by_command.setdefault(run['command'], []).append(run)
    return {command: (sorted(runs, key=lambda r: r['wall_s'])[(len(runs) - 1) // 2],
                      sorted(r['wall_s'] for r in runs))
            for command, runs in by_command.items()}


def sweep_times_table(found: dict[str, Any]) -> str:
    """Return docs/performance.md's table of the sweep's times, from bench/sweep_times.py."""
    lines = ['| command | runs: wall, median [min–max] | the median run: trials | stepping '
             '| overhead a trial: mean (first; the others) | load before |',
             '|---|---|---|---|---|---|']
    for command, (run, walls) in median_runs(found).items():
        overhead = run['overhead_s']
        lines.append(
            f"| `{command}` | {len(walls)}: {run['wall_s']:.1f} s "
            f'[{walls[0]:.1f}–{walls[-1]:.1f}] '
            f"| {run['trials_s']:.1f} s | {run['stepping_s']:.1f} s "
            f'| {statistics.fmean(overhead):.2f} s ({overhead[0]:.2f}; '
            f'{min(overhead[1:]):.2f}–{max(overhead[1:]):.2f}) | {run["load_before"]} |')
    return '\n'.join(lines + ['', f"Measured {found['date']} with `bench/sweep_times.py`; the "
                              'load average (1, 5, 15 min) after the last run: '
                              f"{found.get('load_after', '?')}."])


def trial_phases_table(found: dict[str, Any]) -> str:
    """Return docs/performance.md's phase table, from bench/trial_overhead.py's JSON."""
    modes = found['runs']
    # In a trial's order (the first has no 'recorder told'); 'finished' is the stepping.
    fullest = max((t['phases'] for trials in modes.values() for t in trials), key=len)
    phases = list(dict.fromkeys(
        [*fullest, *(p for trials in modes.values() for t in trials for p in t['phases'])]))
    phases.remove('finished')

    def cells(values: list[float], first: float | None) -> str:
        spread = (f' [{min(values):.2f}–{max(values):.2f}]'
                  if max(values) - min(values) >= 0.005 else '')
        return (f'{statistics.fmean(values):.2f}{spread} | '
                + ('—' if first is None else f'{first:.2f}'))
    header = ' | '.join(f'{mode} | first' for mode in modes)
    lines = [f'| phase | {header} |', '|---|' + '---|---|' * len(modes)]
    for phase in phases:
        row = [cells([t['phases'][phase] for t in trials if phase in t['phases']],
                     trials[0]['phases'].get(phase)) if any(phase in t['phases'] for t in trials)
               else '— | —' for trials in modes.values()]
        lines.append(f'| {phase} | ' + ' | '.join(row) + ' |')
    lines.append("| **overhead** (wall − steps / the plant's steps/s) | " + ' | '.join(
        cells([t['overhead'] for t in trials], trials[0]['overhead'])
        for trials in modes.values()) + ' |')
    per_trial = '; '.join(
        mode + ' ' + ', '.join(f"{t['overhead']:.2f}" for t in trials) + ' s'
        for mode, trials in modes.items())
    return '\n'.join(lines + ['', f'Per trial: {per_trial}. Load average before: '
                              f"{found.get('load_before', '?')}."])


def sweep_times(found: dict[str, Any]) -> str:
    """Return README's sentence on the sweep's time, from bench/sweep_times.py's JSON."""
    (separate, separate_walls), (in_process, in_process_walls) = median_runs(found).values()

    def trial(figures: dict[str, Any]) -> str:
        overhead = figures['overhead_s']
        return (f'{statistics.fmean(overhead):.1f} s a trial beside its stepping: '
                f'{overhead[0]:.1f} s for the first, which starts the warm graph, then '
                f'{min(overhead[1:]):.1f}–{max(overhead[1:]):.1f} s')

    def runs(walls: list[float]) -> str:
        return (f'the median of {len(walls)} runs, {walls[0]:.0f}–{walls[-1]:.0f} s; '
                if len(walls) > 1 else '')
    return (f"{separate['wall_s']:.0f} s on this two-core machine after the set-up "
            f"({runs(separate_walls)}{separate['trials_s']:.0f} s for the "
            f"{separate['trials']} trials, of which {separate['stepping_s']:.0f} s stepping; "
            f'{trial(separate)}, the node processes started once for the sweep and kept warm; '
            "`--in-process`, every node in the sweep's own process: "
            f"{in_process['wall_s']:.0f} s ({runs(in_process_walls)}"
            f"{in_process['trials_s']:.0f} s for the trials of which "
            f"{in_process['stepping_s']:.0f} s stepping; {trial(in_process)}); at load "
            f"{separate['load_before'].split()[0]} and {in_process['load_before'].split()[0]} "
            f"before the median runs, on {found['date']}, `bench/sweep_times.py`; this shared "
            "machine's speed drifts by more than half within minutes: "
            '[docs/performance.md](docs/performance.md)).')


def readme_examples(text: str, example: dict[str, Any]) -> str:
    """Return the README with its example output rendered from ``readme_example.json``."""
    config = TrialConfig.from_json(example['config'])
    summary = TrialSummary.from_json(example['summary'])
    progress = format_progress(example['sweep_index'], example['sweep_trials'], config)
    swept = format_swept(summary, BagInfo(**example['bag']), example['seconds'])
    sweep = '\n'.join(['```', progress, swept, '```'])
    command = f'$ ./scripts/trial --controller {config.controller} --payload {config.payload_kg:g}'
    trial = '\n'.join(['```', command, format_trial(summary), '```'])
    return replace_between(replace_between(text, 'example-sweep', sweep), 'example-trial', trial)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--check', action='store_true')
    parser.add_argument('--faults', type=Path, metavar='JSON',
                        help="take over a full test run's fault catalogue counts")
    args = parser.parse_args()
    if args.faults is not None:
        CATALOGUE.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(args.faults, CATALOGUE)
    stale = []
    for path, content in expected().items():
        if not path.exists() or path.read_text() != content:
            stale.append(path)
            if not args.check:
                path.write_text(content)
    if args.check and stale:
        print('out of date (run python tools/generate_docs.py):',
              ', '.join(str(p.relative_to(ROOT)) for p in stale))
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
