# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
arm26's ablations (``Arm26Options``) of docs/results.md: no passive fibre force, rigid tendons.

The passive option removes the passive force and leaves the active one;
``OpenSimArm26.passive_moment`` is checked against OpenSim's own passive fibre force along each
tendon (a second way to the same moment). Rigid tendons need Millard 2012 muscles (OpenSim's
Thelen 2003 muscle refuses them): their tendons keep their slack length, the elastic ones
stretch, and both muscles activate by the first-order law the human's excitations invert.
"""

from __future__ import annotations

import math
from pathlib import Path

from exosuit_sim.arm import ArmParams, ArmState
from exosuit_sim.opensim_arm26 import Arm26Options, OpenSimArm26
from exosuit_sim.opensim_reference import opensim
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


def test_opensims_thelen_muscle_refuses_rigid_tendons(arm26_model: Path):
    """Why the tendon ablation uses another muscle: OpenSim 4.6 says so, and so do the options."""
    model = opensim.Model(str(arm26_model))
    model.updMuscles().get(0).set_ignore_tendon_compliance(True)
    with pytest.raises(RuntimeError, match='ignore_tendon_compliance flag is not currently'):
        model.initSystem()
    with pytest.raises(ValueError, match="needs muscle_model='millard2012'"):
        Arm26Options(rigid_tendons=True)


@pytest.fixture(scope='module')
def millard(arm26_model: Path) -> dict[bool, OpenSimArm26]:
    return {rigid: OpenSimArm26(PlantModel(ArmParams(payload_mass=0.0)), Arm26Options(
        muscle_model='millard2012', rigid_tendons=rigid)) for rigid in (False, True)}


def test_rigid_tendons_stay_at_their_slack_length_and_elastic_ones_stretch(millard):
    for rigid, plant in millard.items():
        for angle in ANGLES:
            plant.initial(state=ArmState(angle=angle))
            s = plant._state
            plant.osim_model.realizeDynamics(s)
            for m in plant._muscles:
                assert m.getConcreteClassName() == 'Millard2012EquilibriumMuscle'
                stretch = m.getTendonLength(s) - m.getTendonSlackLength()
                if rigid:
                    assert stretch == pytest.approx(0.0, abs=1e-12)
                else:
                    assert stretch > 0.0  # under the muscle's passive and rest force
    # Rigid: the fibre lengths are no states (six fewer), the fibre follows the joint.
    assert (millard[False]._state.getNY() - millard[True]._state.getNY()
            == len(millard[True]._muscles))


@pytest.mark.parametrize('options', [Arm26Options(), Arm26Options(
    muscle_model='millard2012', rigid_tendons=True)], ids=['thelen2003', 'millard2012 rigid'])
def test_both_muscles_activate_by_thelens_first_order_law(arm26_model: Path, options):
    """
    da/dt = (u − a)/τ, τ = τ_act·(0.5 + 1.5a) rising, τ_deact/(0.5 + 1.5a) falling, on both.

    The law the simulated human's excitations invert (``OpenSimArm26._excitations_for``).
    """
    plant = OpenSimArm26(PlantModel(ArmParams(payload_mass=0.0)), options)
    plant.initial(state=ArmState(angle=1.0))
    s = plant._state
    for activation, excitation in ((0.2, 0.9), (0.6, 0.05)):
        for m in plant._muscles:
            m.setActivation(s, activation)
        plant._set_controls(tuple(excitation for _ in plant._muscles), 0.0, 0.0)
        s.invalidateAll(opensim.Stage(opensim.Stage.Velocity))  # the controls are made there
        plant.osim_model.realizeAcceleration(s)
        scale = 0.5 + 1.5 * activation
        for m, t_act, t_deact in zip(plant._muscles, plant._activation_tc,
                                     plant._deactivation_tc):
            tau = t_act * scale if excitation > activation else t_deact / scale
            assert m.getStateVariableDerivativeValue(s, 'activation') == pytest.approx(
                (excitation - activation) / tau, rel=1e-9)
