# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Issue 11's claims through the node graph, on the suit's measured signals (lockstep trials).

The figures are the truth's (ground-truth topics); the controller saw only the `realistic`
sensors' measurements (exosuit_sim.sensors). Measured when written (seed 0, 5 kg): unassisted
RMS τ_h 13.0 N·m; GC told 20 % wrong forearm parameters and no payload 7.28 N·m (44 %
reduction); AGC with the filtered estimator 95.6 % (94.7 % since it removes the sensors'
constant offset, which costs it some speed in the first lift).
"""

from __future__ import annotations

from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.trials.config import TrialConfig
from exosuit_control.trials.live import run_trial
from exosuit_control.trials.metrics import reduction_percent
from exosuit_sim.arm import ArmParams
from exosuit_sim.sensors import SENSOR_PRESETS
import pytest
import table2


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
    assert agc_cut > gc_cut + 30.0  # measured: 94.7 % against 44.0 %
    assert agc.metabolic_energy_j < wrong.metabolic_energy_j


@pytest.mark.parametrize(('payload', 'seed'), [(3.0, 0), (3.0, 1), (10.0, 0)])
def test_filtered_agc_learns_sigma_from_realistic_sensors(payload, seed):
    """
    The acceptance: σ̂ within 2 % of σ at the end of the 4 s trial, on realistic sensors.

    ``exosuit-trial --controller agc --estimator filtered --sensors realistic --payload 3``
    (and 10), σ̂ read from the summary as the JSON has it. Measured: 0.96 % and 0.80 % at
    3 kg (seeds 0, 1; 3.5 % at seed 0 before the offset was removed), 0.01 % at 10 kg.
    """
    doc = trial(controller='agc', estimator='filtered', payload_kg=payload, seed=seed).to_json()
    error = abs(doc['sigma_hat_final'] / doc['sigma_true'] - 1.0)
    print(f"sigma^ {doc['sigma_hat_final']:.4f} of {doc['sigma_true']:.4f} ({100 * error:.2f} %),"
          f" RMS tau_h {doc['rms_human_torque_nm']:.3f} N·m")
    assert doc['sigma_true'] == pytest.approx(table2.sigma(payload), rel=1e-12)
    assert error < 0.02
    assert doc['rms_human_torque_nm'] < (1.0 if payload == 3.0 else 2.0)  # ~22 unassisted


def test_filtered_agc_learns_sigma_over_seeds_offline():
    """
    The same over more noise draws, in the offline loop.

    The offline loop is the graph's trial bit for bit (test_graph.py): seeds 2–4 at 3 kg,
    1–2 at 10 kg (those above run through the graph). Measured: 0.37 / 0.06 / 0.44 % and
    0.02 / 0.18 %; over seeds 0–9, at most 1.03 % (3 kg) and 0.20 % (10 kg).
    """
    preset = SENSOR_PRESETS['realistic']
    worst = {}
    for payload, seeds in ((3.0, (2, 3, 4)), (10.0, (1, 2))):
        arm = ArmParams(payload_mass=payload)
        for seed in seeds:
            record = run_loop(LoopConfig(arm=arm, estimator='filtered', sensors=preset,
                                         seed=seed, estimator_delay=preset.human_torque_delay))
            error = abs(record.estimates[-1][2] / table2.sigma(payload) - 1.0)
            worst[payload] = max(worst.get(payload, 0.0), error)
    print(f'worst sigma^ error: {worst}')
    assert all(e < 0.02 for e in worst.values())
