# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the trial summary's typed form and its JSON.

The keys and their order stay those every ``summary.json`` and ``--summary-json`` file has;
``from_json`` reads back what ``to_json`` wrote.

A short synthetic recording (no nodes): the figures themselves are checked against the offline
loop and the paper in test_graph.py.
"""

from __future__ import annotations

import contextlib
from dataclasses import replace
import json
import math
from pathlib import Path
import time

from exosuit_control.ros.conversions import JointSample
from exosuit_control.ros.recording import Recording
from exosuit_control.trials.config import TrialConfig, TrialError
from exosuit_control.trials.procstat import ProcessUsage
from exosuit_control.trials.results import TrialData, write_results
from exosuit_control.trials.summary import (
    BagInfo,
    comparison,
    summarise,
    TrialRun,
    TrialSummary,
)
from exosuit_sim.energy import ENERGY_NAMES
import pytest
import table2

FIGURES = [
    'controller', 'payload_kg', 'duration_s', 'rate_hz', 'reference', 'estimator',
    'human_gravity_feedforward', 'steps', 'samples_observed', 'rms_human_torque_nm',
    'peak_human_torque_nm', 'rms_tracking_error_rad', 'max_tracking_error_rad', 'sigma_true',
    'sigma_hat_final', 'sigma_error_final', 'sigma_error_at_1s', 'sigma_convergence_time_s',
    'theta_true', 'theta_hat_final', 'missed_commands', 'stale_commands', 'resends',
    'metabolic_energy_j', 'metabolic_terms_j', 'lockstep_steps_per_s', 'sensors', 'sensor_seed',
    'refused_samples', 'unestimated_samples', 'peak_velocity_rad_s', 'timing', 'plant_model',
    'probe_metabolic_energy_j', 'dynamics_faults', 'dynamics_fault']
"""The keys of a summary before it was typed, in their order (exosuit-trial --summary-json),
and the sensors it ran with, its safety refusals, its timing and its plant's back end, probe
energy and dynamics faults (added after)."""
RUN = ['deployment', 'exit_codes', 'failure_logs', 'pids', 'processes']


def recording(config: TrialConfig, sigma: float, torque: float = 0.5) -> Recording:
    rec = Recording()
    for k in range(config.steps + 1):
        stamp = k * config.dt_ns
        rec.joints[stamp] = JointSample(stamp, 0.01 * k, 0.1, 1.0, 2.0, 3.0, 0.2)
        rec.human_torque[stamp] = torque * (-1) ** k
        rec.reference[stamp] = 0.01 * k - 0.001
        rec.estimates[stamp] = [0.02, 0.0, sigma, 0.0]
        rec.energy[stamp] = [0.1 * k] * len(ENERGY_NAMES)
    rec.diagnostics['arm_plant'] = {'missed_commands': '0', 'stale_commands': '1',
                                    'resends': '2', 'lockstep_steps_per_s': '950.5'}
    return rec


CONFIG = TrialConfig(controller='agc', payload_kg=3.0, duration_s=2.0, rate_hz=100.0)
SIGMA = table2.sigma(3.0)
RUN_FACTS = TrialRun(deployment='board', exit_codes={'arm_plant': 0, 'monitor': None},
                     failure_logs={'monitor': 'stopped by SIGKILL'}, pids={'arm_plant': 12},
                     processes={'arm_plant': ProcessUsage(12, 33.5, 75.25)},
                     bag=BagInfo('/tmp/b', 'mcap', 100, 2048, True, 0))


def test_summary_figures():
    s = summarise(CONFIG, recording(CONFIG, SIGMA))
    assert s.steps == 200 and s.samples_observed == 201
    assert s.rms_human_torque_nm == pytest.approx(0.5) and s.peak_human_torque_nm == 0.5
    assert s.rms_tracking_error_rad == pytest.approx(0.001)
    assert s.sigma_true == pytest.approx(SIGMA, rel=1e-12) and s.sigma_error_final < 1e-12
    assert s.sigma_convergence_time_s == 0.0
    assert s.theta_true == pytest.approx(table2.theta(3.0), rel=1e-12)
    assert (s.missed_commands, s.stale_commands, s.resends) == (0, 1, 2)
    assert s.metabolic_energy_j == pytest.approx(20.0) and s.lockstep_steps_per_s == 950.5
    assert s.payload_step is None and s.run is None


def test_json_keys_are_those_of_the_untyped_summary_in_their_order():
    s = summarise(CONFIG, recording(CONFIG, SIGMA))
    assert list(s.to_json()) == FIGURES
    sensed = summarise(replace(CONFIG, sensors='harsh', seed=3), recording(CONFIG, SIGMA))
    assert (sensed.to_json()['sensors'], sensed.to_json()['sensor_seed']) == ('harsh', 3)
    added = ('sensors', 'sensor_seed', 'refused_samples', 'unestimated_samples',
             'peak_velocity_rad_s', 'timing', 'plant_model', 'probe_metabolic_energy_j',
             'dynamics_faults', 'dynamics_fault')
    old = {k: v for k, v in sensed.to_json().items() if k not in added}
    back = TrialSummary.from_json(old)
    assert math.isnan(back.peak_velocity_rad_s) and math.isnan(back.probe_metabolic_energy_j)
    assert back.plant_model == 'rigid_1dof' and back.dynamics_faults == 0
    assert replace(back, peak_velocity_rad_s=0.1, probe_metabolic_energy_j=0.0) == replace(
        sensed, sensors='ideal', sensor_seed=0, probe_metabolic_energy_j=0.0)
    assert list(replace(s, run=RUN_FACTS).to_json()) == [*FIGURES, *RUN, 'bag']
    stepped = replace(CONFIG, payload_step=(1.0, 5.0))
    s = summarise(stepped, recording(stepped, SIGMA))
    assert (s.payload_step.time_s, s.payload_step.payload_kg) == (1.0, 5.0)
    assert list(s.to_json()) == ['payload_step', *FIGURES]
    assert list(s.to_json()['payload_step']) == [
        'time_s', 'payload_kg', 'sigma_true_after', 'sigma_error_1s_after',
        'sigma_settle_time_s', 'peak_human_torque_1s_after_nm', 'rms_human_torque_1s_after_nm']
    assert s.sigma_true == pytest.approx(table2.sigma(5.0), rel=1e-12)
    assert math.isnan(s.payload_step.sigma_settle_time_s)  # σ̂ never learnt the 5 kg
    doc = replace(s, run=RUN_FACTS).to_json()
    assert doc['processes'] == {'arm_plant': {'pid': 12, 'cpu_pct': 33.5, 'peak_rss_mb': 75.25}}
    assert doc['bag'] == {'path': '/tmp/b', 'storage': 'mcap', 'messages': 100,
                          'size_bytes': 2048, 'complete': True, 'lost': 0}
    assert doc['theta_true'] == pytest.approx(list(table2.theta(5.0)), rel=1e-12)  # after


@pytest.mark.parametrize('payload_step', [None, (1.0, 5.0)])
@pytest.mark.parametrize('run', [None, RUN_FACTS, replace(RUN_FACTS, bag=None)])
def test_from_json_reads_back_what_to_json_wrote(payload_step, run):
    config = replace(CONFIG, payload_step=payload_step)
    s = replace(summarise(config, recording(config, SIGMA * 1.2)), run=run)
    text = json.dumps(s.to_json(), indent=2)
    back = TrialSummary.from_json(json.loads(text))
    assert json.dumps(back.to_json(), indent=2) == text
    assert math.isnan(back.sigma_convergence_time_s)  # NaN read back as NaN
    assert math.isnan(back.probe_metabolic_energy_j)  # a rigid plant has no muscles' probe
    unknown = {'sigma_convergence_time_s': 0.0, 'probe_metabolic_energy_j': 0.0,
               'payload_step': None}
    assert replace(back, **unknown) == replace(s, **unknown)


def test_from_json_takes_null_for_nan_as_summary_json_writes_it():
    s = summarise(CONFIG, recording(CONFIG, SIGMA * 1.2))
    doc = {**s.to_json(), 'sigma_convergence_time_s': None}
    assert math.isnan(TrialSummary.from_json(doc).sigma_convergence_time_s)


def test_a_sample_not_observed_is_an_error():
    rec = recording(CONFIG, SIGMA)
    del rec.energy[CONFIG.dt_ns * 7]
    with pytest.raises(TrialError, match='1 of 201 samples were not observed'):
        summarise(CONFIG, rec)


def test_samples_refused_for_safety_are_counted_not_lost():
    """
    Samples refused for safety are counted, not lost: the trial is summarised.

    The arm is driven beyond any elbow's speed for three samples: the monitor refuses them
    (the truth says so) and the controller refused its measurements (its diagnostics say
    so): the trial is summarised, the refusals counted, σ̂ held over the gap.
    """
    rec = recording(CONFIG, SIGMA)
    for k in (50, 51, 52):
        stamp = CONFIG.dt_ns * k
        rec.joints[stamp] = JointSample(stamp, 0.5, 25.0, 1.0, 2.0, 3.0, 0.2)
        del rec.energy[stamp], rec.estimates[stamp]
    rec.estimates[CONFIG.dt_ns * 49] = [0.02, 0.0, 2.0 * SIGMA, 0.0]
    with pytest.raises(TrialError, match='3 of 201 samples were not observed'):
        summarise(CONFIG, rec)  # no estimate, and the controller never said why
    rec.diagnostics['agc_controller'] = {'implausible': '3'}
    s = summarise(CONFIG, rec)
    assert (s.refused_samples, s.unestimated_samples) == (3, 3)
    assert s.peak_velocity_rad_s == 25.0 and s.sigma_error_final == 0.0
    assert TrialSummary.from_json(s.to_json()) == s
    # A gap where the truth is plausible is a loss, whatever the nodes said.
    del rec.energy[CONFIG.dt_ns * 60]
    with pytest.raises(TrialError, match='1 of 201 samples were not observed'):
        summarise(CONFIG, rec)


def test_comparison_json():
    trials = {c: summarise(replace(CONFIG, controller=c), recording(CONFIG, SIGMA, torque))
              for c, torque in (('none', 2.0), ('gc', 0.5), ('agc', 1.0))}
    c = comparison(3.0, trials)
    assert c.reduction['gc'].human_torque_rms_pct == pytest.approx(75.0)
    assert c.reduction['agc'].human_torque_rms_pct == pytest.approx(50.0)
    assert c.paper_table_5_pct == {'gc': 65.0, 'agc': 50.0}
    doc = c.to_json()
    assert list(doc) == ['payload_kg', 'trials', 'reduction', 'paper_table_5_pct',
                         'paper_fig_8_high_payload_pct']
    assert list(doc['trials']) == ['none', 'gc', 'agc']
    assert doc['reduction']['gc'] == {'human_torque_rms_pct': pytest.approx(75.0),
                                      'metabolic_pct': 0.0}
    assert comparison(4.0, trials).paper_table_5_pct is None


def test_trial_configuration_json_round_trip():
    config = replace(CONFIG, payload_step=(1.5, 10.0), plant={'initial_angle': 0.2})
    doc = json.loads(json.dumps(config.to_json()))
    assert doc['payload_step'] == [1.5, 10.0]
    assert TrialConfig.from_json(doc) == config
    with pytest.raises(ValueError, match='not a trial configuration field: colour'):
        TrialConfig.from_json({**doc, 'colour': 'red'})


def test_a_sweep_of_several_conditions_tables_its_first_and_studies_them_all(tmp_path):
    """
    Check the study a sweep of several presets and GC errors writes (``results.write_study``).

    The paper's table is of ideal sensors and GC told the truth; study.json has a row per
    trial with its reductions' inputs, and the figures over the presets and over GC's error.
    """
    from exosuit_control.trials.results import write_results
    from exosuit_control.trials.sweep import conditions

    base = replace(CONFIG, duration_s=0.5)
    configs = conditions([3.0], ['none', 'gc', 'agc'], ['filtered'], base,
                         sensors=['realistic', 'ideal'], gc_errors=[0.2, 0.0])
    assert len(configs) == 8  # per preset: unassisted, GC at each error, AGC
    torque = {'none': 4.0, 'gc': 0.5, 'agc': 1.0}
    trials = [TrialData(f'trial{k}', c, recording(
        c, SIGMA, torque[c.controller] * (1.0 + c.gc_error))) for k, c in enumerate(configs)]
    files = {f.name for f in write_results(tmp_path, trials)}
    assert {'summary.json', 'study.json', 'study.csv', 'sensors_reduction.png',
            'mismatch_3kg_ideal.png', 'mismatch_3kg_realistic.png'} <= files
    table = json.loads((tmp_path / 'summary.json').read_text())
    assert [t['config']['sensors'] for t in table['trials']] == ['ideal'] * 3
    assert table['table'][0]['rms_human_torque_nm']['gc'] == pytest.approx(0.5)  # the truth
    study = json.loads((tmp_path / 'study.json').read_text())
    labels = {(r['sensors'], r['label']) for r in study}
    assert ('realistic', 'GC told wrong (arm +20 %)') in labels and len(study) == 8
    wrong = next(r for r in study if r['label'].startswith('GC told wrong'))
    assert wrong['summary']['rms_human_torque_nm'] == pytest.approx(0.6)
    one = [t for t in trials if t.config.sensors == 'ideal' and t.config.gc_error == 0.0]
    assert 'study.json' not in {f.name for f in write_results(tmp_path / 'one', one)}


def test_loop_health_of_a_plant_that_reported_nothing_is_unknown_not_an_error():
    from exosuit_control.trials.summary import LoopHealth

    health = LoopHealth.of({})  # a real-time plant that never sent its final report
    assert (health.skipped_ticks, health.unanswered, health.missed_commands) == (-1, -1, -1)
    assert math.isnan(health.on_time_pct) and math.isnan(health.stamp_span_s)
    health = LoopHealth.of({'unanswered': '5', 'skipped_ticks': '3', 'first_stamp': '10',
                            'last_stamp': '2000000010', 'on_time_pct': '99.5'})
    assert (health.unanswered, health.skipped_ticks, health.stamp_span_s) == (5, 3, 2.0)


def _sweep_of_two_payloads() -> tuple[list[TrialConfig], list[TrialData]]:
    """Return the configs and made-up trials of ``exosuit-sweep --payloads 0 3`` (0.2 s each)."""
    from exosuit_control.trials.sweep import conditions

    configs = conditions([0.0, 3.0], ['none', 'gc', 'agc'], ['least_squares'],
                         replace(CONFIG, duration_s=0.2))
    return configs, [TrialData(f'trial{k}', c, recording(c, SIGMA, 1.0 + k))
                     for k, c in enumerate(configs)]


def test_the_figure_helpers_draw_the_same_figures_and_a_dead_one_costs_none(tmp_path, capfd):
    """
    The figures drawn by the sweep's two helper processes are the bytes drawn here.

    One of them gone before it is asked: the other draws them all. Both killed: every figure
    is drawn here all the same.
    """
    import os
    import signal

    from exosuit_control.trials.drawing import FigureHelper, Helpers

    configs, trials = _sweep_of_two_payloads()
    here = write_results(tmp_path / 'here', trials)
    with FigureHelper() as one, FigureHelper() as two:
        helped = write_results(tmp_path / 'helped', trials, Helpers([one, two]))
    assert 'figure helper' not in capfd.readouterr().err  # they drew all
    with FigureHelper() as dead, FigureHelper() as alive:
        os.kill(dead.pid, signal.SIGKILL)
        deadline = time.monotonic() + 30.0
        while dead.load() != math.inf and time.monotonic() < deadline:
            time.sleep(0.01)
        assert dead.load() == math.inf  # gone: never given a figure
        one_dead = write_results(tmp_path / 'one_dead', trials, Helpers([dead, alive]))
    assert 'drawn here' not in capfd.readouterr().err
    with FigureHelper() as dead, FigureHelper() as killed:
        os.kill(dead.pid, signal.SIGKILL)
        os.kill(killed.pid, signal.SIGKILL)
        without = write_results(tmp_path / 'dead', trials, Helpers([dead, killed]))
    assert capfd.readouterr().err.count('drawn here') == 5
    pngs = [p.name for p in here if p.suffix == '.png']
    assert len(pngs) == 5
    for files in (helped, one_dead, without):
        assert [p.name for p in files] == [p.name for p in here]
    for name in pngs:
        drawn = (tmp_path / 'here' / name).read_bytes()
        for folder in ('helped', 'one_dead', 'dead'):
            assert (tmp_path / folder / name).read_bytes() == drawn, (folder, name)


def test_a_figure_helper_that_hangs_is_given_up_and_its_figures_drawn_here(tmp_path, capfd):
    """
    A helper that owes an answer and gives none for its patience is killed, not waited for.

    Stopped (SIGSTOP) before it is given anything: the figures it was given are drawn here
    once its patience is out, the same bytes; the other helper draws its own.
    """
    import os
    import signal

    from exosuit_control.trials.drawing import FigureHelper, Helpers

    _, trials = _sweep_of_two_payloads()
    here = write_results(tmp_path / 'here', trials)
    with FigureHelper(patience=2.0) as stopped, FigureHelper() as alive:
        os.kill(stopped.pid, signal.SIGSTOP)
        try:
            files = write_results(tmp_path / 'hung', trials, Helpers([stopped, alive]))
            assert stopped.load() == math.inf  # killed: gone
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.kill(stopped.pid, signal.SIGKILL)
    err = capfd.readouterr().err
    assert 'ended by signal 9; drawn here' in err, err
    assert [p.name for p in files] == [p.name for p in here]
    for name in (p.name for p in here if p.suffix == '.png'):
        assert (tmp_path / 'hung' / name).read_bytes() == (tmp_path / 'here' / name).read_bytes()


def test_a_sweep_with_figure_helpers_never_imports_matplotlib_itself(tmp_path):
    """
    The sweep's process leaves matplotlib (0.7 s to import) to its helpers.

    Its modules, the early figures and ``write_results`` with helpers: all drawn, none here.
    """
    import subprocess
    import sys

    script = f"""
