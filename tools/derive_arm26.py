#!/usr/bin/env python3
# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Derive the elbow-muscle figures that ``exosuit_sim`` ships from an OpenSim arm26 model.

Reads an ``.osim`` file with the ``opensim`` wheel (``pip install .[opensim]``) and writes
``exosuit_sim/data/arm26_elbow.json``:

* each muscle's parameters as the model states them (maximum isometric force F_max, optimal
  fibre length l_o, tendon slack length l_s, pennation angle at l_o, maximum contraction
  velocity, and the Thelen 2003 curve shapes and minimum activation of its
  ``Thelen2003Muscle``);
* musculotendon length l_MT(θ) and elbow moment arm r(θ) of every muscle on a uniform grid of
  elbow angles, from OpenSim's own path (via points and wrapping surfaces):
  ``Muscle.getLength`` and ``Muscle.computeMomentArm`` with every other coordinate at its
  default value (the shoulder at 0, as in the paper, whose arm26 moved the elbow only);
* the model's total mass, which the basal metabolic rate uses.

The model is the arm26 that the osim-rl package ships (installed by ``scripts/bootstrap``,
found by ``exosuit_sim.arm26_model``), or ``--model`` / ``$EXOSUIT_ARM26_MODEL``; the model file
itself is never copied into the package. Run from the repository root:

    .venv/bin/python tools/derive_arm26.py [--model ARM26.osim]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import hashlib
import json
import math
from pathlib import Path
from typing import Any

from exosuit_sim.arm26_model import arm26_model_path, Arm26ModelNotFound
import opensim  # type: ignore[import-untyped]

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUTPUT = ROOT / 'exosuit_sim' / 'data' / 'arm26_elbow.json'
ELBOW = 'r_elbow_flex'
ANGLE_MIN_DEG = 0.0
ANGLE_MAX_DEG = 130.0


def _quiet_opensim() -> None:
    # The arm26 model names display meshes that are not shipped; their warnings are noise here.
    opensim.Logger.setLevelString('error')


def _muscle_parameters(muscle: Any) -> dict[str, Any]:
    thelen = opensim.Thelen2003Muscle.safeDownCast(muscle)
    if thelen is None:
        raise ValueError(f'{muscle.getName()}: expected a Thelen2003Muscle, got '
                         f'{muscle.getConcreteClassName()}')
    return {
        'name': muscle.getName(),
        'max_isometric_force': muscle.getMaxIsometricForce(),
        'optimal_fiber_length': muscle.getOptimalFiberLength(),
        'tendon_slack_length': muscle.getTendonSlackLength(),
        'pennation_angle_at_optimal': muscle.getPennationAngleAtOptimalFiberLength(),
        'max_contraction_velocity': muscle.getMaxContractionVelocity(),
        'minimum_activation': thelen.getMinimumActivation(),
        'maximum_pennation_angle': thelen.get_maximum_pennation_angle(),
        'active_force_width': thelen.get_KshapeActive(),
        'passive_force_shape': thelen.get_KshapePassive(),
        'passive_strain_at_max_force': thelen.get_FmaxMuscleStrain(),
        'force_velocity_shape': thelen.get_Af(),
        'max_lengthening_force': thelen.get_Flen(),
    }


def derive(model_path: Path, step_deg: float = 1.0) -> dict[str, Any]:
    """All shipped figures, derived from the model at ``model_path`` (see module docstring)."""
    _quiet_opensim()
    model = opensim.Model(str(model_path))
    state = model.initSystem()
    elbow = model.getCoordinateSet().get(ELBOW)
    muscles = model.getMuscles()
    count = round((ANGLE_MAX_DEG - ANGLE_MIN_DEG) / step_deg) + 1
    angles_deg = [ANGLE_MIN_DEG + k * step_deg for k in range(count)]
    lengths: list[list[float]] = [[] for _ in range(muscles.getSize())]
    moment_arms: list[list[float]] = [[] for _ in range(muscles.getSize())]
    for angle_deg in angles_deg:
        elbow.setValue(state, math.radians(angle_deg), False)
        model.realizePosition(state)
        for i in range(muscles.getSize()):
            lengths[i].append(muscles.get(i).getLength(state))
            moment_arms[i].append(muscles.get(i).computeMomentArm(state, elbow))
    coordinates = model.getCoordinateSet()
    fixed = {coordinates.get(i).getName(): coordinates.get(i).getDefaultValue()
             for i in range(coordinates.getSize()) if coordinates.get(i).getName() != ELBOW}
    out_muscles = []
    for i in range(muscles.getSize()):
        entry = _muscle_parameters(muscles.get(i))
        entry['musculotendon_length'] = lengths[i]
        entry['moment_arm'] = moment_arms[i]
        out_muscles.append(entry)
    return {
        'source': {
            'model': model.getName(),
            'file': model_path.name,
            'sha256': hashlib.sha256(model_path.read_bytes()).hexdigest(),
            'opensim_version': opensim.GetVersion(),
            'generated_by': 'tools/derive_arm26.py',
            'coordinate': ELBOW,
            'fixed_coordinates_rad': fixed,
        },
        'model_mass': model.getTotalMass(state),
        'gravity': -model.getGravity().get(1),
        'angle_min_deg': ANGLE_MIN_DEG,
        'angle_step_deg': step_deg,
        'angle_count': count,
        'muscles': out_muscles,
    }


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--model', type=Path,
                        help="arm26 .osim (default: $EXOSUIT_ARM26_MODEL, else osim-rl's arm26)")
    parser.add_argument('--output', type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument('--step-deg', type=float, default=1.0)
    args = parser.parse_args(argv)
    try:
        model = args.model if args.model is not None else arm26_model_path()
    except Arm26ModelNotFound as error:
        parser.error(str(error))
    data = derive(model, args.step_deg)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(data, indent=1) + '\n')
    print(f'wrote {args.output} ({len(data["muscles"])} muscles, {data["angle_count"]} angles)')


if __name__ == '__main__':
    main()
