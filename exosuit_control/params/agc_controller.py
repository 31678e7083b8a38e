# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""agc_controller's parameters: the assistance law, its estimator, watchdog and arm model."""

from __future__ import annotations

from exosuit_control.control.controllers import ACCELERATION_INPUTS, MAX_DELAY_STEPS, MODES
from exosuit_control.control.estimators import (
    ESTIMATOR_KINDS,
    EstimatorParams,
    NEEDS_ACCELERATION,
)
from exosuit_control.control.supervision import LoopTiming, WatchdogSettings
from exosuit_control.params.common import (
    AUTOSTART,
    COM_DISTANCE_RANGE,
    FOREARM_LENGTH_RANGE,
    FOREARM_MASS_RANGE,
    KEY_PARAMETER,
    PAYLOAD_RANGE,
    PAYLOAD_STEP_TIME_RANGE,
    RATE_RANGE,
    RECOVERY_HOLD_RANGE,
    RECOVERY_STEPS_RANGE,
    STAMP_TOLERANCE_RANGE,
    WATCHDOG_STEPS_RANGE,
    WATCHDOG_TIMEOUT_RANGE,
    WRIST_DISTANCE_RANGE,
)
from exosuit_control.params.table import Param, TIMINGS
from exosuit_control.params.typed import AgcControllerParameters
from exosuit_sim.arm import ArmParams

