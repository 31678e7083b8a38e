# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What the controller and the cable node decide, message by message (no ROS, time passed in).

The nodes only wire ROS to these: each subscription callback hands its parsed message (or the
reason it could not be parsed) with the time it arrived, the node's clock and what the graph
says of its publishers; a timer hands the time. What comes back is the command to publish, if
any. So every safety decision — stamps, publishers, plausibility, watchdogs, the drive's limits
— can be run offline, tested and fuzzed without ROS (``test_gate_properties.py``,
``harness.offline.run_loop``).

Time: ``wall`` is monotonic seconds (real-time watchdogs, the plant-silence check); ``clock_ns``
the node's ROS clock (only read in real time, where a stamp must be near it); in lockstep the
watchdogs count plant steps, computed from the stamps.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import NamedTuple, Protocol

from exosuit_control.control.controllers import AssistController, ControlOutput, Measurement
from exosuit_control.control.drive import CableDrive
from exosuit_control.control.safety import (
    Fault,
    InputLimits,
    NEW,
    REJECTED,
    REPEAT,
    RESYNC,
    SourceGate,
    STALE_STAMP,
    StampGate,
    StampRules,
    Watchdog,
)
from exosuit_control.control.sync import StampJoin


class JointReading(Protocol):
    """What the cable reads from /joint_states (``conversions.JointSample`` is one)."""

    @property
    def stamp_ns(self) -> int: ...
    @property
    def angle(self) -> float: ...
    @property
    def velocity(self) -> float: ...
    @property
    def assist_torque(self) -> float: ...
    @property
    def motor_velocity(self) -> float: ...
    @property
    def motor_torque(self) -> float: ...


Source = tuple[int, int]
"""(publishers matched now, matches ever) of the subscription a message came from."""
SOLE = (1, 1)
UNTRUSTED_ASSIST = Fault('untrusted_publisher', 'assist torque commands from a publisher that '
                         'has not proved the deployment key')
"""The source of a stream with one publisher that never changed (offline, tests)."""


@dataclass(frozen=True)
class LoopTiming:
    """How a node keeps time: lockstep (steps of the plant) or real time (seconds)."""

    lockstep: bool = True
    rate_hz: float = 1000.0
    stamp_tolerance: float = 0.1
    """Real time: a stamp farther than this (s) from the node's clock is refused."""

    @property
    def step_ns(self) -> int:
        return round(1e9 / self.rate_hz)

    @property
    def dt(self) -> float:
        """Return the nominal step (s), exactly as the plant's stamps advance."""
        return self.step_ns * 1e-9

    def stamp_rules(self) -> StampRules:
        if self.lockstep:
            return StampRules(step_ns=self.step_ns)
        return StampRules(clock_tolerance_ns=round(self.stamp_tolerance * 1e9))


@dataclass(frozen=True)
class WatchdogSettings:
    watchdog_steps: int = 2
    watchdog_timeout: float = 0.02
    recovery_steps: int = 100
    recovery_hold: float = 0.2


class Command(NamedTuple):
    """
    A command to publish: the stamp of the sample it answers and the torque.

    The torque is in N·m. A NamedTuple, made once per message, cheaper than a frozen dataclass.
    """

    stamp: int
    torque: float
    output: ControlOutput | None = None
    """The controller's output for this sample (published as /agc/estimate), if it made one."""


def _went_back(verdict: str, gate: StampGate, previous: int | None) -> bool:
    return verdict == RESYNC and previous is not None and gate.newest is not None \
        and gate.newest < previous


@dataclass
class _Stream:
    topic: str
    stamps: StampGate
    source: SourceGate


