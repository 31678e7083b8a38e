# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Online estimators of Θ = [I, b, σ] from the prediction error (the paper's adaptation law).

The arm obeys Z·Θ = τ_h + τ_a with the regressor Z = [θ̈, θ̇, g·sin θ]. Given the measured
torque y = τ_h + τ_a, the prediction error is ξ = y − Z·Θ̂. Three estimators share one interface
(``update(regressor, torque, dt) -> ξ``):

``gradient``: the paper's law Θ̂' = Λ⁻¹·Zᵀ·ξ. Explicit Euler, Θ̂ += dt·Λ⁻¹·Zᵀ·ξ, is stable only
while dt·Z·Λ⁻¹·Zᵀ < 2, which a large θ̈ breaks at 1 kHz. We discretise it by *implicit* Euler,
Θ̂⁺ = Θ̂ + dt·Λ⁻¹·Zᵀ·(y − Z·Θ̂⁺), which solves (Sherman–Morrison) to the normalised step

    Θ̂⁺ = Θ̂ + dt·Λ⁻¹·Zᵀ·ξ / (1 + dt·Z·Λ⁻¹·Zᵀ).

With V = Θ̃ᵀ·Λ·Θ̃ and s = dt·Z·Λ⁻¹·Zᵀ ≥ 0, noise-free data give
V⁺ − V = −dt·ξ²·(2 + s)/(1 + s)² ≤ 0 at *any* step size: the discrete law keeps the paper's
Lyapunov argument at every rate.

``least_squares``: recursive least squares with exponential forgetting (the composite-adaptation
line of work the paper cites), P(0) = Λ⁻¹. The forgetting factor λ = exp(−dt/T_f) comes from a
time constant T_f, so the memory is the same at any rate. The covariance is kept bounded:
forgetting is suspended while trace(P) exceeds 3·p_max (no wind-up when the arm is still), and
diagonal entries are floored at p_min (adaptation never switches off). A prediction error above
``reset_error`` resets P to P(0) (covariance resetting): the arm has changed — a payload picked
up or put down — and old data would only slow the re-learning. On measured signals noise keeps
|ξ| above that on most samples, so a reset can wait until the error has lasted ``reset_time``
(0: at once; trials on sensors other than ``ideal`` wait ``MEASURED_RESET_TIME``). As for
``filtered``, the unconstrained state is held within the box widened by its own width (no
wind-up), and each off-diagonal |Pᵢⱼ| within √(Pᵢᵢ·Pⱼⱼ): a regression of noise (a still arm,
a finite-difference θ̈) otherwise broke P in rounding. None of the three changes a bit of a run
on ideal sensors.

``filtered``: real suits measure no clean θ̈, so both sides of the model go through the stable
low-pass H(s) = a/(s + a), a = 2π·f_c. Since s·H = a·(1 − H), H(θ̈) = a·(θ̇ − H·θ̇), and

    Z_f = [a·(θ̇ − H·θ̇), H·θ̇, H·(g·sin θ)],   y_f = H·(τ_h + τ_a),   Z_f·Θ = y_f,

