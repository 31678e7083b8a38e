# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Estimators: the discrete laws against hand-computed steps, stability and convergence."""

import math
import random

from exosuit_control.control.controllers import AssistController, Measurement
from exosuit_control.control.estimators import (
    EstimatorParams,
    GradientEstimator,
    LeastSquaresEstimator,
    make_estimator,
)
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_sim.arm import ArmParams, GRAVITY
import pytest
import table2

TRUE = (0.0201, 0.0, 1.2385)


def samples(count, seed=1):
    """Exact (Z, y) pairs of the arm: y = Z·Θ for random, well-excited regressors."""
    rng = random.Random(seed)
    for _ in range(count):
        z = (rng.uniform(-400, 400), rng.uniform(-3, 3), GRAVITY * math.sin(rng.uniform(0, 2)))
        yield z, sum(a * b for a, b in zip(z, TRUE))


def test_gradient_step_is_the_implicit_euler_solution():
    est = GradientEstimator(EstimatorParams())
    z, y, dt = (2.0, 1.0, 3.0), 5.0, 0.01
    xi = est.update(z, y, dt)
    assert xi == pytest.approx(5.0 - 0.1 * 6.0)
    # Implicit Euler: Θ⁺ = Θ + dt·Γ·Zᵀ·(y − Z·Θ⁺), Γ = 1/0.05 = 20.
    theta = est.estimate
    residual = y - sum(a * b for a, b in zip(z, theta))
    for i in range(3):
        assert theta[i] == pytest.approx(0.1 + dt * 20.0 * z[i] * residual, rel=1e-12)


def test_explicit_euler_would_diverge_where_the_implicit_law_does_not():
    """With θ̈ ~ 400 rad/s², dt·Γ·|Z|² ≫ 2 at 1 kHz: the explicit law blows up, ours decays."""
    dt, gamma = 1e-3, 20.0
    explicit = [0.1, 0.1, 0.1]
    implicit = GradientEstimator(EstimatorParams(upper=(1e9, 1e9, 1e9), lower=(-1e9,) * 3))
    for z, y in samples(200):
        xi = y - sum(a * b for a, b in zip(z, explicit))
        explicit = [t + dt * gamma * zi * xi for t, zi in zip(explicit, z)]
        implicit.update(z, y, dt)
    assert not all(abs(v) < 1e6 for v in explicit)
    assert all(abs(v - t) < 0.5 for v, t in zip(implicit.estimate, TRUE))


@pytest.mark.parametrize('dt', [1e-4, 1e-3, 1e-2, 1.0])
def test_gradient_lyapunov_function_never_increases(dt):
    est = GradientEstimator(EstimatorParams(max_dt=1.0))  # the law itself, at every dt

    def lyapunov():
        return sum(0.05 * (t - e) ** 2 for t, e in zip(TRUE, est.estimate))

    last = lyapunov()
    for z, y in samples(300):
        est.update(z, y, dt)
        now = lyapunov()
        assert now <= last + 1e-15
        last = now


def test_least_squares_first_step_by_hand():
    est = LeastSquaresEstimator(EstimatorParams(forgetting_time=1.0, max_dt=1.0))
    z, y, dt = (1.0, 0.0, 0.0), 1.0, 1.0
    lam = math.exp(-1.0)
    xi = est.update(z, y, dt)
    assert xi == pytest.approx(0.9)
    k = 20.0 / (lam + 20.0)
    assert est.estimate == pytest.approx((0.1 + k * 0.9, 0.1, 0.1))
    p = est.covariance
    assert p[0][0] == pytest.approx((20.0 - k * 20.0) / lam)
    assert p[1][1] == pytest.approx(20.0 / lam)


def test_least_squares_converges_to_the_truth():
    est = LeastSquaresEstimator(EstimatorParams())
    for z, y in samples(1000):
        est.update(z, y, 1e-3)
    # What is left is the prior P(0)⁻¹ = Λ, forgotten at the rate 1/T_f.
    assert est.estimate == pytest.approx(TRUE, abs=1e-5)


