# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The motor stage's envelope: what the arm may be made to do, whoever commands the motor (no ROS).

The motor's own torque limit (``motor.MotorLimits.max_torque``, 2 N·m) is not an elbow limit:
through the cable's gain G (up to ~116 with the paper's geometry) 2 N·m at the motor is up to
~230 N·m at the elbow. The envelope bounds what reaches the elbow, from the motor driver's own
readings of the arm (its encoders: the plant's measured θ, θ̇, θ̇_m), never from what any node
says:

* **Elbow-torque cap** ``max_elbow_torque``: the elbow torque τ_a = G(θ, θ̇_m)·τ_m the motor
  torque would deliver (``exosuit_sim.cable.gain`` at the measured angle and motor speed) is at
  most the cap; a larger τ_m is lowered to cap / G. Below ``rom_lower`` G is taken at
  ``rom_lower`` (G grows with flexion there), so a hyperextended reading never lets more motor
  torque through than the elbow at its extension limit would get.
* **Range of motion**: no flexion torque at or beyond ``rom_upper`` (the cable only flexes, so
  any torque there drives the elbow further). Below ``rom_lower`` flexion torque is *allowed*:
  it pulls the elbow back into its range, and withholding it would make nothing safer.
* **Speed**: zero torque while the elbow's angular speed |θ̇| is above ``max_elbow_speed``.
* A reading that is missing or not finite: zero.

It only ever lowers the torque. A step the envelope lowers a positive torque *trips* it; the
trip's first reason is kept (``trip``) while it lasts and later reasons are counted
(``then``); it clears by itself at the first step none of its conditions holds (no lock-out).
``counts`` are steps lowered, by reason. Time is not needed: every decision is of one step.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from exosuit_control.control.safety import Fault
from exosuit_sim.arm import ArmParams, GRAVITY, JointLimit, MAX_PAYLOAD_MASS
from exosuit_sim.cable import CableParams, gain
from exosuit_sim.plant_backend import flexion_limit

ELBOW_TORQUE_MARGIN = 0.10
"""Margin of the elbow-torque cap over the largest payload's gravity moment: it covers the
paper's lift with that payload's inertia included (M·(l_e + l_w)²·θ̈^r ≈ 5 N·m at 25 kg)."""
DEFAULT_MAX_ELBOW_TORQUE = ((1.0 + ELBOW_TORQUE_MARGIN) * GRAVITY
                            * ArmParams(payload_mass=MAX_PAYLOAD_MASS).sigma)
"""The cap's default (N·m): 1.1 × σ(25 kg)·g, the gravity moment of the default forearm holding
the largest allowed payload, horizontal (≈ 89.3 N·m)."""

REASONS = ('no_reading', 'speed', 'range_of_motion', 'elbow_torque')
"""The envelope's reasons, in the order they are checked (the first that holds is the one)."""


@dataclass(frozen=True)
class EnvelopeLimits:
    """The envelope's limits (see module)."""

    max_elbow_torque: float = DEFAULT_MAX_ELBOW_TORQUE
    """N·m: the largest elbow torque τ_a the motor may deliver."""
    rom_lower: float = 0.0
    """rad: the extension end of the range of motion (below it: G taken here)."""
    rom_upper: float = 2.5
    """rad: the flexion end; no flexion torque at or beyond it."""
    max_elbow_speed: float = 6.0
    """rad/s: zero torque while |θ̇| is above it."""

    def __post_init__(self) -> None:
        for name in ('max_elbow_torque', 'rom_lower', 'rom_upper', 'max_elbow_speed'):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f'envelope {name} must be finite, got {value}')
        if not self.rom_lower < self.rom_upper:
            raise ValueError(f'envelope rom_lower ({self.rom_lower:g} rad) must be below '
                             f'rom_upper ({self.rom_upper:g} rad)')
        if self.max_elbow_torque < 0.0 or self.max_elbow_speed < 0.0:
            raise ValueError('envelope max_elbow_torque and max_elbow_speed must be >= 0')


