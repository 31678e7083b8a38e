# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""agc_controller: requests the assistive elbow torque (none / GC / AGC)."""

from __future__ import annotations

from collections.abc import Callable
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from exosuit_control.control.admission import sample_flood_limit
from exosuit_control.control.controllers import (
    acceleration_joined,
    AssistController,
    delay_steps,
)
from exosuit_control.control.estimators import (
    EstimatorParams,
)
from exosuit_control.control.safety import Fault, watch_period, Watchdog
from exosuit_control.control.supervision import (
    Command,
    ControllerSupervisor,
    later_faults,
    LoopTiming,
    WatchdogSettings,
)
from exosuit_control.params.agc_controller import check_combination, PARAMETERS
from exosuit_control.params.typed import AgcControllerParameters
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import (
    acceleration_from_msg,
    MalformedMessage,
    named_values_out,
    reader,
    stamped_joint_sample,
    torque_from_msg,
    torque_out,
)
from exosuit_control.ros.inputs import Input
from exosuit_control.ros.nodes.common import (
    diagnostics,
    ManagedNode,
    Matches,
    Reports,
)
from exosuit_control.ros.nodes.runner import run
from exosuit_control.ros.pairing import CommandProver, node_key
from exosuit_control.ros.params import ParameterSet
from exosuit_sim.arm import ArmParams
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.lifecycle import State as LifecycleState
from rclpy.lifecycle import TransitionCallbackReturn
from sensor_msgs.msg import JointState

ESTIMATE_NAMES = ('inertia', 'damping', 'sigma', 'prediction_error', 'excitation')
"""Entries of /agc/estimate: Θ̂ = [I (kg·m²), b (N·m·s/rad), σ (kg·m)], ξ (N·m) and the
excitation (``filtered``: smallest eigenvalue of R̄; −1: the estimator has no monitor)."""


def _excitation_report(estimator: Any) -> dict[str, str]:
    """Diagnostic values of an estimator with an excitation monitor (``filtered``)."""
    if not hasattr(estimator, 'excitation'):
        return {}
    directions = estimator.excited_directions
    state = ('frozen' if directions == 0 else 'active' if directions == 3
             else f'frozen in {3 - directions} of 3 directions')
    return {'excitation': f'{estimator.excitation:.6g}', 'adaptation': state,
            'frozen_samples': str(estimator.frozen),
            'dead_zone_samples': str(estimator.dead_zone_samples),
            'torque_offset': f'{estimator.offset:.6g}'}