with no θ̈ anywhere (Z[0] is never read; it may be NaN). Each filter is discretised exactly for
how its input behaves between samples: τ_h + τ_a are held over the step that ends at the
sample (the plant's convention), so y_k = p·y_{k−1} + (1 − p)·τ_k (zero-order hold, exact);
θ̇ and g·sin θ are continuous, taken linear between samples (first-order hold, exact for
ramps): x_k = p·x_{k−1} + β·u_k + (1 − p − β)·u_{k−1}, p = e^(−a·dt), β = 1 − (1 − p)/(a·dt).
On the simulated arm the filtered regression then holds to O(dt²) (3.6e-5 N·m at 10 kg, 1 kHz).
The filters start at the first sample in their steady state (x = u): no a·θ̇(0) start-up
transient; what is left of a start in motion is I·θ̈(0)·e^(−a·t) in the regression.

RLS on (Z_f, y_f) as ``least_squares`` (forgetting time T_f, bounded covariance, p_min floor,
covariance resetting, box), with four things for noisy data:

* a dead zone: no update while |ξ_f| ≤ 3·σ_n·√((1 − p)/(1 + p)), three standard deviations
  of white noise of ``noise_level`` σ_n (per sample) after H;
* an excitation monitor: R̄ ← μ·R̄ + (1 − μ)·Z_f·Z_fᵀ, μ = e^(−dt/T_w), the information of
  the last T_w seconds (weights summing to 1, so rate-independent), decomposed every
  ``EXCITATION_INTERVAL`` samples in closed form (trigonometric eigenvalues, an eigenvector
  from a cross product of rows of R̄ − λ·I). Its smallest eigenvalue is ``excitation``.
  Directions whose eigenvalue is at most ``excitation_threshold`` are frozen: Θ̂ moves by
  Π·K·ξ_f (Π the projector onto the excited directions), and P forgets only there,
  P ← P − K·Zᵀ·P + (1/λ − 1)·Π·P·Π, so a still arm neither drives Θ̂ with noise nor inflates
  P. With no direction excited (the arm hanging still) nothing is updated;
* no wind-up: the unconstrained state is held in the box widened by its own width on each
  side (the estimate reported is its projection onto the box, as for RLS);
* a constant torque offset removed (``offset_time`` T_o > 0, the default): a real τ_h estimate
  and load cell read y = Z·Θ + c + noise with a bias c (``realistic``: 0.25 N·m), and over a
  lift g·sin θ is nearly constant for long stretches, so a fit without c reads it as gravity:
  σ̂ off by about c/(g·sin θ), 3.5 % at 3 kg. The regression is taken less its recent means,
  Z_f − m_Z and y_f − m_y, each m ← m + w·(x − m), w = max(1/n, 1 − e^(−dt/T_o)) (the plain
  mean of the n samples since the filters started, then exponential with memory T_o): a
  constant c cancels exactly, from the first sample, and what is fitted is Θ alone — the
  least-squares fit with c as a fourth, unknown parameter (the constant regressor partialled
  out), with no 4×4 algebra in the hot path. ĉ = m_y − m_Z·Θ̂ (``offset``) is reported; it is
  not compensated: it is a bias of the sensors, not a torque on the arm. The price is
  information: only the variation of g·sin θ about its mean tells σ now, so σ̂ converges
  later in a first lift, and a held-still arm excites nothing (σ and c cannot be told apart
  there). A tare at rest instead (c read off while the arm hangs) would need the trial to
  start at rest with the arm hanging and c to stay put; this follows a drifting c as well.

All three report Θ̂ inside a box of physically plausible values. The gradient law clips its state
after each step: with diagonal Λ that is the projection in the Λ-norm onto a convex set that
contains Θ, so it never increases V. Clipping the RLS state would leave P describing data the
state no longer fits (a clipped early step then lingers for several T_f), so RLS keeps its
unconstrained least-squares solution internally and reports its projection onto the box.

Bad input. dt comes from message stamps, i.e. from outside, so ``update`` takes any floats and
never raises; on ordinary samples the guards below change no bit of the laws above.

* A sample with a non-finite Z or y, or a dt that is not a positive finite number, is skipped:
  no update. So is one whose own arithmetic overflows (Z·Θ̂ or the step's denominator is not
  finite, |Z| ≳ 1e154). ``update`` still returns ξ when it is finite, else 0.0.
* dt above ``max_dt`` is clamped to it: a sample stamped 400 s after the one before (a gap, a
  clock jump, a forged stamp) counts as one step of ``max_dt``. RLS floors λ at
  ``FORGETTING_FLOOR``, and its denominator λ + Z·P·Zᵀ, ≥ λ in exact arithmetic, at λ
  (rounding can make Z·P·Zᵀ < 0).
* After every update the state is checked: Θ̂ (for RLS its unconstrained solution) finite and
  within ``ESTIMATE_LIMIT`` times the scale of the box, P finite with entries within
  ``COVARIANCE_LIMIT`` times max(P(0), 3·p_max) and a non-negative diagonal. A state that fails
  goes back to the prior Θ̂(0), P(0), and ``faults`` counts it; RLS's ``resets`` counts only
  covariance resets on large prediction errors.
* ``filtered`` reads only θ̇, g·sin θ and y: a non-finite one skips the sample (returning 0.0),
  as does a dt that is not a positive finite number; the filters then step over the gap with
  the next sample's dt (clamped). A sample whose filtered values overflow restarts the filters
  from the next sample; an information matrix that overflows starts again from zero (frozen);
  R̄'s decomposition works on R̄ scaled to entries ≤ 1. Its state check is RLS's.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import sys
from typing import Literal, NamedTuple, Protocol

EstimatorKind = Literal['gradient', 'least_squares', 'filtered']
ESTIMATOR_KINDS: tuple[str, ...] = ('gradient', 'least_squares', 'filtered')
NEEDS_ACCELERATION: tuple[str, ...] = ('gradient', 'least_squares')
"""The estimators whose regressor uses θ̈; ``filtered`` never reads it."""

Vector3 = tuple[float, float, float]

FORGETTING_FLOOR = 1e-6
"""Smallest RLS forgetting factor λ: one sample never forgets more than this leaves (the past is
gone either way), and 1/λ stays ≤ 10⁶. Reached only when dt/T_f > 13.8."""
ESTIMATE_LIMIT = 1e6
"""A state entry with |Θ̂ᵢ| > ESTIMATE_LIMIT·max(1, |lowerᵢ|, |upperᵢ|, |Θ̂ᵢ(0)|) is a fault."""
COVARIANCE_LIMIT = 1e6
"""A covariance entry with |Pᵢⱼ| > COVARIANCE_LIMIT·max(P(0), 3·p_max) is a fault. The law keeps
the diagonal ≤ max(P(0), 3·p_max), and |Pᵢⱼ| ≤ √(Pᵢᵢ·Pⱼⱼ) while P is positive semidefinite; the
margin leaves room for live reconfiguration and catches a run-away long before overflow."""


@dataclass(frozen=True)
class EstimatorParams:
    """Settings shared by both estimators; defaults are the paper's Table 3 where it has them."""

    initial: Vector3 = (0.1, 0.1, 0.1)
    """Θ̂(0) = [I, b, σ] (kg·m², N·m·s/rad, kg·m)."""
    gain_weight: float = 0.05
    """Λ = diag(gain_weight): adaptation weight of the gradient law; P(0) = Λ⁻¹ for RLS."""
    lower: Vector3 = (1e-3, 0.0, 0.0)
    """Lower bounds of Θ̂ (projection box)."""
    upper: Vector3 = (5.0, 5.0, 10.0)
    """Upper bounds of Θ̂ (projection box)."""
    forgetting_time: float = 0.5
    """T_f (s): RLS forgetting time constant, λ = exp(−dt/T_f)."""
    covariance_max: float = 1e3
    """p_max: RLS forgetting is suspended while trace(P) > 3·p_max."""
    covariance_min: float = 1e-3
    """p_min: floor of the RLS covariance diagonal."""
    reset_error: float = 1.0
    """RLS covariance resetting: a prediction error |ξ| above this (N·m) means the arm has
    changed (a new payload), so P goes back to P(0) and the estimator re-learns at its start-up
    speed; 0 turns it off."""
    reset_time: float = 0.0
    """RLS covariance resetting waits until the prediction error has stayed above
    ``reset_error`` this long (s): a changed arm keeps the error up, noise does not; 0: at the
    first such sample."""
    max_dt: float = 0.1
    """Longest step (s) one update uses; a longer dt is clamped to it (100 steps at 1 kHz)."""
    filter_cutoff: float = 2.0
    """``filtered``: cutoff f_c (Hz) of H(s) = a/(s + a), a = 2π·f_c."""
    noise_level: float = 0.0
    """``filtered``: standard deviation (N·m) of the per-sample noise in τ_h + τ_a − Z·Θ; the
    dead zone is ``DEAD_ZONE_SIGMAS`` times what is left of it after H. 0: no dead zone."""
    excitation_time: float = 1.0
    """``filtered``: T_w (s), the window of the information matrix R (weights exp(−t/T_w))."""
    excitation_threshold: float = 1e-4
    """``filtered``: eigenvalue of R (units of Z_f², per sample of unit weight) above which a
    direction counts as excited; the others are frozen (no update, no forgetting)."""
    offset_time: float = 2.0
    """``filtered``: T_o (s), the memory of the constant torque offset c in τ_h + τ_a (a
    sensor bias) that the regression removes; 0: no offset (c taken as 0)."""


class Estimator(Protocol):
    """What the AGC controller needs from an estimator."""

    faults: int
    """How often the state went non-finite or out of bounds and was put back to the prior."""

    @property
    def estimate(self) -> Vector3:
        """Return the current Θ̂ = [I, b, σ]."""
        ...

    @property
    def state(self) -> Vector3:
        """
        Return the law's internal Θ̂, before its projection onto the box.

        For the gradient law it is in the box.
        """
        ...

    def update(self, regressor: Vector3, torque: float, dt: float) -> float:
        """
        Take one sample Z, y = τ_h + τ_a; return the prior prediction error ξ = y − Z·Θ̂.

        Never raises, and ξ is always finite (0.0 when it is not); see the module on bad input.
        """
        ...

    def reset(self) -> None:
        """Return to Θ̂(0) (and P(0)); the counters start again from 0."""
        ...

    def configure(self, params: EstimatorParams) -> None:
        """Change settings, keeping the current estimate (and covariance)."""
        ...


def _check_shared(params: EstimatorParams) -> None:
    if not (0.0 < params.gain_weight < math.inf and 1.0 / params.gain_weight < math.inf):
        raise ValueError(
            f'gain_weight must be > 0 with 1/gain_weight finite, got {params.gain_weight}')
    if not 0.0 < params.max_dt < math.inf:
        raise ValueError(f'max_dt must be > 0 s and finite, got {params.max_dt}')
    if not all(math.isfinite(v) for v in (*params.initial, *params.lower, *params.upper)):
        raise ValueError(f'initial, lower and upper must be finite, got {params.initial}, '
                         f'{params.lower} and {params.upper}')
    if not all(lo <= hi for lo, hi in zip(params.lower, params.upper)):
        raise ValueError(f'lower must not exceed upper, got {params.lower} and {params.upper}')


def _check_least_squares(params: EstimatorParams) -> None:
    """Check the settings RLS needs (``least_squares`` and ``filtered``)."""
    _check_shared(params)
    if not 0.0 < params.forgetting_time < math.inf:
        raise ValueError(
            f'forgetting_time must be > 0 s and finite, got {params.forgetting_time}')
    if not params.reset_error >= 0.0:
        raise ValueError(f'reset_error must be >= 0 N·m, got {params.reset_error}')
    if not 0.0 <= params.reset_time < math.inf:
        raise ValueError(f'reset_time must be >= 0 s and finite, got {params.reset_time}')
    if not 0.0 < params.covariance_min <= params.covariance_max < math.inf:
        raise ValueError(
            'covariance bounds need 0 < covariance_min <= covariance_max < inf, got '
            f'{params.covariance_min} and {params.covariance_max}')


def _sane_covariance(p: list[list[float]], bound: float) -> bool:
    """P finite, its entries within ``bound``, its diagonal non-negative."""
    limit = (bound, bound, bound)
    return (_within((p[0][0], p[0][1], p[0][2]), limit)
            and _within((p[1][0], p[1][1], p[1][2]), limit)
            and _within((p[2][0], p[2][1], p[2][2]), limit)
            and p[0][0] >= 0.0 and p[1][1] >= 0.0 and p[2][2] >= 0.0)


def _bound_off_diagonal(p: list[list[float]]) -> None:
    """
    Hold each |Pᵢⱼ| within √(Pᵢᵢ·Pⱼⱼ), as a covariance's are.

    RLS's subtractive update P − K·Zᵀ·P loses that in rounding when the data excite some
    direction hardly at all (a still arm, a regressor of noise): with the trace bound seeing only
    the diagonal, the off-diagonal entries then grew by 1/λ a sample, without limit (to 10¹³
    within a minute of harsh sensors, until the health check threw the state away), and P
    (symmetric only up to rounding: the update reads its rows for its columns) grew apart from
    its transpose there. A pair beyond the bound is made symmetric and held on it. On a
    covariance the bound changes nothing: no bit of a run on ideal sensors.
    """
    for i, j in ((0, 1), (0, 2), (1, 2)):
        bound = math.sqrt(p[i][i] * p[j][j])
        if abs(p[i][j]) > bound or abs(p[j][i]) > bound:
            mean = 0.5 * (p[i][j] + p[j][i])
            p[i][j] = p[j][i] = max(-bound, min(bound, mean))


def _finite_limit(value: float) -> float:
    """``value``, or the largest float if it overflowed: a limit that never lets ±inf pass."""
    return min(value, sys.float_info.max)


def _estimate_limit(params: EstimatorParams) -> Vector3:
    lo, hi, init = params.lower, params.upper, params.initial
    return (_finite_limit(ESTIMATE_LIMIT * max(1.0, abs(lo[0]), abs(hi[0]), abs(init[0]))),
            _finite_limit(ESTIMATE_LIMIT * max(1.0, abs(lo[1]), abs(hi[1]), abs(init[1]))),
            _finite_limit(ESTIMATE_LIMIT * max(1.0, abs(lo[2]), abs(hi[2]), abs(init[2]))))


def _usable(regressor: Vector3, torque: float, dt: float) -> bool:
    """Return whether an update can take the sample: finite Z and y, 0 < dt < ∞."""
    return (math.isfinite(regressor[0]) and math.isfinite(regressor[1])
            and math.isfinite(regressor[2]) and math.isfinite(torque)
            and 0.0 < dt < math.inf)


def _within(values: Vector3, limit: Vector3) -> bool:
    """|valuesᵢ| ≤ limitᵢ; False for NaN."""
    return abs(values[0]) <= limit[0] and abs(values[1]) <= limit[1] and abs(values[2]) <= limit[2]


def _finite_or_zero(value: float) -> float:
    return value if math.isfinite(value) else 0.0


def _clip(values: Vector3, lower: Vector3, upper: Vector3) -> Vector3:
    return (min(max(values[0], lower[0]), upper[0]),
            min(max(values[1], lower[1]), upper[1]),
            min(max(values[2], lower[2]), upper[2]))


def _dot(a: Vector3, b: Vector3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class GradientEstimator:
    """The paper's gradient law Θ̂' = Λ⁻¹·Zᵀ·ξ, discretised by implicit Euler (see module)."""

    faults: int
    """States put back to the prior because they went non-finite (see module)."""
    _theta: Vector3

    def __init__(self, params: EstimatorParams) -> None:
        self.configure(params)
        self.reset()

    def configure(self, params: EstimatorParams) -> None:
        _check_shared(params)
        self._params = params
        self._gain = 1.0 / params.gain_weight
        self._limit = _estimate_limit(params)

    @property
    def state(self) -> Vector3:
        """Return the law's own Θ̂ (clipped to the box after every update)."""
        return self._theta

    @property
    def estimate(self) -> Vector3:
        # The state is in the box after any update; Θ̂(0) need not be.
        return _clip(self._theta, self._params.lower, self._params.upper)

    def update(self, regressor: Vector3, torque: float, dt: float) -> float:
        error = torque - _dot(regressor, self._theta)
        if not _usable(regressor, torque, dt):
            return _finite_or_zero(error)
        dt = min(dt, self._params.max_dt)
        zz = _dot(regressor, regressor)
        if not (math.isfinite(error) and math.isfinite(zz)):
            return _finite_or_zero(error)
        step = dt * self._gain * error / (1.0 + dt * self._gain * zz)
        th = self._theta
        self._theta = _clip(
            (th[0] + step * regressor[0], th[1] + step * regressor[1],
             th[2] + step * regressor[2]),
            self._params.lower, self._params.upper)
        if not _within(self._theta, self._limit):  # NaN: clipping lets it through
            self.faults += 1
            self._theta = self._params.initial
        return error

    def reset(self) -> None:
        self._theta = self._params.initial
        self.faults = 0


class _RecursiveLeastSquares:
    """
    What both RLS estimators keep alike: Θ̂, the covariance P and their bounds.

    Θ̂ is reported in the box, the covariance P is reset to P(0) = Λ⁻¹, and the bounds are
    those their health check holds them to.
    """

    _params: EstimatorParams
    _theta: Vector3
    _p: list[list[float]]

    def _set_limits(self, params: EstimatorParams) -> None:
        self._params = params
        self._limit = _estimate_limit(params)
        self._covariance_limit = _finite_limit(
            COVARIANCE_LIMIT * max(1.0 / params.gain_weight, 3.0 * params.covariance_max))

    @property
    def estimate(self) -> Vector3:
        return _clip(self._theta, self._params.lower, self._params.upper)

    @property
    def state(self) -> Vector3:
        """
        Return the unconstrained least-squares Θ̂ the law keeps.

        ``estimate`` is its projection onto the box. How far it lies outside the box is the
        projection's wind-up.
        """
        return self._theta

    @property
    def covariance(self) -> tuple[Vector3, Vector3, Vector3]:
        """
        Return P, the (scaled) parameter covariance.

        For ``filtered``: that of the filtered regression.
        """
        p = self._p
        return ((p[0][0], p[0][1], p[0][2]), (p[1][0], p[1][1], p[1][2]),
                (p[2][0], p[2][1], p[2][2]))

    def _large_error(self, error: float, dt: float) -> bool:
        """
        Return whether to reset the covariance on this sample's prediction error.

        That is when |ξ| has stayed above ``reset_error`` for ``reset_time``, this sample
        (of ``dt``) included.
        """
        params = self._params
        if not 0.0 < params.reset_error < abs(error):
            self._large_for = 0.0
            return False
        self._large_for += dt
        if self._large_for < params.reset_time:
            return False
        self._large_for = 0.0
        return True

    def _reset_covariance(self) -> None:
        p0 = 1.0 / self._params.gain_weight
        self._p = [[p0, 0.0, 0.0], [0.0, p0, 0.0], [0.0, 0.0, p0]]

    def _healthy(self) -> bool:
        """Θ̂ finite and within its limit; P finite, bounded, with a non-negative diagonal."""
        return _within(self._theta, self._limit) and _sane_covariance(
            self._p, self._covariance_limit)


class LeastSquaresEstimator(_RecursiveLeastSquares):
    """Recursive least squares with forgetting and a bounded covariance (see module)."""

    resets: int
    """Covariance resets on a prediction error above ``reset_error``."""
    faults: int
    """States put back to the prior because they went non-finite or out of bounds."""
    _theta: Vector3

    def __init__(self, params: EstimatorParams) -> None:
        self.configure(params)
        self.reset()

    def configure(self, params: EstimatorParams) -> None:
        _check_least_squares(params)
        self._set_limits(params)
        self._wide_lower, self._wide_upper = _widened(params.lower, params.upper)

    def reset(self) -> None:
        self._restore_prior()
        self.resets = 0
        self.faults = 0
        self._large_for = 0.0

    def _restore_prior(self) -> None:
        self._reset_covariance()
        self._theta = self._params.initial

    def update(self, regressor: Vector3, torque: float, dt: float) -> float:
        params, p, z = self._params, self._p, regressor
        prediction_error = torque - _dot(z, self.estimate)
        error = torque - _dot(z, self._theta)
        if not (_usable(z, torque, dt) and math.isfinite(error)
                and math.isfinite(prediction_error)):
            return _finite_or_zero(prediction_error)
        forgetting = max(math.exp(-min(dt, params.max_dt) / params.forgetting_time),
                         FORGETTING_FLOOR)
        pz = (p[0][0] * z[0] + p[0][1] * z[1] + p[0][2] * z[2],
              p[1][0] * z[0] + p[1][1] * z[1] + p[1][2] * z[2],
              p[2][0] * z[0] + p[2][1] * z[1] + p[2][2] * z[2])
        zpz = _dot(z, pz)
        if not math.isfinite(zpz):
            return prediction_error
        if self._large_error(error, min(dt, params.max_dt)):
            self.resets += 1
            # p still names the covariance from before the reset: this sample's gain comes
            # from it and its update of P is dropped, so P(0) takes effect from the next
            # sample. Kept as it is: the published results were computed this way.
            self._reset_covariance()
        denominator = max(forgetting + zpz, forgetting)
        gain = (pz[0] / denominator, pz[1] / denominator, pz[2] / denominator)
        th = self._theta
        # The unconstrained fit, held within the box widened by its own width on either side
        # (as ``filtered``): no wind-up when noise drives it outward.
        self._theta = _clip((th[0] + gain[0] * error, th[1] + gain[1] * error,
                             th[2] + gain[2] * error), self._wide_lower, self._wide_upper)
        # P⁺ = (P − K·Zᵀ·P)/λ; P is symmetric so (Zᵀ·P)ⱼ = pzⱼ.
        trace = 0.0
        for i in range(3):
            row = p[i]
            for j in range(3):
                row[j] -= gain[i] * pz[j]
            trace += row[i]
        if trace <= 3.0 * params.covariance_max * forgetting:
            for row in p:
                row[0] /= forgetting
                row[1] /= forgetting
                row[2] /= forgetting
        for i in range(3):
            if p[i][i] < params.covariance_min:
                p[i][i] = params.covariance_min
        _bound_off_diagonal(p)
        if not self._healthy():
            self.faults += 1
            self._restore_prior()
        return prediction_error


MEASURED_RESET_TIME = 0.1
"""``reset_time`` (s) of a trial on measured signals (a sensor preset other than ``ideal``):
the noise of a finite-difference θ̈ and of the τ_h estimate keeps |ξ| above ``reset_error`` on
most samples of ``harsh``, but not for 100 samples in a row; a changed payload does."""
DEAD_ZONE_SIGMAS = 3.0
"""The dead zone is this many standard deviations of the filtered noise wide."""
EXCITATION_INTERVAL = 10
"""``filtered`` decomposes R every this many samples (and at the first): R moves on the scale
of T_w, so a projector 10 ms old at 1 kHz is current; the decomposition is most of an update's
cost."""
_SERIES_BELOW = 1e-3
"""h = a·dt below which β(h) = (h + expm1(−h))/h is summed as its series (no cancellation)."""

Matrix3 = tuple[Vector3, Vector3, Vector3]
_ZERO3: Matrix3 = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
_IDENTITY3: Matrix3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def filter_coefficients(a: float, dt: float) -> tuple[float, float]:
    """
    (p, β) of the first-order hold discretisation of H(s) = a/(s + a) over a step dt.

    With u linear between samples, x(t_k) = p·x(t_{k−1}) + β·u_k + (1 − p − β)·u_{k−1}
    exactly, p = e^(−a·dt), β = 1 − (1 − p)/(a·dt). A piecewise-constant u held over the step
    that ends at t_k (the plant's torques) filters exactly as x_k = p·x_{k−1} + (1 − p)·u_k.
    """
    h = a * dt
    p = math.exp(-h)
    if h < _SERIES_BELOW:
        beta = h * (0.5 - h * (1.0 / 6.0 - h * (1.0 / 24.0 - h / 120.0)))
    else:
        beta = (h + math.expm1(-h)) / h
    return p, beta


def symmetric_eigenvalues(m: Matrix3) -> Vector3:
    """
    Return the eigenvalues of a symmetric 3×3 matrix, largest first.

    In closed form (trigonometric), computed on m scaled to entries ≤ 1 (so that squares
    neither overflow nor underflow).
    """
    scale = max(abs(v) for row in m for v in row)
    if not 0.0 < scale < math.inf:
        return (scale, scale, scale) if scale == 0.0 else (math.nan,) * 3
    a00, a01, a02 = m[0][0] / scale, m[0][1] / scale, m[0][2] / scale
    a11, a12, a22 = m[1][1] / scale, m[1][2] / scale, m[2][2] / scale
    off = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    if off == 0.0:
        e = sorted((a00, a11, a22), reverse=True)
        return (e[0] * scale, e[1] * scale, e[2] * scale)
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off) / 6.0)
    if p == 0.0:
        return (q * scale, q * scale, q * scale)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02))
    r = min(max(det / (2.0 * p * p * p), -1.0), 1.0)
    phi = math.acos(r) / 3.0
    largest = q + 2.0 * p * math.cos(phi)
    smallest = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    return (largest * scale, (3.0 * q - largest - smallest) * scale, smallest * scale)


