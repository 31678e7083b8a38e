# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""arm_plant: the simulated forearm, human and cable; owns sim time in lockstep."""

from __future__ import annotations

from collections import OrderedDict
import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from exosuit_control.control.envelope import (
    ElbowEnvelope,
    EnvelopeLimits,
    REASONS,
)
from exosuit_control.control.motor import MotorGuard, MotorLimits
from exosuit_control.control.safety import Fault
from exosuit_control.harness.stepper import PlantStepper
from exosuit_control.params.arm_plant import check_limits, PARAMETERS, sensor_params_of
from exosuit_control.params.common import cable_params
from exosuit_control.params.typed import ArmPlantParameters
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import (
    acceleration_out,
    clock_out,
    ELBOW,
    joint_state_out,
    JointSample,
    MalformedMessage,
    named_values_out,
    torque_from_data,
    torque_out,
    wire_enabled,
)
from exosuit_control.ros.lockstep import Handshake, MISSED, RESEND
from exosuit_control.ros.looptiming import LoopTiming, TickCount
from exosuit_control.ros.nodes.common import (
    CountingNode,
    diagnostics,
    Matches,
    Reports,
)
from exosuit_control.ros.nodes.runner import run
from exosuit_control.ros.pairing import CommandVerifier, node_key
from exosuit_control.ros.params import ParameterError, ParameterSet
from exosuit_sim.arm import ArmParams, ArmState, JointLimit
from exosuit_sim.faults import SensorFault
from exosuit_sim.human import HumanParams
from exosuit_sim.plant import PlantModel
from exosuit_sim.plant_backend import make_backend, PlantBackendError
from exosuit_sim.reference import Reference
from exosuit_sim.sensors import (
    Sensors,
)
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

MOTOR_STOP = 'STOP latched at the motor stage (motor.stop true): zero motor torque'
METABOLIC_POWER_NAMES = ('metabolic_power',)
"""The one entry of /ground_truth/metabolic_power (position: W)."""


