#!/usr/bin/env python3
# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Run the trials behind the documented results and keep what they measured in docs/results/.

    .venv/bin/python tools/run_results.py            # ~8 min on two cores
    .venv/bin/python tools/run_results.py --only sensors
    .venv/bin/python tools/generate_docs.py          # the tables, from these files

* ``docs/results/sweep.csv``: the paper's sweep (unassisted, GC and AGC with both estimators at
  0, 3, 5 and 10 kg; 4 s, 1 kHz, lockstep), ``exosuit-sweep``'s own summary table;
* ``docs/figures/``: the sweep's Fig. 7 and Fig. 8;
* ``docs/results/sweep_opensim.csv``: the same sweep on the OpenSim arm26 plant
  (``plant_model='opensim_arm26'``), with ``sweep_opensim_trials.json`` (each trial's summary:
  σ̂ against arm26's σ, the monitor's and OpenSim's probe energy) and
  ``docs/figures/opensim_fig7_*.png``, ``opensim_fig8_*.png`` (~6 min);
* ``docs/figures/fig8_backends.png`` (``--only backends``, also after sweep-opensim): Table 5
  and Fig. 8 on both back ends beside the paper's, from those files;
* ``docs/results/passive_ablation.json``: arm26 with and without its muscles' passive fibre
  force, unassisted, GC and AGC at 0 and 10 kg (the offline loop; needs sweep_opensim first);
* ``docs/results/tendon_ablation.json``: arm26's muscles as Millard 2012 muscles with elastic
  and with rigid tendons, the same runs as the passive ablation (needs it first);
* ``docs/results/payload_step.json``: GC and AGC trials that pick up 7 kg and put 10 kg down
  mid-trial (``exosuit-trial --payload-step``), their summaries;
* ``docs/results/sensors.json``: the suit's measured signals (``--sensors``) and a GC told the
  wrong arm (``--gc-error 0.2 --gc-payload 0``) against AGC with each estimator, at 3 and 10 kg:
  each trial's summary, or why it could not be summarised; with ``docs/figures/sensors_*.png``
  (the reductions, σ̂ error against time, the excitation);
* ``docs/results/mismatch.json``: GC told forearm parameters off by −30 … +30 % (told the payload
  and not told it) against AGC with each estimator (told nothing), at 5 kg on ``realistic``
  sensors; with ``docs/figures/mismatch_reduction.png``;
* ``docs/results/lifts.json``: 60 s of repeated lifts (``--reference lifts``) on ``harsh``
  sensors, GC and AGC with every estimator at 3 and 10 kg: σ̂ error at the end and its largest
  after the first lift, time on the projection bound, the estimator's own state outside the
  box (wind-up), the covariance's largest trace, faults, resets; and
  ``docs/figures/lifts_sigma_error.png``;
* ``docs/results/readme_example.json``: the README's example output (the default sweep's AGC
  trial at 3 kg, through the node processes, recorded), from which it is rendered.

