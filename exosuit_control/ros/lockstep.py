# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The lockstep handshake, written once for the plant and the trial player (no ROS).

A lockstep publisher sends one sample at a time and goes on only when the answer stamped with
it comes back. Meanwhile it sends the sample again every ``resend_period`` (a subscriber that
matched late, or a message lost at start-up, still gets it), and after ``timeout`` without an
answer it counts the answer missed and goes on without it (the plant steps with zero torque, as
a motor driver's own command timeout does). A player waits for its first answer however long
discovery takes (``first_waits``): before that the answer cannot be late, only undiscovered.
Times are seconds of any monotonic clock the caller passes in.
"""

from __future__ import annotations

from dataclasses import dataclass

RESEND = 'resend'
MISSED = 'missed'


@dataclass
class Handshake:
    resend_period: float
    timeout: float
    first_waits: bool = False
    sent_at: float = 0.0
    """When the current sample first went out."""
    resent_at: float = 0.0
    samples: int = 0
    """Samples sent so far (resends not counted)."""

    def sent(self, now: float) -> None:
        """Note that a new sample went out at ``now``."""
        self.sent_at = self.resent_at = now
        self.samples += 1

    def resent(self, now: float) -> None:
        self.resent_at = now

    def due(self, now: float) -> str | None:
        """
        Return what the current sample needs at ``now``.

        ``MISSED`` (give up on its answer), ``RESEND``, or nothing yet.
        """
        patient = self.first_waits and self.samples <= 1
        if not patient and now - self.sent_at >= self.timeout:
            return MISSED
        if now - self.resent_at >= self.resend_period:
            return RESEND
        return None

    def watch_period(self) -> float:
        """How often to call ``due``: half the shorter of the two times."""
        return min(self.resend_period, self.timeout) / 2.0
