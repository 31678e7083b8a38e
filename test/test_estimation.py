# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Issue 11's boundedness check (60 s of repeated lifts on ``harsh`` sensors), and its figures.

The run is the offline loop (the graph's trial bit for bit), the estimator's inner state
watched at every sample; the figures are drawn from such runs.

Measured when written (3 kg, seed 0): ``filtered`` σ̂ error 0.75 % at 60 s, at most 14 % after
the first lift, never on the box's bound, its own Θ̂ at most 0.078 box widths outside the box,
trace P at most 60 (= trace P(0)), no fault, no reset, the arm at most 1.7 rad/s.
``least_squares`` fails the same run: σ̂ on a bound for 40 of the 60 s, its own Θ̂ 11.5 box
widths out, its covariance reset on 47460 samples, the arm flung to 29 rad/s.
"""

from __future__ import annotations

import math

from exosuit_control.control.estimators import EstimatorParams
from exosuit_control.trials.estimation import FIRST_LIFT_S, run_estimation
from exosuit_control.trials.plots import (
    excitation_figure,
    mismatch_figure,
    sensor_reduction_figure,
    sigma_error_figure,
)


def test_filtered_stays_bounded_for_a_minute_of_lifts_on_harsh_sensors():
    params = EstimatorParams()
    run = run_estimation('AGC filtered', 'agc', 'filtered', 3.0, 'harsh', duration_s=60.0,
                         reference='lifts', every=100)
    print(run.to_json())
    assert run.faults == 0  # never non-finite, never beyond ESTIMATE_LIMIT
    assert run.time_at_bound_s == 0.0  # no projection wind-up: σ̂ never pinned to the box
    assert run.state_outside_box <= 1.0  # the law's own hold (the widened box)
    assert run.covariance_trace_max <= 3.0 * params.covariance_max
    assert run.implausible_samples == 0 and run.peak_velocity_rad_s < 5.0
    # Bounded is not lost: σ̂ is still of the right size at the end and after the first lift.
    assert run.sigma_error_final < 0.05
    assert run.sigma_error_max_after_first_lift < 0.3
    assert len(run.time) == len(run.sigma_error) == 601 and len(run.excitation) == 601


def test_least_squares_stays_bounded_for_a_minute_of_lifts_on_harsh_sensors():
    """
    Check that least_squares on a finite-difference θ̈ stays bounded, if not accurate.

    Before its covariance resets waited (``reset_time``) and its state and covariance were
    held, noise reset P on 47 825 of the 60 000 samples, σ̂ sat on a bound for 35 s and the
    arm was flung to 30 rad/s; without the resets, its state ran to 7.7·10⁵ box widths and P
    broke until the health check threw the state away (faults).
    """
    params = EstimatorParams()
    run = run_estimation('AGC least_squares', 'agc', 'least_squares', 3.0, 'harsh',
                         duration_s=60.0, reference='lifts', every=1000)
    print(run.to_json())
    assert run.faults == 0 and run.resets < 10
    assert run.time_at_bound_s < 1.0
    assert run.state_outside_box <= 1.0
    assert run.covariance_trace_max <= 3.0 * params.covariance_max
    assert math.isfinite(run.sigma_error_final)  # reported, however far off


def test_a_run_reports_gc_without_sigma_figures_and_its_json_has_no_nan(tmp_path):
    gc = run_estimation('GC', 'gc', 'least_squares', 3.0, 'realistic', duration_s=0.5)
    doc = gc.to_json()
    assert doc['sigma_error_final'] is None and doc['state_outside_box'] is None
    assert 'time' not in doc and math.isfinite(doc['rms_human_torque_nm'])
    assert gc.sigma_error == () and FIRST_LIFT_S == 4.0
    assert doc['sigma_error_max_after_first_lift'] is None  # shorter than the first lift
    agc = [run_estimation(f'AGC {e}', 'agc', e, 3.0, s, duration_s=0.5)
           for e in ('filtered', 'gradient') for s in ('ideal', 'harsh')]
    assert math.isnan(agc[0].sigma_error_max_after_first_lift)
    paths = [sigma_error_figure([gc, *agc], tmp_path / 'sigma.png', 'σ̂'),
             excitation_figure(agc, tmp_path / 'excitation.png', 1e-4)]
    study = [{'label': label, 'payload_kg': 3.0, 'sensors': sensors,
              'summary': {'rms_human_torque_nm': torque}}
             for label, torque in (('unassisted', 8.0), ('GC', 0.1), ('GC told wrong', 4.0),
                                   ('AGC filtered', 0.2))
             for sensors in ('ideal', 'realistic')]
    paths.append(sensor_reduction_figure(study, tmp_path / 'reduction.png'))
    mismatch = [{'label': label, 'gc_error': error, 'payload_kg': 5.0, 'sensors': 'realistic',
                 'summary': {'rms_human_torque_nm': torque * (1.0 + abs(error)),
                             'metabolic_energy_j': 50.0 * (1.0 + error)}}
                for label, torque, errors in (('unassisted', 8.0, (0.0,)),
                                              ('GC told the payload', 0.1, (-0.2, 0.0, 0.2)),
                                              ('GC not told the payload', 4.0, (-0.2, 0.0, 0.2)),
                                              ('AGC filtered', 0.2, (0.0,)))
                for error in errors]
    paths.append(mismatch_figure(mismatch, tmp_path / 'mismatch.png'))
    assert all(p.stat().st_size > 10_000 for p in paths)
