# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The ``opensim_arm26`` back end: OpenSim's arm26 driven by a muscle human and the exosuit cable.

Each test is a few seconds of simulated time at 1 kHz. The checks that would catch a wrong
co-simulation: without muscles (the human's torque applied as a torque) it reproduces the rigid
1-DOF model with arm26's own inertia and mass properties; an inverse-dynamics solve in a model
built here, apart from the back end, gives back the published τ_h + τ_a; the work of muscles and
cable is the change of the arm's energy.
"""

from __future__ import annotations

import math

from exosuit_control.control.envelope import envelope_for
from exosuit_sim.arm import ArmParams, ArmState, GRAVITY
from exosuit_sim.cable import assist_torque, extension, gain, moment_arm
from exosuit_sim.human import HumanParams
from exosuit_sim.opensim_arm26 import Arm26Options, OpenSimArm26
from exosuit_sim.plant import PlantModel
from exosuit_sim.plant_backend import ARM26_ELBOW_RANGE, make_backend, PlantDynamicsFault
from exosuit_sim.reference import Reference
import pytest

DT = 1e-3
TRACKING_RMS = 0.02
WIDE_RANGE = (-math.pi / 2 - 0.3, math.radians(130.0))
"""paper_sine hyperextends to −90°, beyond arm26's 0–130°: its trials get a wider stop."""


def _model(reference='flex', payload=0.0, assisted=False, payload_step=None):
    return PlantModel(arm=ArmParams(payload_mass=payload),
                      human=HumanParams(gravity_feedforward=not assisted),
                      reference=Reference(reference), payload_step=payload_step)


def _gravity_compensation(backend):
    """τ_m that makes τ_a the arm's true gravity moment (GC told the truth), 0 below θ = 0."""
    def motor(sample):
        arm = backend.equivalent_arm()
        g = gain(sample.angle, sample.motor_velocity, backend.model.cable)
        torque = arm.sigma * GRAVITY * math.sin(sample.angle)
        return max(0.0, torque / g) if g > 0.0 else 0.0
    return motor


def _run(backend, seconds, motor=None):
    sample = backend.initial()
    samples, truths = [sample], [backend.truth]
    for k in range(round(seconds / DT)):
        sample = backend.step(sample, motor(sample) if motor else 0.0, DT, time=(k + 1) * DT)
        samples.append(sample)
        truths.append(backend.truth)
    return samples, truths


def _rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values))


@pytest.fixture(scope='module')
def arm(arm26_model):
    return OpenSimArm26(_model(payload=3.0), Arm26Options(model_path=arm26_model))


def test_the_elbow_range_the_envelope_is_set_from_is_the_model_files(arm):
    """
    Check ``ARM26_ELBOW_RANGE`` against the model file's elbow range.

    It is what the motor stage's default envelope keeps inside, with no OpenSim loaded; the
    envelope's default flexion end is below it by the rigid default's margin (150° − 2.5 rad).
    """
    assert arm.elbow_range == ARM26_ELBOW_RANGE
    assert envelope_for('opensim_arm26').rom_upper == pytest.approx(
        2.26892803 - (math.radians(150.0) - 2.5), abs=1e-6)
    assert envelope_for('rigid_1dof').rom_upper == 2.5


def test_the_cable_path_follows_h_and_its_moment_arm_over_the_elbows_range(arm):
    """
    Over 0-126°: at 2·(90° − atan(a/b)) = 126.9° the paper's two strap points meet.

    There 2b + h(θ) reaches 0 and then goes negative; the path in OpenSim (a real distance)
    grows again, its moment arm turns negative. Table 2's straps cannot reach that far.
    """
    cable = arm.model.cable
    rest, _ = arm.cable_path(0.0)
    assert rest == pytest.approx(2.0 * cable.strap_distance, abs=1e-9)
    meet = 2.0 * (math.pi / 2.0 - math.atan2(cable.strap_half_width, cable.strap_distance))
    assert math.degrees(meet) == pytest.approx(126.87, abs=0.01)
    assert arm.cable_path(meet + 0.01)[1] < 0.0 < moment_arm(meet + 0.01, cable)
    for degrees in range(0, 127):
        angle = math.radians(degrees)
        length, lever = arm.cable_path(angle)
        assert abs(length - rest - extension(angle, cable)) < 1e-3, degrees
        assert lever == pytest.approx(moment_arm(angle, cable), rel=0.01), degrees