def test_covariance_stays_bounded_without_excitation():
    params = EstimatorParams(covariance_max=50.0, covariance_min=0.01)
    est = LeastSquaresEstimator(params)
    for _ in range(20000):  # 20 s of a motionless arm at 1 kHz: nothing to learn from
        est.update((0.0, 0.0, 0.0), 0.0, 1e-3)
    p = est.covariance
    assert p[0][0] + p[1][1] + p[2][2] <= 3 * 50.0 + 1e-9
    for z, y in samples(500):
        est.update(z, y, 1e-3)
        assert min(est.covariance[i][i] for i in range(3)) >= 0.01


def test_a_regression_of_noise_neither_breaks_the_covariance_nor_winds_up():
    """
    Check that RLS on an arm that barely moves and a biased torque stays a covariance.

    What harsh sensors feed ``least_squares`` in the rests between lifts: θ̈ from a finite
    difference of a noisy gyro, θ̇ and g·sin θ near zero, τ with a 1 N·m bias. The subtractive
    update lost P's symmetry and semi-definiteness in rounding, its off-diagonal entries grew
    by 1/λ a sample, and the health check threw the state away (one fault in these 30 s).
    """
    rng = random.Random(1)
    est = LeastSquaresEstimator(EstimatorParams(reset_error=0.0))
    width = [hi - lo for lo, hi in zip(est._params.lower, est._params.upper)]
    for _ in range(30000):
        z = (rng.gauss(0.0, 30.0), rng.gauss(0.0, 0.02), GRAVITY * rng.gauss(0.0, 0.01))
        est.update(z, 1.0 + rng.gauss(0.0, 2.0), 1e-3)
        p = est.covariance
        for i, j in ((0, 1), (0, 2), (1, 2)):
            assert p[i][j] == p[j][i] or abs(p[i][j]) <= math.sqrt(p[i][i] * p[j][j])
    assert est.faults == 0
    assert all(lo - w <= v <= hi + w for v, lo, hi, w in zip(
        est.state, est._params.lower, est._params.upper, width))  # no wind-up


def test_a_covariance_reset_waits_for_reset_time():
    """A large prediction error resets P only once it has lasted ``reset_time``."""
    est = LeastSquaresEstimator(EstimatorParams(reset_error=1.0, reset_time=0.005))
    big, small = ((0.0, 0.0, 1.0), 100.0), ((0.0, 0.0, 0.0), 0.0)
    for _ in range(4):  # 4 ms of a large error
        est.update(*big, 1e-3)
    est.update(*small, 1e-3)  # one small one: the count starts again
    for _ in range(4):
        est.update(*big, 1e-3)
    assert est.resets == 0
    est.update(*big, 1e-3)  # the fifth in a row: 5 ms
    assert est.resets == 1
    immediate = LeastSquaresEstimator(EstimatorParams(reset_error=1.0))
    immediate.update(*big, 1e-3)
    assert immediate.resets == 1
    with pytest.raises(ValueError, match='reset_time must be >= 0 s'):
        LeastSquaresEstimator(EstimatorParams(reset_time=-1.0))


def test_estimates_stay_in_the_box():
    params = EstimatorParams(lower=(0.01, 0.0, 0.0), upper=(0.5, 0.5, 2.0))
    for kind in ('gradient', 'least_squares'):
        est = make_estimator(kind, params)
        for z, _ in samples(300):
            est.update(z, 1e4, 1e-3)  # absurd torques push hard against the bounds
            assert all(lo <= v <= hi for v, lo, hi in zip(est.estimate, params.lower,
                                                          params.upper))


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match='estimator must be one of'):
        make_estimator('kalman', EstimatorParams())
    with pytest.raises(ValueError, match='covariance_min <= covariance_max'):
        LeastSquaresEstimator(EstimatorParams(covariance_min=10.0, covariance_max=1.0))
    with pytest.raises(ValueError, match='gain_weight'):
        GradientEstimator(EstimatorParams(gain_weight=0.0))


