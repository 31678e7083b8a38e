# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Estimator guards, property-based: any floats in, a finite and bounded state out.

The properties hold for any sequence of samples (regressor, torque, dt) drawn from all floats,
NaN, ±inf, subnormals and ±1.8e308 included, and any settings ``configure`` accepts. The
plain tests pin the review's attack and the fault path. Hypothesis runs derandomized (the same
examples every run, no example database written) and without deadlines, for a loaded machine.
"""

import math
import sys

from exosuit_control.control.controllers import AssistController, Measurement, MODES
from exosuit_control.control.estimators import (
    COVARIANCE_LIMIT,
    ESTIMATOR_KINDS,
    EstimatorParams,
    FilteredEstimator,
    GradientEstimator,
    LeastSquaresEstimator,
    make_estimator,
    NEEDS_ACCELERATION,
)
from exosuit_sim.arm import ArmParams
from hypothesis import given, HealthCheck, settings
from hypothesis import strategies as st
import pytest

PROPERTY = settings(derandomize=True, database=None, deadline=None, max_examples=150,
                    suppress_health_check=[HealthCheck.too_slow])

EDGES = st.sampled_from([0.0, -0.0, math.nan, math.inf, -math.inf, sys.float_info.max,
                         -sys.float_info.max, 1e154, -1e154, 5e-324, 1e-300, 1.0])
VALUE = st.one_of(st.floats(-500.0, 500.0), st.floats(), EDGES)
"""A regressor entry or a torque: plausible, anything, or an edge of the float range."""
DT = st.one_of(st.just(1e-3), st.floats(0.0, 1.0), st.floats(), EDGES,
               st.sampled_from([400.0, -1e-3, 1e9]))
PLAUSIBLE_SAMPLE = st.tuples(
    st.tuples(st.floats(-500.0, 500.0), st.floats(-5.0, 5.0), st.floats(-9.81, 9.81)),
    st.floats(-50.0, 50.0), st.one_of(st.just(1e-3), st.floats(1e-4, 0.2)))
SAMPLE = st.one_of(PLAUSIBLE_SAMPLE, st.tuples(st.tuples(VALUE, VALUE, VALUE), VALUE, DT))
SAMPLES = st.lists(SAMPLE, min_size=10, max_size=60)
"""Half plausible samples, so that the state moves and learns between the wild ones."""

POSITIVE = st.one_of(st.floats(1e-3, 1e3), st.floats(1e-300, 1e300))


@st.composite
def estimator_params(draw):
    """
    Draw any settings the estimators accept.

    A finite box (Θ̂(0) may lie outside it, as the node allows), positive finite weights, times and
    covariance bounds.
    """
    finite = st.one_of(st.floats(-10.0, 10.0), st.floats(allow_nan=False, allow_infinity=False))
    box = [sorted((draw(finite), draw(finite))) for _ in range(3)]
    p_min, p_max = sorted((draw(POSITIVE), draw(POSITIVE)))
    return EstimatorParams(
        initial=(draw(finite), draw(finite), draw(finite)),
        gain_weight=draw(st.one_of(st.just(0.05), POSITIVE)),
        lower=(box[0][0], box[1][0], box[2][0]),
        upper=(box[0][1], box[1][1], box[2][1]),
        forgetting_time=draw(st.one_of(st.just(0.5), POSITIVE)),
        covariance_max=p_max, covariance_min=p_min,
        reset_error=draw(st.one_of(st.just(0.0), st.floats(0.0, 1e3), st.just(math.inf))),
        max_dt=draw(st.one_of(st.just(0.1), POSITIVE)),
        filter_cutoff=draw(st.one_of(st.just(2.0), POSITIVE)),
        noise_level=draw(st.one_of(st.just(0.0), st.floats(0.0, 10.0), POSITIVE)),
        excitation_time=draw(st.one_of(st.just(1.0), POSITIVE)),
        excitation_threshold=draw(st.one_of(st.just(1e-4), st.just(0.0), POSITIVE)))


def in_box(estimate, params):
    return all(lo <= v <= hi for v, lo, hi in zip(estimate, params.lower, params.upper))


def prior_estimate(params):
    return tuple(min(max(v, lo), hi)
                 for v, lo, hi in zip(params.initial, params.lower, params.upper))


def assert_sane_covariance(p, params):
    """
    Assert a covariance finite, symmetric, non-negative on its diagonal, within the limit.

    Finite, symmetric, non-negative diagonal, and within the fault limit (``COVARIANCE_LIMIT``
    times max(P(0), 3·p_max)). The law itself stays within the plain bound for ordinary settings;
    with extreme ones (a forgetting time of 1e-285 s, λ at its floor) rounding takes P past it (2×
    was found), which is what the fault limit is for.
    """
    bound = COVARIANCE_LIMIT * max(1.0 / params.gain_weight, 3.0 * params.covariance_max)
    for i in range(3):
        assert p[i][i] >= 0.0
        for j in range(3):
            assert math.isfinite(p[i][j])
            assert abs(p[i][j]) <= bound * (1.0 + 1e-9)
            # Rounding: with extreme settings (λ at its floor, p_max ~1e13) P's entries pass
            # 1e24 before they cancel, and what rounding leaves is relative to that.
            assert abs(p[i][j] - p[j][i]) <= 1e-9 * bound


@pytest.mark.parametrize('kind', ESTIMATOR_KINDS)
@PROPERTY
@given(params=estimator_params(), samples=SAMPLES)
def test_any_samples_leave_a_finite_state_inside_the_box(kind, params, samples):
    est = make_estimator(kind, params)
    faults = 0
    for z, y, dt in samples:
        error = est.update(z, y, dt)  # raises nothing
        assert math.isfinite(error)
        assert in_box(est.estimate, params)
        # White box: RLS reports the projection of its state, which hides an infinite one.
        assert all(math.isfinite(v) for v in est._theta)
        if kind != 'gradient':
            assert_sane_covariance(est.covariance, params)
        if kind == 'filtered':
            # The internal state is held in the box widened by its width (no wind-up), and
            # the information matrix stays finite and positive semidefinite on its diagonal.
            width = [hi - lo for lo, hi in zip(params.lower, params.upper)]
            assert all(lo - w <= v <= hi + w for v, lo, hi, w in zip(
                est._theta, params.lower, params.upper, width))
            r = est.information
            assert all(math.isfinite(v) for row in r for v in row)
            assert all(r[i][i] >= 0.0 for i in range(3))
            assert math.isfinite(est.excitation) and 0 <= est.excited_directions <= 3
        assert est.faults >= faults
        faults = est.faults


@PROPERTY
@given(params=estimator_params(), samples=SAMPLES)
def test_a_fault_puts_the_estimator_back_at_its_prior(params, samples):
    est = LeastSquaresEstimator(params)
    p0 = 1.0 / params.gain_weight
    for z, y, dt in samples:
        before = est.faults
        est.update(z, y, dt)
        if est.faults > before:
            assert est.faults == before + 1
            assert est.estimate == prior_estimate(params)
            assert est.covariance == ((p0, 0.0, 0.0), (0.0, p0, 0.0), (0.0, 0.0, p0))


@PROPERTY
@given(params=estimator_params(), regressor=st.tuples(VALUE, VALUE, VALUE), torque=VALUE,
       dt=st.one_of(st.floats(max_value=0.0), st.sampled_from([math.nan, math.inf])))
def test_a_sample_without_a_usable_step_changes_nothing(params, regressor, torque, dt):
    """Check that any sample with dt ≤ 0 or not finite is skipped: no update, no fault."""
    for kind in ESTIMATOR_KINDS:
        est = make_estimator(kind, params)
        est.update((1.0, 0.5, 2.0), 0.3, 1e-3)  # leave the prior first
        state = est.estimate, getattr(est, 'covariance', None), est.faults
        assert math.isfinite(est.update(regressor, torque, dt))
        assert (est.estimate, getattr(est, 'covariance', None), est.faults) == state


@pytest.mark.parametrize('kind', ESTIMATOR_KINDS)
def test_the_review_attack_is_one_step_of_max_dt(kind):
    """
    Check that the review attack is one step of max_dt.

    A sample stamped 400 s ahead with the arm at rest: exp(−400/T_f) underflows to 0, so the
    unguarded RLS divided by λ + Z·P·Zᵀ = 0 and the controller process ended.
    """
    params = EstimatorParams()
    est = make_estimator(kind, params)
    assert est.update((0.0, 0.0, 0.0), 0.0, 400.0) == 0.0
    assert est.estimate == params.initial and est.faults == 0
    if kind == 'least_squares':
        # Nothing to learn from, so P only forgets, as over one step of max_dt = 0.1 s.
        lam = math.exp(-params.max_dt / params.forgetting_time)
        assert est.covariance[0][0] == pytest.approx(20.0 / lam, rel=1e-15)
    if kind not in NEEDS_ACCELERATION:
        return  # its learning from consistent data: test_filtered_estimator
    # ... and the estimator goes on learning.
    truth = (0.0201, 0.0, 1.2385)
    for k in range(2000):
        z = (400.0 * math.sin(0.01 * k), 3.0 * math.cos(0.013 * k), 9.81 * math.sin(0.002 * k))
        est.update(z, sum(a * b for a, b in zip(z, truth)), 1e-3)
    assert est.estimate[2] == pytest.approx(truth[2], abs=0.05)


def test_the_review_attack_through_the_controller():
    ctrl = AssistController('agc', ArmParams(), 'least_squares', EstimatorParams(), 80.0)
    out = ctrl.update(Measurement(0.0, 0.0, 0.0, 0.0, 0.0), 400.0)
    assert (out.assist_torque, out.prediction_error) == (0.0, 0.0)


def test_a_state_gone_bad_is_reset_to_the_prior_and_counted():
    """Finite samples whose update overflows: the state goes back to Θ̂(0)."""
    params = EstimatorParams()
    est = GradientEstimator(params)
    for _ in range(3):
        est.update((1.0, 0.5, 2.0), 0.3, 1e-3)
    assert est.estimate != params.initial
    # dt·Γ·ξ = 0.1·20·1.8e308 overflows: the step is inf, inf·0 = NaN in θ̂₂ and θ̂₃.
    error = est.update((1.0, 0.0, 0.0), sys.float_info.max, 0.1)
    assert math.isfinite(error)
    assert est.faults == 1
    assert est.estimate == params.initial
    est.reset()
    assert est.faults == 0


def test_a_least_squares_step_far_out_is_held_at_the_widened_box():
    """
    Check that a step that would fling the RLS state far outside the box is held.

    A finite sample that moves the unconstrained θ̂₁ by ~10¹⁰ (before the hold: past 10⁶ times
    the box, a fault) stops at the box widened by its own width: no wind-up, nothing to put
    back; the covariance reset it also triggers is counted.
    """
    params = EstimatorParams()
    est = LeastSquaresEstimator(params)
    for _ in range(3):
        est.update((1.0, 0.5, 2.0), 0.3, 1e-3)
    error = est.update((1e-3, 0.0, 0.0), 1e12, 1e-3)
    assert math.isfinite(error)
    assert (est.faults, est.resets) == (0, 1)
    width = params.upper[0] - params.lower[0]
    assert est.state[0] == params.upper[0] + width and est.estimate[0] == params.upper[0]


def test_an_infinite_step_stays_finite_even_in_the_widest_box():
    """
    Check that an infinite step leaves a finite state even in the widest box.

    With |upper| ~ 10³⁰³ (the box widened by its width: 3·10³⁰³, within the floats; wider, it
    is capped at the largest float), θ̂₁ += 2.24·1.8e308 = inf is held at the widened box.
    """
    params = EstimatorParams(lower=(-1e303, 0.0, 0.0), upper=(1e303, 5.0, 10.0))
    est = LeastSquaresEstimator(params)
    z = math.sqrt(math.exp(-1e-3 / params.forgetting_time) / 20.0)  # largest gain, ≈ 2.24
    est.update((z, 0.0, 0.0), sys.float_info.max, 1e-3)
    width = params.upper[0] - params.lower[0]
    assert est.faults == 0 and est.state[0] == params.upper[0] + width
    assert est.estimate[0] == params.upper[0]


def test_a_filtered_sample_that_overflows_is_skipped_not_a_fault():
    """
    Check that a filtered sample that overflows is skipped, not a fault.

    θ̇ = 10²⁰⁰: the filtered a·θ̇ is finite but |Z_f|² is not: skipped, the filters start again,
    the estimate and covariance untouched; θ̈ is never read, so 10²⁰⁰ there is nothing.
    """
    est = FilteredEstimator(EstimatorParams())
    for k in range(50):
        est.update((1e200, 0.5 * math.cos(0.1 * k), 2.0 * math.sin(0.1 * k)), 0.3, 1e-3)
    state = est.estimate, est.covariance
    assert est.update((0.0, 1e200, 0.0), 0.0, 1e-3) == 0.0
    assert (est.estimate, est.covariance, est.faults) == (*state, 0)
    assert est.filtered is None


@pytest.mark.parametrize('kind', NEEDS_ACCELERATION)
def test_a_sample_that_overflows_the_step_is_skipped_not_a_fault(kind):
    """Z = 10²⁰⁰: Z·Θ̂ is finite but |Z|² (gradient) and Z·P·Zᵀ (RLS) are not."""
    est = make_estimator(kind, EstimatorParams())
    est.update((1.0, 0.5, 2.0), 0.3, 1e-3)
    state = est.estimate, getattr(est, 'covariance', None)
    assert est.update((1e200, 0.0, 0.0), 0.0, 1e-3) == -(1e200 * state[0][0])
    assert (est.estimate, getattr(est, 'covariance', None), est.faults) == (*state, 0)


def test_the_rls_denominator_never_reaches_zero():
    """
    Check that the RLS denominator never reaches zero.

    λ + Z·P·Zᵀ ≥ λ holds while P is positive semidefinite; rounding can break that, so the
    denominator is floored at λ. No sample sequence found here gets there, so P is set by hand to
    the case: Z·P·Zᵀ = −λ, which the unguarded law divided by.
    """
    params = EstimatorParams()
    est = LeastSquaresEstimator(params)
    lam = math.exp(-1e-3 / params.forgetting_time)
    est._p[0][0] = -lam  # white box: the one guard samples alone do not reach
    assert math.isfinite(est.update((1.0, 0.0, 0.0), 0.5, 1e-3))
    assert_sane_covariance(est.covariance, params)
    assert in_box(est.estimate, params)


@pytest.mark.parametrize('change,match', [
    ({'gain_weight': math.nan}, 'gain_weight'),
    ({'gain_weight': 1e-320}, 'gain_weight'),
    ({'max_dt': 0.0}, 'max_dt'),
    ({'max_dt': math.inf}, 'max_dt'),
    ({'lower': (1.0, 0.0, 0.0), 'upper': (0.5, 1.0, 1.0)}, 'lower must not exceed upper'),
    ({'upper': (math.inf, 1.0, 1.0)}, 'must be finite'),
    ({'initial': (math.nan, 0.1, 0.1)}, 'must be finite'),
    ({'forgetting_time': math.nan}, 'forgetting_time'),
    ({'reset_error': math.nan}, 'reset_error'),
    ({'covariance_max': math.inf}, 'covariance'),
])
def test_settings_that_would_break_the_guards_are_refused(change, match):
    params = EstimatorParams(**change)
    with pytest.raises(ValueError, match=match):
        LeastSquaresEstimator(params)
    if not change.keys() & {'covariance_max', 'forgetting_time', 'reset_error'}:  # RLS only
        with pytest.raises(ValueError, match=match):
            GradientEstimator(params)


MEASUREMENT = st.builds(Measurement, VALUE, VALUE, VALUE, VALUE, VALUE)


@PROPERTY
@given(mode=st.sampled_from(MODES), kind=st.sampled_from(ESTIMATOR_KINDS),
       steps=st.lists(st.tuples(MEASUREMENT, DT), min_size=1, max_size=20),
       max_assist=st.floats(0.0, 200.0))
def test_the_controller_asks_for_a_finite_torque_in_range(mode, kind, steps, max_assist):
    ctrl = AssistController(mode, ArmParams(payload_mass=3.0), kind, EstimatorParams(),
                            max_assist)
    for measurement, dt in steps:
        out = ctrl.update(measurement, dt)
        assert 0.0 <= out.assist_torque <= max_assist
        assert math.isfinite(out.prediction_error)
        assert all(math.isfinite(v) for v in out.estimate)
