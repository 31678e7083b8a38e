# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The simulated suit: forearm (Eq. 1) + simulated human + cable, stepped at a fixed rate.

Timing convention, which makes the AGC regression exact: a sample at t_k carries the state
(θ_k, θ̇_k), the torques τ_h, τ_a, τ_m that were *held over the step ending at t_k*, and the
acceleration θ̈(t_k⁻) those torques produced. So I·θ̈ + b·θ̇ + σ·g·sin θ = τ_h + τ_a holds
within rounding for every sample, as it would for ideal sensors, while the elbow is within its
range of motion (beyond it the joint limit's τ_l adds to the right side: ``arm.JointLimit``).
The human decides τ_h for the next step from the state and reference at t_k; the exosuit's
motor torque for that step comes in from outside.
"""

from __future__ import annotations

from dataclasses import dataclass

from exosuit_sim.arm import acceleration, ArmParams, ArmState, JointLimit, rk4_step
from exosuit_sim.cable import assist_torque, CableParams, motor_angle, motor_velocity
from exosuit_sim.human import human_torque, HumanParams
from exosuit_sim.reference import Reference, ReferenceSample


@dataclass(frozen=True)
class PlantSample:
    """Everything the plant's sensors report at one instant (SI units, flexion positive)."""

    time: float
    angle: float
    velocity: float
    acceleration: float
    motor_angle: float
    motor_velocity: float
    human_torque: float
    assist_torque: float
    motor_torque: float
    reference: ReferenceSample


@dataclass(frozen=True)
class PlantModel:
    """The pieces of the simulation; ``step`` is a pure function of a sample and a motor torque."""

    arm: ArmParams = ArmParams()
    cable: CableParams = CableParams()
    human: HumanParams = HumanParams()
    reference: Reference = Reference()
    payload_step: tuple[float, float] | None = None
    """(time s, kg): from the step that starts at this sim time on, the payload is this (picked
    up or put down); ``arm.payload_mass`` before it."""
    limit: JointLimit = JointLimit()
    """The elbow's range of motion (``arm.JointLimit``): always there, as a real elbow's is."""

    def arm_at(self, time: float, dt: float) -> ArmParams:
        """Return the arm over the step that starts at ``time`` (the payload step applied)."""
        step = self.payload_step
        if step is not None and time >= step[0] - 0.5 * dt:
            return self.arm.with_payload(step[1])
        return self.arm

    def initial(self, time: float = 0.0, state: ArmState | None = None) -> PlantSample:
        """Return the sample at ``time`` with the arm at ``state`` and no torque applied yet."""
        return self._sample(time, state or ArmState(), 0.0, 0.0, 0.0)

    def step(self, sample: PlantSample, motor_torque: float, dt: float,
             time: float | None = None) -> PlantSample:
        """
        Hold ``motor_torque`` (N·m) and the human's torque for ``dt`` s; return the next sample.

        ``time`` is the next sample's time (default ``sample.time + dt``); a caller that counts
        steps passes k·dt so that time does not drift by accumulated rounding.
        """
        arm = self.arm_at(sample.time, dt)
        state = ArmState(sample.angle, sample.velocity)
        tau_a = assist_torque(motor_torque, sample.angle, sample.motor_velocity, self.cable)
        tau_h = human_torque(state, sample.reference, arm, self.human)
        nxt = rk4_step(state, tau_h + tau_a, arm, dt, self.limit)
        next_time = sample.time + dt if time is None else time
        return self._sample(next_time, nxt, tau_h, tau_a, max(motor_torque, 0.0), arm)

    def _sample(self, time: float, state: ArmState, tau_h: float, tau_a: float,
                tau_m: float, arm: ArmParams | None = None) -> PlantSample:
        return PlantSample(
            time=time,
            angle=state.angle,
            velocity=state.velocity,
            acceleration=acceleration(state, tau_h + tau_a, arm or self.arm, self.limit),
            motor_angle=motor_angle(state.angle, self.cable),
            motor_velocity=motor_velocity(state.angle, state.velocity, self.cable),
            human_torque=tau_h,
            assist_torque=tau_a,
            motor_torque=tau_m,
            reference=self.reference.sample(time),
        )
