# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Safety gates shared by the controller, the cable drive and the monitor (no ROS, no clocks).

Every fault ends in zero motor torque: these pieces decide *when*; the nodes only wire ROS to
them. Each is a small state machine with time passed in (steps in lockstep, seconds in real
time), so it can be tested and fuzzed without ROS (``test_gate_properties.py``).

* ``Watchdog``: trips on a fault or when valid input has been missing for too long, keeps the
  *first* fault's reason while tripped (later ones are counted by kind), and re-arms only after
  fresh valid input for a hold time.
* ``InputLimits``: plausibility of a measurement (joint range, speeds, torques), so that a
  finite but absurd value is dropped, never propagated.
* ``StampGate``: a stream's stamps are checked, not trusted: a sample becomes the stream's
  newest only if its stamp is the plant's next step (lockstep), near the node's own clock (real
  time) or a bounded step ahead (no timing known); a lone far-future stamp can never lock the
  stream out, and a plant that restarts (stamps go back) is followed after two samples.
* ``SourceGate``: a stream is followed from exactly one publisher, the same one; a second
  publisher, or a change of publisher, is a fault.

The torque limit, rate limit and slack check of the motor command live in
``transmission.CableDrive``; the motor side's own limits in ``motor.MotorGuard``.
"""

from __future__ import annotations

from dataclasses import dataclass


def watch_period(timeout: float) -> float:
    """
    How often a real-time watchdog looks: a quarter of its timeout.

    A silent input is then noticed within 1.25 × ``timeout``, with one timer callback per
    ``timeout / 4`` whatever the loop rate (at 1 kHz and 20 ms, 200 a second instead of 1000).
    """
    return timeout / 4.0


@dataclass(frozen=True)
class Fault:
    """What went wrong: ``kind``, a short fixed key (counted); ``message``, for a person."""

    kind: str
    message: str


STALE = Fault('stale', 'input stale')


class Watchdog:
    """
    Watchdog of an input: zero output on a fault or silence, until valid input has held.

    Trips on a fault or after ``timeout`` without valid input; recovers after ``hold`` of
    valid input.

    ``feed(now, None)`` records one valid input at time ``now``, ``feed(now, fault)`` a fault;
    ``check(now)`` returns whether the output must be zero. Both use the same unit (steps or
    seconds). While tripped, ``reason`` stays the first fault's message; every fault after it is
    counted by kind in ``later`` (a fixed set of kinds, so bounded), cleared at recovery.
    """

    def __init__(self, timeout: float, hold: float) -> None:
        self.timeout = timeout
        self.hold = hold
        self.tripped = False
        self.trips = 0
        self.first: Fault | None = None
        self.later: dict[str, int] = {}
        self._last_valid: float | None = None
        self._valid_since: float | None = None
        self._stale = False

    @property
    def reason(self) -> str:
        """Return the message of the fault that tripped the watchdog ('' while armed)."""
        return self.first.message if self.first is not None else ''

    def configure(self, timeout: float, hold: float) -> None:
        self.timeout, self.hold = timeout, hold

    def start(self, now: float) -> None:
        """Begin watching at ``now`` (the first input is due within ``timeout``)."""
        if self._last_valid is None:
            self._last_valid = now

    def feed(self, now: float, fault: Fault | None = None) -> None:
        if fault is not None:
            self._valid_since = None
            self._trip(fault)
            return
        self._last_valid, self._stale = now, False
        if self._valid_since is None:
            self._valid_since = now
        if self.tripped and now - self._valid_since >= self.hold:
            self.tripped = False
            self.first = None
            self.later = {}

    def check(self, now: float) -> bool:
        """Return True while the output must be held at zero."""
        if self._last_valid is not None and now - self._last_valid > self.timeout:
            self._valid_since = None
            if not self._stale:  # becoming stale is a fault; staying stale is the same one
                self._stale = True
                self._trip(STALE)
        return self.tripped

    def stale(self, now: float) -> bool:
        """No valid input for longer than ``timeout`` at ``now``."""
        return self._last_valid is not None and now - self._last_valid > self.timeout

    def would_recover(self, now: float) -> bool:
        """
        Return whether a valid input at ``now`` would re-arm the watchdog.

        Whether a valid input at ``now`` would re-arm it (it is tripped and the hold has
        passed, or would pass with this input).
        """
        since = self._valid_since if self._valid_since is not None else now
        return self.tripped and now - since >= self.hold

    def restart(self, now: float) -> None:
        """Measure from ``now``: the input's time base started again (a restarted plant)."""
        self._last_valid = now
        self._valid_since = None

    def _trip(self, fault: Fault) -> None:
        if not self.tripped:
            self.tripped = True
            self.trips += 1
            self.first = fault
        else:
            self.later[fault.kind] = self.later.get(fault.kind, 0) + 1