class _Supervisor:
    """What both nodes share: streams with stamp and source gates, a watchdog, counts."""

    def __init__(self, timing: LoopTiming, watch: WatchdogSettings,
                 topics: dict[str, str]) -> None:
        self.timing = timing
        self._lockstep, self._dt = timing.lockstep, timing.dt
        self.limits = InputLimits()
        self.watchdog = Watchdog(math.inf, 0.0)
        self.streams = {name: _Stream(topic, StampGate(timing.stamp_rules()), SourceGate(topic))
                        for name, topic in topics.items()}
        self.counts: dict[str, int] = {}
        self.configure_watchdog(watch)

    def configure_watchdog(self, watch: WatchdogSettings) -> None:
        self.watch = watch

    def now(self, stamp: int | None, wall: float) -> float:
        """Watchdog time: the sample's step in lockstep, wall seconds in real time."""
        if self._lockstep:
            return round((stamp or 0) * 1e-9 / self._dt)
        return wall

    def newest(self) -> int | None:
        """Return the newest stamp any stream has taken."""
        stamps = [s.stamps.newest for s in self.streams.values() if s.stamps.newest is not None]
        return max(stamps) if stamps else None

    def _count(self, key: str) -> None:
        self.counts[key] = self.counts.get(key, 0) + 1

    def _gate(self, stream: str, stamp: int, clock_ns: int, wall: float) -> str:
        """Return the stamp verdict; a refused stamp is counted and trips the watchdog."""
        s = self.streams[stream]
        previous, changes = s.stamps.newest, s.stamps.clock_changes
        verdict = s.stamps.check(stamp, clock_ns)
        if s.stamps.clock_changes != changes:
            # Real time: the clock went back behind this stream's newest (a time source
            # withdrawn or changed): start again from the clock, as after a plant restart.
            self._count('clock_changes')
            self.restarted(stamp, wall)
        if verdict == NEW:
            return verdict
        if verdict == REJECTED:
            self._count('bad_stamps')
            self.watchdog.feed(self.now(previous, wall),
                               Fault('bad_stamp', f'{s.topic}: {s.stamps.reason}'))
        elif verdict == STALE_STAMP:
            self._count('stale')
        elif _went_back(verdict, s.stamps, previous):
            self._count('restarts')
            self.restarted(s.stamps.newest or 0, wall)
        return verdict

    def restarted(self, stamp: int, wall: float) -> None:
        """Restart the watchdog: a stream went back to an earlier stamp (the plant restarted)."""
        self.watchdog.restart(self.now(stamp, wall))


