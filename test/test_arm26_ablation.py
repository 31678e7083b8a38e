# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
arm26 with its muscles' passive fibre force off (``Arm26Options``): docs/results.md's ablation.

The option removes the passive force and leaves the active one; ``OpenSimArm26.passive_moment``
is checked against OpenSim's own passive fibre force along each tendon (a second way to the
same moment).
"""

from __future__ import annotations

import math
from pathlib import Path

from exosuit_sim.arm import ArmParams, ArmState
from exosuit_sim.opensim_arm26 import Arm26Options, OpenSimArm26
from exosuit_sim.plant import PlantModel
import pytest

ANGLES = (0.2, math.pi / 2.0, 2.0)


def _moments(options: Arm26Options) -> list[tuple[float, float, float]]:
    """Return (passive_moment, OpenSim's Σ passive force × moment arm, Σ active) per angle."""
    plant = OpenSimArm26(PlantModel(ArmParams(payload_mass=0.0)), options)
    out = []
    for angle in ANGLES:
        plant.initial(state=ArmState(angle=angle))
        s, elbow = plant.osim_model, plant._state
        s.realizeDynamics(elbow)
        arms = [m.computeMomentArm(elbow, plant._elbow) for m in plant._muscles]
        passive = sum(m.getPassiveFiberForceAlongTendon(elbow) * r
                      for m, r in zip(plant._muscles, arms))
        active = sum(m.getActiveFiberForceAlongTendon(elbow) * r
                     for m, r in zip(plant._muscles, arms))
        out.append((plant.passive_moment(), passive, active))
    return out


@pytest.fixture(scope='module')
def both(arm26_model: Path) -> dict[bool, list[tuple[float, float, float]]]:
    return {flag: _moments(Arm26Options(passive_fibre_force=flag)) for flag in (True, False)}


def test_passive_moment_is_opensims_passive_fibre_force_about_the_elbow(both):
    for ours, opensims, _ in both[True]:
        assert ours == pytest.approx(opensims, rel=1e-6, abs=1e-9)
    # arm26's passive moment over the range: flexing at 0.2 rad, extending at 90° and beyond.
    assert both[True][0][0] > 0.3 and both[True][1][0] < -1.0 and both[True][2][0] < -1.5


def test_switching_the_passive_force_off_leaves_the_active_force(both):
    for (_, _, active_on), (ours, opensims, active_off) in zip(both[True], both[False]):
        assert abs(ours) < 1e-5 and abs(opensims) < 1e-5
        # At rest activation the active fibre force is the same muscle either way (within
        # what the fibres' equilibrium moves once their passive force is gone).
        assert active_off == pytest.approx(active_on, rel=0.05, abs=0.05)
