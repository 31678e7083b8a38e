# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The plant's step, once: what ``arm_plant`` and the offline loop both drive (no ROS).

A plant step is always the same sequence, whoever drives it: the command that answered sample
k goes through the transport delay (``sensors.motor_command.delay``) to the motor driver, whose
guard (``control.motor.MotorGuard``: its limits, the elbow's envelope from the driver's own
reading of the arm, the current sample's measurement) decides the torque applied; the dynamics
back end (``exosuit_sim.plant_backend``: the human's decision, the payload step, the arm) holds
it over the step; the sensors measure the new sample. ``PlantStepper`` owns that sequence and
what it needs (back end, sensors, injected sensor fault, motor guard); the node adds transport
(topics, lockstep handshake, clock), the offline loop calls the controller's and the cable's
supervisors in between. So the graph-equals-offline test checks transport, not two copies.

Dynamics faults: a back end that raises (``PlantDynamicsFault``: the integrator failed, the
state is not finite) or returns a sample that is not finite does not end the trial. The stepper
counts it, keeps its message (``dynamics_fault``), starts the back end again from the last good
state (from rest if that fails too), and applies zero motor torque over the step after it (the
motor guard's rise limit then brings assistance back: no lock-out).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Any

from exosuit_control.control.envelope import DriverReading
from exosuit_control.control.motor import MotorGuard
from exosuit_sim.arm import ArmState
from exosuit_sim.faults import SensorFault
from exosuit_sim.metabolics import MUSCLE_NAMES
from exosuit_sim.plant import PlantModel, PlantSample
from exosuit_sim.plant_backend import PlantBackend
from exosuit_sim.sensors import Measurement, Sensors


@dataclass(frozen=True)
class GroundTruth:
    """What a muscle-driven back end knows at a sample beyond the ``PlantSample``."""

    metabolic_power: float
    """The muscles' metabolic power, OpenSim's Umberger 2010 probe (W)."""
    muscle_names: tuple[str, ...]
    activations: tuple[float, ...]
    """Each muscle's activation (0–1), in the order of ``muscle_names``."""


def has_ground_truth(backend: PlantBackend) -> bool:
    """Return whether ``backend`` knows the muscles' truth (``truth``: ``Arm26Truth``)."""
    return hasattr(backend, 'truth')


def _finite(s: PlantSample) -> bool:
    """Whether the sample's state and torques are finite (one sum: it is on every step)."""
    # A NaN or an infinity makes the sum NaN or infinite; so would values near 1e308, which no
    # arm has either.
    return math.isfinite(s.angle + s.velocity + s.acceleration + s.human_torque
                         + s.assist_torque + s.motor_torque)


class PlantStepper:
    """
    One simulated plant, stepped one sample at a time (see the module docstring).

    ``sample`` is the current sample (the truth), ``measured`` what the sensors report of it,
    ``step`` its index k; ``advance(command, now)`` applies the command that answered it and
    makes sample k + 1 at time (k + 1)·dt.
    """

    def __init__(self, backend: PlantBackend, sensors: Sensors, motor: MotorGuard,
                 dt: float, fault: SensorFault | None = None,
                 initial: ArmState | None = None) -> None:
        self.backend = backend
        self.sensors = sensors
        self.motor = motor
        self.dt = dt
        self.fault = fault if fault is not None else SensorFault()
        self.step = 0
        self.sample: PlantSample = backend.initial(0.0, initial or ArmState())
        self.measured: Measurement = sensors.measure(self.sample)
        self.dynamics_faults = 0
        """Steps whose dynamics failed (each started the back end again)."""
        self.dynamics_fault = ''
        """What the last dynamics fault was ('' : none yet)."""
        self._zero_next = False
        self.ground_truth_available = has_ground_truth(backend)

    def configure(self, model: PlantModel) -> None:
        """Take new plant parameters from the next step on; the sample's reference with them."""
        self.backend.configure(model)
        self.sample = replace(self.sample, reference=model.reference.sample(self.sample.time))

    def faulty_stream(self) -> str:
        """Return the stream the injected sensor fault spoils at the current sample ('' : none)."""
        fault = self.fault
        return fault.stream if fault.affects(fault.stream, self.step, self.dt) else ''

    def ground_truth(self) -> GroundTruth | None:
        """Return the back end's muscle truth at the current sample, None if it has none."""
        if not self.ground_truth_available:
            return None
        truth: Any = getattr(self.backend, 'truth', None)
        if truth is None:
            return None
        return GroundTruth(float(truth.metabolic_power), MUSCLE_NAMES,
                           tuple(float(a) for a in truth.activations))

    def advance(self, command: float | None, now: float) -> float:
        """
        Apply ``command`` (N·m; None: none came) over one step; return the torque applied.

        ``now`` is the motor guard's time (sim seconds in lockstep, the node's clock in real
        time): its rise limit counts from it.
        """
        applied = self.apply(command, now)
        self.hold(applied)
        return applied

    def apply(self, command: float | None, now: float) -> float:
        """
        Return the torque the motor driver applies for ``command``: ``advance``'s first half.

        The command goes through the transport delay to the driver's guard, which reads the
        arm with its own sensors (the current sample's measurement).
        """
        m = self.measured
        delayed = self.sensors.delay_command(command)
        if self._zero_next:  # the step after a dynamics fault: nothing is applied
            delayed, self._zero_next = None, False
        reading = DriverReading(m.angle, m.velocity, m.motor_velocity)
        return self.motor.apply(delayed, now, reading)

    def hold(self, applied: float) -> None:
        """Hold ``applied`` over the step and make the next sample: ``advance``'s second half."""
        self.step += 1
        time = self.step * self.dt
        try:
            nxt = self.backend.step(self.sample, applied, self.dt, time=time)
            if not _finite(nxt):
                raise ValueError(f'state not finite: θ={nxt.angle}, θ̇={nxt.velocity}, '
                                 f'θ̈={nxt.acceleration}, τ_h={nxt.human_torque}')
        except Exception as error:  # noqa: BLE001 - any failure of the dynamics is a fault
            nxt = self._restart(time, error)
        self.sample = nxt
        self.measured = self.sensors.measure(nxt)

    def _restart(self, time: float, error: Exception) -> PlantSample:
        """Count the fault and start the back end again: from the last good state, else rest."""
        self.dynamics_faults += 1
        self.dynamics_fault = f'plant dynamics fault at t={time:.6g} s: {error}'
        self._zero_next = True
        last = self.sample
        for state in (ArmState(last.angle, last.velocity), ArmState()):
            try:
                sample = self.backend.initial(time, state)
            except Exception:  # noqa: BLE001,S112 - try the next state
                continue
            if _finite(sample):
                return sample
        # Nothing starts: hold the last good angle (the next step tries the back end again).
        return self.backend.model.initial(time, ArmState(last.angle, 0.0))