Every trial runs in this process (``--in-process``: the same figures as through the node
processes, to the last bit), its bags in a temporary directory. The series behind the sensor
figures and the 60 s runs come from the offline loop (``trials.estimation``: the graph's trial
bit for bit, test_graph.py), which also shows the estimator's inner state; each sensor figure's
final σ̂ is checked here against the graph trial of the table. The tables in docs/ are
rendered from these files by ``tools/generate_docs.py``, and a test checks they agree.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
import csv
from dataclasses import asdict
import json
import math
from pathlib import Path
import shutil
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from exosuit_control.control.controllers import MODES  # noqa: E402
from exosuit_control.control.estimators import EstimatorParams  # noqa: E402
from exosuit_control.harness.offline import LoopConfig, run_loop  # noqa: E402
from exosuit_control.trials.config import TrialConfig, TrialError  # noqa: E402
from exosuit_control.trials.estimation import EstimationRun, run_estimation  # noqa: E402
from exosuit_control.trials.live import record_trial, run_trial  # noqa: E402
from exosuit_control.trials.metrics import relative_error, rms  # noqa: E402
from exosuit_control.trials.paper import PAPER_FIG_8_HIGH_PAYLOAD, PAPER_TABLE_5  # noqa: E402
from exosuit_control.trials.plots import (  # noqa: E402
    excitation_figure,
    mismatch_figure,
    sensor_reduction_figure,
    sigma_error_figure,
)
from exosuit_control.trials.results import trial_name, TrialData, write_results  # noqa: E402
from exosuit_control.trials.summary import summarise  # noqa: E402
from exosuit_control.trials.sweep import conditions, DEFAULT_PAYLOADS, run_sweep  # noqa: E402
from exosuit_sim.arm import ArmParams  # noqa: E402
from exosuit_sim.energy import ENERGY_NAMES, EnergyAccumulator, make_energy_model  # noqa: E402
from exosuit_sim.human import HumanParams  # noqa: E402
from exosuit_sim.opensim_arm26 import Arm26Options, OpenSimArm26  # noqa: E402
from exosuit_sim.plant import PlantModel  # noqa: E402
from exosuit_sim.plant_backend import true_arm  # noqa: E402

RESULTS = ROOT / 'docs' / 'results'
FIGURES = ROOT / 'docs' / 'figures'
SENSOR_STUDY = [  # (label, TrialConfig fields)
    ('unassisted', {'controller': 'none'}),
    ('GC', {'controller': 'gc'}),
    ('GC told wrong', {'controller': 'gc', 'gc_error': 0.2, 'gc_payload': 0.0}),
    ('AGC filtered', {'controller': 'agc', 'estimator': 'filtered'}),
    ('AGC least_squares', {'controller': 'agc', 'estimator': 'least_squares'}),
    ('AGC gradient', {'controller': 'agc', 'estimator': 'gradient'}),
]
ESTIMATORS = ('filtered', 'least_squares', 'gradient')
PAPER_PAYLOADS, PAPER_ESTIMATORS = (0.0, 3.0, 5.0, 10.0), ('least_squares', 'gradient')
LIFTS = [  # (label, controller, estimator, estimator settings; None: as a trial sets them)
    ('GC', 'gc', 'least_squares', None),
    ('AGC filtered', 'agc', 'filtered', None),
    ('AGC least_squares', 'agc', 'least_squares', None),
    ('AGC least_squares, reset at once', 'agc', 'least_squares',
     EstimatorParams(reset_time=0.0)),
    ('AGC gradient', 'agc', 'gradient', None),
]
MISMATCH_PAYLOAD, MISMATCH_SENSORS = 5.0, 'realistic'
MISMATCH_ERRORS = (-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3)
MISMATCH_STUDY = [  # (label, TrialConfig fields; gc_error added for the GC rows)
    ('unassisted', {'controller': 'none'}),
    ('GC told the payload', {'controller': 'gc'}),
    ('GC not told the payload', {'controller': 'gc', 'gc_payload': 0.0}),
    ('AGC filtered', {'controller': 'agc', 'estimator': 'filtered'}),
    ('AGC least_squares', {'controller': 'agc', 'estimator': 'least_squares'}),
    ('AGC gradient', {'controller': 'agc', 'estimator': 'gradient'}),
]
PAYLOAD_STEPS = [('gc', 3.0, (1.5, 10.0)), ('gc', 10.0, (1.5, 0.0)),
                 ('agc', 3.0, (1.5, 10.0)), ('agc', 10.0, (1.5, 0.0))]


def sweep() -> None:
    """Run the paper's sweep, writing docs/results/sweep.csv and its two figures."""
    _paper_sweep(TrialConfig(deployment='in-process'), 'sweep.csv', '')


