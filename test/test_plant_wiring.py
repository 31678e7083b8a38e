# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The plant's back ends wired into the graph: one stepper, ``plant.model``, ground truth, faults.

Short lockstep trials (a few hundred steps) in-process: ``arm_plant`` and the offline loop both
drive ``harness.stepper.PlantStepper``; ``plant.model`` picks the back end and refuses what it
cannot build with one line; ``opensim_arm26`` publishes the muscles' truth and the summary
carries the probe's energy and arm26's own σ; a dynamics fault zeroes the motor and is said.
"""

from __future__ import annotations

import importlib
import math
from pathlib import Path

from exosuit_control.data.bags import decode, read_bag
from exosuit_control.harness import stepper as stepper_module
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.ros.nodes import arm_plant
from exosuit_control.ros.nodes.arm_plant import ArmPlantNode
from exosuit_control.ros.params import ParameterError
from exosuit_control.ros.recording import MUSCLE_TRUTH_TOPICS
from exosuit_control.trials.config import node_parameters, TrialConfig, TrialError
from exosuit_control.trials.live import record_trial
from exosuit_control.trials.metrics import rms
from exosuit_sim import opensim_arm26
from exosuit_sim.arm import ArmParams
from exosuit_sim.arm26_model import Arm26ModelNotFound
from exosuit_sim.metabolics import MUSCLE_NAMES
from exosuit_sim.plant import PlantModel, PlantSample
from exosuit_sim.plant_backend import make_backend, PLANT_MODELS, Rigid1Dof
from faultkit import tried
import pytest
from rclpy.parameter import Parameter

DURATION = 0.3
"""s of sim time per trial: 300 steps at 1 kHz."""


def _in_process(**fields) -> TrialConfig:
    return TrialConfig(duration_s=DURATION, deployment='in-process', **fields)


@pytest.fixture(params=PLANT_MODELS)
def plant_model(request) -> str:
    """Each back end; ``opensim_arm26`` fails the test saying how to install what it needs."""
    if request.param == 'opensim_arm26':
        request.getfixturevalue('arm26_model')
    return request.param


def test_both_drivers_step_the_one_stepper_and_agree_bit_for_bit(monkeypatch, plant_model):
    """Graph = offline loop on each back end, both of them through ``PlantStepper.hold``."""
    steps = {'count': 0}
    hold = stepper_module.PlantStepper.hold

    def counted(self, applied):
        steps['count'] += 1
        return hold(self, applied)

    monkeypatch.setattr(stepper_module.PlantStepper, 'hold', counted)
    result = record_trial(_in_process(controller='agc', payload_kg=3.0,
                                      plant_model=plant_model))
    graph_steps = steps['count']
    assert graph_steps == result.summary.steps == 300
    expected = run_loop(LoopConfig(controller='agc', arm=ArmParams(payload_mass=3.0),
                                   duration=DURATION, plant_model=plant_model))
    assert steps['count'] - graph_steps == 300  # the offline loop: the same object's step
    rec, dt_ns = result.recording, 1_000_000
    for k, sample in enumerate(expected.samples):
        joint = rec.joints[k * dt_ns]
        assert (joint.angle, joint.velocity, joint.assist_torque, joint.motor_torque) == (
            sample.angle, sample.velocity, sample.assist_torque, sample.motor_torque), k
        assert rec.human_torque[k * dt_ns] == sample.human_torque, k
    assert result.summary.sigma_hat_final == expected.estimates[-1][2]
    assert result.summary.rms_human_torque_nm == rms(
        [s.human_torque for s in expected.samples[1:]])
    assert result.summary.plant_model == plant_model
    assert math.isnan(result.summary.probe_metabolic_energy_j) == (plant_model == 'rigid_1dof')
    if plant_model != 'rigid_1dof':  # the probe's energy: the offline loop's muscle truth
        assert result.summary.probe_metabolic_energy_j == math.fsum(
            t.metabolic_power * dt_ns * 1e-9 for t in expected.ground_truth[1:])
    assert result.summary.dynamics_faults == 0


def test_a_rigid_trial_configures_the_plant_as_before():
    """The default back end is not said anywhere: parameter files and bag metadata unchanged."""
    rigid = TrialConfig()
    assert 'plant.model' not in node_parameters(rigid)['arm_plant']
    assert 'plant_model' not in rigid.to_json()
    assert TrialConfig.from_json(rigid.to_json()) == rigid
    arm26 = TrialConfig(plant_model='opensim_arm26')
    assert node_parameters(arm26)['arm_plant']['plant.model'] == 'opensim_arm26'
    assert TrialConfig.from_json(arm26.to_json()) == arm26


def test_plant_model_is_read_only_and_refuses_unknown_values(context):
    with pytest.raises(ParameterError, match='plant.model must be one of'):
        ArmPlantNode(context=context, parameter_overrides=[
            Parameter('plant.model', value='mujoco_arm')])
    node = ArmPlantNode(context=context)
    try:
        assert node.params.plant_model == PLANT_MODELS[0] == 'rigid_1dof'
        assert isinstance(node.plant.backend, Rigid1Dof)
        with tried('plant.model changed at runtime: refused, the back end kept'):
            result = node.set_parameters([Parameter('plant.model', value='opensim_arm26')])[0]
            assert not result.successful
            assert result.reason.startswith('plant.model is read-only while the node runs')
            assert isinstance(node.plant.backend, Rigid1Dof)
    finally:
        node.destroy_node()


def test_the_plant_refuses_opensim_arm26_without_opensim(context, monkeypatch):
    real = importlib.import_module

    def no_opensim(name, *args):
        if name == 'exosuit_sim.opensim_reference':
            raise ImportError("No module named 'opensim'")
        return real(name, *args)

    monkeypatch.setattr(opensim_arm26.importlib, 'import_module', no_opensim)
    with pytest.raises(ParameterError) as refused:
        ArmPlantNode(context=context, parameter_overrides=[
            Parameter('plant.model', value='opensim_arm26')])
    message = str(refused.value)
    assert '\n' not in message
    assert message.startswith('arm_plant: plant.model opensim_arm26: ')
    assert 'pip install opensim==4.6' in message and "No module named 'opensim'" in message


def test_the_plant_refuses_opensim_arm26_without_the_model_file(context, monkeypatch):
    def nowhere():
        raise Arm26ModelNotFound('no arm26.osim in osim-rl, and $EXOSUIT_ARM26_MODEL is unset')

    monkeypatch.setattr(opensim_arm26, 'arm26_model_path', nowhere)
    with pytest.raises(ParameterError) as refused:
        ArmPlantNode(context=context, parameter_overrides=[
            Parameter('plant.model', value='opensim_arm26')])
    message = str(refused.value)
    assert '\n' not in message
    assert 'has no arm26 model' in message and 'EXOSUIT_ARM26_MODEL' in message


def test_a_trial_on_opensim_arm26_without_the_model_fails_with_the_plants_line(monkeypatch):
    monkeypatch.setenv('EXOSUIT_ARM26_MODEL', '/nonexistent/arm26.osim')
    with pytest.raises(TrialError) as refused:
        record_trial(_in_process(plant_model='opensim_arm26'))
    assert str(refused.value) == (
        'arm_plant: plant.model opensim_arm26: the opensim_arm26 plant has no arm26 model: '
        'EXOSUIT_ARM26_MODEL=/nonexistent/arm26.osim is not a file')


def test_opensim_arm26_end_to_end_in_process(tmp_path: Path, arm26_model):
    """AGC at 3 kg on arm26: it tracks; summary and bag carry τ_h, σ̂, both energies."""
    config = _in_process(controller='agc', payload_kg=3.0, plant_model='opensim_arm26')
    result = record_trial(config, bag=tmp_path / 'bag')
    s = result.summary
    print(f'opensim_arm26 AGC 3 kg, {DURATION} s: RMS e {s.rms_tracking_error_rad:.4f} rad, '
          f'RMS tau_h {s.rms_human_torque_nm:.3f} N·m, sigma^ {s.sigma_hat_final:.4f} / '
          f'{s.sigma_true:.4f}, monitor {s.metabolic_energy_j:.2f} J, probe '
          f'{s.probe_metabolic_energy_j:.2f} J')
    assert s.plant_model == 'opensim_arm26' and s.missed_commands == 0
    assert s.dynamics_faults == 0 and s.dynamics_fault == ''
    assert s.samples_observed == 301
    assert s.max_tracking_error_rad < 0.05  # the muscles track the flex reference
    # arm26's own mass properties with the payload, not the rigid ArmParams.
    arm26 = opensim_arm26.OpenSimArm26(PlantModel(ArmParams(payload_mass=3.0)))
    assert s.sigma_true == arm26.equivalent_arm(3.0).sigma
    assert s.theta_true == arm26.equivalent_arm(3.0).theta != ArmParams(payload_mass=3.0).theta
    assert math.isfinite(s.sigma_hat_final) and s.rms_human_torque_nm > 0.0
    assert 0.0 < s.probe_metabolic_energy_j and 0.0 < s.metabolic_energy_j
    # The probe's energy is the recorded power over the trial.
    power = result.recording.metabolic_power
    assert len(power) == 301
    assert s.probe_metabolic_energy_j == pytest.approx(
        sum(power[k * 1_000_000] for k in range(1, 301)) * 1e-3, rel=1e-9)
    bag = read_bag(tmp_path / 'bag')
    assert set(MUSCLE_TRUTH_TOPICS) <= set(bag.topics)
    activations = bag.on('/ground_truth/activations')
    assert len(activations) == 301 and len(bag.on('/ground_truth/metabolic_power')) == 301
    last = decode(bag.topics['/ground_truth/activations'].msgtype, activations[-1].data)
    assert tuple(last.name) == MUSCLE_NAMES
    assert all(0.0 < a <= 1.0 for a in last.position)
    assert bag.on('/ground_truth/human_torque') and bag.on('/agc/estimate')
    assert bag.on('/metabolic/energy')


class NotFiniteAt:
    """A back end whose state turns NaN at one step (a diverged integrator)."""

    def __init__(self, model: PlantModel, step: int, name: str = 'rigid_1dof') -> None:
        self.inner, self.at, self.steps = make_backend(name, model), step, 0

    def __getattr__(self, name: str):
        """Return the inner back end's ``truth`` and the rest (a muscle back end's truth)."""
        return getattr(self.inner, name)

    @property
    def model(self) -> PlantModel:
        return self.inner.model

    def configure(self, model: PlantModel) -> None:
        self.inner.configure(model)

    def initial(self, time=0.0, state=None) -> PlantSample:
        return self.inner.initial(time, state)

    def step(self, sample, motor_torque, dt, time=None) -> PlantSample:
        self.steps += 1
        nxt = self.inner.step(sample, motor_torque, dt, time)
        if self.steps == self.at:
            return PlantSample(**{**nxt.__dict__, 'angle': math.nan, 'velocity': math.nan})
        return nxt


FAULT_STEP = 150


def test_a_not_finite_state_zeroes_the_motor_offline(plant_model):
    config = LoopConfig(controller='gc', arm=ArmParams(payload_mass=5.0), duration=DURATION,
                        plant_model=plant_model)
    backend = NotFiniteAt(PlantModel(config.arm, config.cable, config.human, config.reference),
                          FAULT_STEP, plant_model)
    record = run_loop(config, backend=backend)
    assert record.dynamics_faults == 1
    assert 'not finite' in record.dynamics_fault and 't=0.15 s' in record.dynamics_fault
    assert len(record.samples) == 301
    assert all(math.isfinite(s.angle) for s in record.samples)
    # Sample k holds the torque applied over step k − 1: assisted before, zero right after.
    assert record.samples[FAULT_STEP - 1].motor_torque > 0.0
    assert record.samples[FAULT_STEP + 1].motor_torque == 0.0
    assert record.samples[FAULT_STEP + 2].motor_torque > 0.0  # back at once: no lock-out


def test_a_not_finite_state_in_the_graph_is_reported_and_summarised(monkeypatch, plant_model):
    def faulty(name, model):
        assert name == plant_model
        return NotFiniteAt(model, FAULT_STEP, name)

    monkeypatch.setattr(arm_plant, 'make_backend', faulty)
    with tried('plant state not finite: motor zeroed, reported, the trial goes on'):
        result = record_trial(_in_process(controller='gc', payload_kg=5.0,
                                          plant_model=plant_model))
        s = result.summary
        assert s.dynamics_faults == 1 and 'not finite' in s.dynamics_fault
        assert s.samples_observed == 301 and s.missed_commands == 0
        joints = result.recording.joints
        assert joints[(FAULT_STEP + 1) * 1_000_000].motor_torque == 0.0
        assert joints[(FAULT_STEP - 1) * 1_000_000].motor_torque > 0.0
        assert joints[(FAULT_STEP + 2) * 1_000_000].motor_torque > 0.0
        plant = result.recording.diagnostics['arm_plant']
        assert 'plant dynamics fault' in plant['_message']
    assert make_backend('rigid_1dof', PlantModel()) is not None  # the real one untouched
