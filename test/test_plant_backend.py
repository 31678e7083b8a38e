# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The plant back-end interface: ``rigid_1dof`` is ``PlantModel`` bit for bit; bad back ends refuse.

No OpenSim needed here (test_opensim_arm26.py checks the OpenSim back end itself): the refusals
are of a missing OpenSim and a missing model file, both at construction, one clear line each.
"""

from __future__ import annotations

import math
from pathlib import Path
import sys

from exosuit_sim.arm import ArmParams, ArmState
from exosuit_sim.human import HumanParams
from exosuit_sim.plant import PlantModel
from exosuit_sim.plant_backend import (
    make_backend,
    PLANT_MODELS,
    PlantBackendError,
    PlantBackendUnavailable,
    PlantDynamicsFault,
    Rigid1Dof,
)
from exosuit_sim.reference import Reference
import pytest

DT = 1e-3


def _motor(k: int) -> float:
    # A motor torque that is positive, zero and negative in turn (the cable refuses to push).
    return 0.12 * math.sin(0.003 * k) + 0.02


@pytest.mark.parametrize('reference', ['flex', 'paper_sine', 'lifts'])
def test_rigid_1dof_gives_plant_models_floats_bit_for_bit(reference):
    model = PlantModel(arm=ArmParams(payload_mass=3.0),
                       human=HumanParams(gravity_feedforward=True),
                       reference=Reference(reference), payload_step=(2.0, 5.0))
    backend = make_backend('rigid_1dof', model)
    assert isinstance(backend, Rigid1Dof) and backend.model is model
    ours, theirs = backend.initial(), model.initial()
    assert ours == theirs
    for k in range(4000):  # one 4 s trial at 1 kHz, the payload step in it
        ours = backend.step(ours, _motor(k), DT, time=(k + 1) * DT)
        theirs = model.step(theirs, _motor(k), DT, time=(k + 1) * DT)
        assert ours == theirs, k


def test_rigid_1dof_takes_new_parameters_from_the_next_step():
    model = PlantModel()
    backend = Rigid1Dof(model)
    first = backend.initial(0.0, ArmState(0.3, 0.0))
    heavier = PlantModel(arm=ArmParams(payload_mass=10.0))
    backend.configure(heavier)
    assert backend.model is heavier
    assert backend.step(first, 0.0, DT) == heavier.step(first, 0.0, DT)


def test_an_unknown_back_end_is_refused_naming_the_choices():
    with pytest.raises(ValueError, match='rigid_1dof'):
        make_backend('mujoco', PlantModel())
    assert PLANT_MODELS[0] == 'rigid_1dof'


def test_the_fault_types_a_node_catches_share_one_base():
    assert issubclass(PlantBackendUnavailable, PlantBackendError)
    assert issubclass(PlantDynamicsFault, PlantBackendError)


def test_no_opensim_installed_refuses_the_opensim_back_end_saying_how_to_install(monkeypatch):
    # A None entry in sys.modules makes `import opensim` raise ImportError, as if not installed.
    monkeypatch.setitem(sys.modules, 'opensim', None)
    monkeypatch.delitem(sys.modules, 'exosuit_sim.opensim_reference', raising=False)
    with pytest.raises(PlantBackendUnavailable) as caught:
        make_backend('opensim_arm26', PlantModel())
    message = str(caught.value)
    assert 'pip install opensim==4.6' in message and '\n' not in message


def test_no_model_file_refuses_the_opensim_back_end_naming_the_lookup(monkeypatch, tmp_path):
    pytest.importorskip('opensim', reason='the model lookup comes after the OpenSim check')
    missing = tmp_path / 'arm26.osim'
    monkeypatch.setenv('EXOSUIT_ARM26_MODEL', str(missing))
    with pytest.raises(PlantBackendUnavailable) as caught:
        make_backend('opensim_arm26', PlantModel())
    message = str(caught.value)
    assert 'EXOSUIT_ARM26_MODEL' in message and str(missing) in message
    assert '\n' not in message

    from exosuit_sim.opensim_arm26 import Arm26Options, OpenSimArm26
    monkeypatch.delenv('EXOSUIT_ARM26_MODEL')
    with pytest.raises(PlantBackendUnavailable, match=str(Path(missing))):
        OpenSimArm26(PlantModel(), Arm26Options(model_path=missing))
