# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The ``filtered`` estimator: its filter, convergence without θ̈, bounds, excitation monitor.

Its filter against the continuous one, convergence without θ̈ (noise-free and noisy,
delay-aligned), boundedness under harsh noise, the excitation monitor.

No θ̈ reaches the estimator anywhere here: every regressor's first entry is NaN.
"""

import math
import random
import sys

from exosuit_control.control.controllers import AssistController, Measurement
from exosuit_control.control.estimators import (
    EstimatorParams,
    excited_projector,
    filter_coefficients,
    FilteredEstimator,
    symmetric_eigenvalues,
)
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_sim.arm import ArmParams, GRAVITY
from exosuit_sim.cable import CableParams
from exosuit_sim.human import HumanParams
from exosuit_sim.plant import PlantModel
from exosuit_sim.reference import Reference
import pytest

A = 2.0 * math.pi * EstimatorParams.filter_cutoff


def regressor(sample):
    return (math.nan, sample.velocity, GRAVITY * math.sin(sample.angle))


# -- the filter ----------------------------------------------------------------------------------
@pytest.mark.parametrize('dt', [1e-5, 1e-3, 0.05])
def test_a_ramp_is_filtered_exactly(dt):
    """
    A ramp is filtered exactly, at every sample.

    u = c·t from rest: x(t) = c·(t − (1 − e^(−a·t))/a), which the first-order hold gives
    exactly at every sample (a ramp is linear between samples).
    """
    p, beta = filter_coefficients(A, dt)
    x, u_prev = 0.0, 0.0
    for k in range(1, 201):
        t, u = k * dt, 2.5 * k * dt
        x = p * x + beta * u + (1.0 - p - beta) * u_prev
        u_prev = u
        assert x == pytest.approx(2.5 * (t + math.expm1(-A * t) / A), rel=1e-11, abs=1e-15)


def test_the_filter_coefficients_are_continuous_across_the_series():
    """β(h) is summed as a series below h = 1e-3 and in closed form above."""
    below = filter_coefficients(1.0, 1e-3 * (1.0 - 1e-12))[1]
    above = filter_coefficients(1.0, 1e-3 * (1.0 + 1e-12))[1]
    assert below == pytest.approx(above, rel=1e-11)
    assert filter_coefficients(1.0, 1e-300)[1] == pytest.approx(0.5e-300)


def plant_run(payload, dt, duration=4.0, reference=Reference()):
    """Return a noise-free arm and its samples, unassisted (the human carries gravity)."""
    arm = ArmParams(payload_mass=payload)
    plant = PlantModel(arm, CableParams(), HumanParams(gravity_feedforward=True), reference)
    sample = plant.initial()
    samples = [sample]
    for k in range(round(duration / dt)):
        sample = plant.step(sample, 0.0, dt, time=(k + 1) * dt)
        samples.append(sample)
    return arm, samples


def worst_filtered_residual(payload, dt):
    arm, samples = plant_run(payload, dt)
    est, worst = FilteredEstimator(EstimatorParams()), 0.0
    for s in samples:
        est.update(regressor(s), s.human_torque + s.assist_torque, dt)
        zf, yf = est.filtered
        worst = max(worst, abs(yf - sum(a * b for a, b in zip(zf, arm.theta))))
    return worst


@pytest.mark.parametrize('payload', [0.0, 10.0])
def test_the_filtered_regression_holds_on_the_simulated_arm(payload):
    """
    The filtered regression holds on the simulated arm, to second order in dt.

    H applied to both sides of I·θ̈ + b·θ̇ + σ·g·sin θ = τ: a·(θ̇ − Hθ̇)·I + Hθ̇·b +
    H(g·sin θ)·σ = H(τ) with no θ̈ anywhere. The torques are held over each step, so H(τ) is
    exact; θ̇ and g·sin θ are taken linear between samples, which leaves O(dt²) (θ̇ curves
    within a step: θ⃛ ~ 10³ rad/s³ at I = 0.02 kg·m²). Halving dt quarters the residual: the
    discretisation converges to the continuous identity at second order. The arm starts at
    rest, the filters in their steady state: no start-up transient.
    """
    coarse, fine = worst_filtered_residual(payload, 1e-3), worst_filtered_residual(payload, 5e-4)
    assert coarse < 5e-5  # N·m, against torques of up to ~35 N·m
    assert 3.8 < coarse / fine < 4.2


# -- convergence -------------------------------------------------------------------------------
@pytest.mark.parametrize('payload', [3.0, 10.0])
def test_sigma_converges_without_acceleration_in_the_closed_loop(payload):
    """AGC with ``filtered`` and no acceleration input, offline loop, 4 s flex."""
    arm = ArmParams(payload_mass=payload)
    record = run_loop(LoopConfig(arm=arm, estimator='filtered', acceleration_input='none'))
    assert all(record.answered)
    assert record.estimates[-1][2] == pytest.approx(arm.sigma, rel=1e-4)
    assert record.estimates[1000][2] == pytest.approx(arm.sigma, rel=0.02)


NOISE = {'velocity': 0.01, 'torque_gain': 0.1, 'torque': 0.5, 'delay': 0.02}
"""White noise on θ̇ (rad/s, standard deviation); τ_h with a gain error uniform in ±10 % and
additive white noise (N·m, standard deviation), drawn anew every sample; τ_h 20 ms late."""


def noisy_replay(payload, params, duration=4.0, reference=Reference(), noise=NOISE, seed=1,
                 align=True, offset=0.0):
    """
    Replay the samples of a noise-free closed-loop AGC trial, made noisy and late.

    ``offset`` N·m is added to τ_h (a sensor bias); the samples go through the controller
    with ``estimator.delay`` set to the delay (``align``). Return the arm, the controller
    and its outputs.
    """
    arm = ArmParams(payload_mass=payload)
    record = run_loop(LoopConfig(arm=arm, estimator='filtered', acceleration_input='none',
                                 duration=duration, reference=reference))
    rng = random.Random(seed)
    late = round(noise['delay'] * 1000.0)
    ctrl = AssistController('agc', arm, 'filtered', params, 80.0,
                            delay_steps=late if align else 0)
    samples, outputs = record.samples, []
    for k, s in enumerate(samples):
        human = samples[k - late].human_torque if k >= late else 0.0
        human = (human * (1.0 + noise['torque_gain'] * rng.uniform(-1.0, 1.0))
                 + noise['torque'] * rng.gauss(0.0, 1.0) + offset)
        velocity = s.velocity + noise['velocity'] * rng.gauss(0.0, 1.0)
        outputs.append(ctrl.update(
            Measurement(s.angle, velocity, math.nan, human, s.assist_torque), 1e-3))
    return arm, ctrl, outputs


@pytest.mark.parametrize('payload', [3.0, 10.0])
@pytest.mark.parametrize('seed', [1, 2])
def test_sigma_converges_with_noise_and_a_known_delay(payload, seed):
    """
    Zero-mean noise and a known delay, no offset to remove (``offset_time`` 0): σ̂ converges.

    With the offset removed as well σ̂ ends within 3.6 % here (3 kg, seed 1): the dead zone
    stops adaptation sooner on the smaller signal that is left once the regression's mean is
    gone.
    """
    arm, ctrl, outputs = noisy_replay(payload, EstimatorParams(noise_level=0.5, offset_time=0.0),
                                      seed=seed)
    assert outputs[-1].estimate[2] == pytest.approx(arm.sigma, rel=0.02)
    assert ctrl.estimator.faults == 0
    assert ctrl.estimator.dead_zone_samples > 0  # the dead zone is doing something


@pytest.mark.parametrize('payload', [3.0, 10.0])
@pytest.mark.parametrize('seed', [1, 2])
def test_a_constant_torque_offset_is_removed_not_read_as_gravity(payload, seed):
    """
    A constant torque offset is removed, not read as gravity.

    0.25 N·m added to every τ_h sample (realistic's bias of the τ_h estimate and load-cell
    offset), the same noisy samples otherwise (a replay: the samples do not depend on the
    assistance). Removed (the default), the offset changes σ̂ by nothing but rounding; with
    ``offset_time`` 0 it is fitted as σ·g·sin θ and moves σ̂ by (measured) +3.1 % at 3 kg,
    +1.2–1.4 % at 10 kg.
    """
    def sigma_hat(offset_time, offset):
        arm, ctrl, outputs = noisy_replay(payload, EstimatorParams(offset_time=offset_time),
                                          seed=seed, offset=offset)
        assert ctrl.estimator.faults == 0
        return outputs[-1].estimate[2] / arm.sigma

    removed = EstimatorParams.offset_time
    assert sigma_hat(removed, 0.25) == pytest.approx(sigma_hat(removed, 0.0), abs=1e-6)
    shift = sigma_hat(0.0, 0.25) - sigma_hat(0.0, 0.0)
    assert shift > (0.02 if payload == 3.0 else 0.005)


def test_without_noise_a_constant_offset_costs_nothing():
    """Noise-free closed loop with a constant 1 N·m in τ_h: removed, σ̂ is exact again."""
    zero = {'velocity': 0.0, 'torque_gain': 0.0, 'torque': 0.0, 'delay': 0.0}
    arm, ctrl, outputs = noisy_replay(3.0, EstimatorParams(), noise=zero, offset=1.0)
    assert outputs[-1].estimate[2] == pytest.approx(arm.sigma, rel=1e-4)
    assert ctrl.estimator.offset == pytest.approx(1.0, abs=1e-3)


def test_the_delay_alignment_undoes_a_known_delay():
    """
    τ_h 20 ms late and nothing else: aligned, σ̂ is as without delay; unaligned, it is off.

    Aligned, the regression is the noise-free one again; unaligned, τ_h no longer fits Z.
    """
    late_only = {'velocity': 0.0, 'torque_gain': 0.0, 'torque': 0.0, 'delay': 0.02}
    errors = []
    for align in (True, False):
        arm, _, outputs = noisy_replay(3.0, EstimatorParams(), noise=late_only, align=align)
        errors.append(abs(outputs[-1].estimate[2] / arm.sigma - 1.0))
    assert errors[0] < 1e-4
    assert errors[1] > 10.0 * errors[0]


def test_harsh_noise_for_a_minute_stays_bounded():
    """
    Ten times the noise, 60 s of lifts with rests: the estimator stays bounded.

    No divergence, no wind-up of the internal state past the widened box, the covariance
    bounded.
    """
    harsh = {'velocity': 0.1, 'torque_gain': 0.5, 'torque': 5.0, 'delay': 0.02}
    params = EstimatorParams(noise_level=5.0)
    arm, ctrl, outputs = noisy_replay(3.0, params, duration=60.0,
                                      reference=Reference(kind='lifts'), noise=harsh)
    est = ctrl.estimator
    assert est.faults == 0
    bound = 3.0 * max(1.0 / params.gain_weight, 3.0 * params.covariance_max)
    for out in outputs:
        assert all(lo <= v <= hi for v, lo, hi in zip(out.estimate, params.lower,
                                                      params.upper))
    width = [hi - lo for lo, hi in zip(params.lower, params.upper)]
    assert all(lo - w <= v <= hi + w for v, lo, hi, w in zip(est._theta, params.lower,
                                                             params.upper, width))
    p = est.covariance
    assert all(math.isfinite(v) and abs(v) <= bound for row in p for v in row)
    assert p[0][0] + p[1][1] + p[2][2] <= bound
    # Bounded is not the same as lost: σ̂ is still of the right size.
    assert outputs[-1].estimate[2] == pytest.approx(arm.sigma, rel=0.25)


# -- the excitation monitor --------------------------------------------------------------------
def test_symmetric_eigenvalues_against_known_spectra():
    rng = random.Random(3)
    for _ in range(200):
        # R = Q·diag(l)·Qᵀ for a random rotation Q (Gram–Schmidt of random vectors).
        values = sorted((rng.uniform(0.0, 10.0) for _ in range(3)), reverse=True)
        q = []
        for _ in range(3):
            v = [rng.gauss(0.0, 1.0) for _ in range(3)]
            for u in q:
                d = sum(a * b for a, b in zip(u, v))
                v = [a - d * b for a, b in zip(v, u)]
            n = math.sqrt(sum(a * a for a in v))
            q.append([a / n for a in v])
        m = tuple(tuple(sum(values[k] * q[k][i] * q[k][j] for k in range(3)) for j in range(3))
                  for i in range(3))
        assert symmetric_eigenvalues(m) == pytest.approx(tuple(values), abs=1e-9)
        projector, n, smallest = excited_projector(m, 0.5 * (values[0] + values[1]))
        assert n == 1 and smallest == pytest.approx(values[2], abs=1e-9)
        for i in range(3):
            for j in range(3):
                assert projector[i][j] == pytest.approx(q[0][i] * q[0][j], abs=1e-6)


def test_at_rest_hanging_the_excitation_is_zero_and_adaptation_frozen():
    params = EstimatorParams()
    est = FilteredEstimator(params)
    for _ in range(2000):
        est.update((math.nan, 0.0, 0.0), 0.0, 1e-3)
    assert est.excitation == 0.0 and est.excited_directions == 0
    assert est.estimate == params.initial and est.frozen == 1999


def test_held_still_flexed_only_sigma_adapts():
    """
    At rest at 45° with the load's gravity torque, only σ adapts.

    No offset is removed (``offset_time`` 0): Z_f = [0, 0, g·sin θ], the σ direction alone is
    excited; I and b stay frozen at their prior, σ̂ goes to the truth.
    """
    params, sigma = EstimatorParams(offset_time=0.0), 1.2385
    gravity = GRAVITY * math.sin(math.pi / 4.0)
    est = FilteredEstimator(params)
    for _ in range(2000):
        est.update((math.nan, 0.0, gravity), sigma * gravity, 1e-3)
    assert est.excited_directions == 1
    assert est.excitation == pytest.approx(0.0, abs=1e-12)
    inertia, damping, estimate = est.estimate
    assert (inertia, damping) == params.initial[:2]
    assert estimate == pytest.approx(sigma, rel=1e-6)


def test_held_still_with_the_offset_removed_nothing_is_excited():
    """
    Held still, a gravity torque and a constant offset cannot be told apart.

    With the offset removed (the default) no direction is excited and Θ̂ stays at its prior.
    """
    params, sigma = EstimatorParams(), 1.2385
    gravity = GRAVITY * math.sin(math.pi / 4.0)
    est = FilteredEstimator(params)
    for _ in range(2000):
        est.update((math.nan, 0.0, gravity), sigma * gravity, 1e-3)
    assert est.excited_directions == 0
    assert est.estimate == params.initial
    assert est.offset == pytest.approx(sigma * gravity - params.initial[2] * gravity)


def test_the_excitation_is_large_in_flexion_and_decays_at_rest():
    params = EstimatorParams()
    _, samples = plant_run(3.0, 1e-3, duration=14.0,
                           reference=Reference(kind='lifts', rest=10.0))  # 4 s, 10 s rest
    est = FilteredEstimator(params)
    during, after = [], []
    for k, s in enumerate(samples):
        est.update(regressor(s), s.human_torque + s.assist_torque, 1e-3)
        if 1000 <= k <= 4000:
            during.append((est.excitation, est.excited_directions))
        if k > 4000:
            after.append(est.excitation)
    assert min(e for e, _ in during) > 10.0 * params.excitation_threshold
    assert all(n == 3 for _, n in during)
    assert after[-1] < params.excitation_threshold  # ~e^(−10) of the flexion's
    frozen = est.frozen
    theta = est.estimate
    for _ in range(1000):
        est.update(regressor(samples[-1]), samples[-1].human_torque, 1e-3)
    assert est.estimate == theta and est.frozen == frozen + 1000


# -- the delay alignment and the acceleration input (every estimator) ---------------------------
@pytest.mark.parametrize('kind', ['gradient', 'least_squares', 'filtered'])
def test_a_known_delay_aligned_gives_the_on_time_estimates_bit_for_bit(kind):
    """
    τ_h d samples late, the controller told d: the estimator sees exactly the on-time samples.

    It sees them d samples later (the first d answers carry ξ = 0 and the prior).
    """
    arm, late = ArmParams(payload_mass=3.0), 20
    samples = run_loop(LoopConfig(arm=arm, duration=0.5)).samples
    on_time = AssistController('agc', arm, kind, EstimatorParams(), 80.0)
    aligned = AssistController('agc', arm, kind, EstimatorParams(), 80.0, delay_steps=late)
    expected, got = [], []
    for k, s in enumerate(samples):
        expected.append(on_time.update(Measurement(
            s.angle, s.velocity, s.acceleration, s.human_torque, s.assist_torque), 1e-3))
        human = samples[k - late].human_torque if k >= late else 0.0
        got.append(aligned.update(Measurement(
            s.angle, s.velocity, s.acceleration, human, s.assist_torque), 1e-3))
    assert all(out.prediction_error == 0.0 for out in got[:late])
    for want, out in zip(expected, got[late:]):
        assert (out.estimate, out.prediction_error) == (want.estimate, want.prediction_error)


def test_an_estimator_that_needs_the_acceleration_cannot_run_without_it():
    for kind in ('gradient', 'least_squares'):
        with pytest.raises(ValueError, match=f"estimator '{kind}' regresses on θ̈"):
            run_loop(LoopConfig(estimator=kind, acceleration_input='none', duration=0.01))
    with pytest.raises(ValueError, match='acceleration_input must be one of'):
        run_loop(LoopConfig(estimator='filtered', acceleration_input='sometimes'))


def test_without_acceleration_nothing_is_read_from_it():
    """
    With ``acceleration_input`` none, nothing is read from the acceleration stream.

    The controller joins two streams and answers every sample; the filtered estimator's trial
    is the same whether the acceleration stream exists or not.
    """
    with_topic = run_loop(LoopConfig(estimator='filtered', duration=0.5))
    without = run_loop(LoopConfig(estimator='filtered', acceleration_input='none',
                                  duration=0.5))
    assert all(without.answered)
    assert without.estimates == with_topic.estimates
    assert without.motor_commands == with_topic.motor_commands


def test_torques_of_the_float_range_s_end_of_either_sign_do_not_break_the_offset_means():
    """
    Torques at the float range's end, of either sign, do not break the offset's means.

    y_f − m_y overflows once y_f has swung from −1.7e308 to +1.7e308 while the mean still
    remembers the former (ξ was −inf here before): that sample is skipped and filters and
    means start again; ξ and the state stay finite, the estimate in its box.
    """
    params = EstimatorParams()
    est = FilteredEstimator(params)
    big = sys.float_info.max
    for k in range(2500):
        error = est.update((math.nan, 0.1, 1.0), big if k >= 2000 else -big, 1e-3)
        assert math.isfinite(error)
        assert all(math.isfinite(v) for v in est.state)
        assert all(lo <= v <= hi for v, lo, hi in zip(est.estimate, params.lower,
                                                      params.upper))