def envelope_for(model: str) -> EnvelopeLimits:
    """
    Return the default envelope on plant back end ``model``.

    Its flexion end as far below that back end's flexion stop (``plant_backend.flexion_limit``:
    the rigid model's 150°, arm26's 130°) as the default 2.5 rad is below the rigid one, so that
    the motor stops assisting before the elbow meets its stop on either.
    """
    margin = JointLimit.upper - EnvelopeLimits.rom_upper
    return EnvelopeLimits(rom_upper=round(flexion_limit(model, JointLimit.upper) - margin, 6))


@dataclass(frozen=True)
class DriverReading:
    """What the motor driver's own sensors read of the arm now (SI, flexion positive)."""

    angle: float
    """θ, elbow angle (rad)."""
    velocity: float
    """θ̇, elbow angular velocity (rad/s)."""
    motor_velocity: float
    """θ̇_m, motor speed (rad/s, positive reeling in): which way the sheath's friction acts."""


class ElbowEnvelope:
    """Lowers a motor torque to what the envelope allows (see module)."""

    def __init__(self, limits: EnvelopeLimits, cable: CableParams) -> None:
        self.limits = limits
        self.cable = cable
        self.counts = dict.fromkeys(REASONS, 0)
        """Steps whose torque the envelope lowered, by reason."""
        self.trips = 0
        """How many times it tripped (a trip: consecutive steps with a condition holding)."""
        self.trip: Fault | None = None
        """The first reason of the current trip (None: clear)."""
        self.then = dict.fromkeys(REASONS, 0)
        """Steps of the current trip lowered for another reason than its first."""
        self.last: Fault | None = None
        """The first reason of the last trip (kept after it cleared)."""
        self.largest_request = 0.0
        """The largest elbow torque asked of the motor in a capped step (N·m)."""

    def limit(self, torque: float, reading: DriverReading | None) -> float:
        """Return the motor torque (N·m) the envelope allows of ``torque`` over this step."""
        fault, allowed = self._check(torque, reading)
        if fault is None:
            self.trip = None
            self.then = dict.fromkeys(REASONS, 0)
            return torque
        if allowed < torque:
            self.counts[fault.kind] += 1
            if self.trip is None:
                self.trip = self.last = fault
                self.trips += 1
            elif fault.kind != self.trip.kind:
                self.then[fault.kind] += 1
        return allowed

    def _check(self, torque: float, reading: DriverReading | None) -> tuple[Fault | None, float]:
        """Return the first condition that holds (None: none) and the torque it allows."""
        lim = self.limits
        if reading is None or not (math.isfinite(reading.angle)
                                   and math.isfinite(reading.velocity)
                                   and math.isfinite(reading.motor_velocity)):
            return Fault('no_reading', 'no valid reading of the elbow'), 0.0
        if abs(reading.velocity) > lim.max_elbow_speed:
            return Fault('speed', f'elbow speed {reading.velocity:.3g} rad/s beyond '
                                  f'{lim.max_elbow_speed:g} rad/s'), 0.0
        if reading.angle >= lim.rom_upper:
            return Fault('range_of_motion', f'elbow at {reading.angle:.3g} rad, at or beyond '
                                            f'the flexion limit {lim.rom_upper:g} rad'), 0.0
        if torque > 0.0:
            g = gain(max(reading.angle, lim.rom_lower), reading.motor_velocity, self.cable)
            cap = lim.max_elbow_torque
            if g > 0.0 and g * torque > cap:
                allowed = cap / g
                if g * allowed > cap:  # the division rounded up: one ulp down
                    allowed = math.nextafter(allowed, 0.0)
                self.largest_request = max(self.largest_request, g * torque)
                return Fault('elbow_torque', f'elbow torque {g * torque:.4g} N·m asked, '
                                             f'capped at {cap:.4g} N·m'), allowed
        return None, torque