PARAMETERS = (
    Param('mode', 'agc', 'Assistance law', choices=MODES, live=True),
    Param('rate_hz', 1000.0, 'Nominal sample rate (step size of the first sample)', 'Hz',
          *RATE_RANGE),
    Param('max_assist_torque', 80.0, 'Largest elbow torque requested', 'N·m', 0.0, 200.0,
          live=True),
    Param('timing', 'lockstep', 'lockstep: the watchdog counts plant steps; realtime: wall time',
          choices=TIMINGS),
    Param('watchdog_timeout', WatchdogSettings.watchdog_timeout,
          'Realtime: no valid sample for this long trips the '
          'watchdog (zero assistance)', 's', *WATCHDOG_TIMEOUT_RANGE, live=True),
    Param('recovery_hold', WatchdogSettings.recovery_hold,
          'Realtime: fresh valid input needed before assistance resumes',
          's', *RECOVERY_HOLD_RANGE, live=True),
    Param('recovery_steps', WatchdogSettings.recovery_steps,
          'Lockstep: valid samples needed before assistance resumes', '',
          *RECOVERY_STEPS_RANGE, live=True),
    Param('watchdog_steps', WatchdogSettings.watchdog_steps,
          'Lockstep: incomplete samples (a sensor stream missing) in a '
          'row that trip the watchdog', '', *WATCHDOG_STEPS_RANGE, live=True),
    Param('stamp_tolerance', LoopTiming.stamp_tolerance,
          "Realtime: a sample stamped farther than this from the node's "
          'clock is refused', 's', *STAMP_TOLERANCE_RANGE),
    Param('estimator.kind', 'least_squares', 'Parameter estimator', choices=ESTIMATOR_KINDS),
    Param('estimator.initial_inertia', EstimatorParams.initial[0],
          'Θ̂₁(0), inertia', 'kg·m²', 0.0, 5.0),
    Param('estimator.initial_damping', EstimatorParams.initial[1],
          'Θ̂₂(0), damping', 'N·m·s/rad', 0.0, 5.0),
    Param('estimator.initial_sigma', EstimatorParams.initial[2], 'Θ̂₃(0), σ', 'kg·m', 0.0, 10.0),
    Param('estimator.gain_weight', EstimatorParams.gain_weight,
          'Λ = diag(gain_weight); gradient gain Λ⁻¹, RLS P(0)',
          '', 1e-6, 1e3, live=True),
    Param('estimator.forgetting_time', EstimatorParams.forgetting_time,
          'RLS forgetting time constant T_f', 's', 1e-3, 1e4,
          live=True),
    Param('estimator.covariance_max', EstimatorParams.covariance_max,
          'RLS covariance bound p_max', '', 1e-6, 1e9,
          live=True),
    Param('estimator.covariance_min', EstimatorParams.covariance_min,
          'RLS covariance floor p_min', '', 1e-12, 1e6,
          live=True),
    Param('estimator.reset_error', EstimatorParams.reset_error,
          'RLS covariance reset when |ξ| exceeds this (the arm '
          'changed, e.g. a new payload); 0 turns it off. Keep it above the noise of τ_h + τ_a',
          'N·m', 0.0, 1e3, live=True),
    Param('estimator.reset_time', EstimatorParams.reset_time,
          'RLS covariance reset only once |ξ| has stayed above reset_error this long (a changed '
          'arm keeps it up, sensor noise does not); 0: at the first such sample. Trials on '
          'measured signals (sensors other than ideal) set it to 0.1 s', 's', 0.0, 60.0,
          live=True),
    Param('estimator.filter_cutoff', EstimatorParams.filter_cutoff,
          'filtered: cutoff f_c of the regression filter H(s) = a/(s + a), a = 2π·f_c', 'Hz',
          1e-3, 1e3, live=True),
    Param('estimator.noise_level', EstimatorParams.noise_level,
          'filtered: standard deviation of the per-sample noise in τ_h + τ_a; no update while '
          '|ξ_f| is within 3 of its standard deviations after the filter; 0: no dead zone',
          'N·m', 0.0, 1e3, live=True),
    Param('estimator.excitation_time', EstimatorParams.excitation_time,
          'filtered: window T_w of the excitation monitor (information matrix R̄)', 's',
          1e-3, 1e4, live=True),
    Param('estimator.excitation_threshold', EstimatorParams.excitation_threshold,
          'filtered: eigenvalue of R̄ at or below which a direction of Θ̂ is frozen', '',
          0.0, 1e6, live=True),
    Param('estimator.offset_time', EstimatorParams.offset_time,
          'filtered: memory T_o of the constant torque offset (a bias of the τ_h estimate or '
          'load cell) removed from the regression and reported as ĉ; 0: none (taken as 0)', 's',
          0.0, 1e4, live=True),
    Param('estimator.delay', 0.0, "The τ_h estimate's known delay: the regression pairs "
          'each τ_h with Z and τ_a of this much earlier (rounded to samples at rate_hz); '
          '0: no alignment', 's', 0.0, MAX_DELAY_STEPS / 10000.0),
    Param('acceleration_input', 'topic', 'topic: join /elbow/acceleration (θ̈); none: do not '
          "subscribe to it (estimator.kind 'filtered' only)", choices=ACCELERATION_INPUTS),
    Param('gc.payload_mass', 0.0, 'Payload GC is told about', 'kg', *PAYLOAD_RANGE, live=True),
    Param('gc.payload_step_time', -1.0, 'Sim time at which GC is told the payload becomes '
          "gc.payload_step_mass (the plant's payload_step_time); < 0: never",
          's', *PAYLOAD_STEP_TIME_RANGE,
          live=True),
    Param('gc.payload_step_mass', 0.0, 'Payload GC is told about from gc.payload_step_time',
          'kg', *PAYLOAD_RANGE, live=True),
    Param('gc.forearm_mass', ArmParams.forearm_mass, 'm_e GC is told about',
          'kg', *FOREARM_MASS_RANGE),
    Param('gc.forearm_length', ArmParams.forearm_length, 'l_e GC is told about',
          'm', *FOREARM_LENGTH_RANGE),
    Param('gc.com_distance', ArmParams.com_distance, 'l_c GC is told about',
          'm', *COM_DISTANCE_RANGE),
    Param('gc.wrist_distance', ArmParams.wrist_distance, 'l_w GC is told about',
          'm', *WRIST_DISTANCE_RANGE),
    KEY_PARAMETER,
    AUTOSTART,
)


def check_combination(values: AgcControllerParameters) -> str | None:
    """Why the estimator's parameters do not fit together, or None."""
    low, high = values.estimator_covariance_min, values.estimator_covariance_max
    if low > high:
        return (f'estimator.covariance_min ({low}) must not exceed '
                f'estimator.covariance_max ({high})')
    kind = values.estimator_kind
    if values.acceleration_input == 'none' and kind in NEEDS_ACCELERATION:
        return (f'estimator.kind {kind!r} regresses on θ̈ and needs acceleration_input '
                "'topic'; with acceleration_input 'none' use estimator.kind 'filtered'")
    return None
