"""Issue 11's claims through the node graph, on the suit's measured signals (lockstep trials).

The figures are the truth's (ground-truth topics); the controller saw only the `realistic`
sensors' measurements (exosuit_sim.sensors). Measured when written (seed 0, 5 kg): unassisted
RMS τ_h 13.0 N·m; GC told 20 % wrong forearm parameters and no payload 7.28 N·m (44 %
reduction); AGC with the filtered estimator 0.577 N·m (95.6 %), σ̂ within 1.9 %.
"""

from __future__ import annotations

from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.live import run_trial
from exosuit_control.trials.metrics import reduction_percent


def trial(**kw):
    summary = run_trial(TrialConfig(sensors='realistic', deployment='in-process', **kw))
    assert summary.missed_commands == 0
    return summary


def test_agc_beats_a_gc_told_the_wrong_arm_and_no_payload():
    none = trial(controller='none', payload_kg=5.0)
    wrong = trial(controller='gc', payload_kg=5.0, gc_error=0.2, gc_payload=0.0)
    agc = trial(controller='agc', estimator='filtered', payload_kg=5.0)
    gc_cut = reduction_percent(wrong.rms_human_torque_nm, none.rms_human_torque_nm)
    agc_cut = reduction_percent(agc.rms_human_torque_nm, none.rms_human_torque_nm)
    print(f'RMS tau_h reduction: GC told wrong {gc_cut:.1f} %, AGC filtered {agc_cut:.1f} %')
    assert agc_cut > gc_cut + 30.0  # measured: 95.6 % against 44.0 %
    assert agc.metabolic_energy_j < wrong.metabolic_energy_j


def test_filtered_agc_learns_sigma_from_realistic_sensors_at_10_kg():
    agc = trial(controller='agc', estimator='filtered', payload_kg=10.0)
    print(f'sigma^ {agc.sigma_hat_final:.4f} of {agc.sigma_true:.4f}, '
          f'RMS tau_h {agc.rms_human_torque_nm:.3f} N·m')
    assert agc.sigma_error_final < 0.02
    assert agc.rms_human_torque_nm < 2.0  # measured: 0.98 N·m (unassisted: ~22 N·m)
