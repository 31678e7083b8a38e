# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The ``opensim_arm26`` plant back end in-process: steps/s at 1 kHz, where the time goes, tracking.

    .venv/bin/python bench/opensim_arm26.py [--seconds 4] [--payload 3] [--repeat 3]
    .venv/bin/python bench/opensim_arm26.py --profile        # + cProfile: time per OpenSim call
    .venv/bin/python bench/opensim_arm26.py --tracking       # RMS angle error, every reference,
                                                             # 0/3/5/10 kg, unassisted and GC
    .venv/bin/python bench/opensim_arm26.py --trial          # + in-process lockstep AGC trials
                                                             # on both back ends, alternated

Each step is what a plant step does with this back end: the simulated human's tracking law,
static optimisation over the six muscles at OpenSim's fibre state, inverse activation dynamics,
the cable's tension from τ_m, ``Manager.integrate`` over 1 ms, and the sample's read-out (θ̈,
tendon forces, moment arms, the Umberger probe). The motor torque is gravity compensation told
arm26's true σ (what GC sends with the right parameters), so the cable is loaded as in a trial.
Prints figures with the load average beside them; asserts nothing (the target, 300 steps/s on
this two-core machine, is read off the output).

``--trial``: the issue's figure, an AGC trial at the payload through the node graph in-process
(lockstep, 1 kHz, no bag), ``opensim_arm26`` and ``rigid_1dof`` one after the other ``repeat``
times: the summary's ``lockstep_steps_per_s`` (steps over the plant's stepping wall time) and
the trial's whole wall time, start-up and wrap-up included.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import math
import os
import pstats
import statistics
import time
from typing import Any

from exosuit_sim.arm import ArmParams, GRAVITY
from exosuit_sim.cable import gain
from exosuit_sim.human import HumanParams
from exosuit_sim.opensim_arm26 import Arm26Options, OpenSimArm26
from exosuit_sim.plant import PlantModel, PlantSample
from exosuit_sim.reference import Reference

DT = 1e-3
WIDE_RANGE = (-math.pi / 2 - 0.3, math.radians(130.0))


def _backend(reference: str, payload: float, assisted: bool) -> OpenSimArm26:
    model = PlantModel(arm=ArmParams(payload_mass=payload),
                       human=HumanParams(gravity_feedforward=not assisted),
                       reference=Reference(reference))
    wide = WIDE_RANGE if reference == 'paper_sine' else None
    return OpenSimArm26(model, Arm26Options(elbow_range=wide))


def _gc(backend: OpenSimArm26, sample: PlantSample) -> float:
    sigma = backend.equivalent_arm().sigma
    g = gain(sample.angle, sample.motor_velocity, backend.model.cable)
    return max(0.0, sigma * GRAVITY * math.sin(sample.angle) / g) if g > 0.0 else 0.0


def run(backend: OpenSimArm26, seconds: float, assisted: bool) -> list[PlantSample]:
    sample = backend.initial()
    out = [sample]
    for k in range(round(seconds / DT)):
        motor = _gc(backend, sample) if assisted else 0.0
        sample = backend.step(sample, motor, DT, time=(k + 1) * DT)
        out.append(sample)
    return out


def speed(seconds: float, payload: float, repeat: int) -> dict[str, Any]:
    rates, cpu_rates = [], []
    for _ in range(repeat):
        backend = _backend('flex', payload, True)
        start, cpu = time.perf_counter(), time.process_time()
        run(backend, seconds, True)
        steps = round(seconds / DT)
        rates.append(steps / (time.perf_counter() - start))
        cpu_rates.append(steps / (time.process_time() - cpu))
    return {'payload_kg': payload, 'seconds': seconds, 'steps_per_s': rates,
            'best': max(rates), 'median': statistics.median(rates),
            'steps_per_cpu_s': cpu_rates, 'best_per_cpu_s': max(cpu_rates),
            'load_average': os.getloadavg()}


def trials(seconds: float, payload: float, repeat: int) -> dict[str, Any]:
    from exosuit_control.trials.config import TrialConfig
    from exosuit_control.trials.live import run_trial

    figures: dict[str, dict[str, list[float]]] = {
        model: {'steps_per_s': [], 'wall_s': []} for model in ('opensim_arm26', 'rigid_1dof')}
    for _ in range(repeat):
        for model, rows in figures.items():
            start = time.perf_counter()
            summary = run_trial(TrialConfig(controller='agc', payload_kg=payload,
                                            duration_s=seconds, deployment='in-process',
                                            plant_model=model))
            rows['wall_s'].append(time.perf_counter() - start)
            rows['steps_per_s'].append(summary.lockstep_steps_per_s)
    return {'payload_kg': payload, 'seconds': seconds, 'load_average': os.getloadavg(),
            **{model: {**rows, 'median_steps_per_s': statistics.median(rows['steps_per_s'])}
               for model, rows in figures.items()}}