from pathlib import Path
import sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
from exosuit_control.trials import sweep
from exosuit_control.trials.drawing import FigureHelper, Helpers
from exosuit_control.trials.results import EarlyFigures, write_results
from test_summary import _sweep_of_two_payloads

configs, trials = _sweep_of_two_payloads()
with FigureHelper() as one, FigureHelper() as two:
    helpers = Helpers([one, two])
    early = EarlyFigures(Path(sys.argv[1]), configs, helpers)
    for trial in trials:
        early.add(trial)
    files = write_results(Path(sys.argv[1]), trials, helpers, early)
print(len([f for f in files if f.suffix == '.png']), 'matplotlib' in sys.modules)
"""
    done = subprocess.run([sys.executable, '-c', script, str(tmp_path / 'out')],
                          capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ['5', 'False'], done.stderr


def test_each_payloads_fig_6_drawn_as_its_trials_come_in_is_the_one_drawn_at_the_end(tmp_path):
    """
    A payload's Fig. 6 drawn once its last trial is in is the file ``write_results`` draws.

    ``EarlyFigures`` has the helper draw it then, and ``write_results`` takes it. One drawn
    of other trials (a sweep planned without GC at 0 kg) is not taken for the file of all
    three: it is drawn again, after the helper saved its own.
    """
    from exosuit_control.trials.drawing import FigureHelper, Helpers
    from exosuit_control.trials.results import EarlyFigures, write_results

    configs, trials = _sweep_of_two_payloads()
    here = write_results(tmp_path / 'here', trials)
    with FigureHelper() as one:
        helper = Helpers([one])
        early = EarlyFigures(tmp_path / 'early', configs, helper)
        for k, trial in enumerate(trials):
            early.add(trial)
            assert len(early.drawn) == (k + 1) // 3  # at 0 kg's third trial, at 3 kg's
        early.add(trials[0])  # a trial again: nothing more
        assert len(early.drawn) == 2
        assert [p.name for p in write_results(tmp_path / 'early', trials, helper, early)] == [
            p.name for p in here]
        other = EarlyFigures(tmp_path / 'other', [c for c in configs if c.controller != 'gc'
                                                  or c.payload_kg != 0.0], helper)
        for trial in trials:
            other.add(trial)
        assert len(other.drawn) == 2  # 0 kg's without GC, and 3 kg's
        write_results(tmp_path / 'other', trials, helper, other)
    for name in (p.name for p in here if p.suffix == '.png'):
        drawn = (tmp_path / 'here' / name).read_bytes()
        assert (tmp_path / 'early' / name).read_bytes() == drawn, name
        assert (tmp_path / 'other' / name).read_bytes() == drawn, name