@pytest.fixture(scope='module')
def assisted_trial(arm26_model):
    """Run flex at 3 kg, GC told the truth, muscles and cable, for 2 s (the arm up to 90°)."""
    backend = OpenSimArm26(_model(payload=3.0, assisted=True),
                           Arm26Options(model_path=arm26_model))
    samples, truths = _run(backend, 2.0, _gravity_compensation(backend))
    return backend, samples, truths


def test_tau_a_from_opensim_is_the_cable_models_for_the_same_motor_torque(assisted_trial):
    backend, samples, _ = assisted_trial
    cable = backend.model.cable
    checked = 0
    for before, after in zip(samples, samples[1:]):
        if after.motor_torque > 0.0:
            ours = assist_torque(after.motor_torque, after.angle, before.motor_velocity, cable)
            assert after.assist_torque == pytest.approx(ours, rel=0.01)
            checked += 1
    assert checked > 1000


def test_published_torques_make_arm26s_own_equation_of_motion(assisted_trial):
    """I·θ̈ + σ·g·sin θ = τ_h + τ_a (+ the stop's) at each sample, I, σ arm26's, θ̈ OpenSim's."""
    backend, samples, truths = assisted_trial
    arm = backend.equivalent_arm()
    worst = max(abs(arm.inertia * s.acceleration + arm.sigma * GRAVITY * math.sin(s.angle)
                    - s.human_torque - s.assist_torque - t.limit_torque)
                for s, t in zip(samples[1:], truths[1:]))
    peak = max(abs(s.human_torque + s.assist_torque) for s in samples)
    assert worst < 1e-6 * peak


def test_inverse_dynamics_of_the_recorded_trial_gives_back_tau_h_plus_tau_a(
        assisted_trial, arm26_model):
    """A model built here (arm26, payload welded at the same point, no muscles or cable)."""
    backend, samples, truths = assisted_trial
    from exosuit_sim.opensim_reference import opensim
    model = opensim.Model(str(arm26_model))
    model.setGravity(opensim.Vec3(0.0, -GRAVITY, 0.0))
    payload = opensim.Body('payload', backend.model.arm.payload_mass, opensim.Vec3(0.0),
                           opensim.Inertia(0.0))
    model.addBody(payload)
    model.addJoint(opensim.WeldJoint(
        'weld', model.getBodySet().get('r_ulna_radius_hand'),
        opensim.Vec3(*backend.payload_point), opensim.Vec3(0.0), payload,
        opensim.Vec3(0.0), opensim.Vec3(0.0)))
    state = model.initSystem()
    muscles = model.getMuscles()
    for i in range(muscles.getSize()):
        muscles.get(i).setAppliesForce(state, False)
    shoulder = model.getCoordinateSet().get('r_shoulder_elev')
    elbow = model.getCoordinateSet().get('r_elbow_flex')
    solver = opensim.InverseDynamicsSolver(model)
    errors, torques = [], []
    for sample, truth in zip(samples[1::10], truths[1::10]):
        shoulder.setValue(state, 0.0, False)
        elbow.setValue(state, sample.angle, False)
        shoulder.setSpeedValue(state, 0.0)
        elbow.setSpeedValue(state, sample.velocity)
        model.realizeVelocity(state)
        accelerations = opensim.Vector(state.getNU(), 0.0)
        accelerations.set(1, sample.acceleration)
        generalised = solver.solve(state, accelerations)
        torque = sample.human_torque + sample.assist_torque + truth.limit_torque
        errors.append(generalised.get(1) - torque)
        torques.append(torque)
    assert state.getNU() == 2
    peak = max(abs(t) for t in torques)
    assert max(abs(e) for e in errors) < 0.01 * peak
    assert _rms(errors) < 0.01 * _rms(torques)


