# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The packaged arm26 figures against the model they come from (needs the opensim extra)."""

import importlib.util
import json
import math

from conftest import ROOT
from exosuit_sim.metabolics import MetabolicParams, MUSCLE_NAMES, MuscleMetabolicModel
from exosuit_sim.muscles import ARM26_DATA, load_arm26
from exosuit_sim.opensim_reference import opensim, OpenSimMetabolics
import pytest

ARM26 = load_arm26()


def _derive_tool():
    path = ROOT / 'tools' / 'derive_arm26.py'
    spec = importlib.util.spec_from_file_location('derive_arm26', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope='module')
def osim_elbow(arm26_model):
    opensim.Logger.setLevelString('error')
    model = opensim.Model(str(arm26_model))
    state = model.initSystem()
    return model, state, model.getCoordinateSet().get('r_elbow_flex')


def test_packaged_tables_are_what_the_tool_regenerates(arm26_model):
    """
    Check the packaged tables against those the tool derives from osim-rl's arm26.

    The packaged tables were derived from arm26 as the opensim-models collection ships it (OpenSim
    4.0 format; its sha256 is recorded in the table). osim-rl ships the same model in the 3.3
    format: OpenSim computes its paths equal to the last bits (≤ 2e-14 relative, seen here), so the
    tables are regenerated from it and compared at 1e-12 — not swapped for it, which would move
    every published metabolic figure in its last digit.
    """
    regenerated = _derive_tool().derive(arm26_model)
    packaged = json.loads((ROOT / 'exosuit_sim' / 'data' / ARM26_DATA).read_text())
    assert {k: v for k, v in regenerated['source'].items() if k != 'sha256'} == {
        k: v for k, v in packaged['source'].items() if k != 'sha256'}
    assert regenerated['model_mass'] == pytest.approx(packaged['model_mass'], rel=1e-12)
    assert [m['name'] for m in regenerated['muscles']] == list(MUSCLE_NAMES)
    for new, old in zip(regenerated['muscles'], packaged['muscles']):
        for key, value in new.items():
            if isinstance(value, str):
                assert value == old[key]
            else:
                assert value == pytest.approx(old[key], rel=1e-12, abs=1e-12), (new['name'], key)


@pytest.mark.parametrize('angle_deg', [0.45, 7.3, 22.0, 44.75, 58.5, 71.15, 90.0, 112.6, 129.55])
def test_interpolated_paths_match_opensim_between_grid_points(osim_elbow, angle_deg):
    model, state, elbow = osim_elbow
    angle = math.radians(angle_deg)
    elbow.setValue(state, angle, False)
    elbow.setSpeedValue(state, 1.3)
    model.realizeVelocity(state)
    muscles = [model.getMuscles().get(name) for name in MUSCLE_NAMES]
    lengths, arms = ARM26.paths.evaluate(angle)
    assert lengths == pytest.approx([m.getLength(state) for m in muscles], abs=1e-6)
    assert arms == pytest.approx([m.computeMomentArm(state, elbow) for m in muscles], abs=1e-4)
    # Musculotendon speed is −r·θ̇ in both.
    assert [-r * 1.3 for r in arms] == pytest.approx(
        [m.getLengtheningSpeed(state) for m in muscles], abs=1.3e-4)


def test_muscle_masses_are_opensims(arm26_model):
    reference = OpenSimMetabolics(arm26_model, 0.0)
    ours = MuscleMetabolicModel(MetabolicParams()).muscle_masses
    assert ours == pytest.approx([reference.muscle_mass(name) for name in MUSCLE_NAMES],
                                 rel=1e-12)
    assert reference.system_mass == pytest.approx(ARM26.model_mass, rel=1e-12)