@dataclass(frozen=True)
class InputLimits:
    """What a plausible measurement of the elbow looks like."""

    min_angle: float = -0.6
    """rad; below full extension with margin (hyperextension of the paper's literal sine)."""
    max_angle: float = 2.6
    """rad; beyond the elbow's ~150° flexion."""
    max_velocity: float = 20.0
    """rad/s, elbow and (× gear ratio) far above human movement."""
    max_acceleration: float = 2000.0
    """rad/s²."""
    max_torque: float = 200.0
    """N·m, human or assistive torque at the elbow."""
    max_motor_velocity: float = 2000.0
    """rad/s at the motor: the elbow's limit times a gear ratio of 100, over a 1 mm spool
    radius, with margin; what the slack check reads must at least be a number of this size."""

    def angle(self, value: float) -> str | None:
        if not self.min_angle <= value <= self.max_angle:
            return (f'elbow angle {value:.3f} rad outside '
                    f'[{self.min_angle:g}, {self.max_angle:g}] rad')
        return None

    def velocity(self, value: float) -> str | None:
        if not abs(value) <= self.max_velocity:
            return f'elbow velocity {value:.3g} rad/s beyond ±{self.max_velocity:g} rad/s'
        return None

    def motor_velocity(self, value: float) -> str | None:
        if not abs(value) <= self.max_motor_velocity:
            return (f'motor velocity {value:.3g} rad/s beyond '
                    f'±{self.max_motor_velocity:g} rad/s')
        return None

    def acceleration(self, value: float) -> str | None:
        if not abs(value) <= self.max_acceleration:
            return f'elbow acceleration {value:.3g} rad/s² beyond ±{self.max_acceleration:g}'
        return None

    def torque(self, value: float, what: str) -> str | None:
        if not abs(value) <= self.max_torque:
            return f'{what} {value:.3g} N·m beyond ±{self.max_torque:g} N·m'
        return None


# -- stamps ------------------------------------------------------------------------------------
NEW = 'new'
"""The stream's next sample: it becomes the newest."""
REPEAT = 'repeat'
"""The newest sample again (a resend)."""
RESYNC = 'resync'
"""The second of two consecutive samples that continue each other but not the old sequence:
the stream starts again from here (the plant restarted, or samples were lost)."""
STALE_STAMP = 'stale'
"""Older than the newest (real time): dropped, no fault."""
REJECTED = 'rejected'
"""Not acceptable: dropped without becoming the newest, a fault (``StampGate.reason``)."""


@dataclass(frozen=True)
class StampRules:
    """
    How a stream's stamps must advance. Exactly one of the three is set.

    * ``step_ns`` (lockstep, the rate known): each new stamp is the newest plus one step.
    * ``clock_tolerance_ns`` (real time): a stamp within this of the node's own clock.
    * ``max_jump_ns`` (no timing known: a passive observer): at most this far ahead of the
      newest.
    """

    step_ns: int | None = None
    clock_tolerance_ns: int | None = None
    max_jump_ns: int | None = None

    def __post_init__(self) -> None:
        given = [v for v in (self.step_ns, self.clock_tolerance_ns, self.max_jump_ns)
                 if v is not None]
        if len(given) != 1 or given[0] <= 0:
            raise ValueError('StampRules needs exactly one positive rule, got '
                             f'{self.step_ns}, {self.clock_tolerance_ns}, {self.max_jump_ns}')


def _seconds(stamp_ns: int) -> str:
    """Format a stamp in seconds, to the nanosecond when it is not a whole microsecond."""
    sec, ns = divmod(stamp_ns, 1_000_000_000)
    return f'{sec}.{ns:09d}' if ns % 1000 else f'{sec}.{ns // 1000:06d}'


