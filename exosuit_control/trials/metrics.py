# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Trial metrics: human effort, tracking, estimation error, and the paper's % reductions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math


def rms(values: Sequence[float]) -> float:
    """Root mean square; 0 for an empty sequence."""
    if not values:
        return 0.0
    return math.sqrt(math.fsum(v * v for v in values) / len(values))


def peak(values: Sequence[float]) -> float:
    """Largest magnitude; 0 for an empty sequence."""
    return max((abs(v) for v in values), default=0.0)


def reduction_percent(assisted: float, unassisted: float) -> float:
    """(unassisted − assisted)/unassisted in %, the paper's Table 5 and Fig. 8 measure."""
    if unassisted == 0.0:
        return math.nan
    return 100.0 * (unassisted - assisted) / unassisted


def relative_error(estimate: float, truth: float) -> float:
    """|estimate − truth| / |truth|."""
    return abs(estimate - truth) / abs(truth)


def convergence_time(times: Sequence[float], estimates: Sequence[float], truth: float,
                     tolerance: float) -> float:
    """
    First time after which the estimate stays within ``tolerance`` (relative) of the truth.

    NaN if it never settles within the record.
    """
    settled = math.nan
    for t, value in zip(times, estimates):
        if relative_error(value, truth) <= tolerance:
            if math.isnan(settled):
                settled = t
        else:
            settled = math.nan
    return settled


@dataclass(frozen=True)
class TrialMetrics:
    rms_human_torque_nm: float
    peak_human_torque_nm: float
    rms_tracking_error_rad: float
    max_tracking_error_rad: float
    sigma_error_final: float
    """|σ̂ − σ|/σ at the end of the trial."""


def trial_metrics(human_torque: Sequence[float], tracking_error: Sequence[float],
                  sigma_hat_final: float, sigma_true: float) -> TrialMetrics:
    return TrialMetrics(
        rms_human_torque_nm=rms(human_torque),
        peak_human_torque_nm=peak(human_torque),
        rms_tracking_error_rad=rms(tracking_error),
        max_tracking_error_rad=peak(tracking_error),
        sigma_error_final=relative_error(sigma_hat_final, sigma_true),
    )
