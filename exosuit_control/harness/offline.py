# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The whole closed loop in one Python function, no ROS: the reference the node graph must match.

Each step does exactly what the nodes do in lockstep, with the same pure pieces they run: the
plant's sample k goes to the controller's supervisor (gates, estimate, request τ_a) and the
cable's (gates, τ_m = G⁻¹·τ_a, limits), and the plant steps with what the motor guard applies
of that τ_m (its limits and the elbow's envelope, from the sample's measurement). The plant's
side is ``harness.stepper.PlantStepper``, the very object ``arm_plant`` drives, so the graph
test, which compares the nodes' trial with this sample by sample, tests the transport.

The sensors are the plant's (``exosuit_sim.sensors``): the controller and the cable get the
measurements of each sample, the motor the command through the same transport delay; the record
keeps both the truth (``samples``) and what was measured (``measurements``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from exosuit_control.control.controllers import (
    acceleration_joined,
    AssistController,
    delay_steps,
)
from exosuit_control.control.drive import CableDrive, DriveLimits
from exosuit_control.control.envelope import ElbowEnvelope, envelope_for, EnvelopeLimits
from exosuit_control.control.estimators import EstimatorParams, Vector3
from exosuit_control.control.motor import MotorGuard, MotorLimits
from exosuit_control.control.supervision import (
    CableSupervisor,
    ControllerSupervisor,
    LoopTiming,
    WatchdogSettings,
)
from exosuit_control.harness.stepper import GroundTruth, PlantStepper
from exosuit_sim.arm import ArmParams, JointLimit
from exosuit_sim.cable import CableParams
from exosuit_sim.faults import SensorFault
from exosuit_sim.human import HumanParams
from exosuit_sim.plant import PlantModel, PlantSample
from exosuit_sim.plant_backend import make_backend, PlantBackend
from exosuit_sim.reference import Reference
from exosuit_sim.sensors import Measurement, SENSOR_PRESETS, SensorParams, Sensors


@dataclass(frozen=True)
class JointValues:
    """/joint_states as the nodes read it (``conversions.JointSample``'s fields)."""

    stamp_ns: int
    angle: float
    velocity: float
    assist_torque: float
    motor_angle: float
    motor_velocity: float
    motor_torque: float


@dataclass(frozen=True)
class LoopConfig:
    controller: str = 'agc'
    arm: ArmParams = ArmParams()
    cable: CableParams = CableParams()
    human: HumanParams = HumanParams()
    reference: Reference = Reference()
    estimator: str = 'least_squares'
    estimator_params: EstimatorParams = EstimatorParams()
    max_assist_torque: float = 80.0
    drive: DriveLimits = DriveLimits()
    motor: MotorLimits = MotorLimits()
    envelope: EnvelopeLimits | None = None
    """The motor stage's envelope (the plant's ``motor.*`` envelope parameters); None: the
    plant's default on ``plant_model`` (``envelope.envelope_for``)."""
    joint_limit: JointLimit = JointLimit()
    """The plant's elbow range of motion (its ``joint_limit.*`` parameters)."""
    duration: float = 4.0
    rate_hz: float = 1000.0
    payload_step: tuple[float, float] | None = None
    """(time s, new payload kg): the payload changes at that time; GC is told, AGC is not."""
    sensor_fault: SensorFault = SensorFault()
    """A sensor fault, as the plant's ``fault.*`` parameters inject it."""
    acceleration_input: str = 'topic'
    """``topic``: the controller joins /elbow/acceleration; ``none``: it does not (the
    plant's θ̈ goes unread; only the ``filtered`` estimator learns without it)."""
    estimator_delay: float = 0.0
    """The controller's ``estimator.delay`` (s): τ_h paired with Z, τ_a this much earlier."""
    sensors: SensorParams = SENSOR_PRESETS['ideal']
    """The sensor models, as the plant's ``sensors.*`` parameters give them."""
    seed: int = 0
    """The sensor noise's seed (the plant's ``sensors.seed``)."""
    plant_model: str = 'rigid_1dof'
    """The dynamics back end (``exosuit_sim.plant_backend.PLANT_MODELS``; the plant's
    ``plant.model``)."""


@dataclass
class LoopRecord:
    """Per-sample history; index k is sample k (k = 0 … steps)."""

    samples: list[PlantSample] = field(default_factory=list)
    """The truth."""
    measurements: list[Measurement] = field(default_factory=list)
    """What the sensors reported of each sample (the control topics)."""
    estimates: list[Vector3] = field(default_factory=list)
    prediction_errors: list[float] = field(default_factory=list)
    assist_requests: list[float] = field(default_factory=list)
    motor_commands: list[float] = field(default_factory=list)
    """The first motor command stamped with each sample (0.0 where none came)."""
    answered: list[bool] = field(default_factory=list)
    """Whether a motor command came for the sample (else the motor side timed out: zero)."""
    envelope: dict[str, int] = field(default_factory=dict)
    """Steps the motor stage's envelope lowered, by reason, and its trips (``trips``)."""
    ground_truth: list[GroundTruth] = field(default_factory=list)
    """The back end's muscle truth of each sample (empty: it has none, as ``rigid_1dof``)."""
    dynamics_faults: int = 0
    """Steps whose dynamics failed (``PlantStepper``); ``dynamics_fault`` says the last."""
    dynamics_fault: str = ''


def run_loop(config: LoopConfig,
             observe: Callable[[int, AssistController], None] | None = None,
             backend: PlantBackend | None = None) -> LoopRecord:
    """
    Run the loop, calling ``observe(k, controller)`` (if given) at every sample.

    ``observe`` runs after the controller has taken sample k (to read the estimator's inner
    state: its covariance, its unprojected Θ̂). ``backend``: the plant's dynamics (default:
    ``config.plant_model``'s for the config's plant), e.g. a faulty one in a test.
    """
    timing = LoopTiming(lockstep=True, rate_hz=config.rate_hz)
    dt_ns, dt = timing.step_ns, timing.dt
    steps = round(config.duration * 1e9 / dt_ns)
    if backend is None:
        backend = make_backend(config.plant_model, PlantModel(
            config.arm, config.cable, config.human, config.reference, config.payload_step,
            config.joint_limit))
    acceleration = acceleration_joined(config.acceleration_input, config.estimator)
    controller = ControllerSupervisor(
        AssistController(config.controller, config.arm, config.estimator,
                         config.estimator_params, config.max_assist_torque,
                         delay_steps(config.estimator_delay, config.rate_hz)),
        timing, WatchdogSettings(), acceleration)
    controller.payload_step = config.payload_step
    cable = CableSupervisor(CableDrive(config.cable, config.drive), timing, WatchdogSettings())
    envelope = ElbowEnvelope(config.envelope or envelope_for(config.plant_model), config.cable)
    motor = MotorGuard(config.motor, envelope)
    motor.reset(-dt)
    plant = PlantStepper(backend, Sensors(config.sensors, config.seed, dt), motor, dt,
                         config.sensor_fault)
    record = LoopRecord()

    for k in range(steps + 1):
        stamp = k * dt_ns
        sample, m, faulty = plant.sample, plant.measured, plant.faulty_stream()
        kind = plant.fault.kind
        joint = JointValues(stamp, m.angle, m.velocity, m.assist_torque, m.motor_angle,
                            m.motor_velocity, m.motor_torque)
        # What the sensors publish, in the plant's order (a faulty stream: NaN, which the
        # nodes' parsers refuse as malformed, or nothing; no acceleration when it is not
        # measured), and what the controller answers.
        requests = []
        for stream, name, value in (('human', 'human', m.human_torque),
                                    ('accel', 'acceleration', m.acceleration),
                                    ('joint', 'joint', joint)):
            if stream not in controller.topics:
                continue  # not subscribed: whatever the plant publishes there goes unread
            if value is None:
                continue  # not measured: the plant publishes nothing there
            if faulty == name:
                if kind == 'not_finite':
                    requests.append(controller.malformed(stream, f'{name} is not finite',
                                                         stamp, 0.0))
            else:
                requests.append(controller.offer(stream, stamp, value, 0.0))
        # The cable: the joint state, then the controller's answers (the other order gives
        # the same first command: CableSupervisor.on_joint).
        commands = []
        if faulty == 'joint':
            if kind == 'not_finite':
                commands.append(cable.malformed('joint', 'elbow position is not finite',
                                                stamp, 0.0))
        else:
            commands.append(cable.on_joint(stamp, joint, 0.0))
        for request in requests:
            if request is not None:
                commands.append(cable.on_assist(request.stamp, request.torque, 0.0))
        # The motor side follows the first command stamped with the sample, if any came.
        tau_m = next((c.torque for c in commands if c is not None and c.stamp == stamp), None)
        out = controller.last_output
        answered = [r for r in requests if r is not None and r.stamp == stamp]
        record.samples.append(sample)
        record.measurements.append(m)
        prior = config.estimator_params.initial
        record.estimates.append(out.estimate if out is not None else prior)
        record.prediction_errors.append(out.prediction_error if out is not None else 0.0)
        record.assist_requests.append(answered[0].torque if answered else 0.0)
        record.motor_commands.append(tau_m if tau_m is not None else 0.0)
        record.answered.append(tau_m is not None)
        truth = plant.ground_truth()
        if truth is not None:
            record.ground_truth.append(truth)
        if observe is not None:
            observe(k, controller.controller)
        if k < steps:
            plant.advance(tau_m, k * dt)  # the motor guard's time: sim seconds
    record.envelope = {**envelope.counts, 'trips': envelope.trips}
    record.dynamics_faults, record.dynamics_fault = plant.dynamics_faults, plant.dynamics_fault
    return record
