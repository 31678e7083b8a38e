"""Online estimators of Θ = [I, b, σ] from the prediction error (the paper's adaptation law).

The arm obeys Z·Θ = τ_h + τ_a with the regressor Z = [θ̈, θ̇, g·sin θ]. Given the measured
torque y = τ_h + τ_a, the prediction error is ξ = y − Z·Θ̂. Two estimators share one interface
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
up or put down — and old data would only slow the re-learning.

Both report Θ̂ inside a box of physically plausible values. The gradient law clips its state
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
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import sys
from typing import Literal, Protocol

EstimatorKind = Literal['gradient', 'least_squares']
ESTIMATOR_KINDS: tuple[str, ...] = ('gradient', 'least_squares')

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
    max_dt: float = 0.1
    """Longest step (s) one update uses; a longer dt is clamped to it (100 steps at 1 kHz)."""


class Estimator(Protocol):
    """What the AGC controller needs from an estimator."""

    faults: int
    """How often the state went non-finite or out of bounds and was put back to the prior."""

    @property
    def estimate(self) -> Vector3:
        """Current Θ̂ = [I, b, σ]."""
        ...

    def update(self, regressor: Vector3, torque: float, dt: float) -> float:
        """Take one sample Z, y = τ_h + τ_a; return the prior prediction error ξ = y − Z·Θ̂.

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


def _finite_limit(value: float) -> float:
    """``value``, or the largest float if it overflowed: a limit that never lets ±inf pass."""
    return min(value, sys.float_info.max)


def _estimate_limit(params: EstimatorParams) -> Vector3:
    lo, hi, init = params.lower, params.upper, params.initial
    return (_finite_limit(ESTIMATE_LIMIT * max(1.0, abs(lo[0]), abs(hi[0]), abs(init[0]))),
            _finite_limit(ESTIMATE_LIMIT * max(1.0, abs(lo[1]), abs(hi[1]), abs(init[1]))),
            _finite_limit(ESTIMATE_LIMIT * max(1.0, abs(lo[2]), abs(hi[2]), abs(init[2]))))


def _usable(regressor: Vector3, torque: float, dt: float) -> bool:
    """A sample an update can take: finite Z and y, 0 < dt < ∞."""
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


class LeastSquaresEstimator:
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
        _check_shared(params)
        if not 0.0 < params.forgetting_time < math.inf:
            raise ValueError(
                f'forgetting_time must be > 0 s and finite, got {params.forgetting_time}')
        if not params.reset_error >= 0.0:
            raise ValueError(f'reset_error must be >= 0 N·m, got {params.reset_error}')
        if not 0.0 < params.covariance_min <= params.covariance_max < math.inf:
            raise ValueError(
                'covariance bounds need 0 < covariance_min <= covariance_max < inf, got '
                f'{params.covariance_min} and {params.covariance_max}')
        self._params = params
        self._limit = _estimate_limit(params)
        self._covariance_limit = _finite_limit(
            COVARIANCE_LIMIT * max(1.0 / params.gain_weight, 3.0 * params.covariance_max))

    @property
    def estimate(self) -> Vector3:
        return _clip(self._theta, self._params.lower, self._params.upper)

    @property
    def covariance(self) -> tuple[Vector3, Vector3, Vector3]:
        """P, the (scaled) parameter covariance."""
        p = self._p
        return ((p[0][0], p[0][1], p[0][2]), (p[1][0], p[1][1], p[1][2]),
                (p[2][0], p[2][1], p[2][2]))

    def reset(self) -> None:
        self._restore_prior()
        self.resets = 0
        self.faults = 0

    def _restore_prior(self) -> None:
        self._reset_covariance()
        self._theta = self._params.initial

    def _reset_covariance(self) -> None:
        p0 = 1.0 / self._params.gain_weight
        self._p = [[p0, 0.0, 0.0], [0.0, p0, 0.0], [0.0, 0.0, p0]]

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
        if 0.0 < params.reset_error < abs(error):
            self.resets += 1
            # p still names the covariance from before the reset: this sample's gain comes
            # from it and its update of P is dropped, so P(0) takes effect from the next
            # sample. Kept as it is: the published results were computed this way.
            self._reset_covariance()
        denominator = max(forgetting + zpz, forgetting)
        gain = (pz[0] / denominator, pz[1] / denominator, pz[2] / denominator)
        th = self._theta
        self._theta = (th[0] + gain[0] * error, th[1] + gain[1] * error, th[2] + gain[2] * error)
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
        if not self._healthy():
            self.faults += 1
            self._restore_prior()
        return prediction_error

    def _healthy(self) -> bool:
        """Θ̂ finite and within its limit; P finite, bounded, with a non-negative diagonal."""
        p, limit = self._p, (self._covariance_limit,) * 3
        return (_within(self._theta, self._limit)
                and _within((p[0][0], p[0][1], p[0][2]), limit)
                and _within((p[1][0], p[1][1], p[1][2]), limit)
                and _within((p[2][0], p[2][1], p[2][2]), limit)
                and p[0][0] >= 0.0 and p[1][1] >= 0.0 and p[2][2] >= 0.0)


def make_estimator(kind: str, params: EstimatorParams) -> Estimator:
    """Build the estimator named ``kind`` (one of ``ESTIMATOR_KINDS``)."""
    if kind == 'gradient':
        return GradientEstimator(params)
    if kind == 'least_squares':
        return LeastSquaresEstimator(params)
    raise ValueError(f'estimator must be one of {ESTIMATOR_KINDS}, got {kind!r}')
