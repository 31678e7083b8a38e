#!/usr/bin/env python3
# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Trial metabolic energy for unassisted/GC/AGC at 0/3/5/10 kg, as docs/metabolic_model.md shows.

Runs ``exosuit_control.harness.offline.run_loop`` (4 s at 1 kHz, least-squares estimator, the
human's gravity feedforward only when unassisted), integrates ``exosuit_sim.metabolics`` over
each trial and prints Markdown tables: energy by model and term, % reduction against
unassisted, and with ``--opensim`` the same trials through OpenSim's probes (the opensim extra)
on the arm26 model osim-rl ships (``exosuit_sim.arm26_model``), or on ``--opensim MODEL.osim``.

    .venv/bin/python tools/metabolic_table.py [--opensim [ARM26.osim]]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import math
from pathlib import Path
import time

from exosuit_control.control.estimators import ESTIMATOR_KINDS
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.trials.metrics import reduction_percent
from exosuit_sim.arm import ArmParams
from exosuit_sim.arm26_model import arm26_model_path, Arm26ModelNotFound
from exosuit_sim.energetics import BASAL_COEFFICIENT
from exosuit_sim.human import HumanParams
from exosuit_sim.metabolics import (
    ARM26,
    ARM26_MINIMUM_ACTIVATION,
    ENERGY_MODELS,
    MetabolicParams,
    MuscleMetabolicModel,
    trial_energy,
)

MODES = ('none', 'gc', 'agc')
LABELS = {'none': 'unassisted', 'gc': 'GC', 'agc': 'AGC'}
PAYLOADS = (0.0, 3.0, 5.0, 10.0)
DT = 1e-3


def kinematics(mode: str, payload: float,
               estimator: str = 'least_squares') -> list[tuple[float, float, float]]:
    record = run_loop(LoopConfig(
        controller=mode, arm=ArmParams(payload_mass=payload), estimator=estimator,
        human=HumanParams(gravity_feedforward=(mode == 'none')), duration=4.0, rate_hz=1e3))
    return [(s.angle, s.velocity, s.human_torque) for s in record.samples]


def print_parameters() -> None:
    """Print the packaged muscle parameters and the masses the heat models use."""
    masses = MuscleMetabolicModel(MetabolicParams()).muscle_masses
    print('| muscle | F_max (N) | l_o (m) | l_s (m) | α_o (°) | v_max (l_o/s) | mass (kg) '
          '| r(0°), r(90°) (mm) |')
    print('|---' * 8 + '|')
    extended = ARM26.paths.evaluate(0.0)[1]
    flexed = ARM26.paths.evaluate(math.pi / 2)[1]
    for muscle, mass, at_0, at_90 in zip(ARM26.muscles, masses, extended, flexed):
        print(f'| {muscle.name} | {muscle.max_isometric_force:g} | '
              f'{muscle.optimal_fiber_length:g} | {muscle.tendon_slack_length:g} | '
              f'{math.degrees(muscle.pennation_angle_at_optimal):.0f} | '
              f'{muscle.max_contraction_velocity:g} | {mass:.3f} | '
              f'{1e3 * at_0:.1f}, {1e3 * at_90:.1f} |')
    print(f'\nModel mass {ARM26.model_mass:.4f} kg; minimum activation '
          f'{ARM26_MINIMUM_ACTIVATION:g}.')


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--opensim', nargs='?', const='', metavar='ARM26.osim',
                        help='add the OpenSim cross-check, on this arm26 model if given '
                        "(default: $EXOSUIT_ARM26_MODEL, else osim-rl's arm26)")
    parser.add_argument('--estimator', default='least_squares', choices=ESTIMATOR_KINDS)
    args = parser.parse_args(argv)
    model: Path | None = None
    if args.opensim is not None:
        try:
            model = Path(args.opensim) if args.opensim else arm26_model_path()
        except Arm26ModelNotFound as error:
            parser.error(str(error))
    print_parameters()
    trials = {(mode, m): kinematics(mode, m, args.estimator) for mode in MODES for m in PAYLOADS}
    started = time.perf_counter()
    energy = {(name, key): trial_energy(samples, DT, MetabolicParams(model=name))
              for name in ENERGY_MODELS for key, samples in trials.items()}
    per_sample = (time.perf_counter() - started) / sum(
        len(samples) for samples in trials.values()) / len(ENERGY_MODELS)
    print(f'\n{args.estimator} estimator; {1e6 * per_sample:.0f} µs per sample (mean over '
          'every sample of every trial, both models)')
    terms = ('basal', 'activation', 'maintenance', 'shortening', 'work', 'total')
    for name in ENERGY_MODELS:
        print(f'\n**{name}** (J over 4 s; basal body mass 3.40 kg)\n')
        print('| payload | mode | ' + ' | '.join(terms) + ' | peak reserve (N·m) |')
        print('|---' * (len(terms) + 3) + '|')
        for m in PAYLOADS:
            for mode in MODES:
                e = energy[name, (mode, m)]
                row = ' | '.join(f'{e[t]:.1f}' for t in terms)
                print(f'| {m:g} kg | {LABELS[mode]} | {row} | {e["reserve_peak"]:.2g} |')
    print('\n**% reduction of trial energy against unassisted** (total; muscles only, '
          'basal left out)\n')
    print('| payload | ' + ' | '.join(f'{n} GC | {n} AGC' for n in ENERGY_MODELS) + ' |')
    print('|---' * (1 + 2 * len(ENERGY_MODELS)) + '|')
    for m in PAYLOADS:
        cells: list[str] = []
        for name in ENERGY_MODELS:
            base = energy[name, ('none', m)]
            for mode in ('gc', 'agc'):
                e = energy[name, (mode, m)]
                total = reduction_percent(e['total'], base['total'])
                muscles = reduction_percent(e['total'] - e['basal'],
                                            base['total'] - base['basal'])
                cells.append(f'{total:.0f} % ({muscles:.0f} %)')
        print(f'| {m:g} kg | ' + ' | '.join(cells) + ' |')
    print("\n**% reduction with the basal rate of arm26 + payload** (as OpenSim's probes count "
          'it)\n')
    print('| payload | ' + ' | '.join(f'{n} GC | {n} AGC' for n in ENERGY_MODELS) + ' |')
    print('|---' * (1 + 2 * len(ENERGY_MODELS)) + '|')
    for m in PAYLOADS:
        cells = []
        for name in ENERGY_MODELS:
            extra = BASAL_COEFFICIENT * m * len(trials['none', m]) * DT
            unassisted = energy[name, ('none', m)]['total'] + extra
            for mode in ('gc', 'agc'):
                assisted = energy[name, (mode, m)]['total'] + extra
                cells.append(f'{reduction_percent(assisted, unassisted):.0f} %')
        print(f'| {m:g} kg | ' + ' | '.join(cells) + ' |')
    if model is None:
        return
    from exosuit_sim.opensim_reference import opensim_trial_energy, OpenSimMetabolics
    print("\n**OpenSim cross-check** (J; both sides with OpenSim's basal mass, arm26 + "
          'payload)\n')
    print('| payload | mode | ' + ' | '.join(
        f'{n} ours | {n} OpenSim | diff' for n in ENERGY_MODELS) + ' |')
    print('|---' * (2 + 3 * len(ENERGY_MODELS)) + '|')
    sharing = MuscleMetabolicModel(MetabolicParams())
    for m in PAYLOADS:
        reference = OpenSimMetabolics(model, m)
        for mode in MODES:
            samples = trials[mode, m]
            inputs = [(a, v, sharing.sample(a, v, t).activations) for a, v, t in samples]
            theirs = opensim_trial_energy(inputs, DT, reference)
            cells = []
            for name in ENERGY_MODELS:
                ours = trial_energy(samples, DT, MetabolicParams(
                    model=name, body_mass=reference.system_mass))['total']
                other = theirs[name]['total']
                cells.append(f'{ours:.1f} | {other:.1f} | {100 * (ours - other) / other:+.1f} %')
            print(f'| {m:g} kg | {LABELS[mode]} | ' + ' | '.join(cells) + ' |')


if __name__ == '__main__':
    main()