def test_reset_restores_the_initial_estimate():
    est = make_estimator('least_squares', EstimatorParams())
    for z, y in samples(10):
        est.update(z, y, 1e-3)
    est.reset()
    assert est.estimate == (0.1, 0.1, 0.1)


ZGS = GRAVITY * math.sin(0.5)
"""g·sin θ of the controller-law sample below (θ = 0.5 rad, at rest, no torque)."""


def sigma_after_one_step(estimator):
    """
    σ̂ after the sample (θ = 0.5, at rest, y = 0) from Θ̂(0) = 0.1, by the laws' formulas.

    Z = [0, 0, g·sin θ] and ξ = −0.1·g·sin θ. Gradient (implicit Euler, Γ = 1/0.05 = 20):
    σ̂⁺ = σ̂ + dt·Γ·Z₃·ξ/(1 + dt·Γ·Z₃²). RLS from P(0) = Γ·I: σ̂⁺ = σ̂ + Γ·Z₃·ξ/(λ + Γ·Z₃²).
    """
    dt, gamma, xi = 1e-3, 20.0, -0.1 * ZGS
    if estimator == 'gradient':
        return 0.1 + dt * gamma * ZGS * xi / (1.0 + dt * gamma * ZGS ** 2)
    return 0.1 + gamma * ZGS * xi / (math.exp(-dt / 0.5) + gamma * ZGS ** 2)


@pytest.mark.parametrize('estimator', ['gradient', 'least_squares'])
@pytest.mark.parametrize('mode', ['none', 'gc', 'agc'])
def test_controller_laws(mode, estimator):
    ctrl = AssistController(mode, ArmParams(payload_mass=3.0), estimator,
                            EstimatorParams(initial=(0.1, 0.1, 0.1)), max_assist=80.0)
    out = ctrl.update(Measurement(0.5, 0.0, 0.0, 0.0, 0.0), 1e-3)
    assert out.prediction_error == pytest.approx(-0.1 * ZGS)
    # The sample moves σ̂ (Z₃ = g·sin θ ≠ 0), and AGC feeds back the estimate *after* it.
    sigma = sigma_after_one_step(estimator)
    assert out.estimate[2] == pytest.approx(sigma, rel=1e-12)
    expected = {'none': 0.0, 'gc': table2.sigma(3.0) * ZGS,
                'agc': sigma * ZGS}[mode]
    assert out.assist_torque == pytest.approx(expected, rel=1e-12)


def test_controller_never_pushes_and_respects_its_limit():
    ctrl = AssistController('gc', ArmParams(payload_mass=10.0), 'least_squares',
                            EstimatorParams(), max_assist=5.0)
    assert ctrl.update(Measurement(-0.5, 0.0, 0.0, 0.0, 0.0), 1e-3).assist_torque == 0.0
    assert ctrl.update(Measurement(1.5, 0.0, 0.0, 0.0, 0.0), 1e-3).assist_torque == 5.0
    with pytest.raises(ValueError, match='mode must be one of'):
        AssistController('pid', ArmParams(), 'gradient', EstimatorParams(), 5.0)


# Bit-identity with the plain laws. The estimators guard against bad input (see the module);
# on ordinary samples the guards must not change a single bit, because the graph tests compare
# node trials with the offline loop bit for bit and the published results come from that loop.
# These are the two laws with no guard at all, written out independently of the module but in
# the same order of operations (floating point is not associative: bit equality needs the same
# order). This test was committed before the guards, against the unguarded module, and passed.

class PlainGradient:
    def __init__(self, params):
        self.params, self.gain, self.theta = params, 1.0 / params.gain_weight, params.initial

    def update(self, z, y, dt):
        th = self.theta
        error = y - (z[0] * th[0] + z[1] * th[1] + z[2] * th[2])
        zz = z[0] * z[0] + z[1] * z[1] + z[2] * z[2]
        step = dt * self.gain * error / (1.0 + dt * self.gain * zz)
        self.theta = tuple(min(max(t + step * zi, lo), hi) for t, zi, lo, hi in zip(
            th, z, self.params.lower, self.params.upper))
        return error, self.theta