class AgcControllerNode(ManagedNode):
    """
    AGC controller: estimates Θ = [I, b, σ] online and requests τ_a.

    Subscribes (all ``qos.LOOP_INPUT``; joined by header stamp, one update per plant sample):

    * ``/joint_states`` sensor_msgs/JointState: elbow θ (rad), θ̇ (rad/s), applied τ_a (N·m).
    * ``/elbow/acceleration`` geometry_msgs/AccelStamped: angular.z = θ̈ (rad/s²); only with
      ``acceleration_input`` ``topic`` (with ``none`` the node does not subscribe, joins joint
      states and human torque alone, and refuses to start unless ``estimator.kind`` is
      ``filtered``, the one estimator that needs no θ̈).
    * ``/human_torque`` geometry_msgs/WrenchStamped: torque.z = τ_h (N·m).

    Publishes, stamped with the sample they answer:

    * ``/assist_torque_cmd`` geometry_msgs/WrenchStamped, ``qos.COMMAND``: torque.z = requested
      τ_a ≥ 0 (N·m): 0 (``none``), σ·g·sin θ (``gc``), σ̂·g·sin θ (``agc``).
    * ``/agc/estimate`` sensor_msgs/JointState, ``qos.STATE``: named values (``position``) —
      ``inertia`` I (kg·m²), ``damping`` b (N·m·s/rad), ``sigma`` σ (kg·m), ``prediction_error``
      ξ (N·m; ``filtered``: ξ_f), ``excitation`` (``filtered``: the smallest eigenvalue of the
      windowed information matrix R̄, units of Z_f²; −1 for an estimator without a monitor).
      JointState is used as a stamped, named array of doubles; no joint is implied; readers
      take the entries by name (a bag recorded before ``excitation`` still reads).
    * ``/diagnostics`` at 1 Hz, on every change of state and of the readers the estimate's writer
      has matched (``matched /agc/estimate``, ``nodes.common.CountingNode``): counts, the
      estimate, and while tripped the first fault's reason and the kinds of fault that followed;
      with
      ``filtered`` also ``excitation``, ``adaptation`` (``active``, ``frozen``, or frozen in
      some directions), ``frozen_samples``, ``dead_zone_samples`` and ``torque_offset``
      (ĉ, N·m: the constant sensor offset in τ_h + τ_a the estimator removes; not assisted).

    ``estimator.delay`` > 0 (any estimator): τ_h is known to come that late (an estimate from
    EMG or a torque observer), so each sample's τ_h is regressed with the Z and τ_a of
    round(delay·rate_hz) samples earlier (a ring buffer); the assistance itself uses the
    current θ. 0 is the plain law, bit for bit.

    The estimator runs in every mode; only ``agc`` feeds σ̂ back. A sample seen again (the plant
    resends while waiting) is answered with the same command without a second estimator update.

    Safety (``supervision.ControllerSupervisor``): zero assistance, an ERROR diagnostic naming
    the first reason and a WARN/ERROR log line, for any sample that is

    * malformed, non-finite or implausible (``safety.InputLimits``: joint range, speeds,
      torques) — dropped, the estimator freezes rather than absorb it;
    * badly stamped (``safety.StampGate``): in lockstep not the plant's next step, in real time
      farther than ``stamp_tolerance`` from this node's clock, ``nanosec`` ≥ 10⁹ — refused
      without becoming the newest, so one far-future stamp cannot make real samples look
      stale; a plant that restarts (stamps go back) is followed again after two samples;
      in real time, a clock that goes back behind the newest (a time source withdrawn or
      changed) restarts the stamp tracking from the clock (``clock_changes``);
    * from a second publisher on its topic, or from a publisher that replaced the one it had
      (``safety.SourceGate``: any process on the domain can publish there);
    * in lockstep, ``watchdog_steps`` samples in a row that never became complete (a sensor
      stream missing), or a stream more than ``watchdog_steps`` behind the others;
    * or a callback that failed (the node boundary, ``nodes.common.CountingNode``);
    * or the node is not in the lifecycle state ``active`` (``nodes.common.ManagedNode``: the
      standard ``~/change_state`` services of ``ros2 lifecycle``; with ``autostart``, the
      default, it configures and activates itself at start-up). Inactive, it still answers
      every sample (with zero) and goes on estimating, so a trial never stalls on it and an
      ``activate`` resumes with what it has learnt; ``cleanup`` forgets Θ̂ (back to Θ̂(0)).

    Floods (real time): each sensor stream is taken at most 4 × ``rate_hz`` samples a second
    (``admission.sample_flood_limit``); beyond, a sample is dropped on arrival, unread
    (``flood_dropped``). ``use_sim_time`` is fixed at start-up, and every set-parameters request
    passes the door of ``nodes.common.CountingNode`` (rate, names) before rclpy sees it.

    Assistance resumes only after ``recovery_steps`` valid samples. In realtime, no valid
    sample for ``watchdog_timeout`` trips it too, and a timer then sends zero every
    ``watchdog_timeout / 4`` (``recovery_hold`` seconds to re-arm).

    Pairing: it answers the transmission's challenges on ``/assist_torque_cmd/challenge`` with
    proofs on ``/assist_torque_cmd/proof`` (std_msgs/String) for its own writer, with the
    deployment key ``auth.key_file`` (``control.pairing``); the transmission follows no other.

    Restart: the node keeps no state across processes. A restarted controller starts from
    Θ̂(0) (σ̂ = 0.1 kg·m by default, i.e. almost no assistance) and re-learns; assistance ramps
    back in as σ̂ converges — the safe direction.

    Parameters: see ``PARAMETERS``.
    """

    supervisor: ControllerSupervisor

    @property
    def params(self) -> AgcControllerParameters:
        """Return the node's parameters, typed: a fresh frozen instance after each change."""
        return self.parameter_set.current

    def __init__(self, **node_options: Any) -> None:
        super().__init__('agc_controller', **node_options)
        self.parameter_set = ParameterSet(self, PARAMETERS, AgcControllerParameters,
                                          on_change=self._reconfigure, combined=check_combination)
        p = self.params
        self._lockstep = p.timing == 'lockstep'
        controller = AssistController(p.mode, self._known_arm(), p.estimator_kind,
                                      self._estimator_params(), p.max_assist_torque,
                                      delay_steps(p.estimator_delay, p.rate_hz))
        timing = LoopTiming(self._lockstep, p.rate_hz, p.stamp_tolerance)
        acceleration = acceleration_joined(p.acceleration_input, p.estimator_kind)
        self.supervisor = ControllerSupervisor(controller, timing, self._watchdog_settings(),
                                               acceleration)
        self.supervisor.payload_step = self._payload_step()
        self.counts = self.supervisor.counts
        self._reported: tuple[bool, str] = (False, '')
        self._handling: int | None = None
        """The stamp of the message being handled (a failure answers it with zero)."""

        self._pub_cmd = self.create_publisher(WrenchStamped, 'assist_torque_cmd', qos.COMMAND)
        # Proves the key for this writer to the transmission (control.pairing).
        self._prover = CommandProver(self, self._pub_cmd, node_key(self, p.auth_key_file),
                                     subscribe=self.create_input)
        self.recovery_checks.append(self._prover.unrecovered)
        self._pub_est = self.create_publisher(JointState, 'agc/estimate', qos.STATE,
                                              report_matches=True)
        self.reports = Reports(self, self._publish_diagnostics)
        self._pub_diag = self.reports.publisher
        self._matches = Matches(self.inputs)
        self._subs: dict[str, Input] = {}
        for msg_type, topic, parse, stream in (
                (JointState, 'joint_states', stamped_joint_sample, 'joint'),
                (AccelStamped, 'elbow/acceleration', acceleration_from_msg, 'accel'),
                (WrenchStamped, 'human_torque', torque_from_msg, 'human')):
            if stream not in self.supervisor.topics:
                continue  # acceleration_input none: not subscribed at all
            read, raw = reader(parse)
            self._subs[stream] = self.create_input(
                msg_type, topic, self._on_message(stream, topic, read), qos.LOOP_INPUT,
                raw=raw, steady=True, event_callbacks=self._matches.events(topic))
        self._msg_cmd, self._msg_est = WrenchStamped(), JointState()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        if not self._lockstep:
            self.watch_timer = self.create_timer(
                watch_period(p.watchdog_timeout), self._watch, clock=steady)
        self.supervisor.start(time.monotonic())
        self.start_lifecycle(p.autostart)

    @property
    def controller(self) -> AssistController:
        return self.supervisor.controller

    @property
    def watchdog(self) -> Watchdog:
        return self.supervisor.watchdog

    def _known_arm(self) -> ArmParams:
        p = self.params
        return ArmParams(forearm_mass=p.gc_forearm_mass, forearm_length=p.gc_forearm_length,
                         com_distance=p.gc_com_distance, wrist_distance=p.gc_wrist_distance,
                         payload_mass=p.gc_payload_mass)

    def _payload_step(self) -> tuple[float, float] | None:
        at = self.params.gc_payload_step_time
        return None if at < 0.0 else (at, self.params.gc_payload_step_mass)

    def _estimator_params(self) -> EstimatorParams:
        p = self.params
        return EstimatorParams(
            initial=(p.estimator_initial_inertia, p.estimator_initial_damping,
                     p.estimator_initial_sigma),
            gain_weight=p.estimator_gain_weight,
            forgetting_time=p.estimator_forgetting_time,
            covariance_max=p.estimator_covariance_max,
            covariance_min=p.estimator_covariance_min,
            reset_error=p.estimator_reset_error,
            reset_time=p.estimator_reset_time,
            filter_cutoff=p.estimator_filter_cutoff,
            noise_level=p.estimator_noise_level,
            excitation_time=p.estimator_excitation_time,
            excitation_threshold=p.estimator_excitation_threshold,
            offset_time=p.estimator_offset_time)

    def _watchdog_settings(self) -> WatchdogSettings:
        p = self.params
        return WatchdogSettings(p.watchdog_steps, p.watchdog_timeout, p.recovery_steps,
                                p.recovery_hold)

    def _reconfigure(self, changed: set[str]) -> None:
        self.supervisor.configure_watchdog(self._watchdog_settings())
        timer = getattr(self, 'watch_timer', None)
        if timer is not None:
            timer.timer_period_ns = round(watch_period(self.params.watchdog_timeout) * 1e9)
        c = self.controller
        c.mode = self.params.mode
        c.max_assist = self.params.max_assist_torque
        c.known_arm = self._known_arm()
        self.supervisor.payload_step = self._payload_step()
        if any(name.startswith('estimator.') for name in changed):
            c.estimator.configure(self._estimator_params())

    # -- inputs ---------------------------------------------------------------------------------
    def _clock_ns(self) -> int:
        """
        Return this node's clock in ns, which real-time stamps must be near.

        Lockstep: the clock is not read (0).
        """
        return 0 if self._lockstep else self.get_clock().now().nanoseconds

    def _on_message(self, stream: str, topic: str,
                    read: Callable[[Any], tuple[int, object]]) -> Callable[[Any], None]:
        supervisor, matches, subs = self.supervisor, self._matches.total, self._subs
        monotonic, clock_ns, emit = time.monotonic, self._clock_ns, self._emit
        flood = None if self._lockstep else sample_flood_limit(self.params.rate_hz)
        counts = supervisor.counts

        def callback(msg: Any) -> None:
            wall = monotonic()
            if flood is not None and not flood.admit(wall):
                counts['flood_dropped'] = counts.get('flood_dropped', 0) + 1
                return  # beyond FLOOD_FACTOR × the rate: dropped before it is read
            try:
                stamp, value = read(msg)
            except MalformedMessage as exc:
                emit(supervisor.malformed(stream, str(exc), exc.stamp_ns, wall, clock_ns()))
                return
            self._handling = stamp
            emit(supervisor.offer(stream, stamp, value, wall, clock_ns(),
                                  (subs[stream].get_publisher_count(), matches[topic])))
        return callback

    def _watch(self) -> None:
        """Realtime timer: zero every period while the input is stale."""
        self._emit(self.supervisor.tick(time.monotonic(), self.get_clock().now().nanoseconds))

    def on_internal_error(self, fault: Fault) -> None:
        stamp, self._handling = self._handling, None
        self._emit(self.supervisor.internal_error(fault, time.monotonic(), stamp))

    # -- lifecycle ------------------------------------------------------------------------------
    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.controller.reset()  # unconfigured: what was learnt is gone, as after a restart
        return super().on_cleanup(state)

    # -- outputs --------------------------------------------------------------------------------
    def _emit(self, command: Command | None) -> None:
        if command is not None:
            torque = self.torque_if_active(command.stamp, command.torque)
            self._pub_cmd.publish(torque_out(self._msg_cmd, command.stamp, torque))
            out = command.output
            if out is not None:
                est = out.estimate
                self._pub_est.publish(named_values_out(
                    self._msg_est, command.stamp, ESTIMATE_NAMES,
                    (est[0], est[1], est[2], out.prediction_error, out.excitation)))
        watchdog = self.supervisor.watchdog
        if watchdog.tripped != self._reported[0]:
            self._state_changed()

    def _state_changed(self) -> None:
        """Diagnostics at once, and a console line (a trip is an ERROR, recovery INFO)."""
        watchdog = self.supervisor.watchdog
        self._reported = (watchdog.tripped, watchdog.reason)
        if watchdog.tripped:
            self.get_logger().error(f'zero assistance: {watchdog.reason}')
        else:
            self.get_logger().info('assistance resumed')
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        c, watchdog = self.controller, self.supervisor.watchdog
        est = dict(zip(ESTIMATE_NAMES, (f'{v:.6g}' for v in c.estimator.estimate)))
        self.counts['watchdog_trips'] = watchdog.trips
        last = self.supervisor.last_output
        health = {'estimator_resets': getattr(c.estimator, 'resets', 0),
                  'estimator_faults': getattr(c.estimator, 'faults', 0),
                  'last_prediction_error': f'{last.prediction_error:.3g}' if last else 'none',
                  **_excitation_report(c.estimator)}
        if watchdog.tripped:
            message, level = f'zero assistance: {watchdog.reason}', DiagnosticStatus.ERROR
        else:
            message, level = f'mode {c.mode}', DiagnosticStatus.OK
        self._pub_diag.publish(diagnostics(
            self, message, {'lifecycle': self.lifecycle_state, **self.counts, **est, **health,
                            **later_faults(watchdog)}, level))


def main(args: list[str] | None = None) -> int:
    return run(AgcControllerNode, args, PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())
