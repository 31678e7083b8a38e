# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
OpenSim's own metabolic probes on arm26, fed the kinematics and activations we use.

Needs the ``opensim`` extra (``pip install .[opensim]``). Builds from an arm26 ``.osim`` file:

* each ``Thelen2003Muscle`` replaced by a ``Millard2012EquilibriumMuscle`` with the same path,
  F_max, l_o, l_s, α_o, v_max and minimum activation, a rigid tendon
  (``ignore_tendon_compliance``), no activation dynamics and no fibre damping. OpenSim 4.6's
  Thelen2003Muscle cannot ignore tendon compliance, and our model's tendon is rigid; the
  Millard muscle brings its own force–length–velocity curves, so its forces differ a little
  from ours at the same activation;
* the payload as a point mass welded to the forearm at ``payload_distance`` from the elbow;
* an ``Umberger2010MuscleMetabolicsProbe`` and a ``Bhargava2004MuscleMetabolicsProbe`` with
  OpenSim's defaults, except for what ``MetabolicParams`` sets (slow-twitch ratios, aerobic
  factor, basal coefficient and the switches; muscle masses from its σ and ρ), plus one probe
  per term with only that term switched on.

Each instant sets the elbow angle and velocity (shoulder at 0) and every muscle's excitation,
realises the model to dynamics and reads the probes. OpenSim's basal rate uses the mass of the
whole model, payload included.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
import math
import os
from pathlib import Path
from typing import Any

from exosuit_sim.arm import ArmParams
from exosuit_sim.energetics import BHARGAVA_ACTIVATION, BHARGAVA_MAINTENANCE
from exosuit_sim.metabolics import MetabolicParams, MUSCLE_NAMES, MuscleMetabolicModel


def _import_opensim() -> Any:
    """
    ``import opensim``, leaving this process's environment as it was.

    The wheel's import rewrites LD_LIBRARY_PATH (dropping the ROS wheels' library paths) and
    PATH; every process started afterwards, ROS nodes included, would inherit that.
    """
    saved = dict(os.environ)
    import opensim  # type: ignore[import-untyped]
    os.environ.clear()
    os.environ.update(saved)
    return opensim


opensim = _import_opensim()

ELBOW = 'r_elbow_flex'
HAND_BODY = 'r_ulna_radius_hand'
DEFAULT_PAYLOAD_DISTANCE = ArmParams().forearm_length + ArmParams().wrist_distance
"""Elbow to payload (m): the paper's l_e + l_w (Table 2), 0.32 m."""
# Probe switches per reported term; the Umberger probe has one switch for activation and
# maintenance together, reported here under 'activation'.
_UMBERGER_TERMS = {
    'activation': 'activation_maintenance_rate_on', 'shortening': 'shortening_rate_on',
    'work': 'mechanical_work_rate_on', 'basal': 'basal_rate_on'}
_BHARGAVA_TERMS = {
    'activation': 'activation_rate_on', 'maintenance': 'maintenance_rate_on',
    'shortening': 'shortening_rate_on', 'work': 'mechanical_work_rate_on',
    'basal': 'basal_rate_on'}


def _rigid_tendon_copy(old: Any) -> object:
    new = opensim.Millard2012EquilibriumMuscle(
        old.getName(), old.getMaxIsometricForce(), old.getOptimalFiberLength(),
        old.getTendonSlackLength(), old.getPennationAngleAtOptimalFiberLength())
    new.set_path(old.get_path())
    new.setMaxContractionVelocity(old.getMaxContractionVelocity())
    thelen = opensim.Thelen2003Muscle.safeDownCast(old)
    minimum = thelen.getMinimumActivation() if thelen is not None else 0.01
    new.set_minimum_activation(minimum)
    new.setMinControl(minimum)
    new.set_ignore_tendon_compliance(True)
    new.set_ignore_activation_dynamics(True)
    new.set_fiber_damping(0.0)
    return new