def test_muscle_and_cable_work_is_the_arms_change_of_energy(assisted_trial):
    _, samples, truths = assisted_trial
    # The arm's energy (kinetic, gravity, the stop's spring) plus what the stop's damping took.
    energy = [t.kinetic_energy + t.potential_energy + t.dissipated_energy for t in truths]
    work, worst = 0.0, 0.0
    for k in range(1, len(samples)):
        before, after = samples[k - 1], samples[k]
        power_before = (before.human_torque + before.assist_torque) * before.velocity
        power_after = (after.human_torque + after.assist_torque) * after.velocity
        work += 0.5 * (power_before + power_after) * DT
        worst = max(worst, abs(work - (energy[k] - energy[0])))
    gained = energy[-1] - energy[0]
    assert gained > 5.0  # the 3 kg payload and forearm raised to 90°
    assert worst < 0.01 * gained
    assert work == pytest.approx(gained, rel=0.01)


def test_the_muscles_activations_and_metabolic_power_are_reported(assisted_trial):
    _, _, truths = assisted_trial
    for truth in truths:
        assert all(0.0 < a <= 1.0 for a in truth.activations)
        assert all(0.0 <= u <= 1.0 for u in truth.excitations)
        assert math.isfinite(truth.metabolic_power) and truth.metabolic_power > 0.0
    assert max(max(t.activations) for t in truths) > 0.02  # the muscles do work


@pytest.mark.parametrize('payload', [5.0])
@pytest.mark.parametrize('assisted', [False, True], ids=['unassisted', 'gc'])
def test_without_muscles_it_is_the_rigid_model_with_arm26s_own_mass_properties(
        arm26_model, payload, assisted):
    backend = OpenSimArm26(_model(payload=payload, assisted=assisted),
                           Arm26Options(model_path=arm26_model, muscles=False, accuracy=1e-7))
    rigid = PlantModel(arm=backend.equivalent_arm(), human=backend.model.human,
                       reference=backend.model.reference, cable=backend.model.cable)
    motor = _gravity_compensation(backend) if assisted else None
    ours = backend.initial()
    theirs = rigid.initial()
    worst = 0.0
    for k in range(4000):
        ours = backend.step(ours, motor(ours) if motor else 0.0, DT, time=(k + 1) * DT)
        theirs = rigid.step(theirs, motor(theirs) if motor else 0.0, DT, time=(k + 1) * DT)
        worst = max(worst, abs(ours.angle - theirs.angle))
        # The same torques, but for the cable: the rigid model holds τ_a = G(θ_k)·τ_m over the
        # step, OpenSim holds the tension and r(θ) changes along the step (< 5 mN·m here).
        assert ours.human_torque == pytest.approx(theirs.human_torque, abs=5e-3)
    assert worst < 1e-4
    assert abs(ours.velocity - theirs.velocity) < 1e-3


TRACKING = [  # bench/opensim_arm26.py --tracking runs every reference at 0/3/5/10 kg, both ways
    ('flex', 0.0, False), ('flex', 10.0, True), ('lifts', 5.0, False),
    ('paper_sine', 0.0, False),
]


@pytest.mark.parametrize(('reference', 'payload', 'assisted'), TRACKING,
                         ids=[f'{r}-{p:g}kg-{"gc" if a else "unassisted"}'
                              for r, p, a in TRACKING])
def test_the_muscle_driven_human_tracks_the_reference(
        arm26_model, reference, payload, assisted):
    seconds = 6.0 if reference == 'lifts' else 4.0
    wide = WIDE_RANGE if reference == 'paper_sine' else None
    backend = OpenSimArm26(_model(reference, payload, assisted),
                           Arm26Options(model_path=arm26_model, elbow_range=wide))
    samples, truths = _run(backend, seconds, _gravity_compensation(backend) if assisted else None)
    error = _rms([s.angle - s.reference.angle for s in samples])
    print(f'{reference} {payload:g} kg {"gc" if assisted else "unassisted"}: '
          f'RMS angle error {error:.2e} rad')
    assert error <= TRACKING_RMS
    assert max(abs(t.reserve_torque) for t in truths[1000:]) == 0.0


def test_paper_sine_at_10kg_misses_only_where_the_start_asks_more_than_the_muscles_have(
        arm26_model):
    """
    θ̇^r(0) = θ_max·ω with the arm at rest: the tracking law asks more than six muscles give.

    Over the whole 4 s the RMS error is 0.036 rad (bench/opensim_arm26.py --tracking); from
    0.5 s on, the muscles within their bounds, it is within the 0.02 rad of the other trials.
    """
    backend = OpenSimArm26(_model('paper_sine', 10.0),
                           Arm26Options(model_path=arm26_model, elbow_range=WIDE_RANGE))
    samples, truths = _run(backend, 4.0)
    errors = [s.angle - s.reference.angle for s in samples]
    start = round(0.5 / DT)
    assert max(t.reserve_torque for t in truths[:start]) > 1.0
    assert all(t.reserve_torque == 0.0 for t in truths[start:])
    assert _rms(errors[start:]) <= TRACKING_RMS