class ArmPlantNode(CountingNode):
    """
    Simulated arm plant: forearm (Eq. 1), simulated human and cable, at ``rate_hz``.

    Publishes (stamp = the sample's sim time; all torques are those held over the step that
    ended at the stamp, the acceleration is the one they produced). The control topics carry
    what the sensors measure (``sensors.*``, ``exosuit_sim.sensors``; ``ideal``: the truth,
    bit for bit), ``/ground_truth/*`` the truth, whatever the sensors:

    * ``/joint_states`` sensor_msgs/JointState, ``qos.STATE``: names ``elbow``, ``motor``;
      position θ, θ_m (rad, encoders); velocity θ̇ (rad/s, gyro or differentiated encoder),
      θ̇_m (rad/s); effort τ_a (elbow, N·m, cable load cell), τ_m (motor, N·m, applied).
    * ``/elbow/acceleration`` geometry_msgs/AccelStamped, ``qos.STATE``: angular.z = θ̈ (rad/s²),
      exact or a finite difference of the measured velocity; not published (no publisher) with
      ``sensors.acceleration.mode`` ``none``.
    * ``/human_torque`` geometry_msgs/WrenchStamped, ``qos.STATE``: torque.z = τ̂_h (N·m), the
      human-torque estimate (noise, bias, low-pass, delay).
    * ``/ground_truth/joint_states`` sensor_msgs/JointState, ``qos.STATE``: the layout of
      ``/joint_states`` with the true θ, θ̇, τ_a, θ_m, θ̇_m, τ_m.
    * ``/ground_truth/human_torque`` geometry_msgs/WrenchStamped, ``qos.STATE``: the true τ_h.
    * ``/human/reference`` sensor_msgs/JointState, ``qos.STATE``: ``elbow`` position θ^r (rad),
      velocity θ̇^r (rad/s) — what the simulated human is tracking.
    * ``/ground_truth/metabolic_power`` sensor_msgs/JointState, ``qos.STATE`` (``opensim_arm26``
      only): ``metabolic_power`` position = the muscles' metabolic power (W), OpenSim's
      Umberger 2010 probe.
    * ``/ground_truth/activations`` sensor_msgs/JointState, ``qos.STATE`` (``opensim_arm26``
      only): the six arm26 muscles in ``name``, their activations (0–1) in ``position``.
    * ``/clock`` rosgraph_msgs/Clock (lockstep only): sim time, one tick per sample.
    * ``/diagnostics`` diagnostic_msgs/DiagnosticArray, 1 Hz and once when the trial ends:
      steps, missed/stale/malformed commands, resends; at the end also steps per wall second
      and, in ``realtime``, the share of commands back before the next tick, loop latency and
      tick jitter (``exosuit_control.ros.looptiming``).

    Subscribes ``/motor_torque_cmd`` geometry_msgs/WrenchStamped, ``qos.COMMAND``: torque.z = τ_m
    (N·m), stamped with the sample it answers.

    Timing: in ``lockstep`` it publishes sample k and steps only when the command stamped k
    arrives (republishing sample k every ``resend_period`` meanwhile); after
    ``command_timeout`` the command counts as missed and the step runs with τ_m = 0. In
    ``realtime`` a wall timer steps at ``rate_hz`` with the command for the last sample, or zero
    (counted missed) if it has not arrived. A command is never reused for a later step.

    Stamps: in ``lockstep`` sample k is stamped k·dt (sim time); in ``realtime`` each sample is
    stamped with this node's clock at its tick, so stamps never drift from the clock however
    the timer is delayed, and a tick the timer skipped is counted (``skipped_ticks``).

    The motor side (``motor.MotorGuard``, what a motor driver enforces in firmware) applies
    every command within its own limits, trusting nobody: at most ``motor.max_torque``, a rise
    of at most ``motor.max_torque_rate`` per second from the torque actually applied (after a
    step applied as zero the next rise starts from zero), zero for a step without a command,
    and commands only from a single publisher that proved it holds the deployment key
    (``auth.key_file``; ``control.pairing``: a challenge on ``/motor_torque_cmd/challenge``
    std_msgs/String, its proof on ``/motor_torque_cmd/proof``, then that writer pinned by its
    GID until the publisher changes) and has not changed; a second publisher, a changed one or
    one that has not proved the key, whatever its node name, gets zero (``refused_commands``)
    until a single paired publisher has been seen for ``motor.source_hold``. A keyed
    transmission that restarts or is rediscovered is paired again within a round trip. The
    trial starts only once the command publisher is paired (see docs/safety.md for the limits).

    STOP at the motor stage (``motor.stop``, ``motor.StopLatch``): true holds the applied motor
    torque at zero from the next step on, whatever is commanded, until it is set false; it is
    one of STOP's two independent paths (the other: ``cable_transmission``'s ``estop``), so
    either alone holds the motor at zero. While latched the report is an ERROR, ``motor stop``
    ``true`` and ``motor stop after stamp`` the newest sample's stamp when it latched (every
    later sample has τ_m = 0); ``motor stopped`` counts the steps it held.

    The motor stage's envelope (``envelope.ElbowEnvelope``), from the driver's own reading of
    the arm (the current sample's measured θ, θ̇, θ̇_m, not anything a node sends): the elbow
    torque G·τ_m at most ``motor.max_elbow_torque``, no motor torque at or beyond
    ``motor.rom_upper``, zero while |θ̇| > ``motor.max_elbow_speed``. A trip is an ERROR on
    ``/diagnostics`` naming its first reason (``envelope``, ``envelope last``, counts
    ``envelope <reason>``, ``envelope trips``; reported when it trips or clears, at most 10
    times a second, and in every periodic report); it clears by itself at the first step
    none of its conditions holds.

    Dynamics (``plant.model``, read-only): ``rigid_1dof`` (the paper's Eq. 1, the default) or
    ``opensim_arm26`` (OpenSim's arm26, six muscles; ``exosuit_sim.plant_backend``), behind the
    one plant step the offline loop also runs (``harness.stepper.PlantStepper``). Without OpenSim
    or the arm26 model the node refuses ``opensim_arm26`` at start-up with one line saying what
    to install or where the model was looked for. A dynamics fault (the integrator failed, a
    state not finite) is an ERROR on ``/diagnostics`` at once (``dynamics_faults``,
    ``dynamics_fault``, in every report after it); the back end starts again from the last good
    state and the step after it applies zero motor torque.

    Range of motion: the elbow's joint limit (``joint_limit.*``, ``arm.JointLimit``, OpenSim's
    CoordinateLimitForce) acts beyond [``joint_limit.lower``, ``joint_limit.upper``]; inside it
    the plant is the paper's Eq. 1, bit for bit. ``initial_angle`` must be within it.

    Sensors: a sample is measured once, when it is made (a resend repeats the same
    measurement); a motor command goes through the transport delay
    (``sensors.motor_command.delay``) before the motor guard. Injected faults (``fault.*``)
    act on the measured streams. The noise levels, biases, offsets, cut-offs and resolutions
    are live; the preset, seed, velocity source, acceleration mode and delays read-only.

    Bad input: a malformed or non-finite command is counted and dropped; a command whose stamp
    is not the current sample's is counted stale and dropped.

    Payload: ``payload_mass`` is live (a ``set_parameters`` applies between two steps);
    ``payload_step_time``/``payload_step_mass`` schedule a change at an exact step.

    Parameters: see ``PARAMETERS`` (and the table in docs/parameters.md generated from it).
    """

    STOP_PARAMETERS = frozenset({'motor.stop'})

    _dt: float
    """The step in s: the period of ``rate_hz``."""

    @property
    def params(self) -> ArmPlantParameters:
        """Return the node's parameters, typed: a fresh frozen instance after each change."""
        return self.parameter_set.current

    def __init__(self, **node_options: object) -> None:
        super().__init__('arm_plant', **node_options)
        self.parameter_set = ParameterSet(self, PARAMETERS, ArmPlantParameters,
                                          on_change=self._rebuild_model,
                                          combined=self._check_combined)
        p = self.params
        self._lockstep = p.timing == 'lockstep'
        self._dt_ns = round(1e9 / p.rate_hz)
        self._dt = self._dt_ns * 1e-9
        self._steps = round(p.duration * 1e9 / self._dt_ns) if p.duration > 0 else 0
        self.motor = MotorGuard(self._motor_limits(),
                                ElbowEnvelope(self._envelope_limits(), cable_params(p)))
        self.motor.stop.set_latched(p.motor_stop, 0)  # started stopped: nothing moves the motor
        # The plant's step (back end, sensors, injected fault, motor guard): the offline
        # loop's very object (harness.stepper). A back end that cannot be built (or start) is a
        # refusal at start-up with its one line.
        try:
            self.plant = PlantStepper(
                make_backend(p.plant_model, self._make_model()),
                Sensors(sensor_params_of(p), p.sensors_seed, self._dt),
                self.motor, self._dt, SensorFault(p.fault_stream, p.fault_kind,
                                                  p.fault_start, p.fault_duration),
                ArmState(p.initial_angle, 0.0))
        except PlantBackendError as error:
            raise ParameterError(f'arm_plant: plant.model {p.plant_model}: {error}') from None
        self.sensors = self.plant.sensors

        self._pub_joint = self.create_publisher(JointState, 'joint_states', qos.STATE)
        self._pub_accel = (None if p.sensors_acceleration_mode == 'none' else
                           self.create_publisher(AccelStamped, 'elbow/acceleration', qos.STATE))
        self._pub_human = self.create_publisher(WrenchStamped, 'human_torque', qos.STATE)
        self._pub_true_joint = self.create_publisher(JointState, 'ground_truth/joint_states',
                                                     qos.STATE)
        self._pub_true_human = self.create_publisher(WrenchStamped, 'ground_truth/human_torque',
                                                     qos.STATE)
        self._pub_ref = self.create_publisher(JointState, 'human/reference', qos.STATE)
        self._pub_clock = (self.create_publisher(ClockMsg, 'clock', qos.CLOCK)
                           if self._lockstep else None)
        # Only a back end that knows the muscles' truth has these (rigid_1dof does not).
        truth = self.plant.ground_truth_available
        self._pub_true_power = (self.create_publisher(
            JointState, 'ground_truth/metabolic_power', qos.STATE) if truth else None)
        self._pub_true_act = (self.create_publisher(
            JointState, 'ground_truth/activations', qos.STATE) if truth else None)
        self._msg_true_power, self._msg_true_act = JointState(), JointState()
        self._dynamics_faults = 0
        """Dynamics faults reported so far (a new one is reported at once)."""
        self.reports = Reports(self, self._publish_diagnostics)
        self._pub_diag = self.reports.publisher
        self._matches = Matches(self.inputs)
        self._cmd_sub = self.create_input(  # bytes on the wire path: see conversions
            WrenchStamped, 'motor_torque_cmd', self._on_command, qos.COMMAND,
            raw=wire_enabled(), steady=True, event_callbacks=self._matches.events(
                'motor_torque_cmd', on_change=self._source_changed))
        self._verifier = CommandVerifier(self, self._cmd_sub, self._matches.total,
                                         'motor_torque_cmd', node_key(self, p.auth_key_file),
                                         on_paired=self._source_changed,
                                         subscribe=self.create_input)
        self.recovery_checks.append(self._verifier.unrecovered)
        self._msg_joint, self._msg_accel = JointState(), AccelStamped()
        self._msg_human, self._msg_ref, self._msg_clock = WrenchStamped(), JointState(), ClockMsg()
        self._msg_true_joint, self._msg_true_human = JointState(), WrenchStamped()

        self.started = False
        self.finished = False
        self.counts = {'missed_commands': 0, 'stale_commands': 0, 'malformed_commands': 0,
                       'resends': 0, 'refused_commands': 0, 'skipped_ticks': 0,
                       'late_ticks': 0, 'internal_errors': 0}
        self._envelope_state = ''
        """The envelope's trip as last reported ('' : clear)."""
        self._envelope_reported = -math.inf
        """Steady time (s) of the last report of an envelope change (at most 10 a second)."""
        self._stamp = self._first_stamp = 0
        """The current sample's stamp (ns), and sample 0's."""
        self._clock0 = self.get_clock().now().nanoseconds
        self._steps_by_stamp: OrderedDict[int, int] = OrderedDict()
        """Realtime: the step of each of the last stamps, for the loop timing record."""
        self._ticks: TickCount | None = None
        """Realtime: the skipped and late ticks of the stepping timer."""
        self._next_source_check = 0.0
        self.wall_start = self.wall_elapsed = 0.0
        self._pending: tuple[float | None] | None = None
        """Realtime: what answered the current sample ((None,): a refused command)."""
        self._refusal = ''
        """The kind of fault for which motor commands are refused now ('' : followed)."""
        self._handshake = Handshake(p.resend_period, p.command_timeout)
        # Realtime: tick/publish/answer times of the last ≤ 65536 samples, allocated once.
        capacity = min(self._steps + 1, 1 << 16) if self._steps else 1 << 16
        self.timing = None if self._lockstep else LoopTiming(self._dt, capacity)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._steady = steady
        if self._lockstep:
            self._watch = self.create_timer(self._handshake.watch_period(),
                                            self._lockstep_watch, clock=steady)
        self._start_timer = self.create_timer(0.01, self._try_start, clock=steady)
        # Unpaired while running: keep asking (a publisher that is not sending is paired too).
        self.create_timer(0.02, self._pairing_watch, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)

    @property
    def step(self) -> int:
        """Return the current sample's index k."""
        return self.plant.step

    # -- model ---------------------------------------------------------------------------------
    def _make_model(self) -> PlantModel:
        p = self.params
        arm = ArmParams(
            forearm_mass=p.forearm_mass, forearm_length=p.forearm_length,
            com_distance=p.com_distance, wrist_distance=p.wrist_distance,
            inertia=p.inertia, damping=p.damping, payload_mass=p.payload_mass,
            payload_inertia=p.payload_inertia)
        cable = cable_params(p)
        human = HumanParams(kp=p.human_kp, kd=p.human_kd,
                            gravity_feedforward=p.human_gravity_feedforward)
        reference = Reference(p.reference_kind, p.reference_amplitude,
                              p.reference_frequency, p.reference_rest)
        at = p.payload_step_time
        limit = JointLimit(p.joint_limit_lower, p.joint_limit_upper,
                           p.joint_limit_lower_stiffness, p.joint_limit_upper_stiffness,
                           p.joint_limit_damping, p.joint_limit_transition)
        return PlantModel(arm, cable, human, reference,
                          None if at < 0.0 else (at, p.payload_step_mass), limit)

    def _motor_limits(self) -> MotorLimits:
        p = self.params
        return MotorLimits(max_torque=p.motor_max_torque,
                           max_torque_rate=p.motor_max_torque_rate,
                           source_hold=p.motor_source_hold)

    def _envelope_limits(self) -> EnvelopeLimits:
        p = self.params
        return EnvelopeLimits(max_elbow_torque=p.motor_max_elbow_torque,
                              rom_lower=p.motor_rom_lower, rom_upper=p.motor_rom_upper,
                              max_elbow_speed=p.motor_max_elbow_speed)

    def _check_combined(self, proposed: ArmPlantParameters) -> str | None:
        return check_limits(proposed) or self._check_finish(proposed)

    def _check_finish(self, proposed: ArmPlantParameters) -> str | None:
        """Refuse a change of ``finish`` the trial's state does not allow, with the reason."""
        declared = getattr(self, 'parameter_set', None)  # None while they are declared
        current = False if declared is None else declared.current.finish
        wanted = proposed.finish
        if wanted == current:
            return None
        if not wanted:
            return 'finish: the trial has finished, and a finished trial does not restart ' \
                   '(start a new plant for a new trial)'
        if not getattr(self, 'started', False):
            return 'finish: the trial has not started, so there is nothing to finish ' \
                   '(autostart true starts it)'
        return None

    def _rebuild_model(self, changed: set[str]) -> None:
        if 'motor.stop' in changed:
            self._stop_changed()
            if changed == {'motor.stop'}:
                return
        if 'finish' in changed and self.params.finish:
            # Between two callbacks, so at a step boundary: this step is the last.
            if not self.finished:
                self.get_logger().info(f'finish requested: the trial ends at step {self.step}')
                self._finish()
            if changed == {'finish'}:
                return
        # Runs between callbacks, so between two steps: the next step uses the new model.
        self._handshake.resend_period = self.params.resend_period
        self._handshake.timeout = self.params.command_timeout
        self.plant.configure(self._make_model())
        if any(name.startswith('sensors.') for name in changed):
            self.sensors.update(sensor_params_of(self.params))

    def _stop_changed(self) -> None:
        """Latch or release the motor stage's STOP (``motor.stop``), between two steps."""
        if self.motor.stop.set_latched(self.params.motor_stop, self._stamp):
            if self.motor.stop.latched:
                self.get_logger().error(f'STOP latched at the motor stage (motor.stop true) '
                                        f'after the sample stamped {self._stamp}: zero motor '
                                        'torque until motor.stop is set false')
            else:
                self.get_logger().warning('STOP released at the motor stage (motor.stop false)')
            self._publish_diagnostics()

    # -- start-up -------------------------------------------------------------------------------
    def _connected(self) -> bool:
        """
        Return whether the graph is connected enough to start the trial.

        It is when every subscriber the graph knows of has matched, and at least
        ``min_subscribers`` on ``/joint_states`` and ``/ground_truth/joint_states`` together (the
        loop reads the one, observers the other); and the motor command publisher has matched and
        is the one the motor side follows (else the first commands would be refused while discovery
        catches up, and a lockstep trial would depend on how fast it did).
        """
        if (self._pub_joint.get_subscription_count()
                + self._pub_true_joint.get_subscription_count()
                < self.params.min_subscribers):
            return False
        for pub in (self._pub_joint, self._pub_accel, self._pub_human, self._pub_true_joint,
                    self._pub_true_human, self._pub_ref, self._pub_true_power,
                    self._pub_true_act):
            if pub is not None and (pub.get_subscription_count()
                                    < self.count_subscribers(pub.topic_name)):
                return False
        if self._verifier.effective(self._cmd_sub.get_publisher_count()) != 1:
            self._check_command_source()  # ask: a ghost is told apart by its silence
            return False
        return self._check_command_source()

    def _try_start(self) -> None:
        if self.started or not self.params.autostart or not self._connected():
            return
        self._start_timer.cancel()
        self.started = True
        self.wall_start = time.perf_counter()
        if self._lockstep:  # zero applied until t = 0, where step 0 applies the first command
            self.motor.reset(-self._dt)
        else:
            # Zero applied as of the first sample's stamp, the same reading of the clock: the
            # first rise is then limited against the time since that sample, however late the
            # first tick comes (with one step before it, a late first tick could rise by
            # max_torque_rate·dt more than the stamps allow).
            stamp = self.get_clock().now().nanoseconds
            self._stamp = self._first_stamp = self._clock_stamp(stamp)
            self.motor.reset((stamp - self._clock0) * 1e-9)
            self._ticks = TickCount(self._dt, self.wall_start)
            self.create_timer(self._dt, self._realtime_tick, clock=self._steady)
        self.get_logger().info(
            f'started: {self.params.timing} at {self.params.rate_hz:g} Hz, '
            f'{self._steps or "unlimited"} steps, payload {self.params.payload_mass:g} kg')
        self._publish_sample()

    # -- stepping -------------------------------------------------------------------------------
    def _stamp_ns(self) -> int:
        return self._stamp

    def _clock_stamp(self, stamp: int | None = None) -> int:
        """
        Return the stamp of a sample taken now, in real time, remembered by step.

        The stamp is this node's clock, or ``stamp`` read from it.
        """
        if stamp is None:
            stamp = self.get_clock().now().nanoseconds
        self._steps_by_stamp[stamp] = self.step
        if len(self._steps_by_stamp) > 64:
            self._steps_by_stamp.popitem(last=False)
        return stamp

    def _motor_now(self) -> float:
        """
        Return the motor guard's time.

        Sim seconds in lockstep; in real time seconds of this node's clock since it started (small
        numbers: exact differences).
        """
        if self._lockstep:
            return self.step * self._dt
        return (self.get_clock().now().nanoseconds - self._clock0) * 1e-9

    def _check_command_source(self) -> bool:
        """Whether the (single) motor command publisher is paired; challenge it if not."""
        return self._verifier.check()

    def _source_changed(self) -> None:
        self._check_command_source()

    def _pairing_watch(self) -> None:
        if self.started and not self.finished and self._verifier.watching():
            self._check_command_source()

    def _publish_sample(self, resend: bool = False) -> None:
        plant = self.plant
        s, m, stamp = plant.sample, plant.measured, self._stamp_ns()
        if self._pub_clock is not None:
            self._pub_clock.publish(clock_out(self._msg_clock, stamp))
        # An injected sensor fault (fault.*): that stream's value is NaN, or it is not sent.
        faulty = plant.faulty_stream()
        drop, nan = plant.fault.kind == 'drop', math.nan
        human = joint = None
        if not (faulty == 'human' and drop):
            human = torque_out(self._msg_human, stamp,
                               nan if faulty == 'human' else m.human_torque)
            self._pub_human.publish(human)
        if self._pub_accel is not None and not (faulty == 'acceleration' and drop):
            self._pub_accel.publish(acceleration_out(
                self._msg_accel, stamp,
                nan if faulty == 'acceleration' or m.acceleration is None else m.acceleration))
        if not (faulty == 'joint' and drop):
            joint = joint_state_out(self._msg_joint, JointSample(
                stamp, nan if faulty == 'joint' else m.angle, m.velocity, m.assist_torque,
                m.motor_angle, m.motor_velocity, m.motor_torque))
            self._pub_joint.publish(joint)
        # After the loop's inputs: only observers read the truth and the reference. With ideal
        # sensors and no fault the truth is the measured message itself: not made twice.
        exact = self.sensors.exact
        if not exact or human is None or faulty == 'human':
            human = torque_out(self._msg_true_human, stamp, s.human_torque)
        self._pub_true_human.publish(human)
        if not exact or joint is None or faulty == 'joint':
            joint = joint_state_out(self._msg_true_joint, JointSample(
                stamp, s.angle, s.velocity, s.assist_torque, s.motor_angle, s.motor_velocity,
                s.motor_torque))
        self._pub_true_joint.publish(joint)
        self._pub_ref.publish(named_values_out(self._msg_ref, stamp, (ELBOW,),
                                               (s.reference.angle,), (s.reference.velocity,)))
        truth = plant.ground_truth()
        if truth is not None and self._pub_true_power is not None:
            self._pub_true_power.publish(named_values_out(
                self._msg_true_power, stamp, METABOLIC_POWER_NAMES, (truth.metabolic_power,)))
        if truth is not None and self._pub_true_act is not None:
            self._pub_true_act.publish(named_values_out(
                self._msg_true_act, stamp, truth.muscle_names, truth.activations))
        now = time.perf_counter()
        if resend:
            self._handshake.resent(now)
        else:
            self._handshake.sent(now)
            if self.timing is not None:
                self.timing.published(self.step, now)

    def _advance(self, command: float | None) -> None:
        """Apply ``command`` (None: none came) through the motor guard for one step."""
        # Real time: one reading of the clock per tick, for the new sample's stamp and the
        # motor's time alike (its rate limit is then exact against the stamps).
        stamp = 0 if self._lockstep else self.get_clock().now().nanoseconds
        now = self.step * self._dt if self._lockstep else (stamp - self._clock0) * 1e-9
        # The command travels to the driver (sensors.motor_command.delay) before its guard,
        # which reads the arm with its own sensors: the current sample's measurement; the back
        # end steps (harness.stepper: the offline loop's step).
        motor_torque = self.plant.apply(command, now)
        self._note_envelope()
        self.plant.hold(motor_torque)
        self._stamp = self.step * self._dt_ns if self._lockstep else self._clock_stamp(stamp)
        self._note_dynamics()
        self._pending = None
        self._publish_sample()
        if self._steps and self.step >= self._steps:
            self._finish()

    def _finish(self) -> None:
        self.finished = True
        self.wall_elapsed = time.perf_counter() - self.wall_start
        self.get_logger().info(
            f'trial finished: {self.step} steps in {self.wall_elapsed:.2f} s wall '
            f'({self.step / max(self.wall_elapsed, 1e-9):.0f} steps/s), counts {self.counts}')
        self._publish_diagnostics()

    def _on_command(self, msg: WrenchStamped | bytes) -> None:
        try:
            stamp, torque = torque_from_data(msg)
        except MalformedMessage:
            self.counts['malformed_commands'] += 1
            return
        if self.timing is not None and self.started and stamp in self._steps_by_stamp:
            self.timing.answered(self._steps_by_stamp[stamp], time.perf_counter())
        if not self.started or self.finished or stamp != self._stamp_ns():
            self.counts['stale_commands'] += 1
            return
        publishers, matches = self._verifier.matches()
        trusted = self._verifier.trusted(publishers, matches)  # per message: two comparisons
        if not trusted and time.monotonic() >= self._next_source_check:
            # The graph may name a new publisher a moment after it matched: look again.
            self._next_source_check = time.monotonic() + 0.01
            trusted = self._check_command_source()
        # A killed keyed transmission's ghost writer does not count (ros.pairing).
        refused = self.motor.source(self._verifier.effective(publishers), matches, trusted,
                                    self._motor_now(), self._verifier.who)
        self._note_refusal(refused)
        # A refused command still answers the step: it runs with zero, at once.
        command = None if refused is not None else torque
        if self._lockstep:
            self._advance(command)
        else:
            self._pending = (command,)

    def _note_refusal(self, fault: Fault | None) -> None:
        """Count a refused command; log (and report) when refusing starts, changes or ends."""
        kind = fault.kind if fault is not None else ''
        if fault is not None:
            self.counts['refused_commands'] += 1
        if kind != self._refusal:
            self._refusal = kind
            if fault is not None:
                self.get_logger().error(f'motor commands applied as zero: {fault.message}')
            else:
                self.get_logger().info('motor commands followed again')
            self._publish_diagnostics()

    def _note_envelope(self) -> None:
        """Report (and log) a trip of the envelope or its clearing, at most 10 times a second."""
        envelope = self.motor.envelope
        assert envelope is not None
        state = '' if envelope.trip is None else envelope.trip.kind
        if state == self._envelope_state:
            return
        now = time.monotonic()
        if now - self._envelope_reported < 0.1:
            return  # reported when the next step finds it still changed, 0.1 s on
        self._envelope_state, self._envelope_reported = state, now
        if envelope.trip is not None:
            self.get_logger().error(f'envelope: {envelope.trip.message}')
        else:
            self.get_logger().info('envelope clear: motor torque as commanded again')
        self._publish_diagnostics()

    def _note_dynamics(self) -> None:
        """Report (and log) a dynamics fault of the back end as it happens: an ERROR."""
        faults = self.plant.dynamics_faults
        if faults == self._dynamics_faults:
            return
        self._dynamics_faults = faults
        self.get_logger().error(f'{self.plant.dynamics_fault}; the back end started again '
                                'from the last good state, motor torque zero for a step')
        self._publish_diagnostics()

    def on_internal_error(self, fault: Fault) -> None:
        # The step whose command failed runs with zero when its command times out (lockstep)
        # or at the next tick (realtime): nothing to undo. Say so.
        self.counts['internal_errors'] += 1
        self._publish_diagnostics(fault.message)

    def _lockstep_watch(self) -> None:
        if not self.started or self.finished:
            return
        due = self._handshake.due(time.perf_counter())
        if due == MISSED:
            self.counts['missed_commands'] += 1
            self._advance(None)
        elif due == RESEND:
            self.counts['resends'] += 1
            self._publish_sample(resend=True)

    def _realtime_tick(self) -> None:
        if self.finished:
            return
        now = time.perf_counter()
        if self.timing is not None:
            self.timing.tick(self.step + 1, now)
        if self._ticks is not None:
            self._ticks.tick(now)
            self.counts['skipped_ticks'] = self._ticks.skipped
            self.counts['late_ticks'] = self._ticks.late
        if self._pending is None:
            self.counts['missed_commands'] += 1
        self._advance(None if self._pending is None else self._pending[0])

    def _publish_diagnostics(self, error: str = '') -> None:
        values: dict[str, object] = {'step': self.step, 'steps': self._steps,
                                     'finished': str(self.finished).lower(), **self.counts,
                                     **{f'motor {k}': v for k, v in self.motor.counts.items()}}
        if self.finished:
            values['first_stamp'], values['last_stamp'] = self._first_stamp, self._stamp
            values['lockstep_steps_per_s'] = f'{self.step / max(self.wall_elapsed, 1e-9):.1f}'
            if self.timing is not None:
                values.update((k, f'{v:.6g}') for k, v in self.timing.summary().items())
        state = 'finished' if self.finished else ('running' if self.started else 'waiting')
        level = (DiagnosticStatus.OK if self.counts['missed_commands'] == 0
                 else DiagnosticStatus.WARN)
        if self.motor.fault is not None:
            state, level = (f'{state}; motor commands applied as zero: '
                            f'{self.motor.fault.message}'), DiagnosticStatus.ERROR
        envelope = self.motor.envelope
        if envelope is not None:
            values.update(envelope_values(envelope))
            if envelope.trip is not None:
                state = f'{state}; envelope: {envelope.trip.message}'
                level = DiagnosticStatus.ERROR
        stop = self.motor.stop
        values['motor stop'] = str(stop.latched).lower()
        if stop.latched:
            values['motor stop after stamp'] = stop.after
            state, level = f'{state}; {MOTOR_STOP}', DiagnosticStatus.ERROR
        if self.plant.dynamics_faults:  # said only once it happened: a trial's report as was
            values['dynamics_faults'] = self.plant.dynamics_faults
            values['dynamics_fault'] = self.plant.dynamics_fault
            state, level = f'{state}; {self.plant.dynamics_fault}', DiagnosticStatus.ERROR
        if error:
            state, level = f'{state}; {error}', DiagnosticStatus.ERROR
        self._pub_diag.publish(diagnostics(self, state, values, level))


def envelope_values(envelope: ElbowEnvelope) -> dict[str, object]:
    """Return the envelope's diagnostic values: its trip, counts by reason, the last trip."""
    values: dict[str, object] = {
        'envelope': 'clear' if envelope.trip is None else envelope.trip.kind,
        'envelope trips': envelope.trips,
        **{f'envelope {reason}': envelope.counts[reason] for reason in REASONS},
        'envelope last': '' if envelope.last is None else envelope.last.message,
    }
    values.update((f'envelope then {reason}', n) for reason, n in envelope.then.items() if n)
    return values


def main(args: list[str] | None = None) -> int:
    return run(ArmPlantNode, args, PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())
