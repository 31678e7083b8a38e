# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Plant dynamics back ends: what steps the arm, behind one interface.

A back end is configured by a ``PlantModel`` (arm, cable, human, reference, payload step: the
parameters a plant node has) and stepped exactly as ``PlantModel.step`` is: each ``step`` holds
a motor torque τ_m and the simulated human's torque over ``dt`` and returns the next
``PlantSample`` with the timing convention of ``exosuit_sim.plant`` (the torques held over the
step ending at t_k, the acceleration θ̈(t_k⁻) they produced).

Back ends:

* ``rigid_1dof`` (``Rigid1Dof``): today's ``PlantModel``, the paper's Eq. 1 with a
  computed-torque human; stateless, ``step`` is a pure function of the sample, bit for bit the
  same floats as ``PlantModel.step``.
* ``opensim_arm26`` (``exosuit_sim.opensim_arm26.OpenSimArm26``): OpenSim's arm26, muscle-driven
  human, the cable as a path actuator. Stateful (muscle states live in OpenSim), so ``step``
  must be given the sample it returned last.

Errors a plant node turns into faults (all ``PlantBackendError``):

* ``PlantBackendUnavailable``: the back end cannot be built (OpenSim not installed, no model
  file); raised by the constructor with one line saying what to do. Refuse the back end.
* ``PlantDynamicsFault``: the integrator failed or the state is not finite. The back end's state
  is then undefined: report the fault, zero the motor and call ``initial`` to start again.
"""

from __future__ import annotations

from functools import cache
from typing import Protocol, TYPE_CHECKING

from exosuit_sim.arm import ArmParams, ArmState
from exosuit_sim.plant import PlantModel, PlantSample

if TYPE_CHECKING:  # OpenSim is imported only when its back end is built
    from exosuit_sim.opensim_arm26 import OpenSimArm26

PLANT_MODELS: tuple[str, ...] = ('rigid_1dof', 'opensim_arm26')
"""Back-end names, the values of a plant's ``plant.model`` parameter (first: the default)."""

ARM26_ELBOW_RANGE: tuple[float, float] = (0.0, 2.26892803)
"""arm26's elbow coordinate range (rad; 0–130°, as the model file writes it), where its stiff
damped stop begins (``opensim_arm26`` reads it from the file; test_opensim_arm26 checks the two
agree, so the motor stage's envelope can be set from it without loading OpenSim). The
``joint_limit.*`` parameters are the rigid model's; on arm26 this is the elbow's range."""


def flexion_limit(model: str, rigid_upper: float) -> float:
    """Return the angle (rad) where back end ``model``'s elbow meets its flexion stop."""
    return ARM26_ELBOW_RANGE[1] if model == 'opensim_arm26' else rigid_upper


class PlantBackendError(RuntimeError):
    """Base of every error a plant back end raises on purpose."""


class PlantBackendUnavailable(PlantBackendError):
    """The back end cannot be constructed here; the message says how to fix that."""


class PlantDynamicsFault(PlantBackendError):
    """The dynamics failed (integrator error, non-finite state); the state is undefined."""


class PlantBackend(Protocol):
    """What steps the arm; see the module docstring."""

    @property
    def model(self) -> PlantModel:
        """Return the parameters in use."""
        ...

    def configure(self, model: PlantModel) -> None:
        """Take new parameters (a live payload change, new gains) from the next step on."""
        ...

    def initial(self, time: float = 0.0, state: ArmState | None = None) -> PlantSample:
        """Reset to the arm at ``state`` (default: hanging at rest) at ``time``; its sample."""
        ...

    def step(self, sample: PlantSample, motor_torque: float, dt: float,
             time: float | None = None) -> PlantSample:
        """Hold ``motor_torque`` and the human's torque for ``dt`` s; return the next sample."""
        ...


class Rigid1Dof:
    """The ``rigid_1dof`` back end: ``PlantModel`` itself behind the interface."""

    def __init__(self, model: PlantModel) -> None:
        self._model = model

    @property
    def model(self) -> PlantModel:
        return self._model

    def configure(self, model: PlantModel) -> None:
        self._model = model

    def initial(self, time: float = 0.0, state: ArmState | None = None) -> PlantSample:
        return self._model.initial(time, state)

    def step(self, sample: PlantSample, motor_torque: float, dt: float,
             time: float | None = None) -> PlantSample:
        return self._model.step(sample, motor_torque, dt, time)


def make_backend(name: str, model: PlantModel) -> PlantBackend:
    """
    Build the back end called ``name`` (one of ``PLANT_MODELS``) for ``model``.

    ``opensim_arm26`` imports OpenSim only here, so that ``rigid_1dof`` never needs it; it
    raises ``PlantBackendUnavailable`` when OpenSim or the arm26 model is missing.
    """
    if name == 'rigid_1dof':
        return Rigid1Dof(model)
    if name == 'opensim_arm26':
        from exosuit_sim.opensim_arm26 import OpenSimArm26
        return OpenSimArm26(model)
    raise ValueError(f'plant model must be one of {PLANT_MODELS}, got {name!r}')


def true_arm(name: str, arm: ArmParams) -> ArmParams:
    """
    Return the 1-DOF arm (Θ = [I, b, σ]) the back end ``name`` really is, for a plant's ``arm``.

    ``rigid_1dof``: ``arm`` itself. ``opensim_arm26``: arm26's own forearm (its mass, centre
    of mass and inertia about the elbow axis) with the payload ``arm.payload_mass`` at
    l_e + l_w (``OpenSimArm26.equivalent_arm``); the rest of ``arm`` does not enter. What a
    trial's σ̂ is compared with.
    """
    if name == 'rigid_1dof':
        return arm
    if name == 'opensim_arm26':
        return _arm26(arm.forearm_length, arm.wrist_distance).equivalent_arm(arm.payload_mass)
    raise ValueError(f'plant model must be one of {PLANT_MODELS}, got {name!r}')


@cache
def _arm26(forearm_length: float, wrist_distance: float) -> OpenSimArm26:
    """Build arm26 once per payload lever (its mass properties do not change)."""
    from exosuit_sim.opensim_arm26 import OpenSimArm26
    return OpenSimArm26(PlantModel(ArmParams(forearm_length=forearm_length,
                                             wrist_distance=wrist_distance)))
