# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Static optimisation: exact torque when feasible, optimal against SLSQP, reserve if not."""

import random

from exosuit_sim.load_sharing import share_torque
import numpy as np
import pytest
from scipy.optimize import minimize

# Elbow-like problems: three extensors (negative gains) and three flexors, N·m per activation.
GAINS = (-16.0, -14.5, -13.7, 12.0, 9.0, 20.0)


def _random_problem(seed):
    rng = random.Random(seed)
    gains = ([rng.uniform(-30.0, -2.0) for _ in range(3)]
             + [rng.uniform(2.0, 30.0) for _ in range(3)])
    if seed % 4 == 0:
        gains[rng.randrange(6)] = 0.0
    lower = [rng.choice((0.0, 0.01, 0.05)) for _ in gains]
    upper = [rng.choice((1.0, 0.6)) for _ in gains]
    weakest = sum(g * (hi if g < 0 else lo) for g, lo, hi in zip(gains, lower, upper))
    strongest = sum(g * (hi if g > 0 else lo) for g, lo, hi in zip(gains, lower, upper))
    target = rng.uniform(weakest, strongest)
    return gains, lower, upper, target


def _qp(gains, lower, upper, target):
    gains = np.asarray(gains)
    result = minimize(
        lambda a: float(a @ a), x0=np.clip(np.full(len(gains), 0.3), lower, upper),
        jac=lambda a: 2 * a, bounds=list(zip(lower, upper)), method='SLSQP',
        constraints=[{'type': 'eq', 'fun': lambda a: gains @ a - target,
                      'jac': lambda a: gains}],
        options={'ftol': 1e-14, 'maxiter': 500})
    assert result.success, result.message
    return result.x


@pytest.mark.parametrize('seed', range(40))
def test_feasible_torque_is_met_exactly_and_optimally(seed):
    gains, lower, upper, target = _random_problem(seed)
    share = share_torque(gains, target, lower, upper)
    acts = np.array(share.activations)
    assert share.reserve_torque == 0.0
    assert float(np.dot(gains, acts)) == pytest.approx(target, abs=1e-12 * max(1.0, abs(target)))
    assert np.all(acts >= lower) and np.all(acts <= upper)
    reference = _qp(gains, lower, upper, target)
    assert float(acts @ acts) <= float(reference @ reference) + 1e-10
    assert acts == pytest.approx(reference, abs=1e-5)


@pytest.mark.parametrize('seed', range(10))
def test_kkt_conditions_hold(seed):
    # a_i = clip(λ·g_i, lo_i, hi_i) with one λ for every muscle strictly inside its bounds.
    gains, lower, upper, target = _random_problem(seed)
    acts = share_torque(gains, target, lower, upper).activations
    free = [(a, g) for a, g, lo, hi in zip(acts, gains, lower, upper) if lo < a < hi]
    multipliers = [a / g for a, g in free]
    assert multipliers, 'a feasible interior target leaves some muscle between its bounds'
    lam = multipliers[0]
    assert multipliers == pytest.approx([lam] * len(multipliers), rel=1e-9)
    for a, g, lo, hi in zip(acts, gains, lower, upper):
        assert a == pytest.approx(min(max(lam * g, lo), hi), abs=1e-12)


def test_zero_torque_with_zero_lower_bounds_needs_no_activation():
    share = share_torque(GAINS, 0.0, [0.0] * 6, [1.0] * 6)
    assert share.activations == (0.0,) * 6
    assert share.reserve_torque == 0.0


def test_flexion_recruits_flexors_in_proportion_to_their_gains():
    share = share_torque(GAINS, 5.0, [0.0] * 6, [1.0] * 6)
    flexors = share.activations[3:]
    assert share.activations[:3] == (0.0, 0.0, 0.0)
    assert [a / g for a, g in zip(flexors, GAINS[3:])] == pytest.approx([flexors[0] / 12.0] * 3)


def test_extension_recruits_extensors():
    share = share_torque(GAINS, -5.0, [0.01] * 6, [1.0] * 6)
    assert share.activations[3:] == (0.01, 0.01, 0.01)
    assert all(a > 0.01 for a in share.activations[:3])
    assert sum(g * a for g, a in zip(GAINS, share.activations)) == pytest.approx(-5.0, abs=1e-12)


@pytest.mark.parametrize('excess', [1e-6, 3.0, 1e4])
def test_too_much_flexion_saturates_and_reports_the_reserve(excess):
    lower, upper = [0.01] * 6, [1.0] * 6
    strongest = sum(GAINS[3:]) + 0.01 * sum(GAINS[:3])
    share = share_torque(GAINS, strongest + excess, lower, upper)
    assert share.activations == (0.01, 0.01, 0.01, 1.0, 1.0, 1.0)
    assert share.reserve_torque == pytest.approx(excess, rel=1e-9, abs=1e-9)


def test_too_much_extension_saturates_and_reports_the_reserve():
    lower, upper = [0.0] * 6, [1.0] * 6
    share = share_torque(GAINS, -100.0, lower, upper)
    assert share.activations == (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
    assert share.reserve_torque == pytest.approx(-100.0 - sum(GAINS[:3]))


def test_boundary_of_the_feasible_range_is_met_without_reserve():
    lower, upper = [0.0] * 6, [1.0] * 6
    share = share_torque(GAINS, sum(GAINS[3:]), lower, upper)
    assert share.reserve_torque == 0.0
    assert share.activations == (0.0, 0.0, 0.0, 1.0, 1.0, 1.0)


def test_mismatched_lengths_are_rejected():
    with pytest.raises(ValueError):
        share_torque(GAINS, 1.0, [0.0] * 5, [1.0] * 6)