class ControllerSupervisor(_Supervisor):
    """
    The controller node's decisions, free of ROS.

    It joins the three sensor streams by stamp, gates them, updates the assistance law once per
    plant sample, answers every sample.

    See ``nodes.agc_controller`` for the behaviour in full; in short: a sample that is
    malformed, implausible, badly stamped or from a second or changed publisher trips the
    watchdog and is answered (if its stamp is acceptable) with zero, the estimator never seeing
    it; in lockstep, ``watchdog_steps`` incomplete samples in a row trip it too; assistance
    resumes after ``recovery_steps`` valid samples (``recovery_hold`` s in real time).
    """

    TOPICS = {'joint': '/joint_states', 'accel': '/elbow/acceleration',
              'human': '/human_torque'}

    def __init__(self, controller: AssistController, timing: LoopTiming,
                 watch: WatchdogSettings, acceleration: bool = True) -> None:
        topics = dict(self.TOPICS)
        if not acceleration:
            del topics['accel']
        super().__init__(timing, watch, topics)
        self.topics = topics
        """The streams joined: without ``acceleration`` only joint states and human torque,
        θ̈ then NaN in every ``Measurement`` (only ``filtered`` can learn from such samples)."""
        self._acceleration = acceleration
        self.controller = controller
        self._join = StampJoin(tuple(topics))
        self._stamp_gates = [s.stamps for s in self.streams.values()]
        self._dropped = 0
        self._incomplete_run = 0
        self.last_stamp: int | None = None
        self.first_stamp: int | None = None
        self.last_output: ControlOutput | None = None
        self.answered: int | None = None
        self.answer = 0.0
        self.payload_step: tuple[float, float] | None = None
        """(s after the first sample, kg): GC is told the payload becomes this then (the plant's
        scheduled payload step); AGC is told nothing."""
        self.counts = {'samples': 0, 'malformed': 0, 'implausible': 0, 'stale': 0,
                       'repeated': 0, 'incomplete': 0, 'zero_commands': 0, 'bad_stamps': 0,
                       'rival_publishers': 0, 'estimates_forgotten': 0, 'restarts': 0,
                       'internal_errors': 0}
        self._forgot = False
        self.configure_watchdog(watch)

    def configure_watchdog(self, watch: WatchdogSettings) -> None:
        self.watch = watch
        if self._lockstep:
            self.watchdog.configure(math.inf, watch.recovery_steps)
        else:
            self.watchdog.configure(watch.watchdog_timeout, watch.recovery_hold)

    def start(self, wall: float) -> None:
        if not self._lockstep:
            self.watchdog.start(wall)

    def restarted(self, stamp: int, wall: float) -> None:
        super().restarted(stamp, wall)
        self._join.discard_after(stamp)
        self.last_stamp = self.first_stamp = None

    def offer(self, stream: str, stamp: int, value: object, wall: float, clock_ns: int = 0,
              source: Source = SOLE) -> Command | None:
        """
        Take one parsed message; return the command to publish, if any.

        The message is of ``stream``: ``joint``, ``accel``, ``human`` (``accel`` only when
        the supervisor joins it).
        """
        verdict = self._gate(stream, stamp, clock_ns, wall)
        if verdict == REJECTED or verdict == STALE_STAMP:
            return None
        fault = self.streams[stream].source.check(*source)
        if fault is not None:
            if not self._forgot:
                # The subscription's publisher count can lag the first messages of a new
                # publisher by a moment (DDS updates it from its listener thread), so what
                # the estimator took just before may have been spoofed: start again from
                # the prior.
                self._forgot = True
                self.counts['estimates_forgotten'] += 1
                self.controller.forget()
            return self._reject('rival_publishers', fault, stamp, wall)
        zero = None
        if self._lockstep and verdict != REPEAT:
            lagging = self._lagging()
            if lagging is not None:
                # Answered with zero now: the lagging stream may never complete this sample.
                zero = self._reject(None, lagging, stamp, wall)
        joined = self._join.put(stream, stamp, value)
        if joined is None:
            return zero
        incomplete = self._join.dropped - self._dropped
        if incomplete:
            self._dropped = self._join.dropped
            self.counts['incomplete'] += incomplete
            self._incomplete_run += incomplete
            if self._incomplete_run >= self.watch.watchdog_steps:
                self.watchdog.feed(self.now(stamp, wall), Fault(
                    'incomplete', 'samples incomplete (a sensor stream is missing)'))
        else:
            self._incomplete_run = 0
        if stamp == self.last_stamp and self.last_output is not None:
            self.counts['repeated'] += 1
            return self._answer(stamp, self.answer, self.last_output)
        if self._acceleration:
            joint, accel, human = joined
        else:
            (joint, human), accel = joined, math.nan
        lim = self.limits
        reason = (lim.angle(joint.angle) or lim.velocity(joint.velocity)
                  or (lim.acceleration(accel) if self._acceleration else None)
                  or lim.torque(human, 'human torque')
                  or lim.torque(joint.assist_torque, 'assist torque'))
        if reason:
            # Dropped: the estimator never sees it (it freezes), the sample gets zero.
            return self._reject('implausible', Fault('implausible', reason), stamp, wall)
        if self.first_stamp is None:
            self.first_stamp = stamp
        self._apply_payload_step(stamp)
        dt = (self._dt if self.last_stamp is None
              else (stamp - self.last_stamp) * 1e-9)
        out = self.controller.update(
            Measurement(joint.angle, joint.velocity, accel, human, joint.assist_torque), dt)
        self.counts['samples'] += 1
        self._forgot = False
        self.last_stamp, self.last_output = stamp, out
        now = self.now(stamp, wall)
        self.watchdog.feed(now)
        tripped = self.watchdog.check(now)
        self.counts['zero_commands'] += tripped
        return self._answer(stamp, 0.0 if tripped else out.assist_torque, out)

    def _apply_payload_step(self, stamp: int) -> None:
        step, first, known = self.payload_step, self.first_stamp, self.controller.known_arm
        if step is None or first is None:
            return
        at, mass = step
        if (stamp - first) * 1e-9 >= at - 0.5 * self._dt and known.payload_mass != mass:
            self.controller.known_arm = replace(known, payload_mass=mass)

    def _lagging(self) -> Fault | None:
        """Lockstep: a stream more than ``watchdog_steps`` behind the others."""
        stamps = [gate.newest for gate in self._stamp_gates if gate.newest is not None]
        if len(stamps) < len(self._stamp_gates):
            return None
        lag = (max(stamps) - min(stamps)) * 1e-9 / self._dt
        if lag > self.watch.watchdog_steps:
            lagging = tuple(self.topics.values())[stamps.index(min(stamps))]
            return Fault('stale', f'{lagging} stale ({lag:.0f} steps behind)')
        return None

    def malformed(self, stream: str, reason: str, stamp: int | None, wall: float,
                  clock_ns: int = 0) -> Command | None:
        """Refuse a message of ``stream`` that could not be parsed (``stamp`` if readable)."""
        self.counts['malformed'] += 1
        fault = Fault('malformed', reason)
        if (stamp is not None
                and self._gate(stream, stamp, clock_ns, wall) in (NEW, REPEAT, RESYNC)):
            return self._reject(None, fault, stamp, wall)
        return self._reject(None, fault, None, wall)

    def _reject(self, count: str | None, fault: Fault, stamp: int | None,
                wall: float) -> Command | None:
        """Trip the watchdog; answer the sample, if its stamp is known, with zero."""
        if count is not None:
            self.counts[count] += 1
        self.watchdog.feed(self.now(stamp if stamp is not None else self.last_stamp, wall),
                           fault)
        if stamp is not None and (self.last_stamp is None or stamp >= self.last_stamp):
            return self._zero(stamp)
        return None

    def internal_error(self, fault: Fault, wall: float,
                       stamp: int | None = None) -> Command | None:
        """
        Trip the watchdog after a callback failed, and answer with zero.

        The callback was handling the sample ``stamp``, if known: that sample, else the newest,
        is answered with zero.
        """
        self.counts['internal_errors'] += 1
        self.watchdog.feed(self.now(self.last_stamp, wall), fault)
        target = stamp if stamp is not None else self.newest()
        return self._zero(target) if target is not None else None

    def _zero(self, stamp: int) -> Command:
        self.counts['zero_commands'] += 1
        return self._answer(stamp, 0.0, None)

    def _answer(self, stamp: int, torque: float, output: ControlOutput | None) -> Command:
        self.answered, self.answer = stamp, torque
        return Command(stamp, torque, output)

    def tick(self, wall: float, clock_ns: int) -> Command | None:
        """Real-time timer: zero, stamped with the clock, while the watchdog holds."""
        if not self._lockstep and self.watchdog.check(wall):
            return self._zero(clock_ns)
        return None