def sweep_opensim() -> None:
    """
    Run the paper's sweep on the OpenSim arm26 plant: docs/results/sweep_opensim.csv, figures.

    Also ``sweep_opensim_trials.json``: each trial's summary (σ̂ against arm26's own σ, the
    monitor's metabolic energy and OpenSim's Umberger probe's), which the sweep's table omits.
    """
    trials = _paper_sweep(TrialConfig(deployment='in-process', plant_model='opensim_arm26'),
                          'sweep_opensim.csv', 'opensim_')
    (RESULTS / 'sweep_opensim_trials.json').write_text(json.dumps(
        [summarise(t.config, t.recording).to_json() for t in trials], indent=1) + '\n')
    backends_figure()


def _paper_sweep(base: TrialConfig, table: str, prefix: str) -> list[TrialData]:
    """Run the paper's sweep on ``base``; its summary.csv as ``table``, figures ``prefix``-ed."""
    with tempfile.TemporaryDirectory(prefix='exosuit-results-') as tmp:
        out = Path(tmp) / 'sweep'
        configs = conditions(PAPER_PAYLOADS, ('none', 'gc', 'agc'), PAPER_ESTIMATORS, base)
        trials = run_sweep(configs, out)
        write_results(out, trials)
        shutil.copyfile(out / 'summary.csv', RESULTS / table)
        for figure in ('fig7_parameter_error.png', 'fig8_metabolic_reduction.png'):
            shutil.copyfile(out / figure, FIGURES / (prefix + figure))
    return trials


