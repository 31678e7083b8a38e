# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""MuscleMetabolicModel: interface, torque balance, reserve, determinism, robustness, trials."""

import dataclasses
import math
import random

from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.trials.metrics import reduction_percent
from exosuit_sim.arm import ArmParams
from exosuit_sim.energetics import HeatOptions
from exosuit_sim.human import HumanParams
from exosuit_sim.metabolics import (
    ARM26_MASS,
    ENERGY_MODELS,
    MetabolicParams,
    MetabolicSample,
    MUSCLE_NAMES,
    MuscleMetabolicModel,
    trial_energy,
)
import pytest

MODELS = {name: MuscleMetabolicModel(MetabolicParams(model=name)) for name in ENERGY_MODELS}


def test_interface_constants():
    assert ENERGY_MODELS == ('umberger2010', 'bhargava2004')
    assert MUSCLE_NAMES == ('TRIlong', 'TRIlat', 'TRImed', 'BIClong', 'BICshort', 'BRA')
    assert MetabolicParams().model == 'umberger2010'
    assert MetabolicParams().body_mass == ARM26_MASS == pytest.approx(3.398887)
    assert {f.name for f in dataclasses.fields(MetabolicSample)} >= {
        'basal', 'activation', 'maintenance', 'shortening', 'work', 'total', 'activations',
        'reserve_torque'}


@pytest.mark.parametrize('name', ENERGY_MODELS)
@pytest.mark.parametrize('angle, velocity, torque', [
    (0.0, 0.0, 0.0), (0.3, 1.2, 4.0), (1.0, -1.0, 20.0), (1.5, 0.0, -6.0), (2.2, 0.5, 30.0)])
def test_muscles_produce_the_human_torque(name, angle, velocity, torque):
    model = MODELS[name]
    solution = model.solve(angle, velocity, torque)
    sample = model.sample(angle, velocity, torque)
    assert sample.reserve_torque == 0.0
    assert solution.muscle_torque == pytest.approx(torque, abs=1e-10)
    assert sample.activations == solution.activations
    assert all(0.01 <= a <= 1.0 for a in sample.activations)
    terms = (sample.basal, sample.activation, sample.maintenance, sample.shortening,
             sample.work)
    assert sample.total == pytest.approx(math.fsum(terms), rel=1e-12)
    assert sample.basal == pytest.approx(1.2 * ARM26_MASS)
    assert sample.total >= sample.basal  # no muscle's total power is negative


def test_flexion_uses_flexors_and_extension_extensors():
    model = MODELS['umberger2010']
    flexing = model.sample(1.0, 0.0, 15.0).activations
    extending = model.sample(1.0, 0.0, -15.0).activations
    assert min(flexing[3:]) > 0.1 and max(flexing[:3]) == 0.01
    assert min(extending[:3]) > 0.1 and max(extending[3:]) == 0.01


def test_more_torque_costs_more():
    model = MODELS['umberger2010']
    totals = [model.sample(1.0, 0.0, torque).total for torque in (0.0, 5.0, 15.0, 30.0)]
    assert totals == sorted(totals) and totals[-1] > 2 * totals[0]


@pytest.mark.parametrize('name', ENERGY_MODELS)
def test_an_impossible_torque_goes_to_the_reserve(name):
    model = MODELS[name]
    for torque in (500.0, -500.0):
        solution = model.solve(1.0, 0.0, torque)
        sample = model.sample(1.0, 0.0, torque)
        assert sample.reserve_torque == pytest.approx(torque - solution.muscle_torque)
        assert abs(sample.reserve_torque) > 400.0
        assert math.copysign(1.0, sample.reserve_torque) == math.copysign(1.0, torque)
        assert 1.0 in sample.activations


def test_zero_minimum_activation_allows_silent_muscles():
    model = MuscleMetabolicModel(MetabolicParams(minimum_activation=0.0))
    acts = model.sample(1.0, 0.0, 10.0).activations
    assert acts[:3] == (0.0, 0.0, 0.0)
    assert model.solve(1.0, 0.0, 10.0).muscle_torque == pytest.approx(10.0, abs=1e-10)