class OpenSimMetabolics:
    """arm26 with rigid-tendon muscles, a welded payload and OpenSim's metabolic probes."""

    def __init__(self, model_path: str | Path, payload_mass: float,
                 params: MetabolicParams | None = None,
                 payload_distance: float = DEFAULT_PAYLOAD_DISTANCE) -> None:
        params = params if params is not None else MetabolicParams()
        opensim.Logger.setLevelString('error')
        model = opensim.Model(str(model_path))
        forces = model.updForceSet()
        muscles = model.getMuscles()
        names = tuple(muscles.get(i).getName() for i in range(muscles.getSize()))
        if names != MUSCLE_NAMES:
            raise ValueError(f'{model_path}: muscles {names}, expected {MUSCLE_NAMES}')
        copies = [_rigid_tendon_copy(muscles.get(i)) for i in range(muscles.getSize())]
        for name in names:
            forces.remove(forces.getIndex(name))
        for muscle in copies:
            model.addForce(muscle)
        if payload_mass > 0.0:
            payload = opensim.Body('payload', payload_mass, opensim.Vec3(0),
                                   opensim.Inertia(0))
            model.addBody(payload)
            model.addJoint(opensim.WeldJoint(
                'payload_weld', model.getBodySet().get(HAND_BODY),
                opensim.Vec3(0, -payload_distance, 0), opensim.Vec3(0),
                payload, opensim.Vec3(0), opensim.Vec3(0)))
        self._probes: dict[str, dict[str, Any]] = {'umberger2010': {}, 'bhargava2004': {}}
        for kind, switches in (('umberger2010', _UMBERGER_TERMS),
                               ('bhargava2004', _BHARGAVA_TERMS)):
            self._probes[kind]['total'] = self._add_probe(model, kind, params, None, switches)
            for term in switches:
                self._probes[kind][term] = self._add_probe(model, kind, params, term, switches)
        self.model = model
        self.state = model.initSystem()
        ours = MuscleMetabolicModel(params).muscle_masses
        if any(not math.isclose(self.muscle_mass(name), mass, rel_tol=1e-12)
               for name, mass in zip(MUSCLE_NAMES, ours)):
            # σ, ρ other than OpenSim's defaults: give the probes our masses instead.
            for probes in self._probes.values():
                for probe in probes.values():
                    for name, mass in zip(MUSCLE_NAMES, ours):
                        probe.useProvidedMass(name, mass)
            self.state = model.initSystem()
        self._elbow = model.getCoordinateSet().get(ELBOW)
        self.system_mass: float = model.getTotalMass(self.state)

    @staticmethod
    def _add_probe(model: Any, kind: str, params: MetabolicParams, only: str | None,
                   switches: dict[str, str]) -> object:
        if kind == 'umberger2010':
            probe = opensim.Umberger2010MuscleMetabolicsProbe()
            probe.set_aerobic_factor(params.heat.aerobic_factor)
            probe.set_use_Bhargava_recruitment_model(params.heat.use_bhargava_recruitment)
        else:
            probe = opensim.Bhargava2004MuscleMetabolicsProbe()
        probe.setName(f'{kind}_{only or "total"}')
        probe.set_basal_coefficient(params.basal_coefficient)
        probe.set_basal_exponent(params.basal_exponent)
        probe.set_include_negative_mechanical_work(params.heat.include_negative_work)
        probe.set_forbid_negative_total_power(params.heat.forbid_negative_total_power)
        probe.set_enforce_minimum_heat_rate_per_muscle(params.heat.enforce_minimum_heat_rate)
        if only is not None:
            for term, switch in switches.items():
                getattr(probe, f'set_{switch}')(term == only)
        model.addProbe(probe)
        for name, slow in zip(MUSCLE_NAMES, params.slow_twitch_ratio):
            if kind == 'umberger2010':
                probe.addMuscle(name, slow)
            else:
                probe.addMuscle(name, slow, *BHARGAVA_ACTIVATION, *BHARGAVA_MAINTENANCE)
        return probe

    def muscle_mass(self, name: str) -> float:
        """Return the muscle mass OpenSim's Umberger probe uses (kg)."""
        return float(self._probes['umberger2010']['total'].getMuscleMass(name))

    def _set(self, angle: float, velocity: float, activations: Sequence[float]) -> None:
        self._elbow.setValue(self.state, angle, False)
        self._elbow.setSpeedValue(self.state, velocity)
        self.model.realizeVelocity(self.state)
        controls = self.model.updControls(self.state)
        for i, a in enumerate(activations):
            controls.set(i, a)
        self.model.setControls(self.state, controls)
        self.model.realizeDynamics(self.state)

    def sample(self, angle: float, velocity: float,
               activations: Sequence[float]) -> dict[str, dict[str, float]]:
        """
        Probe outputs (W) by model and term at one instant.

        For Umberger the 'activation' entry is activation + maintenance (OpenSim lumps them)
        and 'maintenance' is 0. 'total' is the complete probe: it also holds each muscle's
        top-up to the minimum heat rate, which the single-term probes do not.
        """
        self._set(angle, velocity, activations)
        out: dict[str, dict[str, float]] = {}
        for kind, probes in self._probes.items():
            values = {term: float(probe.computeProbeInputs(self.state).get(0))
                      for term, probe in probes.items()}
            values.setdefault('maintenance', 0.0)
            out[kind] = values
        return out

    def muscle_state(self, angle: float, velocity: float,
                     activations: Sequence[float]) -> dict[str, tuple[float, ...]]:
        """Per-muscle fibre length, velocity, active fibre force and tendon force at an instant."""
        self._set(angle, velocity, activations)
        muscles = self.model.getMuscles()
        rows = [muscles.get(name) for name in MUSCLE_NAMES]
        return {
            'fibre_length': tuple(m.getFiberLength(self.state) for m in rows),
            'fibre_velocity': tuple(m.getFiberVelocity(self.state) for m in rows),
            'active_fibre_force': tuple(m.getActiveFiberForce(self.state) for m in rows),
            'tendon_force': tuple(m.getTendonForce(self.state) for m in rows),
            'moment_arm': tuple(m.computeMomentArm(self.state, self._elbow) for m in rows),
        }


def opensim_trial_energy(
        samples: Iterable[tuple[float, float, Sequence[float]]], dt: float,
        reference: OpenSimMetabolics) -> dict[str, dict[str, float]]:
    """Σ probe·dt (J) by model and term over (angle, velocity, activations) samples."""
    sums: dict[str, dict[str, float]] = {}
    for angle, velocity, activations in samples:
        for kind, values in reference.sample(angle, velocity, activations).items():
            row = sums.setdefault(kind, dict.fromkeys(values, 0.0))
            for term, value in values.items():
                row[term] += value
    return {kind: {term: value * dt for term, value in row.items()}
            for kind, row in sums.items()}