class StampGate:
    """
    One stream's stamps: which sample is new, a repeat, stale or to be refused.

    ``check(stamp, clock_ns)`` classifies a stamp (``clock_ns``: the node's clock, only read
    under ``clock_tolerance_ns``) and, if the sample is taken (new or resync), makes it the
    newest. A stamp that breaks the rules is refused and remembered as a *candidate*: if the
    next refused stamp continues it (one step on, or within the jump), the stream resyncs there
    (``RESYNC``; a restart when it went back). One lone stamp, however far off, never becomes
    the newest, so it can never make the real samples after it look stale; under the clock rule
    nothing far from the clock is ever taken, so nothing needs resyncing.

    No newest is held forever. Under the clock rule the newest is at most the tolerance ahead of
    the clock, and when the clock falls behind it by more (the clock went back: a hijacked
    ``/clock`` withdrawn, a time source changed, a stepped system clock) the gate forgets it
    and follows the clock again (``clock_changes``): a stamp from a time base that is gone
    holds the stream for at most the tolerance. Under the other two rules two samples that
    continue each other are followed, wherever they are.
    """

    def __init__(self, rules: StampRules) -> None:
        self.rules = rules
        self.newest: int | None = None
        self.reason = ''
        """Why the last stamp was refused."""
        self._candidate: int | None = None
        self._step = rules.step_ns or 0  # lockstep's step; 0: another rule
        self.clock_changes = 0
        """Clock rule: how often the clock fell behind the newest by more than the tolerance
        (it went back), so that tracking started again from the clock."""

    def reset(self) -> None:
        self.newest = None
        self._candidate = None

    def _follows(self, stamp: int, previous: int) -> bool:
        rules = self.rules
        if rules.step_ns is not None:
            return stamp == previous + rules.step_ns
        assert rules.max_jump_ns is not None
        return previous < stamp <= previous + rules.max_jump_ns

    def check(self, stamp: int, clock_ns: int = 0) -> str:
        newest, rules = self.newest, self.rules
        if self._step and newest is not None and stamp == newest + self._step:  # the usual
            self.newest, self._candidate = stamp, None
            return NEW
        if rules.clock_tolerance_ns is not None:
            if newest is not None and newest - clock_ns > rules.clock_tolerance_ns:
                # The newest is now ahead of the clock by more than the tolerance: the clock went
                # back (a hijacked /clock withdrawn, a time source changed, a stepped system
                # clock). The newest belongs to another time base: follow the clock from here.
                self.newest = newest = None
                self.clock_changes += 1
            if not abs(stamp - clock_ns) <= rules.clock_tolerance_ns:
                self.reason = (f'stamp {stamp * 1e-9:.6f} s is {(stamp - clock_ns) * 1e-9:+.3g} s '
                               f'from the clock (tolerance {rules.clock_tolerance_ns * 1e-9:g} s)')
                return REJECTED
            if newest is not None and stamp <= newest:
                return REPEAT if stamp == newest else STALE_STAMP
            self.newest = stamp
            return NEW
        if newest is None:
            self.newest, self._candidate = stamp, None
            return NEW
        if stamp == newest:
            return REPEAT
        if self._follows(stamp, newest):
            self.newest, self._candidate = stamp, None
            return NEW
        candidate = self._candidate
        if candidate is not None and (stamp == candidate or self._follows(stamp, candidate)):
            if stamp == candidate:
                return REJECTED  # the candidate resent: still waiting for its successor
            self.newest, self._candidate = stamp, None
            return RESYNC
        self._candidate = stamp
        expected = (f'{_seconds(newest + rules.step_ns)} s' if rules.step_ns is not None
                    else f'within {rules.max_jump_ns * 1e-9:g} s after '  # type: ignore[operator]
                    f'{_seconds(newest)} s')
        self.reason = f'stamp {_seconds(stamp)} s is not the next sample (expected {expected})'
        return REJECTED


class SourceGate:
    """
    A stream followed from exactly one publisher, the same one.

    ``check(publishers, matches)`` takes, at each message, the number of publishers the
    subscription is matched with now and the number of matches it has ever had (``matches``,
    the DDS matched status's ``total_count``, which grows by one for every publisher that
    appears, so a publisher replaced by another shows as a change even when the count stays 1).
    It returns a fault while more than one publisher is matched, and once when the publisher
    changed; the watchdog's recovery hold then decides when the new one is followed.

    The matched status may be read after the first message (it is an event the executor
    delivers): a first publisher is the one the gate adopts whether or not its match has been
    counted yet.
    """

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self._adopted: int | None = None
        self.faults = 0

    def check(self, publishers: int, matches: int) -> Fault | None:
        if publishers > 1:
            self.faults += 1
            return Fault('rival_publisher', f'{publishers} publishers on {self.topic}')
        if self._adopted is None:
            self._adopted = max(matches, 1)
            return None
        if matches > self._adopted:
            self._adopted = matches
            self.faults += 1
            return Fault('publisher_changed', f'the publisher of {self.topic} changed')
        return None