def test_a_payload_step_and_a_live_payload_change_carry_the_state_over(arm26_model):
    backend = OpenSimArm26(_model(payload=0.0, payload_step=(0.3, 5.0)),
                           Arm26Options(model_path=arm26_model))
    sample = backend.initial()
    masses = []
    previous = sample.angle
    for k in range(900):
        if k == 600:
            backend.configure(_model(payload=2.0))  # a live change: 2 kg from here on
        before = backend.truth
        sample = backend.step(sample, 0.0, DT, time=(k + 1) * DT)
        payload = 5.0 if 300 <= k < 600 else 2.0 if k >= 600 else 0.0
        masses.append(payload)
        arm = backend.equivalent_arm(payload)
        residual = (arm.inertia * sample.acceleration
                    + arm.sigma * GRAVITY * math.sin(sample.angle)
                    - sample.human_torque - sample.assist_torque - backend.truth.limit_torque)
        assert abs(residual) < 1e-6 * max(1.0, abs(sample.human_torque)), k
        # Fibres and activations carry over: no jump in the muscles' state at a change.
        if k in (300, 600):
            # A reset would drop every activation to a_min (0.01); Thelen's deactivation
            # (τ_deact = 40 ms) lets one fall by at most dt·a·(0.5 + 1.5a)/τ_deact in a step.
            after = backend.truth
            assert max(before.activations) > 0.015, k
            assert all(a > b - 1.1 * DT * b * (0.5 + 1.5 * b) / 0.04
                       for a, b in zip(after.activations, before.activations)), k
            assert abs(sample.angle - previous) < 0.01, k
        previous = sample.angle
    assert abs(sample.angle - sample.reference.angle) < 0.02


def test_a_non_finite_initial_state_is_a_dynamics_fault(arm):
    with pytest.raises(PlantDynamicsFault, match='not finite'):
        arm.initial(0.0, ArmState(math.nan, 0.0))
    assert arm.initial().angle == 0.0  # and it starts again


def test_an_absurd_motor_torque_is_a_dynamics_fault_not_a_hang(arm):
    """1e9 N·m flings the arm past every stop: refused after the step, not integrated on."""
    sample = arm.initial()
    with pytest.raises(PlantDynamicsFault, match='envelope'):
        for _ in range(3):
            sample = arm.step(sample, 1e9, DT)
    with pytest.raises(ValueError, match='returned last'):
        arm.step(sample, 0.0, DT)  # nothing more until it starts again
    assert arm.initial().angle == 0.0


def test_an_integrator_failure_is_a_dynamics_fault(arm, monkeypatch):
    """A SimTK exception reaches Python as RuntimeError; the back end names the step."""
    sample = arm.initial()

    class Failing:
        def integrate(self, time):
            raise RuntimeError('SimTK Exception thrown at Integrator.cpp: step size too small')

    monkeypatch.setattr(arm, '_manager', Failing())
    with pytest.raises(PlantDynamicsFault, match='integration to t=0.001 failed'):
        arm.step(sample, 0.0, DT)
    assert arm.initial().angle == 0.0


def test_a_motor_torque_nan_is_no_torque_as_in_the_rigid_model(arm):
    sample = arm.initial()
    sample = arm.step(sample, math.nan, DT)
    assert sample.assist_torque == 0.0 and sample.motor_torque == 0.0


def test_step_needs_the_sample_it_returned_last(arm):
    first = arm.initial()
    arm.step(first, 0.0, DT)
    with pytest.raises(ValueError, match='returned last'):
        arm.step(first, 0.0, DT)


def test_make_backend_builds_the_opensim_back_end(arm26_model, monkeypatch):
    monkeypatch.setenv('EXOSUIT_ARM26_MODEL', str(arm26_model))
    backend = make_backend('opensim_arm26', _model())
    assert isinstance(backend, OpenSimArm26)
    assert backend.initial().angle == 0.0