GROUPS = {
    'Manager.integrate': ('Manager_integrate',),
    'realizeAcceleration (θ̈, forces)': ('realizeAcceleration',),
    'moment arms (6 muscles + cable)': ('computeMomentArm',),
    'muscle multipliers (f_L, f_V, f_PE, cos α)': ('Multiplier', 'CosPennation'),
    'tendon forces, activations, coordinates': ('getTendonForce', 'getActivation', 'getValue',
                                                'getSpeedValue', 'getAccelerationValue'),
    'metabolic probe': ('computeProbeInputs',),
    'energies, limit force': ('calcKineticEnergy', 'calcPotentialEnergy', 'calcLimitForce',
                              'getDissipatedEnergy'),
    'setting controls': ('Constant_setValue',),
    'load sharing (Python)': ('share_torque', '_torque'),
}


def profile(seconds: float, payload: float) -> dict[str, float]:
    backend = _backend('flex', payload, True)
    profiler = cProfile.Profile()
    profiler.enable()
    run(backend, seconds, True)
    profiler.disable()
    stats = pstats.Stats(profiler)
    steps = round(seconds / DT)
    total = 0.0
    grouped = dict.fromkeys(GROUPS, 0.0)
    for (_, _, name), (_, _, own, _, _) in stats.stats.items():  # type: ignore[attr-defined]
        total += own
        for group, keys in GROUPS.items():
            if any(key in name for key in keys):
                grouped[group] += own
                break
    grouped['everything else (Python)'] = total - sum(grouped.values())
    return {group: value / steps * 1e6 for group, value in grouped.items()}


def tracking(seconds: float) -> list[dict[str, Any]]:
    rows = []
    for reference in ('flex', 'paper_sine', 'lifts'):
        length = 6.0 if reference == 'lifts' else seconds
        for payload in (0.0, 3.0, 5.0, 10.0):
            for assisted in (False, True):
                samples = run(_backend(reference, payload, assisted), length, assisted)
                errors = [s.angle - s.reference.angle for s in samples]
                late = errors[round(0.5 / DT):]
                rows.append({
                    'reference': reference, 'payload_kg': payload,
                    'assist': 'gc' if assisted else 'none',
                    'rms_rad': math.sqrt(sum(e * e for e in errors) / len(errors)),
                    'rms_after_0.5s_rad': math.sqrt(sum(e * e for e in late) / len(late)),
                    'max_rad': max(abs(e) for e in errors)})
                print(_row(rows[-1]), flush=True)
    return rows


def _row(row: dict[str, Any]) -> str:
    cells = (row['reference'], format(row['payload_kg'], 'g'), row['assist'],
             *(format(row[key], '.2e') for key in ('rms_rad', 'rms_after_0.5s_rad', 'max_rad')))
    return '| ' + ' | '.join(cells) + ' |'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seconds', type=float, default=4.0)
    parser.add_argument('--payload', type=float, default=3.0)
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--profile', action='store_true')
    parser.add_argument('--tracking', action='store_true')
    parser.add_argument('--trial', action='store_true')
    parser.add_argument('--json', help='write the figures to this file')
    args = parser.parse_args()
    out: dict[str, Any] = {'speed': speed(args.seconds, args.payload, args.repeat)}
    figures = out['speed']
    load = ', '.join(f'{v:.1f}' for v in figures['load_average'])
    best, median, per_cpu = figures['best'], figures['median'], figures['best_per_cpu_s']
    print(f'opensim_arm26, flex, {args.payload:g} kg, GC, {args.seconds:g} s at 1 kHz: '
          f'{best:.0f} steps/s best, {median:.0f} median of {args.repeat} (load average {load}); '
          f'{per_cpu:.0f} steps per CPU second of this process')
    if args.profile:
        out['profile_us_per_step'] = profile(args.seconds, args.payload)
        print('\nµs per step (cProfile, own time; the profiler adds its overhead):')
        for group, us in out['profile_us_per_step'].items():
            print(f'  {us:8.1f}  {group}')
    if args.tracking:
        print('\n| reference | payload kg | assist | RMS error rad | RMS after 0.5 s | max |')
        print('|---|---|---|---|---|---|')
        out['tracking'] = tracking(args.seconds)
    if args.trial:
        out['trial'] = trials(args.seconds, args.payload, args.repeat)
        load = ', '.join(f'{v:.1f}' for v in out['trial']['load_average'])
        for model in ('opensim_arm26', 'rigid_1dof'):
            rows = out['trial'][model]
            print(f'in-process lockstep AGC trial, {model}, {args.payload:g} kg, '
                  f'{args.seconds:g} s: {rows["median_steps_per_s"]:.0f} steps/s median '
                  f'(each: {", ".join(f"{v:.0f}" for v in rows["steps_per_s"])}), wall '
                  f'{", ".join(f"{v:.1f}" for v in rows["wall_s"])} s (load average {load})')
    if args.json:
        with open(args.json, 'w') as file:
            json.dump(out, file, indent=1)


if __name__ == '__main__':
    main()