def _eigenvector(m: Matrix3, value: float) -> Vector3 | None:
    """
    Return a unit eigenvector of symmetric ``m`` for its (simple) eigenvalue ``value``.

    It is the widest cross product of two rows of m − value·I; None when they are all
    (nearly) parallel.
    """
    r0 = (m[0][0] - value, m[0][1], m[0][2])
    r1 = (m[1][0], m[1][1] - value, m[1][2])
    r2 = (m[2][0], m[2][1], m[2][2] - value)
    best, norm = (0.0, 0.0, 0.0), 0.0
    for u, v in ((r0, r1), (r0, r2), (r1, r2)):
        c = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        n = _dot(c, c)
        if n > norm:
            best, norm = c, n
    scale = max(_dot(r0, r0), _dot(r1, r1), _dot(r2, r2))
    if not (norm > 1e-20 * scale * scale and math.isfinite(norm)):
        return None
    length = math.sqrt(norm)
    return (best[0] / length, best[1] / length, best[2] / length)


def _outer(v: Vector3) -> Matrix3:
    return ((v[0] * v[0], v[0] * v[1], v[0] * v[2]), (v[1] * v[0], v[1] * v[1], v[1] * v[2]),
            (v[2] * v[0], v[2] * v[1], v[2] * v[2]))


