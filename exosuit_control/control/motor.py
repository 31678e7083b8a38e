# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The motor driver's own stage: limits that hold whatever the nodes before it send (no ROS).

A real driver enforces these in firmware; here the simulated plant stands in for the driver and
applies every motor command through ``MotorGuard``. It trusts nobody: not the cable node's
limits (a process that dies, or one that is not the cable node at all, can publish on
``/motor_torque_cmd``), not the command's own history.

* **Torque limit** ``max_torque`` on the torque applied, and never a push (τ_m ≥ 0).
* **Rate limit** on the torque *actually applied*: a rise of at most ``max_torque_rate`` per
  second of the time between two applications (sim time in lockstep, wall time in real time).
  After a step applied with zero (a missed command), the next rise starts from zero. Falling
  torque is never limited: zero is the safe direction and must come at once.
* **Envelope** (``envelope.ElbowEnvelope``, when the guard has one): the elbow torque the
  cable would deliver capped, no flexion torque at or beyond the range of motion, zero above an
  elbow speed, all from the driver's own reading of the arm passed with each command.
* **Command watchdog**: a step without a command for it applies zero (``apply(None, now)``);
  the plant steps only on the command for its current sample or on its own timeout.
* **Source check**: commands are followed only from a single publisher that belongs to the
  expected node (``trusted``, decided by the caller from the graph) and has not changed; after
  a second publisher, a change of publisher or an untrusted one, commands apply as zero until
  a single trusted publisher has been seen without change for ``source_hold``.
* **STOP latch** (``StopLatch``): while latched every command applies as zero, whatever else
  holds; only a deliberate release ends it, after which torque rises from zero within the rate
  limit. It is the motor stage's own STOP, independent of the cable node's (docs/safety.md).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from exosuit_control.control.envelope import DriverReading, ElbowEnvelope
from exosuit_control.control.safety import Fault


@dataclass(frozen=True)
class MotorLimits:
    max_torque: float = 2.0
    """N·m at the motor: the drive's own current limit."""
    max_torque_rate: float = 1000.0
    """N·m/s: the largest rise of the applied torque (the cable node's own limit is 500)."""
    source_hold: float = 0.2
    """s a new command publisher must be the only one, unchanged, before it is followed."""


class StopLatch:
    """
    The motor stage's STOP: latched, it holds the applied torque at zero until released.

    ``set_latched(latched, at)`` is the only way in or out (the driver's own interface: the plant's
    ``motor.stop`` parameter); nothing else clears it, no recovery, no time. ``at`` is the
    caller's mark of when it latched (the plant passes the newest sample's stamp, after which
    every sample has zero motor torque).
    """

    def __init__(self) -> None:
        self.latched = False
        self.after: int | None = None
        """The caller's mark (a stamp) of when it was latched; None while released."""
        self.latches = 0
        """How many times it was latched (a STOP while latched is no new latch)."""

    def set_latched(self, latched: bool, at: int | None = None) -> bool:
        """Latch (True) or release (False); return whether that changed anything."""
        if latched == self.latched:
            return False
        self.latched = latched
        self.after = at if latched else None
        self.latches += latched
        return True


class MotorGuard:
    """Applies motor commands within the driver's own limits (see module)."""

    def __init__(self, limits: MotorLimits, envelope: ElbowEnvelope | None = None) -> None:
        self.limits = limits
        self.envelope = envelope
        """The elbow's envelope (None: the motor's own limits only)."""
        self.stop = StopLatch()
        """The motor stage's STOP: latched, every command applies as zero."""
        self.applied = 0.0
        """The torque applied over the current step (N·m)."""
        self._applied_at: float | None = None
        self._adopted: int | None = None
        self._hold_from: float | None = None
        self.counts = {'limited': 0, 'rate_limited': 0, 'refused': 0, 'stopped': 0}
        self.fault: Fault | None = None
        """Why commands are refused now (None: followed)."""

    def reset(self, now: float) -> None:
        """Record that the motor has applied zero until ``now`` (the start of a trial)."""
        self.applied, self._applied_at = 0.0, now

    def source(self, publishers: int, matches: int, trusted: bool, now: float,
               who: str = '') -> Fault | None:
        """
        Check the command stream's publisher; return the fault while it must not be followed.

        Check the command stream's publisher at ``now`` (before each command); the fault
        while its commands must not be followed, else None.

        ``publishers``: publishers matched now; ``matches``: matches ever (DDS matched status
        ``total_count``; it grows when a publisher is replaced); ``trusted``: the (single)
        publisher belongs to the node the driver expects; ``who`` names it for the message.
        """
        fault = None
        if publishers != 1:
            fault = Fault('rival_publisher',
                          f'{publishers} publishers on the motor command topic')
        elif not trusted:
            fault = Fault('untrusted_publisher',
                          f'motor commands from {who or "an unexpected node"}')
        elif self._adopted is None:
            self._adopted = max(matches, 1)  # the first publisher: followed at once
        elif matches > self._adopted:
            self._adopted = matches
            fault = Fault('publisher_changed', 'the motor command publisher changed')
        if fault is not None:
            self._hold_from = now
        elif self._hold_from is not None:
            if now - self._hold_from < self.limits.source_hold:
                fault = Fault('source_hold', 'a new motor command publisher is on hold')
            else:
                self._hold_from = None
        self.fault = fault
        if fault is not None:
            self.counts['refused'] += 1
        return fault

    def apply(self, command: float | None, now: float,
              reading: DriverReading | None = None) -> float:
        """
        Return the torque applied from ``now`` on for ``command`` (None: no command).

        ``reading``: the driver's own reading of the arm at ``now``, for the envelope (a guard
        with an envelope and no reading applies zero). STOP latched: zero (``stopped`` counts
        the steps it held).
        """
        lim = self.limits
        target = 0.0
        if self.stop.latched:
            self.counts['stopped'] += 1
        elif command is not None and self.fault is None and command > 0.0:
            target = command if command <= lim.max_torque else lim.max_torque
            if target < command:
                self.counts['limited'] += 1
        if not math.isfinite(target):
            target = 0.0
        if self.envelope is not None:
            target = self.envelope.limit(target, reading)
        if target > self.applied:
            elapsed = 0.0 if self._applied_at is None else max(now - self._applied_at, 0.0)
            ceiling = self.applied + lim.max_torque_rate * elapsed
            if target > ceiling:
                target = ceiling
                self.counts['rate_limited'] += 1
        self.applied, self._applied_at = target, now
        return target
