# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A sweep interrupted or failed goes on with ``--resume``; ``exosuit-report`` names a bad bag.

In-process, short trials: what is checked is which trials run again and what is kept.
"""

from __future__ import annotations

import json
import shutil

from exosuit_control.trials import report
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.results import write_results
from exosuit_control.trials.study_engine import RUNS, StudyTable
from exosuit_control.trials.sweep import conditions, run_sweep
import pytest


@pytest.fixture(scope='module')
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp('resume') / 'sweep'
    configs = conditions([3.0], ['none', 'gc'], ['least_squares'],
                         TrialConfig(duration_s=0.5, deployment='in-process'))
    trials = run_sweep(configs, out, log=lambda *a, **k: None)
    write_results(out, trials)
    return configs, out


def test_resume_keeps_complete_bags_and_runs_the_rest(swept, tmp_path):
    configs, done = swept
    out = tmp_path / 'sweep'
    shutil.copytree(done, out)
    (out / 'summary.json').unlink()
    # The sweep was stopped while the GC trial ran: its bag has no metadata yet.
    gc_bag = out / 'bags' / 'gc_3kg'
    shutil.rmtree(gc_bag)
    gc_bag.mkdir()
    (gc_bag / 'gc_3kg_0.mcap').write_bytes(b'\x89MCAP0\r\n')
    lines: list[str] = []
    trials = run_sweep(configs, out, log=lambda text, **_: lines.append(text), resume=True)
    write_results(out, trials)
    assert lines[1] == '      kept: its bag is complete (--resume)'  # unassisted
    assert lines[3].startswith('      RMS tau_h')  # GC ran again
    again = json.loads((out / 'summary.json').read_text())
    first = json.loads((done / 'summary.json').read_text())
    assert again['table'] == first['table']
    # The table: the kept trial's row as it was, the GC trial's row replaced by its new run's.
    rows = StudyTable(out).rows()
    assert [(r['controller'], r['status'], r['bag']) for r in rows] == [
        ('none', 'ok', 'bags/none_3kg'), ('gc', 'ok', 'bags/gc_3kg')]
    assert [r['rms_human_torque_nm'] for r in rows] == [
        t['summary']['rms_human_torque_nm'] for t in first['trials']]
    runs = [json.loads(line) for line in (out / RUNS).read_text().splitlines()]
    assert [r['status'] for r in runs] == ['ok', 'ok', 'ok']  # two first, then GC again


def test_a_sweep_that_would_overwrite_bags_refuses_without_resume(swept, tmp_path):
    from exosuit_control.trials.config import TrialError

    configs, done = swept
    with pytest.raises(TrialError, match='a bag is never overwritten'):
        run_sweep(configs, done, log=lambda *a, **k: None)


def test_report_names_each_bad_bag_and_reports_the_rest(swept, tmp_path, capsys):
    _, done = swept
    bags = tmp_path / 'bags'
    shutil.copytree(done / 'bags', bags)
    broken = bags / 'gc_3kg'
    storage = next(broken.glob('*.mcap'))
    storage.write_bytes(storage.read_bytes()[: storage.stat().st_size // 3])  # cut short
    (broken / 'metadata.yaml').unlink()
    code = report.main([str(bags / 'none_3kg'), str(broken), '--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err
    assert code == 1
    assert f'error: {broken}: ' in err and f'1 bad bags left out: {broken}' in err
    doc = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert [t['name'] for t in doc['trials']] == ['none_3kg']
