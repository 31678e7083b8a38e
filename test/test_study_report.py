# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""A study's report from its table alone: reductions paired per wearer, percentiles, figures."""

from __future__ import annotations

from dataclasses import replace

from exosuit_control.trials import report
from exosuit_control.trials.study_engine import failed_row, StudyTable
from exosuit_control.trials.study_report import summary_rows, with_reductions, write_report
from exosuit_control.trials.study_spec import StudySpec, trials
import pytest


def _table(tmp_path):
    """Write a made-up table: 5 wearers, unassisted, GC and AGC, energies known; one failed."""
    rows = []
    for trial in trials(StudySpec(wearers=5, controllers=('none', 'gc', 'agc'))):
        row = failed_row(trial, '')
        law = trial.config.controller
        energy = {'none': 100.0, 'gc': 80.0, 'agc': 70.0}[law] + trial.wearer
        row.update(status='ok', metabolic_energy_j=energy,
                   rms_human_torque_nm={'none': 2.0, 'gc': 1.0, 'agc': 0.5}[law] + trial.wearer,
                   sigma_error_final=0.01 * (trial.wearer + 1))
        if law == 'agc' and trial.wearer == 4:
            row = failed_row(trial, 'TrialError: made up')
        rows.append(row)
    table = StudyTable(tmp_path)
    with table.appending() as add:
        for row in rows:
            add(row, {'key': row['key']})
    return rows


def test_reductions_pair_each_wearer_with_themself_unassisted(tmp_path):
    rows = with_reductions(StudyTable(tmp_path).rows() if _table(tmp_path) else [])
    gc = [r for r in rows if r['controller'] == 'gc']
    for r in gc:
        base = 100.0 + r['wearer']
        assert r['metabolic_reduction_pct'] == pytest.approx(100.0 * (1 - (base - 20.0) / base))
    summary = {s['controller']: s for s in summary_rows(rows)}
    assert summary['agc']['trials'] == 5 and summary['agc']['failed'] == 1
    assert summary['gc']['failed'] == 0 and summary['gc']['wearers'] == 5
    assert summary['gc']['rms_human_torque_nm_median'] == pytest.approx(3.0)  # 1 + 0..4
    assert summary['agc']['rms_human_torque_nm_median'] == pytest.approx(2.0)  # 0.5 + 0..3
    assert summary['gc']['rms_human_torque_nm_p10'] == pytest.approx(1.4)


def test_exosuit_report_draws_the_population_figures_of_a_study(tmp_path):
    _table(tmp_path)
    assert report.main([str(tmp_path)]) == 0
    for name in ('study_human_torque.png', 'study_metabolic_reduction.png',
                 'study_agc_minus_gc.png', 'study_sigma_error.png', 'study_summary.csv',
                 'study_summary.md'):
        assert (tmp_path / name).stat().st_size > 0, name
    before = (tmp_path / 'study_agc_minus_gc.png').read_bytes()
    write_report(tmp_path)
    assert (tmp_path / 'study_agc_minus_gc.png').read_bytes() == before  # same table, same bytes
    text = (tmp_path / 'study_summary.md').read_text()
    assert '| AGC | 0 | ideal | 5 | 1 |' in text


def test_a_study_of_failed_trials_only_draws_nothing_but_its_summary(tmp_path):
    study = trials(StudySpec(wearers=2))
    table = StudyTable(tmp_path)
    with table.appending() as add:
        for t in study:
            add(failed_row(replace(t), 'TrialError: x'), {'key': t.key})
    files = write_report(tmp_path)
    assert [f.name for f in files] == ['study_summary.csv', 'study_summary.md']
