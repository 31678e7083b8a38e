"""agc_controller: requests the assistive elbow torque (none / GC / AGC)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
import math
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState

from exosuit_control import qos
from exosuit_control.controllers import AssistController, ControlOutput, Measurement, MODES
from exosuit_control.conversions import (
    acceleration_from_msg,
    MalformedMessage,
    named_values_out,
    stamped_joint_sample,
    torque_from_msg,
    torque_out,
)
from exosuit_control.estimators import ESTIMATOR_KINDS, EstimatorParams
from exosuit_control.nodes.common import CountingNode, diagnostics, subscribe_parsed
from exosuit_control.nodes.runner import run
from exosuit_control.params import Param, ParameterSet, Value
from exosuit_control.safety import InputLimits, watch_period, Watchdog
from exosuit_control.sync import StampJoin
from exosuit_sim.arm import ArmParams

ESTIMATE_NAMES = ('inertia', 'damping', 'sigma', 'prediction_error')
"""Entries of /agc/estimate: Θ̂ = [I (kg·m²), b (N·m·s/rad), σ (kg·m)] and ξ (N·m)."""

PARAMETERS = (
    Param('mode', 'agc', 'Assistance law', choices=MODES, live=True),
    Param('rate_hz', 1000.0, 'Nominal sample rate (step size of the first sample)', 'Hz',
          1.0, 10000.0),
    Param('max_assist_torque', 80.0, 'Largest elbow torque requested', 'N·m', 0.0, 200.0,
          live=True),
    Param('timing', 'lockstep', 'lockstep: the watchdog counts plant steps; realtime: wall time',
          choices=('lockstep', 'realtime')),
    Param('watchdog_timeout', 0.02, 'Realtime: no valid sample for this long trips the '
          'watchdog (zero assistance)', 's', 1e-4, 10.0, live=True),
    Param('recovery_hold', 0.2, 'Realtime: fresh valid input needed before assistance resumes',
          's', 0.0, 60.0, live=True),
    Param('recovery_steps', 100, 'Lockstep: valid samples needed before assistance resumes', '',
          0, 100000, live=True),
    Param('watchdog_steps', 2, 'Lockstep: incomplete samples (a sensor stream missing) in a '
          'row that trip the watchdog', '', 1, 10000, live=True),
    Param('estimator.kind', 'least_squares', 'Parameter estimator', choices=ESTIMATOR_KINDS),
    Param('estimator.initial_inertia', 0.1, 'Θ̂₁(0), inertia', 'kg·m²', 0.0, 5.0),
    Param('estimator.initial_damping', 0.1, 'Θ̂₂(0), damping', 'N·m·s/rad', 0.0, 5.0),
    Param('estimator.initial_sigma', 0.1, 'Θ̂₃(0), σ', 'kg·m', 0.0, 10.0),
    Param('estimator.gain_weight', 0.05, 'Λ = diag(gain_weight); gradient gain Λ⁻¹, RLS P(0)',
          '', 1e-6, 1e3, live=True),
    Param('estimator.forgetting_time', 0.5, 'RLS forgetting time constant T_f', 's', 1e-3, 1e4,
          live=True),
    Param('estimator.covariance_max', 1e3, 'RLS covariance bound p_max', '', 1e-6, 1e9,
          live=True),
    Param('estimator.covariance_min', 1e-3, 'RLS covariance floor p_min', '', 1e-12, 1e6,
          live=True),
    Param('estimator.reset_error', 1.0, 'RLS covariance reset when |ξ| exceeds this (the arm '
          'changed, e.g. a new payload); 0 turns it off. Keep it above the noise of τ_h + τ_a',
          'N·m', 0.0, 1e3, live=True),
    Param('gc.payload_mass', 0.0, 'Payload GC is told about', 'kg', 0.0, 25.0, live=True),
    Param('gc.payload_step_time', -1.0, 'Sim time at which GC is told the payload becomes '
          "gc.payload_step_mass (the plant's payload_step_time); < 0: never", 's', -1.0, 1e6,
          live=True),
    Param('gc.payload_step_mass', 0.0, 'Payload GC is told about from gc.payload_step_time',
          'kg', 0.0, 25.0, live=True),
    Param('gc.forearm_mass', 1.5343, 'm_e GC is told about', 'kg', 0.1, 10.0),
    Param('gc.forearm_length', 0.28, 'l_e GC is told about', 'm', 0.05, 1.0),
    Param('gc.com_distance', 0.1815, 'l_c GC is told about', 'm', 0.01, 1.0),
    Param('gc.wrist_distance', 0.04, 'l_w GC is told about', 'm', 0.0, 0.5),
)


def _check_combination(values: dict[str, Value]) -> str | None:
    low, high = values['estimator.covariance_min'], values['estimator.covariance_max']
    if low > high:  # type: ignore[operator]
        return (f'estimator.covariance_min ({low}) must not exceed '
                f'estimator.covariance_max ({high})')
    return None


class AgcControllerNode(CountingNode):
    """AGC controller: estimates Θ = [I, b, σ] online and requests τ_a.

    Subscribes (all ``qos.STATE``; joined by header stamp, one update per plant sample):

    * ``/joint_states`` sensor_msgs/JointState: elbow θ (rad), θ̇ (rad/s), applied τ_a (N·m).
    * ``/elbow/acceleration`` geometry_msgs/AccelStamped: angular.z = θ̈ (rad/s²).
    * ``/human_torque`` geometry_msgs/WrenchStamped: torque.z = τ_h (N·m).

    Publishes, stamped with the sample they answer:

    * ``/assist_torque_cmd`` geometry_msgs/WrenchStamped, ``qos.COMMAND``: torque.z = requested
      τ_a ≥ 0 (N·m): 0 (``none``), σ·g·sin θ (``gc``), σ̂·g·sin θ (``agc``).
    * ``/agc/estimate`` sensor_msgs/JointState, ``qos.OUTPUT``: named values (``position``) —
      ``inertia`` I (kg·m²), ``damping`` b (N·m·s/rad), ``sigma`` σ (kg·m), ``prediction_error``
      ξ (N·m). JointState is used as a stamped, named array of doubles; no joint is implied.
    * ``/diagnostics`` at 1 Hz: counts and the estimate; ``estimator_faults`` counts estimator
      states that went non-finite or out of bounds and were reset to Θ̂(0) (``estimators``).

    The estimator runs in every mode; only ``agc`` feeds σ̂ back. A sample seen again (the plant
    resends while waiting) is answered with the same command without a second estimator update.

    Safety: a sample that is malformed, non-finite or implausible (``safety.InputLimits``: joint
    range, speeds, torques) is counted and dropped — the estimator freezes rather than absorb
    it — and answered with zero assistance; in lockstep, ``watchdog_steps`` samples in a row
    that never became complete (a sensor stream missing) count the same. Either trips the
    watchdog: zero
    assistance, an ERROR diagnostic naming the reason, and assistance resumes only after
    ``recovery_steps`` valid samples. In realtime, no valid sample for ``watchdog_timeout`` trips
    it too, and a timer then sends zero every ``watchdog_timeout / 4`` (``recovery_hold`` seconds
    to re-arm).
    Samples older than the last one are counted stale and dropped.

    Restart: the node keeps no state across processes. A restarted controller starts from
    Θ̂(0) (σ̂ = 0.1 kg·m by default, i.e. almost no assistance) and re-learns; assistance ramps
    back in as σ̂ converges — the safe direction.

    Parameters: see ``PARAMETERS``.
    """

    def __init__(self, **node_options: Any) -> None:
        super().__init__('agc_controller', **node_options)
        self.params = ParameterSet(self, PARAMETERS, on_change=self._reconfigure,
                                   combined=_check_combination)
        self.controller = AssistController(
            self.params['mode'], self._known_arm(), self.params['estimator.kind'],
            self._estimator_params(), self.params['max_assist_torque'])
        self._nominal_dt = round(1e9 / self.params['rate_hz']) * 1e-9
        self._lockstep = self.params['timing'] == 'lockstep'
        self._join = StampJoin(('joint', 'accel', 'human'))
        self._last_stamp: int | None = None
        self._first_stamp: int | None = None
        self._last_output: ControlOutput | None = None
        self._dropped = 0
        self._incomplete_run = 0
        self._latest: dict[str, int] = {}
        self._answered: int | None = None
        self._answer = 0.0
        self.limits = InputLimits()
        self.watchdog = Watchdog(1.0, 0.0)
        self._configure_watchdog()
        self._reported_trip = False
        self.counts = {'samples': 0, 'malformed': 0, 'implausible': 0, 'stale': 0,
                       'repeated': 0, 'incomplete': 0, 'zero_commands': 0, 'watchdog_trips': 0}

        self._pub_cmd = self.create_publisher(WrenchStamped, '/assist_torque_cmd', qos.COMMAND)
        self._pub_est = self.create_publisher(JointState, '/agc/estimate', qos.OUTPUT)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', qos.COMMAND)
        for msg_type, topic, parse, stream in (
                (JointState, '/joint_states', stamped_joint_sample, 'joint'),
                (AccelStamped, '/elbow/acceleration', acceleration_from_msg, 'accel'),
                (WrenchStamped, '/human_torque', torque_from_msg, 'human')):
            subscribe_parsed(self, msg_type, topic, qos.LOOP_INPUT, parse,
                             self._offer_to(stream), self.counts, self._on_malformed)
        self._msg_cmd, self._msg_est = WrenchStamped(), JointState()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        if not self._lockstep:
            self.watch_timer = self.create_timer(
                watch_period(self.params['watchdog_timeout']), self._watch, clock=steady)
        if not self._lockstep:
            self.watchdog.start(time.monotonic())

    def _known_arm(self) -> ArmParams:
        p = self.params
        return ArmParams(forearm_mass=p['gc.forearm_mass'], forearm_length=p['gc.forearm_length'],
                         com_distance=p['gc.com_distance'], wrist_distance=p['gc.wrist_distance'],
                         payload_mass=p['gc.payload_mass'])

    def _estimator_params(self) -> EstimatorParams:
        p = self.params
        return EstimatorParams(
            initial=(p['estimator.initial_inertia'], p['estimator.initial_damping'],
                     p['estimator.initial_sigma']),
            gain_weight=p['estimator.gain_weight'],
            forgetting_time=p['estimator.forgetting_time'],
            covariance_max=p['estimator.covariance_max'],
            covariance_min=p['estimator.covariance_min'],
            reset_error=p['estimator.reset_error'])

    def _configure_watchdog(self) -> None:
        p = self.params
        if self._lockstep:
            self.watchdog.configure(math.inf, p['recovery_steps'])
        else:
            self.watchdog.configure(p['watchdog_timeout'], p['recovery_hold'])
            timer = getattr(self, 'watch_timer', None)
            if timer is not None:
                timer.timer_period_ns = round(watch_period(p['watchdog_timeout']) * 1e9)

    def _reconfigure(self, changed: set[str]) -> None:
        self._configure_watchdog()
        c = self.controller
        c.mode = self.params['mode']
        c.max_assist = self.params['max_assist_torque']
        c.known_arm = self._known_arm()
        if any(name.startswith('estimator.') for name in changed):
            c.estimator.configure(self._estimator_params())

    def _offer_to(self, stream: str) -> Callable[[int, object], None]:
        return lambda stamp, value: self._offer(stream, stamp, value)

    def _now(self, stamp: int) -> float:
        """Watchdog time: the step number in lockstep, wall seconds in real time."""
        return round(stamp * 1e-9 / self._nominal_dt) if self._lockstep else time.monotonic()

    def _offer(self, stream: str, stamp: int, value: object) -> None:
        if self._last_stamp is not None and stamp < self._last_stamp:
            self.counts['stale'] += 1
            return
        self._latest[stream] = max(self._latest.get(stream, stamp), stamp)
        if self._lockstep and len(self._latest) == 3:
            lagging = min(self._latest, key=self._latest.__getitem__)
            lag = (max(self._latest.values()) - self._latest[lagging]) * 1e-9 / self._nominal_dt
            if lag > self.params['watchdog_steps']:
                names = {'joint': '/joint_states', 'accel': '/elbow/acceleration',
                         'human': '/human_torque'}
                self._reject(None, f'{names[lagging]} stale ({lag:.0f} steps behind)',
                             max(self._latest.values()))
        joined = self._join.put(stream, stamp, value)
        if joined is None:
            return
        incomplete = self._join.dropped - self._dropped
        if incomplete:
            self._dropped = self._join.dropped
            self.counts['incomplete'] += incomplete
            self._incomplete_run += incomplete
            if self._incomplete_run >= self.params['watchdog_steps']:
                self.watchdog.feed(self._now(stamp), False,
                                   'samples incomplete (a sensor stream is missing)')
        else:
            self._incomplete_run = 0
        if stamp == self._last_stamp and self._last_output is not None:
            self.counts['repeated'] += 1
            self._publish(stamp, self._last_output, self._answer)
            return
        joint, accel, human = joined
        reason = (self.limits.angle(joint.angle) or self.limits.velocity(joint.velocity)
                  or self.limits.acceleration(accel)
                  or self.limits.torque(human, 'human torque')
                  or self.limits.torque(joint.assist_torque, 'assist torque'))
        if reason:
            # Dropped: the estimator never sees it (it freezes), the sample gets zero.
            self._reject('implausible', reason, stamp)
            return
        if self._first_stamp is None:
            self._first_stamp = stamp
        self._apply_payload_schedule(stamp)
        dt = (self._nominal_dt if self._last_stamp is None
              else (stamp - self._last_stamp) * 1e-9)
        out = self.controller.update(
            Measurement(joint.angle, joint.velocity, accel, human, joint.assist_torque), dt)
        self.counts['samples'] += 1
        self._last_stamp, self._last_output = stamp, out
        self.watchdog.feed(self._now(stamp), True)
        tripped = self.watchdog.check(self._now(stamp))
        self.counts['zero_commands'] += tripped
        self._publish(stamp, out, 0.0 if tripped else out.assist_torque)

    def _apply_payload_schedule(self, stamp: int) -> None:
        p = self.params
        start = p['gc.payload_step_time']
        if (start >= 0.0 and self._first_stamp is not None
                and (stamp - self._first_stamp) * 1e-9 >= start - 0.5 * self._nominal_dt
                and self.controller.known_arm.payload_mass != p['gc.payload_step_mass']):
            self.controller.known_arm = replace(self.controller.known_arm,
                                                payload_mass=p['gc.payload_step_mass'])

    def _on_malformed(self, exc: MalformedMessage) -> None:
        self._reject(None, str(exc), exc.stamp_ns)

    def _reject(self, count: str | None, reason: str, stamp: int | None) -> None:
        """Trip the watchdog; answer the sample, if its stamp is known, with zero."""
        if count is not None:
            self.counts[count] += 1
        self.watchdog.feed(self._now(stamp or 0), False, reason)
        if stamp is not None and (self._last_stamp is None or stamp >= self._last_stamp):
            self._send_zero(stamp)
        self._report_state()

    def _send_zero(self, stamp: int) -> None:
        self.counts['zero_commands'] += 1
        self._answered, self._answer = stamp, 0.0
        self._pub_cmd.publish(torque_out(self._msg_cmd, stamp, 0.0))

    def _watch(self) -> None:
        """Realtime timer: zero every period while the input is stale."""
        if self.watchdog.check(time.monotonic()):
            self._send_zero(self.get_clock().now().nanoseconds)
        self._report_state()

    def _report_state(self) -> None:
        if self.watchdog.tripped != self._reported_trip:
            self._reported_trip = self.watchdog.tripped
            self._publish_diagnostics()

    def _publish(self, stamp: int, out: ControlOutput, assist: float) -> None:
        self._answered, self._answer = stamp, assist
        self._pub_cmd.publish(torque_out(self._msg_cmd, stamp, assist))
        self._report_state()
        est = out.estimate
        self._pub_est.publish(named_values_out(
            self._msg_est, stamp, ESTIMATE_NAMES, (est[0], est[1], est[2], out.prediction_error)))

    def _publish_diagnostics(self) -> None:
        est = dict(zip(ESTIMATE_NAMES, (f'{v:.6g}' for v in self.controller.estimator.estimate)))
        self.counts['watchdog_trips'] = self.watchdog.trips
        health = {'estimator_resets': getattr(self.controller.estimator, 'resets', 0),
                  'estimator_faults': self.controller.estimator.faults,
                  'last_prediction_error': (f'{self._last_output.prediction_error:.3g}'
                                            if self._last_output else 'none')}
        if self.watchdog.tripped:
            message, level = f'zero assistance: {self.watchdog.reason}', DiagnosticStatus.ERROR
        else:
            message, level = f'mode {self.controller.mode}', DiagnosticStatus.OK
        self._pub_diag.publish(diagnostics(self, message, {**self.counts, **est, **health}, level))


def main(args: list[str] | None = None) -> int:
    return run(AgcControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
