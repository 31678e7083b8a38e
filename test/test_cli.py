# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the command lines: options, their defaults and the values they refuse.

Every option described with its default, and every value that becomes a node parameter checked
against that node's table before any process starts (exit 2, argparse's usage and error naming the
option and the value), as are paths that would be overwritten.

The executables run as installed (scripts/bootstrap); none of these gets as far as a node.
"""

from __future__ import annotations

import os
import subprocess
import sys

from exosuit_control.trials import replay, report, study, sweep, trial
from exosuit_control.trials.graph import package_prefix
import pytest

PARSERS = {'exosuit-trial': trial.build_parser, 'exosuit-sweep': sweep.build_parser,
           'exosuit-replay': replay.build_parser, 'exosuit-report': report.build_parser,
           'exosuit-study': study.build_parser}


def _run(*cmd: str) -> subprocess.CompletedProcess[str]:
    prefix = package_prefix()
    assert prefix is not None, 'package not installed in the ROS layout (run scripts/bootstrap)'
    env = os.environ.copy()
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)  # see graph.ros_environment
    return subprocess.run([str(prefix / 'lib' / 'exosuit_control' / cmd[0]), *cmd[1:]], env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('name', PARSERS)
def test_help_describes_every_option_and_says_its_default_once(name):
    parser = PARSERS[name]()
    assert parser.prog == name
    for action in parser._actions:
        if action.dest == 'help':
            continue
        what = action.option_strings or [action.dest]
        assert action.help, f'{name} {what}: no description'
        assert action.help.count('(default:') <= 1, f'{name} {what}: {action.help}'
        takes_a_value = action.nargs != 0
        if takes_a_value and action.default not in (None, [], False) and not action.required:
            assert '(default: ' in action.help, f'{name} {what}: default not shown'
    text = parser.format_help()
    assert '(default: None)' not in text and '(default: [])' not in text


@pytest.mark.parametrize('name', PARSERS)
def test_help_runs_without_loading_rclpy(name):
    result = _run(name, '--help')
    assert result.returncode == 0 and result.stdout.startswith('usage: ' + name), result.stderr
    imported = subprocess.run(
        [sys.executable, '-c', 'import sys; from exosuit_control.trials import '
         f'{name.removeprefix("exosuit-")}; print(sorted(m for m in sys.modules '
         "if m == 'rclpy' or m.startswith('exosuit_control.ros.nodes.')))"],
        capture_output=True, text=True, check=True)
    assert imported.stdout.strip() == '[]'


@pytest.mark.parametrize('args, error', [
    (['--payload', '30'], 'argument --payload: payload_mass must be within [0, 25] kg, got 30.0'),
    (['--payload', 'nan'], 'argument --payload: payload_mass must be finite, got nan'),
    (['--rate', '0'], 'argument --rate: rate_hz must be within [1, 10000] Hz, got 0.0'),
    (['--duration', '0'], 'argument --duration: must be > 0 s, got 0.0'),
    (['--duration', 'inf'], 'argument --duration: duration must be finite, got inf'),
    (['--payload-step', '1:30'],
     'argument --payload-step: payload_step_mass must be within [0, 25] kg, got 30.0'),
    (['--payload-step', 'nan:3'],
     'argument --payload-step: payload_step_time must be finite, got nan'),
    (['--deployment', 'plant,brain'], "argument --deployment: unknown node 'brain'"),
    (['--sensors', 'perfect'], "argument --sensors: invalid choice: 'perfect'"),
    (['--seed', '-1'], 'argument --seed: sensors.seed must be within [0, 2147483647], got -1'),
    (['--seed', '1.5'], "argument --seed: invalid int value: '1.5'"),
    (['--timing', 'fast'], "argument --timing: invalid choice: 'fast'"),
    (['--timing', 'realtime', '--bag', 'b'],
     'argument --bag: a real-time trial is not recorded by exosuit-trial yet'),
    (['--payload-step', '9:3'], 'argument --payload-step: the change at 9 s comes at or after '
     'the end of the 4 s trial (--duration): it would never happen'),
    (['--payload-step', '2:3', '--duration', '2'],
     'argument --payload-step: the change at 2 s comes at or after the end of the 2 s trial'),
])
def test_trial_refuses_what_a_node_would_refuse_before_starting_one(args, error):
    result = _run('exosuit-trial', *args)
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stderr.startswith('usage: exosuit-trial')
    assert result.stderr.splitlines()[-1].startswith(f'exosuit-trial: error: {error}')
    assert result.stdout == ''


def test_trial_refuses_a_bag_that_exists(tmp_path):
    result = _run('exosuit-trial', '--bag', str(tmp_path))
    assert result.returncode == 2
    assert result.stderr.splitlines()[-1] == (
        f'exosuit-trial: error: argument --bag: {tmp_path} exists; a bag is never overwritten: '
        'choose another path or delete it')
    (tmp_path / 'gc').mkdir()
    result = _run('exosuit-trial', '--compare', '--bag', str(tmp_path))
    assert result.returncode == 2 and f'{tmp_path / "gc"} exists' in result.stderr


def test_sweep_refuses_a_bad_payload_and_says_what_to_do_with_an_out_that_holds_its_bags(
        tmp_path):
    result = _run('exosuit-sweep', '--payloads', '3', '30', '--out', str(tmp_path / 'new'))
    assert result.returncode == 2
    assert result.stderr.splitlines()[-1] == ('exosuit-sweep: error: argument --payloads: '
                                              'payload_mass must be within [0, 25] kg, got 30.0')
    assert not (tmp_path / 'new').exists()
    (tmp_path / 'bags' / 'gc_3kg').mkdir(parents=True)
    result = _run('exosuit-sweep', '--payloads', '3', '--out', str(tmp_path))
    assert result.returncode == 2 and result.stdout == ''
    assert result.stderr.splitlines()[-1] == (
        f'exosuit-sweep: error: argument --out: {tmp_path / "bags"} already holds gc_3kg and a '
        'bag is never overwritten: choose another --out, or delete those bags (or all of '
        f'{tmp_path}) to run them again, or add --resume to keep the complete ones')


@pytest.mark.parametrize('args, error', [
    (['--duration', '700'], 'argument --duration: must be in (0, 600] s, got 700'),
    (['--gc-error', '6'], 'argument --gc-error: must be within [-0.9, 5], got 6.0'),
    (['--workers', '-1'], 'argument --workers: must be >= 0, got -1'),
])
def test_sweep_refuses_what_its_study_spec_refuses_naming_the_option(
        tmp_path, capsys, args, error):
    """The sweep's grid is a study spec: the study's check, in the sweep's options' names."""
    with pytest.raises(SystemExit) as exit_:
        sweep.main([*args, '--out', str(tmp_path / 'new')])
    assert exit_.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1] == f'exosuit-sweep: error: {error}'
    assert not (tmp_path / 'new').exists()


@pytest.mark.parametrize('args, error', [
    (['--param', 'estimator.gain_weight=-1'],
     'argument --param: estimator.gain_weight must be within [1e-06, 1000], got -1.0'),
    (['--param', 'estimator.gain_weight=nan'],
     'argument --param: estimator.gain_weight must be finite, got nan'),
    (['--param', 'gain=2'], "argument --param: no node of the replay has a parameter 'gain'"),
    (['--window', '0'], 'argument --window: must be > 0 s, got 0.0'),
    ([], 'argument BAG: '),
])
def test_replay_refuses_bad_values_before_reading_the_bag(tmp_path, args, error):
    result = _run('exosuit-replay', str(tmp_path / 'no-bag'), *args)
    assert result.returncode == 2
    assert result.stderr.splitlines()[-1].startswith(f'exosuit-replay: error: {error}')


def test_replay_refuses_an_out_that_exists(tmp_path):
    result = _run('exosuit-replay', str(tmp_path / 'no-bag'), '--out', str(tmp_path))
    assert result.returncode == 2
    assert result.stderr.splitlines()[-1] == (
        f'exosuit-replay: error: argument --out: {tmp_path} exists; a bag is never overwritten: '
        'choose another path or delete it')


def test_report_needs_out_for_a_bag(tmp_path):
    (tmp_path / 'metadata.yaml').touch()
    result = _run('exosuit-report', str(tmp_path))
    assert result.returncode == 2
    assert result.stderr.splitlines()[-1] == (
        'exosuit-report: error: argument --out: needed unless one sweep directory is given')


@pytest.mark.parametrize('tool', ['trial', 'sweep', 'replay', 'report'])
def test_each_tool_runs_by_its_ros_style_name_too(tool):
    dashed, snake = _run(f'exosuit-{tool}', '--help'), _run(f'exosuit_{tool}', '--help')
    assert dashed.returncode == snake.returncode == 0, snake.stderr
    assert snake.stdout == dashed.stdout


def _step(step_time: float, settle: float):
    from exosuit_control.trials.summary import PayloadStepTransient

    return PayloadStepTransient(time_s=step_time, payload_kg=3.0, sigma_true_after=1.2385,
                                sigma_error_1s_after=0.01, sigma_settle_time_s=settle,
                                peak_human_torque_1s_after_nm=2.0,
                                rms_human_torque_1s_after_nm=1.0)


@pytest.mark.parametrize('step_time, settle, says', [
    (2.0, 0.25, ['sigma^ error 1 s later 1.00 %', 'within 5 % after 0.250 s',
                 'human torque in that second peak 2.00']),
    (2.0, float('nan'), ['sigma^ error 1 s later 1.00 %', 'within 5 %: not reached (sigma^ is '
                         'not within 5 % of the new sigma at the end of the trial, 2 s after']),
    (3.6, float('nan'), ['sigma^ error 1 s later: not reached (the trial ends 0.4 s after the '
                         'change)', 'human torque in the 0.4 s left peak 2.00']),
])
def test_a_payload_step_figure_that_could_not_be_computed_says_why_not_nan(step_time, settle,
                                                                           says):
    from exosuit_control.trials.cli import payload_step_figures

    text = payload_step_figures(_step(step_time, settle), 4.0 - step_time)
    for part in says:
        assert part in text, text
    assert 'nan' not in text.lower()


@pytest.mark.parametrize('node', ['arm_plant', 'agc_controller', 'cable_transmission',
                                  'metabolic_monitor', 'trial_recorder', 'trial_player'])
def test_a_node_executables_help_lists_its_parameters_and_the_ros_args_syntax(node):
    from exosuit_control.params.registry import TABLES

    result = _run(node, '--help')
    assert result.returncode == 0, result.stderr
    text = result.stdout
    assert f'{node} --ros-args -p NAME:=VALUE --params-file FILE.yaml' in text
    table = text.split('\nparameters (default; unit; range or choices; live or read-only):\n')[1]
    listed = [line.split(' (')[0].strip() for line in table.splitlines()
              if line.startswith('  ') and not line.startswith('   ')]
    assert listed == [p.name for p in TABLES[node]]


def test_a_lockstep_node_refuses_use_sim_time_false_alone_and_says_what_to_give(ros_domain):
    """The rule as a ROS user meets it: exit status 2 and the reason, not a node that waits."""
    result = _run('cable_transmission', '--ros-args', '-p', 'use_sim_time:=false')
    assert result.returncode == 2, result.stderr
    assert ('error: cable_transmission: use_sim_time:=false does not make this node real-time'
            in result.stderr) and '-p timing:=realtime' in result.stderr
    assert 'timing, not use_sim_time, chooses real time' in _run('arm_plant', '--help').stdout


@pytest.mark.parametrize('tool', ['exosuit-trial', 'exosuit-sweep', 'exosuit-replay',
                                  'exosuit-report', 'arm_plant'])
def test_the_tools_are_on_the_venvs_path_too(tool):
    # What `source .venv/bin/activate` (or typing .venv/bin/TOOL) finds: scripts/bootstrap
    # links each executable of lib/exosuit_control (where `ros2 run` looks) into bin.
    exe = os.path.join(sys.prefix, 'bin', tool)
    env = os.environ.copy()
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    result = subprocess.run([exe, '--help'], env=env, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0 and result.stdout.startswith(f'usage: {tool}'), result.stderr