def excited_projector(information: Matrix3, threshold: float) -> tuple[Matrix3, int, float]:
    """
    Return (Π, n, λ_min) of R: its excited directions' projector and count, its least eigenvalue.

    Π is the orthogonal projector onto the eigen-directions of R above ``threshold``, n how
    many there are, and λ_min R's smallest eigenvalue (0.0 for a zero or non-finite R). An
    excited direction whose eigenvector is ill-defined (a nearly double
    eigenvalue straddling the threshold) is counted as not excited: freezing is the safe
    side.
    """
    scale = max(abs(v) for row in information for v in row)
    if not 0.0 < scale < math.inf:
        return _ZERO3, 0, 0.0
    # The eigenvectors from the matrix scaled to entries ≤ 1: its rows' cross products
    # neither overflow nor underflow.
    r0, r1, r2 = information
    information = ((r0[0] / scale, r0[1] / scale, r0[2] / scale),
                   (r1[0] / scale, r1[1] / scale, r1[2] / scale),
                   (r2[0] / scale, r2[1] / scale, r2[2] / scale))
    values = symmetric_eigenvalues(information)
    smallest = values[2] * scale
    n = sum(1 for v in values if v * scale > threshold)
    if n == 0:
        return _ZERO3, 0, smallest
    if n == 3:
        return _IDENTITY3, 3, smallest
    if n == 1:
        v = _eigenvector(information, values[0])
        return (_ZERO3, 0, smallest) if v is None else (_outer(v), 1, smallest)
    v = _eigenvector(information, values[2])
    if v is None:
        return _ZERO3, 0, smallest
    o = _outer(v)
    return ((1.0 - o[0][0], -o[0][1], -o[0][2]), (-o[1][0], 1.0 - o[1][1], -o[1][2]),
            (-o[2][0], -o[2][1], 1.0 - o[2][2])), 2, smallest


