# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Static optimisation of one joint torque over muscles whose torque is linear in activation.

With the muscle model of ``exosuit_sim.muscles`` each muscle's torque at a given instant is
τ_i = g_i·a_i + p_i: g_i = r_i·F_max·f_L·f_V·cos α (the torque per unit activation, negative for
an extensor in flexion) and p_i its passive torque. Sharing a torque τ among them by

    minimise Σ a_i²   subject to   Σ g_i·a_i = τ − Σ p_i,   lo_i ≤ a_i ≤ hi_i

is a strictly convex separable quadratic programme with one equality. Its KKT conditions give
a_i = clip(λ·g_i, lo_i, hi_i) for the single multiplier λ that meets the torque; the torque
T(λ) = Σ g_i·clip(λ·g_i, lo_i, hi_i) is continuous, non-decreasing and piecewise linear in λ
with its kinks at λ = lo_i/g_i and hi_i/g_i. Sorting the kinks and interpolating on the segment
that brackets the target solves it exactly (to rounding) in O(n log n), no iteration: the
"water-filling" solution.

When the torque lies outside [T(−∞), T(+∞)] no activation meets it. Every muscle then sits at
the bound that pushes towards the target, and the remainder is a reserve torque, reported.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple


class LoadShare(NamedTuple):
    """Activations that share a torque, and the torque they could not produce."""

    activations: tuple[float, ...]
    reserve_torque: float
    """Target minus the torque the activations produce (N·m); 0 when feasible."""


def _clip(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


def _torque(multiplier: float, gains: Sequence[float], lower: Sequence[float],
            upper: Sequence[float]) -> float:
    # A plain loop (same order, same rounding as sum() over a generator, without its cost).
    total = 0.0
    for g, lo, hi in zip(gains, lower, upper):
        a = multiplier * g
        total += g * (lo if a < lo else hi if a > hi else a)
    return total


def share_torque(gains: Sequence[float], target: float, lower: Sequence[float],
                 upper: Sequence[float]) -> LoadShare:
    """
    Minimum-Σa² activations with Σ g_i·a_i = ``target`` and lower ≤ a ≤ upper.

    ``target`` is the torque the activations must add to the passive torque (N·m). Bounds must
    satisfy 0 ≤ lower_i ≤ upper_i (a muscle with g_i = 0 stays at its lower bound).
    """
    if not len(gains) == len(lower) == len(upper):
        raise ValueError('gains, lower and upper must have the same length')
    weakest = strongest = 0.0
    for g, lo, hi in zip(gains, lower, upper):
        weakest += g * (hi if g < 0.0 else lo)
        strongest += g * (hi if g > 0.0 else lo)
    if target >= strongest:
        acts = tuple(hi if g > 0.0 else lo for g, lo, hi in zip(gains, lower, upper))
        return LoadShare(acts, target - strongest)
    if target <= weakest:
        acts = tuple(hi if g < 0.0 else lo for g, lo, hi in zip(gains, lower, upper))
        return LoadShare(acts, target - weakest)
    kinks = sorted({bound / g for g, lo, hi in zip(gains, lower, upper) if g != 0.0
                    for bound in (lo, hi)})
    # T(λ) is constant below the first kink and above the last, equal to weakest/strongest
    # there, so the target lies on a segment between two kinks.
    below, torque_below = kinks[0], weakest
    for kink in kinks[1:]:
        torque_here = _torque(kink, gains, lower, upper)
        if torque_here >= target:
            rise = torque_here - torque_below
            fraction = (target - torque_below) / rise if rise > 0.0 else 0.0
            multiplier = below + fraction * (kink - below)
            acts = tuple(_clip(multiplier * g, lo, hi) for g, lo, hi in zip(gains, lower, upper))
            return LoadShare(acts, 0.0)
        below, torque_below = kink, torque_here
    raise AssertionError('unreachable: the target lies within the feasible range')
