# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""cable_transmission: turns the requested elbow torque into a motor torque, τ_m = G⁻¹·τ_a."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticStatus
from exosuit_control.control.admission import sample_flood_limit
from exosuit_control.control.drive import CableDrive, DriveLimits
from exosuit_control.control.safety import Fault, watch_period, Watchdog
from exosuit_control.control.supervision import (
    CableSupervisor,
    Command,
    later_faults,
    LoopTiming,
    WatchdogSettings,
)
from exosuit_control.params.cable_transmission import PARAMETERS
from exosuit_control.params.common import cable_params
from exosuit_control.params.typed import CableTransmissionParameters
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import (
    MalformedMessage,
    reader,
    stamped_joint_sample,
    torque_from_msg,
    torque_out,
)
from exosuit_control.ros.nodes.common import (
    diagnostics,
    ManagedNode,
    Matches,
    Reports,
)
from exosuit_control.ros.nodes.runner import run
from exosuit_control.ros.pairing import CommandProver, CommandVerifier, node_key
from exosuit_control.ros.params import ParameterSet
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from sensor_msgs.msg import JointState

ESTOP = Fault('estop', 'STOP latched (estop true): zero until estop is set false')


class CableTransmissionNode(ManagedNode):
    """
    Cable drive: the last node before the motor, and the last line of defence.

    Subscribes:

    * ``/assist_torque_cmd`` geometry_msgs/WrenchStamped, ``qos.COMMAND``: torque.z = τ_a (N·m).
    * ``/joint_states`` sensor_msgs/JointState, ``qos.LOOP_INPUT``: elbow θ (rad), θ̇ (rad/s),
      motor θ̇_m (rad/s), which pick G(θ, sign θ̇_m) and reveal slack, and the motor torque τ_m
      applied over the last step, which the rate limit starts from.

    Publishes ``/motor_torque_cmd`` geometry_msgs/WrenchStamped, ``qos.COMMAND``: torque.z = τ_m
    (N·m), stamped with the sample it answers, always in [0, ``max_motor_torque``] and rising by
    at most ``max_torque_rate`` from the torque the motor applied over the last step (falling
    at once: less tension is the safe direction);
    ``/diagnostics`` at 1 Hz and on every state change (ERROR while the watchdog holds the motor
    at zero, naming the first reason, and counting the kinds of fault that followed;
    ``assist_paired``: whether the ``/assist_torque_cmd`` publisher is paired; ``estop``,
    and while it is latched ``estop_after_stamp``: the newest sample when STOP was set, after
    which every answer is zero).

    Zero torque, whatever the request, while any of these holds
    (``supervision.CableSupervisor``):

    * the command is stale: in ``lockstep`` a plant sample more than ``watchdog_steps`` steps
      newer than the last valid command trips the watchdog (the plant itself stepped with zero
      for the missing commands: a motor driver's own timeout), and a plant silent for
      ``silence_timeout`` (no sample, not even a resend) has its newest sample answered with
      zero, whether its command came or not; lockstep never answers a live plant by wall time,
      so load can slow a trial but never change it. In ``realtime`` no valid command for
      ``watchdog_timeout`` trips it, and a timer then sends zero every ``watchdog_timeout / 4``,
      even if the plant has gone quiet;
    * the command or the joint state is malformed, non-finite or implausible (joint range,
      speeds, torques: ``safety.InputLimits``), or asks for a negative tension;
    * a stamp is not acceptable (``safety.StampGate``: lockstep, not the plant's next step;
      realtime, farther than ``stamp_tolerance`` from this node's clock): refused without
      becoming the newest; a plant that restarts is followed again after two samples; in
      realtime a clock that goes back behind the newest restarts the tracking from the clock;
    * more than one node publishes ``/joint_states`` or ``/assist_torque_cmd``, or the publisher
      of either changed (``safety.SourceGate``), or another node publishes
      ``/motor_torque_cmd``;
    * the ``/assist_torque_cmd`` publisher has not proved the deployment key (``auth.key_file``,
      ``control.pairing``: challenges on ``/assist_torque_cmd/challenge``, proofs on
      ``/assist_torque_cmd/proof``, std_msgs/String), whatever its node name;
    * the cable is slack (tension commanded while the motor pays out faster than the elbow
      explains, by ``slack_tolerance``, on ``slack_samples`` consecutive samples);
    * a callback failed (the node boundary, ``nodes.common.CountingNode``);
    * the node is not in the lifecycle state ``active`` (``nodes.common.ManagedNode``; with
      ``autostart`` it configures and activates itself at start-up);
    * ``estop`` is true (STOP): latched in this node, so it outlives whoever set it, and only
      setting it false releases it (never a lifecycle transition or a recovery).

    Floods (real time): ``/joint_states`` is taken at most 4 × ``rate_hz`` samples a second;
    beyond, a sample is dropped on arrival, unread (``flood_dropped``).

    Pairing: this node proves the key for its own ``/motor_torque_cmd`` writer to the motor
    stage (answers on ``/motor_torque_cmd/proof``), but only while its ``/assist_torque_cmd``
    publisher is paired: a plant that waits for a paired command publisher then starts with the
    whole chain paired.

    After a freeze of this process past its DDS lease, its four readers (the two inputs, the
    pairing's challenges and proofs) are made again (``ros.inputs``): new matches, so the source
    gates and the pairing hold zero until they have passed again.

    After a trip, torque resumes only after ``recovery_steps`` valid steps (``recovery_hold``
    seconds in real time), ramping up from zero at ``max_torque_rate``. Every trip and recovery
    is logged too (ERROR / INFO).

    Parameters: see ``PARAMETERS``.
    """

    supervisor: CableSupervisor

    STOP_PARAMETERS = frozenset({'estop'})

    @property
    def params(self) -> CableTransmissionParameters:
        """Return the node's parameters, typed: a fresh frozen instance after each change."""
        return self.parameter_set.current

    def __init__(self, **node_options: object) -> None:
        super().__init__('cable_transmission', **node_options)
        self.parameter_set = ParameterSet(self, PARAMETERS, CableTransmissionParameters,
                                          on_change=self._reconfigure)
        p = self.params
        self._lockstep = p.timing == 'lockstep'
        timing = LoopTiming(self._lockstep, p.rate_hz, p.stamp_tolerance)
        self.supervisor = CableSupervisor(CableDrive(cable_params(p), self._drive_limits()),
                                          timing, self._watchdog_settings(),
                                          p.silence_timeout)
        self.counts = self.supervisor.counts
        self.counts['watchdog_trips'] = 0
        self._reported = False
        self._limited_seen = (0, 0)
        """(limited, rate_limited) when the console last heard of them."""
        self._handling: int | None = None
        """The stamp of the message being handled (a failure answers it with zero)."""
        self._next_rival_check = 0.0
        self._pub = self.create_publisher(WrenchStamped, 'motor_torque_cmd', qos.COMMAND)
        self.reports = Reports(self, self._publish_diagnostics)
        self._pub_diag = self.reports.publisher
        # Raw subscriptions where the wire path reads the bytes (conversions.reader).
        self._matches = Matches(self.inputs)
        self._read_assist, raw = reader(torque_from_msg)
        self._assist_sub = self.create_input(
            WrenchStamped, 'assist_torque_cmd', self._on_assist, qos.COMMAND, raw=raw, steady=True,
            event_callbacks=self._matches.events('assist_torque_cmd',
                                                 on_change=self._assist_changed))
        key = node_key(self, p.auth_key_file)
        self._assist_source = CommandVerifier(self, self._assist_sub, self._matches.total,
                                              'assist_torque_cmd', key,
                                              on_paired=self._assist_paired,
                                              subscribe=self.create_input)
        self._next_source_check = 0.0
        self._prover = CommandProver(self, self._pub, key, ready=self._assist_source.trusted,
                                     subscribe=self.create_input)
        self.recovery_checks += [self._assist_source.unrecovered, self._prover.unrecovered]
        self._read_joint, raw = reader(stamped_joint_sample)
        self._joint_flood = None if self._lockstep else sample_flood_limit(p.rate_hz)
        self._joint_sub = self.create_input(
            JointState, 'joint_states', self._on_joint, qos.LOOP_INPUT, raw=raw, steady=True,
            event_callbacks=self._matches.events('joint_states'))
        self._msg = WrenchStamped()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        period = 0.02 if self._lockstep else watch_period(p.watchdog_timeout)
        self.watch_timer = self.create_timer(period, self._watch, clock=steady)
        self.supervisor.start(time.monotonic())
        self.start_lifecycle(p.autostart)

    @property
    def watchdog(self) -> Watchdog:
        return self.supervisor.watchdog

    @property
    def drive(self) -> CableDrive:
        return self.supervisor.drive

    def _drive_limits(self) -> DriveLimits:
        p = self.params
        return DriveLimits(max_motor_torque=p.max_motor_torque,
                           max_torque_rate=p.max_torque_rate,
                           slack_tolerance=p.slack_tolerance,
                           slack_samples=p.slack_samples)

    def _watchdog_settings(self) -> WatchdogSettings:
        p = self.params
        return WatchdogSettings(p.watchdog_steps, p.watchdog_timeout, p.recovery_steps,
                                p.recovery_hold)

    def _reconfigure(self, changed: set[str]) -> None:
        if 'estop' in changed:
            self._estop_changed()
        sup = self.supervisor
        sup.drive.cable, sup.drive.limits = cable_params(self.params), self._drive_limits()
        sup.silence_timeout = self.params.silence_timeout
        sup.configure_watchdog(self._watchdog_settings())
        if not self._lockstep:
            self.watch_timer.timer_period_ns = round(
                watch_period(self.params.watchdog_timeout) * 1e9)

    # -- inputs ---------------------------------------------------------------------------------
    def _clock_ns(self) -> int:
        return 0 if self._lockstep else self.get_clock().now().nanoseconds

    def _on_joint(self, msg: JointState | bytes) -> None:
        wall = time.monotonic()
        if self._joint_flood is not None and not self._joint_flood.admit(wall):
            self.counts['flood_dropped'] = self.counts.get('flood_dropped', 0) + 1
            return  # beyond FLOOD_FACTOR × the rate: dropped before it is read
        try:
            stamp, joint = self._read_joint(msg)
        except MalformedMessage as exc:
            self._emit(self.supervisor.malformed('joint', str(exc), exc.stamp_ns, wall,
                                                 self._clock_ns()))
            return
        self._handling = stamp
        self._emit(self.supervisor.on_joint(
            stamp, joint, wall, self._clock_ns(),
            (self._joint_sub.get_publisher_count(), self._matches.total['joint_states'])))

    def _on_assist(self, msg: WrenchStamped | bytes) -> None:
        wall = time.monotonic()
        try:
            stamp, assist = self._read_assist(msg)
        except MalformedMessage as exc:
            self._emit(self.supervisor.malformed('assist', str(exc), exc.stamp_ns, wall,
                                                 self._clock_ns()))
            return
        self._handling = stamp
        source = self._assist_source.matches()
        trusted = self._assist_source.trusted(*source)  # per message: two comparisons
        if not trusted and wall >= self._next_source_check:
            self._next_source_check = wall + 0.01  # a graph query: at most 100 Hz
            trusted = self._assist_source.check()
        # A killed keyed controller's ghost writer does not count (ros.pairing).
        self._emit(self.supervisor.on_assist(
            stamp, assist, wall, self._clock_ns(),
            (self._assist_source.effective(source[0]), source[1]), trusted))

    def _assist_paired(self) -> None:
        self._prover.became_ready()
        self._publish_diagnostics()  # assist_paired: what a replay waits for before it plays

    def _assist_changed(self) -> None:
        self._assist_source.check()

    def _watch(self) -> None:
        """Timer: another publisher on the output; a silent plant; zero while tripped."""
        now = time.monotonic()
        if now >= self._next_rival_check:
            self._next_rival_check = now + 0.02  # a graph query: 50 Hz is plenty
            if self.count_publishers('motor_torque_cmd') > 1:
                self._emit(self.supervisor.rival_on_output(now))
            if self._assist_source.watching():
                self._assist_source.check()  # a challenge for a new controller, when due
        self._emit(self.supervisor.tick(now, self._clock_ns()))

    def on_internal_error(self, fault: Fault) -> None:
        stamp, self._handling = self._handling, None
        self._emit(self.supervisor.internal_error(fault, time.monotonic(), stamp))

    # -- outputs --------------------------------------------------------------------------------
    def _emit(self, command: Command | None) -> None:
        if command is not None:
            if self.stopped:  # every answer zero; the recovery follows the release
                torque = 0.0
                sup = self.supervisor
                sup.watchdog.feed(sup.now(command.stamp, time.monotonic()), ESTOP)
            else:
                torque = self.torque_if_active(command.stamp, command.torque)
            self._pub.publish(torque_out(self._msg, command.stamp, torque))
        if self.supervisor.watchdog.tripped != self._reported:
            self._state_changed()
        counts = self.counts
        if (counts['limited'], counts['rate_limited']) != self._limited_seen:
            self._limits_hit()

    def _limits_hit(self) -> None:
        """Say on the console (at most once a second each) that a limit cut a command."""
        counts, (limited, rate_limited) = self.counts, self._limited_seen
        logger, p = self.get_logger(), self.params
        if counts['limited'] > limited:
            logger.warning(f'motor torque held at max_motor_torque {p.max_motor_torque:g} N·m '
                           f'({counts["limited"]} commands so far)', throttle_duration_sec=1.0)
        if counts['rate_limited'] > rate_limited:
            logger.warning(f'motor torque rise held at max_torque_rate {p.max_torque_rate:g} '
                           f'N·m/s ({counts["rate_limited"]} commands so far)',
                           throttle_duration_sec=1.0)
        self._limited_seen = (counts['limited'], counts['rate_limited'])

    _stopped_after: int | None = None
    """The newest stamp when STOP was set: every sample after it is answered with zero."""

    @property
    def stopped(self) -> bool:
        """STOP is latched (``estop``)."""
        return bool(self.params.estop)

    def _estop_changed(self) -> None:
        """
        Act on a change of ``estop`` (STOP).

        STOP set: trip now (the next answer is zero); released: say so, and let the watchdog's
        recovery bring torque back.
        """
        logger = self.get_logger()
        if self.stopped:
            sup = self.supervisor
            self._stopped_after = sup.newest()
            sup.watchdog.feed(sup.now(self._stopped_after, time.monotonic()), ESTOP)
            logger.error('STOP latched (estop true): zero motor torque until estop is set '
                         'false')
        else:
            logger.warning('STOP released (estop false): torque resumes after the watchdog '
                           'recovery')
        self._emit(None)
        self._publish_diagnostics()

    def _state_changed(self) -> None:
        watchdog = self.supervisor.watchdog
        self._reported = watchdog.tripped
        if watchdog.tripped:
            self.get_logger().error(f'zero torque: {watchdog.reason}')
        else:
            self.get_logger().info('torque resumed')
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        watchdog = self.supervisor.watchdog
        tripped = watchdog.tripped
        message = f'zero torque: {watchdog.reason}' if tripped else 'ok'
        if self.stopped and watchdog.reason != ESTOP.message:
            message = f'zero torque: {ESTOP.message}; first: {watchdog.reason or "none"}'
        level = DiagnosticStatus.ERROR if tripped or self.stopped else DiagnosticStatus.OK
        self.counts['watchdog_trips'] = watchdog.trips
        self._pub_diag.publish(diagnostics(self, message, {
            'lifecycle': self.lifecycle_state, 'estop': str(self.stopped).lower(),
            'assist_paired': str(self._assist_source.trusted()).lower(),
            **({'estop_after_stamp': self._stopped_after}
               if self.stopped and self._stopped_after is not None else {}),
            **self.counts, **later_faults(watchdog)}, level))


def main(args: list[str] | None = None) -> int:
    return run(CableTransmissionNode, args, PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())