def test_sample_is_deterministic_whatever_came_before():
    model = MuscleMetabolicModel(MetabolicParams())
    first = model.sample(0.8, 0.4, 12.0)
    for angle, velocity, torque in ((0.1, -2.0, -3.0), (2.0, 1.0, 40.0), (0.8, 0.4, 11.0)):
        model.sample(angle, velocity, torque)
    assert model.sample(0.8, 0.4, 12.0) == first
    assert MuscleMetabolicModel(MetabolicParams()).sample(0.8, 0.4, 12.0) == first


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize('position', range(3))
def test_non_finite_input_raises_value_error(bad, position):
    args = [1.0, 0.0, 5.0]
    args[position] = bad
    with pytest.raises(ValueError):
        MODELS['umberger2010'].sample(*args)


@pytest.mark.parametrize('name', ENERGY_MODELS)
def test_any_finite_input_gives_a_finite_sample(name):
    rng = random.Random(7)
    extremes = [0.0, -0.0, 1e-300, -1e-300, 1e6, -1e6, 1e300, -1e300, 5e-324]
    # Power grows linearly with speed: finite up to |θ̇| ~ 1e300 rad/s (see ``sample``).
    speeds = [0.0, 1e-300, -1e-300, 1e6, -1e6, 1e250, -1e250]
    cases = [(a, v, t) for a in extremes for v in speeds for t in extremes[::2]]
    cases += [(rng.uniform(-10, 10), rng.uniform(-50, 50), rng.uniform(-500, 500))
              for _ in range(300)]
    for angle, velocity, torque in cases:
        sample = MODELS[name].sample(angle, velocity, torque)
        values = (sample.total, sample.reserve_torque, *sample.activations)
        assert all(math.isfinite(v) for v in values), (angle, velocity, torque, sample)


@pytest.mark.parametrize('changes', [
    {'model': 'margaria'}, {'body_mass': -1.0}, {'body_mass': math.nan}, {'density': 0.0},
    {'slow_twitch_ratio': (0.5,) * 5}, {'slow_twitch_ratio': (1.5,) * 6},
    {'minimum_activation': 1.0}, {'heat': HeatOptions(aerobic_factor=0.0)}])
def test_bad_params_are_rejected(changes):
    with pytest.raises(ValueError):
        MetabolicParams(**changes)


def test_trial_energy_integrates_the_samples():
    samples = [(0.5 + 0.001 * k, 0.3, 5.0 + 0.01 * k) for k in range(50)]
    energy = trial_energy(samples, 0.002)
    model = MuscleMetabolicModel(MetabolicParams())
    expected = math.fsum(model.sample(*s).total for s in samples) * 0.002
    assert energy['total'] == pytest.approx(expected, rel=1e-12)
    assert energy['total'] == pytest.approx(math.fsum(
        energy[k] for k in ('basal', 'activation', 'maintenance', 'shortening', 'work')))
    assert energy['duration'] == pytest.approx(0.1)
    assert energy['samples'] == 50
    assert energy['reserve_impulse'] == 0.0
    overloaded = trial_energy([(1.0, 0.0, 300.0)] * 10, 0.001)
    assert overloaded['reserve_peak'] > 200.0
    assert overloaded['reserve_impulse'] == pytest.approx(overloaded['reserve_peak'] * 0.01)


def _trial(mode, payload):
    record = run_loop(LoopConfig(
        controller=mode, arm=ArmParams(payload_mass=payload),
        human=HumanParams(gravity_feedforward=(mode == 'none'))))
    return [(s.angle, s.velocity, s.human_torque) for s in record.samples]


def test_assistance_saves_energy_and_more_with_a_heavier_payload():
    energy = {(mode, payload): trial_energy(_trial(mode, payload), 1e-3)['total']
              for mode in ('none', 'gc') for payload in (0.0, 10.0)}
    light = reduction_percent(energy['gc', 0.0], energy['none', 0.0])
    heavy = reduction_percent(energy['gc', 10.0], energy['none', 10.0])
    assert 0.0 < light < heavy < 100.0
    assert energy['none', 10.0] > 2.0 * energy['none', 0.0]