class PlainLeastSquares:
    def __init__(self, params):
        self.params, self.theta = params, params.initial
        self.p = self.prior_covariance()
        self.branches = {'reset': 0, 'forget': 0, 'no_forget': 0, 'floor': 0}

    def prior_covariance(self):
        p0 = 1.0 / self.params.gain_weight
        return [[p0, 0.0, 0.0], [0.0, p0, 0.0], [0.0, 0.0, p0]]

    def box(self, theta):
        return tuple(min(max(t, lo), hi)
                     for t, lo, hi in zip(theta, self.params.lower, self.params.upper))

    def update(self, z, y, dt):
        params, th = self.params, self.theta
        lam = math.exp(-dt / params.forgetting_time)
        shown = self.box(th)
        prediction_error = y - (z[0] * shown[0] + z[1] * shown[1] + z[2] * shown[2])
        error = y - (z[0] * th[0] + z[1] * th[1] + z[2] * th[2])
        p = self.p
        if 0.0 < params.reset_error < abs(error):
            # As the module does it: the sample that triggers a reset still takes its gain
            # from the covariance before the reset, and that update is then dropped; P(0)
            # takes effect from the next sample.
            self.branches['reset'] += 1
            self.p = self.prior_covariance()
        pz = [p[i][0] * z[0] + p[i][1] * z[1] + p[i][2] * z[2] for i in range(3)]
        denominator = lam + (z[0] * pz[0] + z[1] * pz[1] + z[2] * pz[2])
        gain = [pz[i] / denominator for i in range(3)]
        self.theta = tuple(th[i] + gain[i] * error for i in range(3))
        for i in range(3):
            for j in range(3):
                p[i][j] -= gain[i] * pz[j]
        trace = p[0][0] + p[1][1] + p[2][2]
        if trace <= 3.0 * params.covariance_max * lam:
            self.branches['forget'] += 1
            for row in p:
                row[:] = [v / lam for v in row]
        else:
            self.branches['no_forget'] += 1
        for i in range(3):
            if p[i][i] < params.covariance_min:
                self.branches['floor'] += 1
                p[i][i] = params.covariance_min
        return prediction_error, self.box(self.theta)


BIT_CASES = {
    'gradient, payload 1 → 3 kg': (
        'gradient', EstimatorParams(), ()),
    'RLS, payload 1 → 3 kg (covariance resets)': (
        'least_squares', EstimatorParams(), ('reset',)),
    'RLS, tight covariance bounds (forgetting suspended, diagonal floored)': (
        'least_squares', EstimatorParams(covariance_max=2.0, covariance_min=0.5,
                                         forgetting_time=0.05), ('no_forget', 'floor')),
}


@pytest.mark.parametrize('case', BIT_CASES)
def test_nominal_samples_give_exactly_the_plain_laws(case):
    """A 4 s closed AGC loop (PlantModel, human, cable) at 1 kHz, replayed through the laws."""
    kind, params, branches = BIT_CASES[case]
    record = run_loop(LoopConfig(controller='agc', estimator=kind, estimator_params=params,
                                 arm=ArmParams(payload_mass=1.0), payload_step=(2.0, 3.0)))
    plain = PlainGradient(params) if kind == 'gradient' else PlainLeastSquares(params)
    dt = round(1e9 / 1000.0) * 1e-9  # run_loop's step
    assert len(record.samples) == 4001
    for k, s in enumerate(record.samples):
        m = Measurement(s.angle, s.velocity, s.acceleration, s.human_torque, s.assist_torque)
        error, estimate = plain.update(m.regressor(), m.human_torque + m.assist_torque, dt)
        # == on floats, not approx: the same bits (repr would also show them).
        assert (record.prediction_errors[k], record.estimates[k]) == (error, estimate), k
    for branch in branches:  # the case really went through the branch it is named for
        assert plain.branches[branch] > 0, branch