SILENCE_TIMEOUT = 5.0
"""Lockstep: how long a running plant may be silent (no sample, no resend) before the cable
takes its last command back, s of wall time. Long, because a lockstep plant is a simulation
(whatever the cable answers, nothing pulls on an arm) and one starved of CPU on a loaded
machine is late, not dead: at 1 s a load of 15 made trials differ from the offline loop."""


class CableSupervisor(_Supervisor):
    """
    The cable node's decisions, free of ROS.

    It answers each plant sample with a motor torque, zero on any fault (see
    ``nodes.cable_transmission`` for the behaviour in full).
    """

    TOPICS = {'joint': '/joint_states', 'assist': '/assist_torque_cmd'}

    def __init__(self, drive: CableDrive, timing: LoopTiming, watch: WatchdogSettings,
                 silence_timeout: float = SILENCE_TIMEOUT) -> None:
        super().__init__(timing, watch, self.TOPICS)
        self.drive = drive
        self.silence_timeout = silence_timeout
        self.counts = {'commands': 0, 'zero_commands': 0, 'malformed': 0, 'implausible': 0,
                       'negative_tension': 0, 'stale': 0, 'limited': 0, 'rate_limited': 0,
                       'slack': 0, 'extra_publishers': 0, 'bad_stamps': 0, 'restarts': 0,
                       'early_commands': 0, 'internal_errors': 0}
        self.joint: JointReading | None = None
        self.assist: tuple[int, float] | None = None
        self.answered: int | None = None
        self.answer = 0.0
        self._pending: tuple[int, float] | None = None
        """The newest sample stamp seen and when it first showed up (monotonic s)."""
        self._silent = False
        self._plant_heard = 0.0
        """When the plant last sent a sample (a resend counts): monotonic seconds."""
        self._command_newest: int | None = None
        """Lockstep: the newest command stamp taken."""
        self._zero_due: int | None = None
        """Lockstep: a refused sample whose zero answer waits for its command."""
        self._commanded: float | None = None
        """Lockstep: the step of the newest sample the controller answered (validly or not)."""
        self.configure_watchdog(watch)

    def configure_watchdog(self, watch: WatchdogSettings) -> None:
        self.watch = watch
        if self._lockstep:
            self.watchdog.configure(watch.watchdog_steps, watch.recovery_steps)
        else:
            self.watchdog.configure(watch.watchdog_timeout, watch.recovery_hold)

    def start(self, wall: float) -> None:
        if not self._lockstep:
            self.watchdog.start(wall)

    def restarted(self, stamp: int, wall: float) -> None:
        super().restarted(stamp, wall)
        self.joint = self.assist = None
        self.answered = self._command_newest = self._zero_due = self._commanded = None
        self._pending, self._silent = None, False

    # -- inputs ---------------------------------------------------------------------------------
    def on_joint(self, stamp: int, joint: JointReading, wall: float, clock_ns: int = 0,
                 source: Source = SOLE) -> Command | None:
        self._plant_heard = wall
        verdict = self._gate('joint', stamp, clock_ns, wall)
        if verdict == REJECTED or verdict == STALE_STAMP:
            return None
        fault = self.streams['joint'].source.check(*source)
        if fault is not None:
            self.joint = None
            return self._reject_sample('extra_publishers', fault, stamp, wall)
        lim = self.limits
        reason = (lim.angle(joint.angle) or lim.velocity(joint.velocity)
                  or lim.motor_velocity(joint.motor_velocity)
                  or lim.torque(joint.assist_torque, 'assist torque'))
        if reason:
            self.joint = None
            return self._reject_sample('implausible', Fault('implausible', reason), stamp,
                                       wall)
        self.joint = joint
        self._seen(stamp, wall)
        now = self.now(stamp, wall)
        self.watchdog.start(now)
        if self._commanded is None:
            self._commanded = now  # watching the controller from the first sample on
        if self.assist is not None and self.assist[0] == stamp:
            return self._try_answer(wall)  # its command came first: a valid step either way
        # Lockstep, the controller silent (no command at all for the previous
        # ``watchdog_steps`` samples) and the watchdog staying tripped whatever this sample's
        # command will be: answer zero now, so the plant need not time out waiting for a
        # controller that is gone. While the controller answers (even with zeros, tripped
        # itself), wait for its command: the plant then never runs ahead of the controller,
        # and the answer never depends on which of the two messages of a sample came first.
        if self._lockstep and self._controller_silent(now - 1):
            self.watchdog.check(now - 1)
            if not self.watchdog.would_recover(now):
                return self._send(stamp, 0.0)
        return self._try_answer(wall)

    def _controller_silent(self, step: float) -> bool:
        return self._commanded is not None and step - self._commanded > self.watch.watchdog_steps

    def _command_stamp(self, stamp: int, clock_ns: int, wall: float) -> str:
        """
        Return the verdict on a command's stamp.

        In real time the clock rule, as for the samples. In lockstep it
        must answer a sample the plant has sent, give or take ``watchdog_steps`` (its joint
        state may still be on its way): one beyond that is refused without becoming the
        newest (and answered with zero); one older than the newest command is stale (dropped,
        no fault: the controller answers only complete samples, so it may skip stamps, never
        go back).
        """
        if not self._lockstep:
            return self._gate('assist', stamp, clock_ns, wall)
        joint = self.streams['joint'].stamps.newest
        if joint is None:
            self._count('early_commands')  # kept, answered once the plant's sample is here
            return NEW
        ahead = (stamp - joint) / self.timing.step_ns
        if ahead > self.watch.watchdog_steps:
            self._count('bad_stamps')
            self.watchdog.feed(self.now(joint, wall), Fault(
                'bad_stamp', f'/assist_torque_cmd: stamp {stamp * 1e-9:.6f} s answers no '
                f'sample the plant sent (newest {joint * 1e-9:.6f} s)'))
            return REJECTED
        newest = self._command_newest
        if newest is not None and stamp <= newest:
            if stamp < newest:
                self._count('stale')
                return STALE_STAMP
            return REPEAT
        self._command_newest = stamp
        return NEW

    def on_assist(self, stamp: int, assist: float, wall: float, clock_ns: int = 0,
                  source: Source = SOLE, trusted: bool = True) -> Command | None:
        """
        Take a requested assist torque; ``trusted``: its publisher proved the deployment key.

        An untrusted one is refused like a rival publisher's (``control.pairing``).
        """
        verdict = self._command_stamp(stamp, clock_ns, wall)
        joint = self.streams['joint'].stamps.newest
        if self._lockstep and verdict != STALE_STAMP and joint is not None:
            # The controller is alive: it answered (a sample the plant sent, or its next).
            ahead = joint + self.watch.watchdog_steps * self.timing.step_ns
            step = self.now(min(stamp, ahead), wall)
            self._commanded = step if self._commanded is None else max(self._commanded, step)
        if verdict == REJECTED and self._lockstep:
            # Beyond the joint states this node has: its sample's joint state is lost (or the
            # stamp is forged). Zero is the one safe answer whatever it is for.
            return self._send(stamp, 0.0)
        if verdict == REJECTED or verdict == STALE_STAMP:
            return None
        fault = self.streams['assist'].source.check(*source)
        if fault is None and not trusted:
            fault = UNTRUSTED_ASSIST
        if fault is not None:
            return self._reject('extra_publishers', fault, stamp, wall)
        if assist < 0.0:
            return self._reject('negative_tension', Fault(
                'negative_tension', f'negative tension requested ({assist:.3g} N·m)'),
                stamp, wall)
        reason = self.limits.torque(assist, 'requested assist torque')
        if reason:
            return self._reject('implausible', Fault('implausible', reason), stamp, wall)
        self.assist = (stamp, assist)
        self._seen(stamp, wall)
        if stamp == self._zero_due:
            self._zero_due = None
            return self._send(stamp, 0.0)  # its sample was refused: see _reject_sample
        # A joint state stream that stopped shows as refused stamps when it comes back (not
        # the next sample) and as commands never answered meanwhile (the motor side times
        # out): not judged here, where it would depend on which message of a sample came first.
        return self._try_answer(wall)

    def malformed(self, stream: str, reason: str, stamp: int | None, wall: float,
                  clock_ns: int = 0) -> Command | None:
        if stream == 'joint':
            fault = Fault('malformed', f'malformed joint state: {reason}')
            if stamp is not None and self._gate('joint', stamp, clock_ns, wall) in (
                    NEW, REPEAT, RESYNC):
                return self._reject_sample('malformed', fault, stamp, wall)
            return self._reject('malformed', fault, None, wall)
        fault = Fault('malformed', f'malformed assist command: {reason}')
        if stamp is not None and self._command_stamp(stamp, clock_ns, wall) in (NEW, REPEAT):
            return self._reject('malformed', fault, stamp, wall)
        return self._reject('malformed', fault, None, wall)

    def _reject_sample(self, count: str, fault: Fault, stamp: int,
                       wall: float) -> Command | None:
        """
        Refuse a plant sample this node cannot use: trip the watchdog, answer with zero.

        A plant sample this node cannot use: the watchdog trips and the sample is answered
        with zero. In lockstep the zero waits for the controller's command for the sample,
        unless that has come already or the commands are stale (the controller gone): the
        plant then steps only once the controller has seen the sample too, whatever the
        fault, and a trial stays the same to the last bit however the messages interleave.
        """
        if not self._lockstep:
            return self._reject(count, fault, stamp, wall)
        self.counts[count] += 1
        now = self.now(stamp, wall)
        self.watchdog.feed(now, fault)
        commanded = self.assist is not None and self.assist[0] == stamp
        if commanded or self._controller_silent(now - 1):
            return self._send(stamp, 0.0)
        self._zero_due = stamp
        return None

    def _seen(self, stamp: int, wall: float) -> None:
        """Note when the newest sample first showed up (the plant-silence check starts there)."""
        if self._pending is None or stamp > self._pending[0]:
            self._pending = (stamp, wall)
            self._silent = False

    def _try_answer(self, wall: float) -> Command | None:
        joint, assist = self.joint, self.assist
        if joint is None or assist is None or assist[0] != joint.stamp_ns:
            return None
        stamp = joint.stamp_ns
        now = self.now(stamp, wall)
        if self._lockstep:
            self.watchdog.check(now - 1)  # the samples before this one: stale? (see on_joint)
        self.watchdog.feed(now)  # a valid command for this sample: counts
        if stamp == self.answered:
            # Answered already (a resent sample, or zero sent at once while tripped): the same
            # answer again, the drive not stepped twice.
            return Command(stamp, self.answer)
        if self.watchdog.check(now):
            return self._send(stamp, 0.0)
        out = self.drive.command(assist[1], joint.angle, joint.velocity, joint.motor_velocity,
                                 self._dt, joint.motor_torque)
        self.counts['limited'] += out.limited
        self.counts['rate_limited'] += out.rate_limited
        if out.slack:
            return self._reject('slack', Fault(
                'slack', 'cable slack: motor paying out faster than the elbow moves'),
                stamp, wall)
        return self._send(stamp, out.motor_torque)

    # -- outputs --------------------------------------------------------------------------------
    def _reject(self, count: str, fault: Fault, stamp: int | None,
                wall: float) -> Command | None:
        """Count a bad input, trip the watchdog and answer the sample, if known, with zero."""
        self.counts[count] += 1
        self.watchdog.feed(self.now(stamp, wall), fault)
        return self._send(stamp, 0.0) if stamp is not None else None

    def internal_error(self, fault: Fault, wall: float,
                       stamp: int | None = None) -> Command | None:
        """
        Trip the watchdog after a callback failed, and answer with zero.

        The callback was handling the sample ``stamp``, if known: that sample, else the newest,
        is answered with zero.
        """
        self.counts['internal_errors'] += 1
        target = stamp if stamp is not None else self.newest()
        self.watchdog.feed(self.now(target, wall), fault)
        return self._send(target, 0.0) if target is not None else None

    def _send(self, stamp: int, torque: float) -> Command:
        if torque == 0.0:
            self.counts['zero_commands'] += 1
        self.counts['commands'] += 1
        self.answered, self.answer = stamp, torque
        return Command(stamp, torque)

    def rival_on_output(self, wall: float) -> Command | None:
        """Another node publishes the motor command topic: zero."""
        return self._reject('extra_publishers', Fault(
            'rival_publisher', 'another publisher on /motor_torque_cmd'), None, wall)

    def tick(self, wall: float, clock_ns: int) -> Command | None:
        """
        Answer the timer: the zero commands a silent plant or a tripped watchdog calls for.

        Zero for a sample whose plant went silent (lockstep); zero while tripped
        (real time, stamped with the clock).
        """
        if self._lockstep:
            pending = self._pending
            if (pending is not None and not self._silent and wall - max(
                    pending[1], self._plant_heard) > self.silence_timeout):
                # No sample, not even a resend: the motor keeps its last command, so take it
                # back, answering the newest sample, answered or not (a plant killed while
                # publishing may leave the controller or this node without its last sample).
                # A plant waiting for an answer resends: a slow controller is not silence.
                self._silent = True
                self.watchdog.feed(self.now(pending[0], wall),
                                   Fault('silent', 'plant silent'))
                return self._send(pending[0], 0.0)
            return None
        if self.watchdog.check(wall):
            return self._send(clock_ns, 0.0)
        return None


def later_faults(watchdog: Watchdog) -> dict[str, str]:
    """Diagnostic values: the kinds of fault that followed the first while tripped."""
    return {f'then {kind}': str(n) for kind, n in sorted(watchdog.later.items())}