def backends_figure() -> None:
    """
    docs/figures/fig8_backends.png: Table 5 and Fig. 8 on both plant back ends, and the paper's.

    Drawn from docs/results/sweep.csv, sweep_opensim.csv and sweep_opensim_trials.json (no trial
    runs): RMS τ_h reduction, and metabolic reduction by the monitor on both plants and by
    OpenSim's Umberger probe on arm26, for GC and AGC with each estimator of the sweep.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    def table(name: str) -> dict[tuple[str, float], dict[str, str]]:
        with (RESULTS / name).open() as f:
            return {(r['estimator'], float(r['payload_kg'])): r for r in csv.DictReader(f)}
    rigid, arm26 = table('sweep.csv'), table('sweep_opensim.csv')
    trials = {(t['controller'], t['estimator'] if t['controller'] == 'agc' else '',
               t['payload_kg']): t
              for t in json.loads((RESULTS / 'sweep_opensim_trials.json').read_text())}
    fig, (torque, energy) = plt.subplots(1, 2, figsize=(13, 5))
    payloads = sorted({p for _, p in arm26})
    for estimator, dash in zip(PAPER_ESTIMATORS, ('-', '--')):
        for controller, colour in (('gc', 'tab:blue'), ('agc', 'tab:red')):
            if controller == 'gc' and estimator != PAPER_ESTIMATORS[0]:
                continue
            name = 'GC' if controller == 'gc' else f'AGC ({estimator.replace("_", " ")})'
            for rows, marker, plant in ((rigid, 's', 'rigid_1dof'), (arm26, 'o', 'arm26')):
                style = {'color': colour, 'marker': marker, 'linestyle': dash,
                         'fillstyle': 'none'}
                torque.plot(payloads, [float(rows[(estimator, p)][
                    f'human_torque_reduction_{controller}_pct']) for p in payloads],
                    label=f'{name}, {plant}', **style)
                energy.plot(payloads, [float(rows[(estimator, p)][
                    f'metabolic_reduction_{controller}_pct']) for p in payloads],
                    label=f'{name}, {plant}, monitor', **style)
            key = estimator if controller == 'agc' else ''
            energy.plot(payloads, [100.0 * (1.0 - trials[(controller, key, p)][
                'probe_metabolic_energy_j'] / trials[('none', '', p)][
                'probe_metabolic_energy_j']) for p in payloads],
                label=f"{name}, arm26, OpenSim's probe", color=colour, marker='^',
                linestyle=dash if dash != '-' else '-.', fillstyle='full')
    for k, (controller, colour) in enumerate((('gc', 'tab:blue'), ('agc', 'tab:red'))):
        torque.plot(list(PAPER_TABLE_5), [v[k] for v in PAPER_TABLE_5.values()], color=colour,
                    marker='*', markersize=11, linestyle=':',
                    label=f'paper, Table 5, {controller.upper()}')
        energy.axhline(PAPER_FIG_8_HIGH_PAYLOAD[k], color=colour, linestyle=':', linewidth=1.0,
                       label=f'paper, Fig. 8, {controller.upper()} at high payloads '
                             f'({PAPER_FIG_8_HIGH_PAYLOAD[k]:g} %)')
    for ax, what in ((torque, 'RMS human torque'), (energy, 'metabolic energy')):
        ax.set_xlabel('payload (kg)')
        ax.set_ylabel(f'{what} reduction vs unassisted (%)')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    torque.set_title('Table 5: RMS τ_h reduction, both plants and the paper')
    energy.set_title('Fig. 8: metabolic reduction, both plants and the paper')
    fig.tight_layout()
    fig.savefig(FIGURES / 'fig8_backends.png', dpi=100, metadata={'Software': None})
    plt.close(fig)


PASSIVE_STUDY = [  # (label, controller, estimator) at each of PASSIVE_PAYLOADS
    ('unassisted', 'none', 'least_squares'), ('GC', 'gc', 'least_squares'),
    ('AGC least_squares', 'agc', 'least_squares'), ('AGC gradient', 'agc', 'gradient')]
PASSIVE_PAYLOADS = (0.0, 10.0)


def passive_ablation() -> None:
    """
    docs/results/passive_ablation.json: arm26 with and without its muscles' passive fibre force.

    The offline loop (the graph's lockstep trial bit for bit) on ``opensim_arm26`` built with
    ``Arm26Options(passive_fibre_force=...)``, which a trial's parameters do not reach. Each
    run's figures are a trial summary's: RMS τ_h over samples 1…K, the metabolic monitor's
    energy (its default model, fed the true θ, θ̇, τ_h of every sample), OpenSim's Umberger
    probe energy, σ̂ at the end against arm26's σ; and the passive moment's mean and RMS and
    its least-squares fit a + c·sin θ over the trial. The runs with passive force are
    checked against the OpenSim sweep's graph trials (sweep_opensim_trials.json): their
    figures (``SAME_AS_THE_GRAPH``) must be the same to the last bit.
    """
    graph = {(t['controller'], t['estimator'] if t['controller'] == 'agc' else '',
              t['payload_kg']): t
             for t in json.loads((RESULTS / 'sweep_opensim_trials.json').read_text())}
    runs = []
    for options, run in _ablation('passive ablation', [
            (f'passive fibre force {"on" if on else "off"}', Arm26Options(passive_fibre_force=on))
            for on in (True, False)]):
        if options.passive_fibre_force:
            _check_against_the_sweep(run, graph[(run['controller'], run['estimator'],
                                                 run['payload_kg'])])
        runs.append(run)
    (RESULTS / 'passive_ablation.json').write_text(json.dumps(runs, indent=1) + '\n')


def _ablation(what: str, variants: list[tuple[str, Arm26Options]]) -> Iterator[
        tuple[Arm26Options, dict[str, object]]]:
    """Yield each variant's labelled runs (``_arm26_run``) of PASSIVE_STUDY at PASSIVE_PAYLOADS."""
    for name, options in variants:
        for payload in PASSIVE_PAYLOADS:
            for label, controller, estimator in PASSIVE_STUDY:
                print(f'{what}: {label} at {payload:g} kg, {name}', flush=True)
                run = _arm26_run(controller, estimator, payload, options)
                run['label'] = label
                yield options, run


def tendon_ablation() -> None:
    """
    docs/results/tendon_ablation.json: arm26's muscles with elastic and with rigid tendons.

    OpenSim 4.6's Thelen2003Muscle cannot ignore tendon compliance (``initSystem`` refuses it),
    so each muscle becomes a Millard 2012 equilibrium muscle (``Arm26Options(muscle_model=
    'millard2012')``, which can), once with elastic tendons and once with rigid ones
    (``rigid_tendons``): rigid against elastic is the tendons' part, elastic Millard against
    arm26's Thelen muscles (passive_ablation.json's runs with passive force, the sweep's graph
    trials) what the change of muscle model alone does. The same conditions and figures as
    ``passive_ablation`` (its offline loop); needs passive first.
    """
    runs = []
    for options, run in _ablation('tendon ablation', [
            (f'Millard 2012 muscles, {"rigid" if rigid else "elastic"} tendons',
             Arm26Options(muscle_model='millard2012', rigid_tendons=rigid))
            for rigid in (False, True)]):
        run.update(muscle_model=options.muscle_model, rigid_tendons=options.rigid_tendons)
        runs.append(run)
    (RESULTS / 'tendon_ablation.json').write_text(json.dumps(runs, indent=1) + '\n')


def _arm26_run(controller: str, estimator: str, payload: float,
               options: Arm26Options) -> dict[str, object]:
    """One offline 4 s flex trial on arm26 built with ``options`` (ideal sensors), its figures."""
    trial = TrialConfig(controller=controller, payload_kg=payload, estimator=estimator,
                        plant_model='opensim_arm26')
    config = LoopConfig(controller=controller, arm=ArmParams(payload_mass=payload),
                        human=HumanParams(gravity_feedforward=trial.human_gravity),
                        estimator=estimator, estimator_params=EstimatorParams(reset_time=0.0),
                        plant_model=trial.plant_model)
    backend = OpenSimArm26(PlantModel(config.arm, config.cable, config.human, config.reference,
                                      config.payload_step, config.joint_limit),
                           options)
    moments: list[float] = []
    record = run_loop(config, lambda k, ctrl: moments.append(backend.passive_moment()),
                      backend=backend)
    dt_ns = round(1e9 / config.rate_hz)
    energy = EnergyAccumulator(make_energy_model('umberger2010'))
    for k, sample in enumerate(record.samples):
        energy.add(k * dt_ns, sample.angle, sample.velocity, sample.human_torque)
    sigma = true_arm('opensim_arm26', config.arm).sigma
    sines = [math.sin(sample.angle) for sample in record.samples]
    fit = _line_fit(sines, moments)
    return {
        'controller': controller, 'estimator': estimator if controller == 'agc' else '',
        'payload_kg': payload, 'passive_fibre_force': options.passive_fibre_force,
        'rms_human_torque_nm': rms([s.human_torque for s in record.samples[1:]]),
        'rms_tracking_error_rad': rms([s.angle - s.reference.angle for s in record.samples]),
        'metabolic_energy_j': dict(zip(ENERGY_NAMES, energy.energy))['total'],
        'probe_metabolic_energy_j': math.fsum(  # each sample's power over the step before it
            t.metabolic_power * dt_ns * 1e-9 for t in record.ground_truth[1:]),
        'sigma_true': sigma, 'sigma_hat_final': record.estimates[-1][2],
        'sigma_error_final': relative_error(record.estimates[-1][2], sigma),
        'passive_moment_mean_nm': math.fsum(moments) / len(moments),
        'passive_moment_rms_nm': rms(moments),
        'passive_moment_fit_nm': {'constant': fit[0], 'sin_theta': fit[1]},
        'dynamics_faults': record.dynamics_faults}


def _line_fit(x: list[float], y: list[float]) -> tuple[float, float]:
    """Least-squares (a, c) of y ≈ a + c·x."""
    n, mx, my = len(x), math.fsum(x) / len(x), math.fsum(y) / len(y)
    sxx = math.fsum((u - mx) ** 2 for u in x)
    sxy = math.fsum((u - mx) * (v - my) for u, v in zip(x, y))
    c = sxy / sxx if n > 1 and sxx > 0.0 else 0.0
    return my - c * mx, c


def _check_against_the_sweep(run: dict[str, object], trial: dict[str, object]) -> None:
    """Exit unless the offline run gives the sweep's graph trial's figures, to the last bit."""
    for key in SAME_AS_THE_GRAPH:
        if run[key] != trial[key]:
            raise SystemExit(f"{run['label']} at {run['payload_kg']:g} kg: the offline loop "
                             f'gives {key} {run[key]!r}, the graph {trial[key]!r}')
    print("      = the graph's trial", flush=True)


SAME_AS_THE_GRAPH = ('rms_human_torque_nm', 'rms_tracking_error_rad', 'metabolic_energy_j',
                     'probe_metabolic_energy_j', 'sigma_hat_final', 'dynamics_faults')


def payload_steps() -> None:
    """docs/results/payload_step.json."""
    steps = []
    for controller, payload, step in PAYLOAD_STEPS:
        print(f'payload step: {controller} {payload:g} -> {step[1]:g} kg at {step[0]:g} s',
              flush=True)
        summary = run_trial(TrialConfig(controller=controller, payload_kg=payload,
                                        payload_step=step, deployment='in-process'))
        steps.append(summary.to_json())
    (RESULTS / 'payload_step.json').write_text(json.dumps(steps, indent=1) + '\n')


def sensor_study() -> None:
    """docs/results/sensors.json."""
    study = []
    for payload in (3.0, 10.0):
        for sensors in ('ideal', 'realistic', 'harsh'):
            for label, fields in SENSOR_STUDY:
                print(f'sensors: {label} at {payload:g} kg, {sensors}', flush=True)
                row: dict[str, object] = {'label': label, 'payload_kg': payload,
                                          'sensors': sensors}
                try:
                    row['summary'] = run_trial(TrialConfig(
                        payload_kg=payload, sensors=sensors, deployment='in-process',
                        **fields)).to_json()  # type: ignore[arg-type]
                except TrialError as exc:  # e.g. the arm flung beyond what the monitor reads
                    row['failed'] = str(exc)
                study.append(row)
    (RESULTS / 'sensors.json').write_text(json.dumps(study, indent=1) + '\n')
    runs = []
    for payload in (3.0, 10.0):
        for sensors in ('ideal', 'realistic', 'harsh'):
            for estimator in ESTIMATORS:
                run = run_estimation(f'AGC {estimator}', 'agc', estimator, payload, sensors)
                _check_against_the_graph(run, study)
                runs.append(run)
    sensor_reduction_figure(study, FIGURES / 'sensors_reduction.png')
    sigma_error_figure(runs, FIGURES / 'sensors_sigma_error.png',
                       'AGC σ̂ error on measured signals (4 s flex, seed 0)')
    excitation_figure(runs, FIGURES / 'sensors_excitation.png',
                      EstimatorParams.excitation_threshold)


def _check_against_the_graph(run: EstimationRun, study: list[dict[str, object]]) -> None:
    """
    Check that the figure's run is the table's trial.

    The two must give the same final σ̂ error, to the last bit; exit if they do not, or if the
    table holds no such trial.
    """
    for row in study:
        summary = row.get('summary')
        if (row['label'] == run.label and row['payload_kg'] == run.payload_kg
                and row['sensors'] == run.sensors and isinstance(summary, dict)):
            if summary['sigma_error_final'] != run.sigma_error_final:
                raise SystemExit(f'{run.label} at {run.payload_kg:g} kg, {run.sensors}: the '
                                 f'offline loop gives σ̂ error {run.sigma_error_final!r}, the '
                                 f"graph {summary['sigma_error_final']!r}")
            return
    raise SystemExit(f'{run.label} at {run.payload_kg:g} kg, {run.sensors}: no graph trial')


def mismatch() -> None:
    """docs/results/mismatch.json and docs/figures/mismatch_reduction.png."""
    study = []
    for label, fields in MISMATCH_STUDY:
        gc = label.startswith('GC')
        for error in (MISMATCH_ERRORS if gc else (0.0,)):
            print(f'mismatch: {label}, GC error {error:+.0%}', flush=True)
            summary = run_trial(TrialConfig(
                payload_kg=MISMATCH_PAYLOAD, sensors=MISMATCH_SENSORS, deployment='in-process',
                gc_error=error, **fields))  # type: ignore[arg-type]
            study.append({'label': label, 'gc_error': error, 'payload_kg': MISMATCH_PAYLOAD,
                          'sensors': MISMATCH_SENSORS, 'summary': summary.to_json()})
    (RESULTS / 'mismatch.json').write_text(json.dumps(study, indent=1) + '\n')
    mismatch_figure(study, FIGURES / 'mismatch_reduction.png')


def lifts() -> None:
    """docs/results/lifts.json and docs/figures/lifts_sigma_error.png."""
    runs = []
    for payload in (3.0, 10.0):
        for label, controller, estimator, params in LIFTS:
            print(f'lifts: {label} at {payload:g} kg, harsh, 60 s', flush=True)
            runs.append(run_estimation(label, controller, estimator, payload, 'harsh',
                                       duration_s=60.0, reference='lifts', params=params,
                                       every=50))
    (RESULTS / 'lifts.json').write_text(
        json.dumps([r.to_json() for r in runs], indent=1) + '\n')
    sigma_error_figure(runs, FIGURES / 'lifts_sigma_error.png',
                       'AGC σ̂ error over 60 s of repeated lifts, harsh sensors (seed 0)')


README_EXAMPLE = TrialConfig(controller='agc', payload_kg=3.0)
"""The trial whose output the README shows: the default sweep's AGC at 3 kg, as the sweep runs it
(the four node processes, recorded)."""


def readme_example() -> None:
    """docs/results/readme_example.json: what the README's example output is rendered from."""
    configs = conditions(DEFAULT_PAYLOADS, MODES, ('least_squares',), TrialConfig())
    index = configs.index(README_EXAMPLE)
    print(f'readme example: {README_EXAMPLE.controller} at {README_EXAMPLE.payload_kg:g} kg, '
          'separate processes, recorded', flush=True)
    with tempfile.TemporaryDirectory(prefix='exosuit-results-') as tmp:
        began = time.perf_counter()
        result = record_trial(README_EXAMPLE, Path(tmp) / 'bag')
        seconds = time.perf_counter() - began
    assert result.bag is not None
    doc = {'sweep_index': index + 1, 'sweep_trials': len(configs),
           'config': README_EXAMPLE.to_json(), 'summary': result.summary.to_json(),
           'bag': {**asdict(result.bag), 'path': 'runs/sweep/bags/' + trial_name(README_EXAMPLE)},
           'seconds': round(seconds, 1)}
    (RESULTS / 'readme_example.json').write_text(json.dumps(doc, indent=1) + '\n')


PARTS = {'sweep': sweep, 'sweep-opensim': sweep_opensim, 'backends': backends_figure,
         'passive': passive_ablation, 'tendons': tendon_ablation, 'payload-step': payload_steps,
         'sensors': sensor_study, 'lifts': lifts, 'mismatch': mismatch, 'readme': readme_example}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--only', nargs='+', choices=PARTS, default=list(PARTS),
                        help='measure only these (default: all)')
    args = parser.parse_args(argv)
    RESULTS.mkdir(parents=True, exist_ok=True)
    FIGURES.mkdir(parents=True, exist_ok=True)
    for part in args.only:
        PARTS[part]()
    print(f'wrote into {RESULTS.relative_to(ROOT)}/ and {FIGURES.relative_to(ROOT)}/')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
