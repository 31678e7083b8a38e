"""A trial's summary: its figures, from what its observer recorded (live or from a bag)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from exosuit_control.trials.bags import read_metadata
from exosuit_control.trials.config import TrialConfig, TrialError
from exosuit_control.trials.metrics import convergence_time, peak, relative_error, rms
from exosuit_control.trials.recording import RECORDER_METADATA_KEY, Recording
from exosuit_sim.arm import ArmParams
from exosuit_sim.energy import ENERGY_NAMES


def bag_info(path: Path) -> dict[str, Any]:
    """What the trial reports about its bag, from the bag's metadata alone."""
    meta = read_metadata(path)
    check = json.loads(meta['custom_data'].get(RECORDER_METADATA_KEY, '{}') or '{}')
    return {'path': str(path), 'storage': meta['storage'], 'messages': meta['messages'],
            'size_bytes': sum(f.stat().st_size for f in path.iterdir() if f.is_file()),
            'complete': bool(check.get('complete', False)), 'lost': int(check.get('lost', -1))}


def summarise(config: TrialConfig, rec: Recording) -> dict[str, Any]:
    """The trial's figures, from what the observer recorded."""
    stamps = sorted(rec.joints)
    expected = config.steps + 1
    missing = [s for s in range(0, config.steps * config.dt_ns + 1, config.dt_ns)
               if s not in rec.joints or s not in rec.human_torque or s not in rec.reference
               or s not in rec.estimates or s not in rec.energy]
    if missing:
        raise TrialError(f'{len(missing)} of {expected} samples were not observed '
                         f'(first missing stamp {missing[0]} ns)')
    times = [s * 1e-9 for s in stamps]
    # Sample 0 carries no applied torque yet; samples 1..K hold the torques of steps 0..K−1.
    human = [rec.human_torque[s] for s in stamps[1:]]
    errors = [rec.joints[s].angle - rec.reference[s] for s in stamps]
    sigma_hat = [rec.estimates[s][2] for s in stamps]
    arm = ArmParams(payload_mass=config.payload_kg)
    sigma_start = sigma = arm.sigma
    per_second = round(1e9 / config.dt_ns)
    final = rec.estimates[stamps[-1]]
    terms = dict(zip(ENERGY_NAMES, rec.energy[max(rec.energy)]))
    plant = rec.diagnostics.get('arm_plant', {})
    transient = {}
    if config.payload_step is not None:
        at, mass = config.payload_step
        arm = ArmParams(payload_mass=mass)
        sigma = arm.sigma
        first = round(at * per_second)
        window = [rec.human_torque[s] for s in stamps[first + 1:first + 1 + per_second]]
        after = stamps[min(first + per_second, len(stamps) - 1)]
        transient = {'payload_step': {
            'time_s': at, 'payload_kg': mass, 'sigma_true_after': sigma,
            'sigma_error_1s_after': relative_error(rec.estimates[after][2], sigma),
            'sigma_settle_time_s': convergence_time(times[first:], sigma_hat[first:], sigma,
                                                    0.05) - at,
            'peak_human_torque_1s_after_nm': peak(window),
            'rms_human_torque_1s_after_nm': rms(window)}}
    return {**transient,
        'controller': config.controller,
        'payload_kg': config.payload_kg,
        'duration_s': config.duration_s,
        'rate_hz': config.rate_hz,
        'reference': config.reference,
        'estimator': config.estimator,
        'human_gravity_feedforward': config.human_gravity,
        'steps': config.steps,
        'samples_observed': len(stamps),
        'rms_human_torque_nm': rms(human),
        'peak_human_torque_nm': peak(human),
        'rms_tracking_error_rad': rms(errors),
        'max_tracking_error_rad': peak(errors),
        'sigma_true': sigma,
        'sigma_hat_final': final[2],
        'sigma_error_final': relative_error(final[2], sigma),
        'sigma_error_at_1s': relative_error(sigma_hat[min(per_second, len(stamps) - 1)],
                                            sigma_start),
        'sigma_convergence_time_s': convergence_time(times, sigma_hat, sigma_start, 0.05),
        'theta_true': list(arm.theta),
        'theta_hat_final': final[:3],
        'missed_commands': int(plant.get('missed_commands', -1)),
        'stale_commands': int(plant.get('stale_commands', -1)),
        'resends': int(plant.get('resends', -1)),
        'metabolic_energy_j': terms['total'],
        'metabolic_terms_j': terms,
        'lockstep_steps_per_s': float(plant.get('lockstep_steps_per_s', 'nan')),
    }
