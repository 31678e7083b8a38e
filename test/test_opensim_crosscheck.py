# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Our trial energy against OpenSim's own metabolic probes on the same inputs (opensim extra).

Same kinematics (the unassisted trial of ``run_loop``) and the same activations (our load
sharing) go to arm26 in OpenSim, with rigid-tendon muscles and the payload welded to the hand;
its Umberger2010 and Bhargava2004 probes give the energy. The basal rate uses OpenSim's system
mass (arm26 plus payload) on both sides.
"""

from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.trials.metrics import rms
from exosuit_sim.arm import ArmParams
from exosuit_sim.human import HumanParams
from exosuit_sim.metabolics import (
    ARM26,
    ENERGY_MODELS,
    MetabolicParams,
    MuscleMetabolicModel,
    trial_energy,
)
from exosuit_sim.opensim_reference import opensim_trial_energy, OpenSimMetabolics
import pytest

DT = 1e-3
TOLERANCE = 0.10


@pytest.fixture(scope='module', params=[0.0, 10.0], ids=['0kg', '10kg'])
def trial(request, arm26_model):
    payload = request.param
    record = run_loop(LoopConfig(controller='none', arm=ArmParams(payload_mass=payload),
                                 human=HumanParams(gravity_feedforward=True)))
    kinematics = [(s.angle, s.velocity, s.human_torque) for s in record.samples]
    reference = OpenSimMetabolics(arm26_model, payload)
    sharing = MuscleMetabolicModel(MetabolicParams())
    inputs = [(a, v, sharing.sample(a, v, t).activations) for a, v, t in kinematics]
    return payload, kinematics, inputs, reference, opensim_trial_energy(inputs, DT, reference)


@pytest.mark.parametrize('energy_model', ENERGY_MODELS)
def test_trial_energy_within_ten_percent_of_opensim(trial, energy_model):
    _, kinematics, _, reference, opensim_energy = trial
    ours = trial_energy(kinematics, DT, MetabolicParams(model=energy_model,
                                                        body_mass=reference.system_mass))
    theirs = opensim_energy[energy_model]
    assert ours['reserve_peak'] == 0.0
    assert ours['basal'] == pytest.approx(theirs['basal'], rel=1e-9)
    assert ours['total'] == pytest.approx(theirs['total'], rel=TOLERANCE)
    # The muscles' part alone, without the basal rate both sides share.
    assert ours['total'] - ours['basal'] == pytest.approx(
        theirs['total'] - theirs['basal'], rel=TOLERANCE)


def test_heat_terms_agree_with_opensims_single_term_probes(trial):
    _, kinematics, _, reference, opensim_energy = trial
    umberger = trial_energy(kinematics, DT, MetabolicParams(model='umberger2010'))
    bhargava = trial_energy(kinematics, DT, MetabolicParams(model='bhargava2004'))
    # Bhargava's activation heat depends on the excitations alone: the same on both sides.
    assert bhargava['activation'] == pytest.approx(
        opensim_energy['bhargava2004']['activation'], rel=1e-6)
    # Umberger's activation-maintenance heat also depends on f_L (fibres past l_o), where
    # OpenSim's Millard curve and our Thelen curve differ a little.
    assert umberger['activation'] + umberger['maintenance'] == pytest.approx(
        opensim_energy['umberger2010']['activation'], rel=0.05)
    # Shortening heat depends on fibre force, the curves' differences show most here.
    for name, ours in (('umberger2010', umberger), ('bhargava2004', bhargava)):
        assert ours['shortening'] == pytest.approx(
            opensim_energy[name]['shortening'], rel=0.25)


def test_same_fibre_kinematics_and_similar_muscle_torque(trial):
    _, kinematics, inputs, reference, _ = trial
    model = MuscleMetabolicModel(MetabolicParams())
    optimal = [m.optimal_fiber_length for m in ARM26.muscles]
    errors, torques = [], []
    for (angle, velocity, torque), (_, _, activations) in list(zip(kinematics, inputs))[::40]:
        ours = model.solve(angle, velocity, torque)
        theirs = reference.muscle_state(angle, velocity, activations)
        lengths = [i.norm_fibre_length * lo for i, lo in zip(ours.instants, optimal)]
        assert lengths == pytest.approx(theirs['fibre_length'], abs=1e-6)
        assert [i.fibre_velocity for i in ours.instants] == pytest.approx(
            theirs['fibre_velocity'], abs=2e-4)
        # OpenSim's Millard curves differ from our Thelen ones: same activations, similar
        # (not equal) torque.
        errors.append(sum(r * f for r, f in zip(theirs['moment_arm'], theirs['tendon_force']))
                      - ours.muscle_torque)
        torques.append(ours.muscle_torque)
    assert rms(errors) < 0.15 * rms(torques)
