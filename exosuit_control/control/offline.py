"""The whole closed loop in one Python function, no ROS: the reference the node graph must match.

Each step does exactly what the nodes do in lockstep, with the same pure pieces they run: the
plant's sample k goes to the controller's supervisor (gates, estimate, request τ_a) and the
cable's (gates, τ_m = G⁻¹·τ_a, limits), and the plant steps with what the motor guard applies
of that τ_m. The graph test compares the nodes' trial with this, sample by sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from exosuit_control.control.controllers import AssistController
from exosuit_control.control.drive import CableDrive, DriveLimits
from exosuit_control.control.estimators import EstimatorParams, Vector3
from exosuit_control.control.motor import MotorGuard, MotorLimits
from exosuit_control.control.supervision import (
    CableSupervisor,
    ControllerSupervisor,
    LoopTiming,
    WatchdogSettings,
)
from exosuit_sim.arm import ArmParams
from exosuit_sim.cable import CableParams
from exosuit_sim.human import HumanParams
from exosuit_sim.plant import PlantModel, PlantSample
from exosuit_sim.reference import Reference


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
    duration: float = 4.0
    rate_hz: float = 1000.0
    payload_step: tuple[float, float] | None = None
    """(time s, new payload kg): the payload changes at that time; GC is told, AGC is not."""


@dataclass
class LoopRecord:
    """Per-sample history; index k is sample k (k = 0 … steps)."""

    samples: list[PlantSample] = field(default_factory=list)
    estimates: list[Vector3] = field(default_factory=list)
    prediction_errors: list[float] = field(default_factory=list)
    assist_requests: list[float] = field(default_factory=list)
    motor_commands: list[float] = field(default_factory=list)


def run_loop(config: LoopConfig) -> LoopRecord:
    timing = LoopTiming(lockstep=True, rate_hz=config.rate_hz)
    dt_ns, dt = timing.step_ns, timing.dt
    steps = round(config.duration * 1e9 / dt_ns)
    plant = PlantModel(config.arm, config.cable, config.human, config.reference)
    controller = ControllerSupervisor(
        AssistController(config.controller, config.arm, config.estimator,
                         config.estimator_params, config.max_assist_torque),
        timing, WatchdogSettings())
    controller.payload_step = config.payload_step
    cable = CableSupervisor(CableDrive(config.cable, config.drive), timing, WatchdogSettings())
    motor = MotorGuard(config.motor)
    motor.reset(-dt)
    record = LoopRecord()

    def step_index(time: float) -> int:
        return round(time * 1e9 / dt_ns)

    sample = plant.initial()
    for k in range(steps + 1):
        stamp = k * dt_ns
        joint = JointValues(stamp, sample.angle, sample.velocity, sample.assist_torque,
                            sample.motor_angle, sample.motor_velocity, sample.motor_torque)
        # In the order the plant publishes them; the controller answers once all three came.
        controller.offer('human', stamp, sample.human_torque, 0.0)
        controller.offer('accel', stamp, sample.acceleration, 0.0)
        request = controller.offer('joint', stamp, joint, 0.0)
        cable.on_joint(stamp, joint, 0.0)
        assert request is not None and controller.last_output is not None
        command = cable.on_assist(request.stamp, request.torque, 0.0)
        tau_m = command.torque if command is not None else None
        out = controller.last_output
        record.samples.append(sample)
        record.estimates.append(out.estimate)
        record.prediction_errors.append(out.prediction_error)
        record.assist_requests.append(request.torque)
        record.motor_commands.append(tau_m if tau_m is not None else 0.0)
        if k < steps:
            applied = motor.apply(tau_m, k * dt)
            sample = plant.step(sample, applied, dt, time=(k + 1) * dt)
            if config.payload_step is not None and k + 1 == step_index(config.payload_step[0]):
                plant = replace(plant, arm=replace(config.arm,
                                                   payload_mass=config.payload_step[1]))
    return record