def _widened(lower: Vector3, upper: Vector3) -> tuple[Vector3, Vector3]:
    """Return the box widened by its own width on either side, within the finite floats."""
    big = sys.float_info.max
    lo = tuple(max(lo - (hi - lo), -big) for lo, hi in zip(lower, upper))
    hi = tuple(min(hi + (hi - lo), big) for lo, hi in zip(lower, upper))
    return (lo[0], lo[1], lo[2]), (hi[0], hi[1], hi[2])


def _matvec(m: Matrix3, v: Vector3) -> Vector3:
    return (_dot(m[0], v), _dot(m[1], v), _dot(m[2], v))


class _StepConstants(NamedTuple):
    p: float
    """e^(−a·dt)"""
    beta: float
    gamma: float
    """1 − p − β"""
    zoh: float
    """1 − p"""
    keep: float
    """μ = e^(−dt/T_w)"""
    new: float
    """1 − μ"""
    dead_zone: float
    forgetting: float
    """λ = e^(−dt/T_f), floored"""
    offset: float
    """1 − e^(−dt/T_o); 0 without an offset"""


class FilteredEstimator(_RecursiveLeastSquares):
    """
    RLS on the regression filtered by H(s) = a/(s + a): no θ̈ needed (see module).

    ``update`` reads θ̇ = Z[1] and g·sin θ = Z[2] only; Z[0] (θ̈) may be anything, NaN too.
    """

    resets: int
    """Covariance resets on a filtered prediction error above ``reset_error``."""
    faults: int
    """States put back to the prior because they went non-finite or out of bounds."""
    frozen: int
    """Samples at which some direction of Θ̂ was frozen (not excited): all of them, or the
    others outside the dead zone."""
    dead_zone_samples: int
    """Samples whose filtered prediction error was inside the dead zone (no update)."""
    _theta: Vector3

    def __init__(self, params: EstimatorParams) -> None:
        self.configure(params)
        self.reset()

    def configure(self, params: EstimatorParams) -> None:
        _check_least_squares(params)
        if not 0.0 < params.filter_cutoff < math.inf:
            raise ValueError(f'filter_cutoff must be > 0 Hz and finite, got '
                             f'{params.filter_cutoff}')
        if not 0.0 <= params.noise_level < math.inf:
            raise ValueError(f'noise_level must be >= 0 N·m and finite, got '
                             f'{params.noise_level}')
        if not 0.0 < params.excitation_time < math.inf:
            raise ValueError(f'excitation_time must be > 0 s and finite, got '
                             f'{params.excitation_time}')
        if not 0.0 <= params.excitation_threshold < math.inf:
            raise ValueError(f'excitation_threshold must be >= 0 and finite, got '
                             f'{params.excitation_threshold}')
        if not 0.0 <= params.offset_time < math.inf:
            raise ValueError(f'offset_time must be >= 0 s and finite, got '
                             f'{params.offset_time}')
        self._set_limits(params)
        self._a = _finite_limit(2.0 * math.pi * params.filter_cutoff)
        self._wide_lower, self._wide_upper = _widened(params.lower, params.upper)
        self._coefficients: _StepConstants | None = None
        self._coefficients_dt = math.nan

    @property
    def information(self) -> Matrix3:
        """R̄ = Σ w_k·Z_f·Z_fᵀ / Σ w_k over the window T_w: the recent data's information."""
        r = self._r
        return ((r[0][0], r[0][1], r[0][2]), (r[1][0], r[1][1], r[1][2]),
                (r[2][0], r[2][1], r[2][2]))

    @property
    def excitation(self) -> float:
        """Return the smallest eigenvalue of R̄ at its last decomposition (0 before any data)."""
        return self._excitation

    @property
    def excited_directions(self) -> int:
        """How many eigen-directions of R̄ are above the threshold (the others are frozen)."""
        return self._excited

    @property
    def filtered(self) -> tuple[Vector3, float] | None:
        """
        Return (Z_f, y_f) of the last sample taken, None before the first.

        Both are taken before the offset's means are taken off.
        """
        if self._state is None:
            return None
        v, xv, xg, y = self._state
        return (self._a * (v - xv), xv, xg), y

    def reset(self) -> None:
        self._restore_prior()
        self.resets = 0
        self.faults = 0
        self._large_for = 0.0
        self.frozen = 0
        self.dead_zone_samples = 0

    def _restore_prior(self) -> None:
        self._reset_covariance()
        self._theta = _clip(self._params.initial, self._params.lower, self._params.upper)
        self._state: tuple[float, float, float, float] | None = None
        self._previous_gravity = 0.0
        self._mean = [0.0, 0.0, 0.0, 0.0]
        self._mean_samples = 0
        self._r = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        self._projector, self._excited, self._excitation = _ZERO3, 0, 0.0
        self._since_decomposition = 0

    def _step_coefficients(self, dt: float) -> _StepConstants:
        """
        Return what a step of ``dt`` needs.

        Kept while dt repeats (every sample at a fixed rate).
        """
        cached = self._coefficients
        if cached is not None and self._coefficients_dt == dt:
            return cached
        params = self._params
        p, beta = filter_coefficients(self._a, dt)
        window = dt / params.excitation_time
        dead_zone = (DEAD_ZONE_SIGMAS * params.noise_level * math.sqrt((1.0 - p) / (1.0 + p))
                     if params.noise_level > 0.0 else 0.0)
        self._coefficients = _StepConstants(
            p, beta, 1.0 - p - beta, 1.0 - p, math.exp(-window), -math.expm1(-window),
            dead_zone, max(math.exp(-dt / params.forgetting_time), FORGETTING_FLOOR),
            -math.expm1(-dt / params.offset_time) if params.offset_time > 0.0 else 0.0)
        self._coefficients_dt = dt
        return self._coefficients

    def update(self, regressor: Vector3, torque: float, dt: float) -> float:
        """
        Filter θ̇, g·sin θ and y = τ_h + τ_a; one RLS step on (Z_f, y_f); return ξ_f.

        ξ_f = y_f − Z_f·Θ̂ before this sample's update (with ``offset_time``, of the regression
        less its means); 0.0 for a skipped sample.
        """
        velocity, gravity = regressor[1], regressor[2]
        if not (math.isfinite(velocity) and math.isfinite(gravity) and math.isfinite(torque)
                and 0.0 < dt < math.inf):
            return 0.0
        params = self._params
        dt = min(dt, params.max_dt)
        state, c = self._state, self._step_coefficients(dt)
        if state is None:
            # At rest this is the filters' steady state; a start in motion leaves I·θ̈(0)
            # decaying as e^(−a·t) in the filtered regression (see module).
            xv, xg, y = velocity, gravity, torque
        else:
            p, beta, gamma = c.p, c.beta, c.gamma
            v0, xv, xg, y = state
            xv = p * xv + beta * velocity + gamma * v0
            xg = p * xg + beta * gravity + gamma * self._previous_gravity
            y = p * y + c.zoh * torque
        z = (self._a * (velocity - xv), xv, xg)
        if not (math.isfinite(y - _dot(z, self._theta)) and math.isfinite(_dot(z, z))):
            # Overflow (|θ̇| or |τ| ≳ 1e150): the filters start again from this sample's
            # successor, the estimate untouched.
            self._state = None
            return 0.0
        self._state, self._previous_gravity = (velocity, xv, xg, y), gravity
        if c.offset > 0.0:
            z, y = self._without_offset(z, y, 0.0 if state is None else c.offset)
        error = y - _dot(z, self._theta)
        if not (math.isfinite(error) and math.isfinite(_dot(z, z))):
            # The means overflowed against this sample (|τ| ≳ 1e307 of either sign in turn):
            # filters and means start again from the next sample, the estimate untouched.
            self._state = None
            return 0.0
        self._observe(z, c)
        if state is None:
            return error
        if self._excited == 0:
            self.frozen += 1
            return error
        # The dead zone: DEAD_ZONE_SIGMAS standard deviations of white noise of
        # ``noise_level`` after H, whose variance is (1 − p)/(1 + p) times the noise's.
        if abs(error) <= c.dead_zone:
            self.dead_zone_samples += 1
            self._large_for = 0.0
            return error
        self.frozen += self._excited < 3
        self._learn(z, error, c.forgetting, dt)
        return error

    def _without_offset(self, z: Vector3, y: float, offset: float) -> tuple[Vector3, float]:
        """
        Return (Z_f − m_Z, y_f − m_y): the filtered regression less its recent means m.

        Each m ← m + w·(x − m) with w = max(1/n, 1 − e^(−dt/T_o)) (the mean of the n samples since
        the filters started, then an exponential one): a constant c in y cancels exactly.
        """
        m = self._mean
        if offset == 0.0 or self._mean_samples == 0:
            # The first sample (the filters started, or the offset was just turned on).
            self._mean, self._mean_samples = [z[0], z[1], z[2], y], 1
            return (0.0, 0.0, 0.0), 0.0
        self._mean_samples = n = self._mean_samples + 1
        w = max(1.0 / n, offset)
        m[0] += w * (z[0] - m[0])
        m[1] += w * (z[1] - m[1])
        m[2] += w * (z[2] - m[2])
        m[3] += w * (y - m[3])
        return (z[0] - m[0], z[1] - m[1], z[2] - m[2]), y - m[3]

    @property
    def offset(self) -> float:
        """
        Return ĉ = m_y − m_Z·Θ̂, the constant torque offset in N·m.

        It is the offset the current estimate leaves in the recent filtered data (0.0 without
        ``offset_time``).
        """
        if self._params.offset_time == 0.0 or self._mean_samples == 0:
            return 0.0
        m = self._mean
        return m[3] - _dot((m[0], m[1], m[2]), self.estimate)

    def _observe(self, z: Vector3, c: _StepConstants) -> None:
        """
        Update R̄ ← μ·R̄ + (1 − μ)·Z_f·Z_fᵀ, μ = e^(−dt/T_w), and decompose it now and then.

        Its eigen-directions are recomputed every ``EXCITATION_INTERVAL`` samples.
        """
        keep, new = c.keep, c.new
        r0, r1, r2 = self._r
        z0, z1, z2 = z
        w0, w1 = new * z0, new * z1
        r0[0] = keep * r0[0] + w0 * z0
        r0[1] = r1[0] = keep * r0[1] + w0 * z1
        r0[2] = r2[0] = keep * r0[2] + w0 * z2
        r1[1] = keep * r1[1] + w1 * z1
        r1[2] = r2[1] = keep * r1[2] + w1 * z2
        r2[2] = keep * r2[2] + new * z2 * z2
        if not math.isfinite(r0[0] + r0[1] + r0[2] + r1[1] + r1[2] + r2[2]):
            # Only samples near the float range's end get here (|Z_f|² ~ 1e308): that
            # window's information is unknown, so the monitor starts again, frozen.
            self._r = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
            self._since_decomposition = 0
        self._since_decomposition -= 1
        if self._since_decomposition <= 0:
            self._since_decomposition = EXCITATION_INTERVAL
            information = self.information
            self._projector, self._excited, smallest = excited_projector(
                information, self._params.excitation_threshold)
            self._excitation = max(smallest, 0.0)  # R̄ ⪰ 0: below 0 is rounding

    def _learn(self, z: Vector3, error: float, forgetting: float, dt: float) -> None:
        """
        Take an RLS step with Θ̂ moved and P forgotten only in the excited directions Π.

        K = P·Z/(1 + Z·P·Z), Θ̂ += Π·K·ξ, P ← P − K·Zᵀ·P + (1/λ − 1)·Π·P·Π.
        """
        params, projector = self._params, self._projector
        if self._large_error(error, dt):
            self.resets += 1
            self._reset_covariance()
        p = self._p
        pz = (p[0][0] * z[0] + p[0][1] * z[1] + p[0][2] * z[2],
              p[1][0] * z[0] + p[1][1] * z[1] + p[1][2] * z[2],
              p[2][0] * z[0] + p[2][1] * z[1] + p[2][2] * z[2])
        zpz = _dot(z, pz)
        if not math.isfinite(zpz):
            return
        denominator = max(1.0 + zpz, 1.0)
        gain = (pz[0] / denominator, pz[1] / denominator, pz[2] / denominator)
        if self._excited < 3:
            gain = _matvec(projector, gain)  # frozen directions do not move
        th = self._theta
        # As for RLS, the state is the unconstrained fit (a true value on the box's edge,
        # b = 0, is fitted as it is), but held within the box widened by its own width on
        # either side: noise can push it there and no further (no wind-up).
        self._theta = _clip((th[0] + gain[0] * error, th[1] + gain[1] * error,
                             th[2] + gain[2] * error), self._wide_lower, self._wide_upper)
        for i in range(3):
            row, k = p[i], pz[i] / denominator
            row[0] -= k * pz[0]
            row[1] -= k * pz[1]
            row[2] -= k * pz[2]
        trace = p[0][0] + p[1][1] + p[2][2]
        if trace <= 3.0 * params.covariance_max * forgetting:
            # Only the excited directions forget: P is not inflated where data say nothing.
            inflate = 1.0 / forgetting - 1.0
            if self._excited == 3:
                for row in p:
                    row[0] += inflate * row[0]
                    row[1] += inflate * row[1]
                    row[2] += inflate * row[2]
            else:
                current = self.covariance
                pp = (_matvec(current, projector[0]), _matvec(current, projector[1]),
                      _matvec(current, projector[2]))  # (P·Π)ᵀ = Π·P
                for i in range(3):
                    for j in range(3):
                        p[i][j] += inflate * _dot(projector[i], (pp[0][j], pp[1][j],
                                                                 pp[2][j]))
        for i in range(3):
            if p[i][i] < params.covariance_min:
                p[i][i] = params.covariance_min
        # Symmetric by construction up to rounding; kept exactly so.
        for i, j in ((0, 1), (0, 2), (1, 2)):
            mean = 0.5 * (p[i][j] + p[j][i])
            p[i][j] = p[j][i] = mean
        if not self._healthy():
            self.faults += 1
            self._restore_prior()


def make_estimator(kind: str, params: EstimatorParams) -> Estimator:
    """Build the estimator named ``kind`` (one of ``ESTIMATOR_KINDS``)."""
    if kind == 'gradient':
        return GradientEstimator(params)
    if kind == 'least_squares':
        return LeastSquaresEstimator(params)
    if kind == 'filtered':
        return FilteredEstimator(params)
    raise ValueError(f'estimator must be one of {ESTIMATOR_KINDS}, got {kind!r}')
