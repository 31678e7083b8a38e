# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A study's spec, its trials and its table, without running a trial.

A bad spec is refused with the field's name before anything runs (here: before any trial, the
table never made); the trials carry the wearer's arm to the plant and the average arm to GC
only; the table keeps one row per key, survives a half-written row and gives back every float
bit for bit.
"""

from __future__ import annotations

import math
import os
import socket
import subprocess

from exosuit_control.trials.graph import package_prefix
from exosuit_control.trials.study_engine import failed_row, NAMES, StudyTable
from exosuit_control.trials.study_spec import (
    ARM_FIELDS,
    load_spec,
    spec_from_mapping,
    SpecError,
    StudySpec,
    trials,
)
from exosuit_sim.population import average_arm, sample_wearers
import pytest


def _study(*args: str) -> subprocess.CompletedProcess[str]:
    prefix = package_prefix()
    assert prefix is not None, 'package not installed in the ROS layout (run scripts/bootstrap)'
    env = os.environ.copy()
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    return subprocess.run([str(prefix / 'lib' / 'exosuit_control' / 'exosuit-study'), *args],
                          env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('doc, message', [
    ({'wearer': 3}, 'wearer: not a study field'),
    ({'payloads': [0, 30]}, 'payloads: 30 kg is outside [0, 25] kg'),
    ({'wearers': -2}, 'wearers: must be >= 0, got -2'),
    ({'controllers': ['gc', 'pid']}, "controllers: 'pid' is not one of"),
    ({'sensors': []}, 'sensors: needs at least one value'),
    ({'duration': 0}, 'duration: must be in (0, 600] s'),
    ({'seeds': [1.5]}, 'seeds: expected a whole number'),
    ({'rate': 'fast'}, 'rate: expected a number'),
    ({'plants': ['mujoco']}, "plants: 'mujoco' is not one of rigid_1dof, opensim_arm26"),
    ({'wearers': 2, 'plants': ['rigid_1dof', 'opensim_arm26']},
     "plants: opensim_arm26 has one arm of its own (arm26's mass properties), not a wearer's"),
])
def test_a_bad_spec_is_refused_naming_the_field(doc, message):
    with pytest.raises(SpecError) as caught:
        spec_from_mapping(doc)
    assert str(caught.value).startswith(message)


def test_a_yaml_spec_is_read_and_checked(tmp_path):
    path = tmp_path / 'study.yaml'
    path.write_text('wearers: 3\npayloads: [0, 5]\ncontrollers: [gc, agc]\nsensors: realistic\n')
    spec = load_spec(path)
    assert spec == StudySpec(wearers=3, payloads=(0.0, 5.0), sensors=('realistic',))
    path.write_text('wearers: 3\npayload: 5\n')
    with pytest.raises(SpecError, match='^payload: not a study field'):
        load_spec(path)


@pytest.mark.parametrize('args, message', [
    (['--payloads', '0', '30'], 'payloads (--payloads): 30 kg is outside [0, 25] kg'),
    (['--wearers', '-1'], 'wearers (--wearers): must be >= 0, got -1'),
])
def test_the_command_line_refuses_before_any_trial(tmp_path, args, message):
    result = _study(*args, '--workers', '0', '--out', str(tmp_path / 'out'))
    assert result.returncode == 2
    assert result.stderr.splitlines()[-1] == f'exosuit-study: error: {message}'
    assert not (tmp_path / 'out').exists()


def test_an_unknown_key_in_the_spec_file_is_refused(tmp_path):
    spec = tmp_path / 'bad.yaml'
    spec.write_text('wearers: 2\nworkerz: 3\n')
    result = _study('--spec', str(spec), '--workers', '0', '--out', str(tmp_path / 'out'))
    assert result.returncode == 2
    assert 'workerz: not a study field' in result.stderr.splitlines()[-1]
    assert not (tmp_path / 'out').exists()


def test_an_unreachable_scheduler_is_refused_before_any_trial(tmp_path):
    with socket.socket() as sock:  # a port nothing listens on
        sock.bind(('127.0.0.1', 0))
        port = sock.getsockname()[1]
    result = _study('--scheduler', f'tcp://127.0.0.1:{port}', '--out', str(tmp_path / 'out'))
    assert result.returncode == 2
    last = result.stderr.splitlines()[-1]
    assert last.startswith('exosuit-study: error: argument --scheduler: cannot reach the '
                           f'scheduler at tcp://127.0.0.1:{port}'), result.stderr
    assert not (tmp_path / 'out' / 'table.csv').exists()


def test_the_plant_gets_the_wearers_arm_gc_the_average_and_agc_nothing():
    spec = StudySpec(wearers=3, seed=5, payloads=(0.0, 2.0), controllers=('none', 'gc', 'agc'),
                     gc_errors=(0.0, 0.2))
    study = trials(spec)
    wearers = sample_wearers(3, 5)
    average = average_arm()
    # per wearer and payload: none, gc ×2 errors, agc
    assert len(study) == 3 * 2 * 4
    assert [t.index for t in study] == list(range(len(study)))
    assert len({t.key for t in study}) == len(study)
    for t in study:
        arm = wearers[t.wearer].arm
        assert t.config.deployment == 'in-process' and t.config.timing == 'lockstep'
        assert t.config.plant == {name: getattr(arm, name) for name in ARM_FIELDS}
        assert t.config.arm(0.0) == arm
        if t.config.controller == 'gc':
            error = t.config.gc_error
            assert t.config.controller_params['gc.forearm_mass'] == pytest.approx(
                average.forearm_mass * (1.0 + error))
            assert t.config.controller_params['gc.com_distance'] == pytest.approx(
                average.com_distance * (1.0 + error))
        else:
            assert t.config.controller_params == {} and t.config.gc_error == 0.0
        assert t.sigma_distance == pytest.approx((arm.sigma - average.sigma) / average.sigma)
    assert [t.key for t in trials(spec)] == [t.key for t in study]  # stable


def test_each_plant_back_end_runs_the_grid_and_a_rigid_trial_keeps_its_key():
    spec = StudySpec(plants=('rigid_1dof', 'opensim_arm26'), payloads=(0.0, 3.0),
                     controllers=('none', 'agc'))
    study = trials(spec)
    assert [(t.config.plant_model, t.config.payload_kg, t.config.controller) for t in study] == [
        (model, payload, law) for model in ('rigid_1dof', 'opensim_arm26')
        for payload in (0.0, 3.0) for law in ('none', 'agc')]
    assert len({t.key for t in study}) == len(study)
    # A rigid trial's configuration is what it was before the field (its bag's metadata too):
    # the same trial on the default back end has the same key with the field or without it.
    rigid = trials(StudySpec(payloads=(0.0, 3.0), controllers=('none', 'agc')))
    assert [t.key for t in study[:4]] == [t.key for t in rigid]


def test_a_sample_keeps_that_many_of_the_grid_in_its_order():
    spec = StudySpec(wearers=4, payloads=(0.0, 1.0, 2.0), sample=5, seed=2)
    grid = {t.key for t in trials(StudySpec(wearers=4, payloads=(0.0, 1.0, 2.0), seed=2))}
    chosen = trials(spec)
    assert len(chosen) == 5 and {t.key for t in chosen} <= grid
    assert [t.key for t in trials(spec)] == [t.key for t in chosen]


def test_the_table_keeps_one_row_per_key_and_survives_a_half_written_row(tmp_path):
    study = trials(StudySpec(wearers=2, payloads=(0.0,)))
    table = StudyTable(tmp_path)
    rows = [failed_row(t, 'TrialError: made up') for t in study]
    rows[0]['rms_human_torque_nm'] = 0.1 + 0.2  # not a short decimal: must come back exactly
    with table.appending() as add:
        assert add(rows[0], {'key': rows[0]['key']})
        assert not add(rows[0], {'key': rows[0]['key']})  # counted once
    with (tmp_path / 'table.csv').open('a') as handle:
        handle.write(rows[1]['key'] + ',3,1,ma')  # the client killed mid-row
    table = StudyTable(tmp_path)
    assert [r['key'] for r in table.rows()] == [rows[0]['key']]
    with table.appending() as add:
        for row in rows[1:]:
            assert add(row, {'key': row['key']})
    back = StudyTable(tmp_path).rows()
    assert [r['key'] for r in back] == [t.key for t in study]
    assert back[0]['rms_human_torque_nm'] == 0.1 + 0.2
    for mine, theirs in zip(rows, back):
        for name in NAMES:
            if isinstance(mine[name], float) and math.isnan(mine[name]):
                assert math.isnan(theirs[name])
            else:
                assert theirs[name] == mine[name], name
    lines = (tmp_path / 'table.csv').read_text().splitlines()
    assert len(lines) == 1 + len(study)
    import pyarrow.parquet as pq

    parquet = pq.read_table(table.write_parquet()).to_pylist()
    assert [r['key'] for r in parquet] == [t.key for t in study]
    assert parquet[0]['rms_human_torque_nm'] == 0.1 + 0.2
