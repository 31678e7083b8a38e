# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""arm_plant's parameters: the arm, human, cable, sensors, faults and motor stage it simulates."""

from __future__ import annotations

from exosuit_control.control.envelope import EnvelopeLimits
from exosuit_control.control.motor import MotorLimits
from exosuit_control.params.common import (
    ANSWER_TIMEOUT_RANGE,
    CABLE_PARAMETERS,
    COM_DISTANCE_RANGE,
    FOREARM_LENGTH_RANGE,
    FOREARM_MASS_RANGE,
    KEY_PARAMETER,
    PAYLOAD_RANGE,
    PAYLOAD_STEP_TIME_RANGE,
    RATE_RANGE,
    RESEND_PERIOD_RANGE,
    SUBSCRIBERS_RANGE,
    WRIST_DISTANCE_RANGE,
)
from exosuit_control.params.table import field_name, Param, TIMINGS
from exosuit_control.params.typed import ArmPlantParameters
from exosuit_sim.arm import ArmParams, JointLimit
from exosuit_sim.faults import FAULT_KINDS, FAULT_STREAMS, SensorFault
from exosuit_sim.human import HumanParams
from exosuit_sim.plant_backend import PLANT_MODELS
from exosuit_sim.reference import Reference, REFERENCE_KINDS
from exosuit_sim.sensors import (
    ACCELERATION_MODES,
    SENSOR_PRESET_NAMES,
    SENSOR_PRESETS,
    SensorParams,
    VELOCITY_SOURCES,
)

IDEAL = SENSOR_PRESETS['ideal']
SENSOR_FIELDS: dict[str, str] = {}
"""Parameter name → ``SensorParams`` field, of every sensor model's parameter."""


def _sensor(name: str, field: str, description: str, unit: str = '', low: float | None = None,
            high: float | None = None, choices: tuple[str, ...] = (),
            live: bool = True) -> Param:
    """Declare a sensor model's parameter: its default is the value of ``sensors.preset``."""
    SENSOR_FIELDS[f'sensors.{name}'] = field
    return Param(f'sensors.{name}', getattr(IDEAL, field),
                 f"{description} (default: the value of the preset; the table shows ideal's)",
                 unit, low, high, choices, live,
                 default_from=lambda values: getattr(SENSOR_PRESETS[str(values['sensors.preset'])],
                                                     field))


SENSOR_PARAMETERS = (
    Param('sensors.preset', 'ideal', 'Sensor models the control topics are measured with '
          '(docs/sensors.md): ideal (the truth, exactly), realistic or harsh; the sensors.* '
          'parameters below default to its values', choices=SENSOR_PRESET_NAMES),
    Param('sensors.seed', 0, 'Seed of the sensor noise (same seed, same measurements)', '', 0,
          2**31 - 1),
    _sensor('elbow_encoder.bits', 'elbow_encoder_bits', 'Elbow encoder resolution per turn; '
            '0: exact', 'bit', 0, 32),
    _sensor('motor_encoder.bits', 'motor_encoder_bits', 'Motor encoder resolution per turn; '
            '0: exact', 'bit', 0, 32),
    _sensor('velocity.source', 'velocity_source', 'Elbow velocity from the rate gyro or the '
            'differentiated elbow encoder', choices=VELOCITY_SOURCES, live=False),
    _sensor('velocity.cutoff', 'velocity_cutoff', 'Low-pass cutoff of the differentiated '
            'encoder (velocity.source encoder); 0: none', 'Hz', 0.0, 5000.0),
    _sensor('gyro.noise', 'gyro_noise', 'Gyro white noise σ per sample', 'rad/s', 0.0, 10.0),
    _sensor('gyro.bias', 'gyro_bias', 'Gyro constant bias', 'rad/s', -10.0, 10.0),
    _sensor('gyro.bias_walk', 'gyro_bias_walk', 'Gyro bias random walk', 'rad/s/√s', 0.0, 1.0),
    _sensor('acceleration.mode', 'acceleration', 'Elbow acceleration on /elbow/acceleration: '
            'exact (ideal only), finite_difference of the measured velocity (low-passed), or '
            'none (not published)', choices=ACCELERATION_MODES, live=False),
    _sensor('acceleration.cutoff', 'acceleration_cutoff', 'Low-pass cutoff of the finite '
            'difference; 0: none', 'Hz', 0.0, 5000.0),
    _sensor('human_torque.gain_noise', 'human_torque_gain_noise', 'Multiplicative white noise '
            'of the human-torque estimate (1σ fraction)', '', 0.0, 2.0),
    _sensor('human_torque.noise', 'human_torque_noise', 'Additive white noise σ of the '
            'human-torque estimate', 'N·m', 0.0, 50.0),
    _sensor('human_torque.bias', 'human_torque_bias', 'Bias of the human-torque estimate',
            'N·m', -50.0, 50.0),
    _sensor('human_torque.cutoff', 'human_torque_cutoff', 'Low-pass cutoff of the human-torque '
            'estimate; 0: none', 'Hz', 0.0, 5000.0),
    _sensor('human_torque.delay', 'human_torque_delay', 'Delay of the human-torque estimate '
            '(whole samples)', 's', 0.0, 1.0, live=False),
    _sensor('load_cell.noise', 'load_cell_noise', 'Cable load cell white noise σ on τ_a '
            '(/joint_states elbow effort)', 'N·m', 0.0, 50.0),
    _sensor('load_cell.offset', 'load_cell_offset', 'Cable load cell offset on τ_a', 'N·m',
            -50.0, 50.0),
    _sensor('motor_command.delay', 'command_delay', 'Motor command transport delay: the '
            'command for sample k is applied this much later (whole steps; zero before the '
            'first)', 's', 0.0, 0.1, live=False),
)
"""The sensor layer's parameters (``exosuit_sim.sensors``); each model's defaults to the
preset's value."""


def sensor_params_of(params: ArmPlantParameters) -> SensorParams:
    """Return the sensor models the parameters describe."""
    return SensorParams(**{field: getattr(params, field_name(name))
                           for name, field in SENSOR_FIELDS.items()})


JOINT_LIMIT_PARAMETERS = (
    Param('joint_limit.lower', JointLimit.lower, "θ_l, the elbow's extension limit: beyond "
          "it a stiff, damped torque pushes back (OpenSim's CoordinateLimitForce; "
          'docs/modelling.md); read-only, as every joint_limit.* (no request can remove '
          "the elbow's range of motion)", 'rad', -1.0, 1.0),
    Param('joint_limit.upper', JointLimit.upper, "θ_u, the elbow's flexion limit",
          'rad', 0.5, 3.1),
    Param('joint_limit.lower_stiffness', JointLimit.lower_stiffness, 'K_l, stiffness '
          'beyond the extension limit, once past the transition', 'N·m/rad', 100.0, 1e5),
    Param('joint_limit.upper_stiffness', JointLimit.upper_stiffness, 'K_u, stiffness '
          'beyond the flexion limit, once past the transition', 'N·m/rad', 100.0, 1e5),
    Param('joint_limit.damping', JointLimit.damping, 'd, damping beyond either limit, once '
          'past the transition', 'N·m·s/rad', 0.0, 1000.0),
    Param('joint_limit.transition', JointLimit.transition, 'w, the angle beyond a limit '
          'over which its stiffness and damping ramp in', 'rad', 1e-3, 0.5),
)
"""The elbow's range of motion in the plant (``arm.JointLimit``), read-only."""

ENVELOPE_PARAMETERS = (
    Param('motor.max_elbow_torque', EnvelopeLimits.max_elbow_torque, "The motor stage's "
          "elbow-torque cap: the elbow torque G·τ_m (the cable's gain at the measured "
          'angle and motor speed) is at most this, whatever the motor is sent; default '
          '1.1 × the gravity moment of the default forearm with the largest payload '
          '(docs/safety.md); read-only, as every envelope parameter', 'N·m', 0.0, 200.0),
    Param('motor.rom_lower', EnvelopeLimits.rom_lower, "The envelope's extension end: "
          'below it flexion torque is allowed (it pulls the elbow back) but capped with the '
          'gain at this angle', 'rad', -0.5, 1.0),
    Param('motor.rom_upper', EnvelopeLimits.rom_upper, "The envelope's flexion end: no "
          'motor torque at or beyond it (at most joint_limit.upper)', 'rad', 0.5, 3.1),
    Param('motor.max_elbow_speed', EnvelopeLimits.max_elbow_speed, 'Zero motor torque '
          'while the measured elbow speed |θ̇| is above this', 'rad/s', 0.0, 50.0),
)
"""The motor stage's envelope (``envelope.EnvelopeLimits``), read-only."""


PARAMETERS = (
    Param('plant.model', PLANT_MODELS[0], 'The dynamics back end (docs/modelling.md): '
          "rigid_1dof, the paper's Eq. 1 with a computed-torque human; opensim_arm26, "
          "OpenSim's arm26 with six muscles (needs OpenSim 4.6 and the arm26 model); "
          'read-only', choices=PLANT_MODELS),
    Param('timing', 'lockstep', 'lockstep: advance when the motor command for the current step '
          'arrives; realtime: advance on a wall timer and apply the latest command',
          choices=TIMINGS),
    Param('rate_hz', 1000.0, 'Simulation and sample rate', 'Hz', *RATE_RANGE),
    Param('duration', 0.0, 'Trial length; 0 runs until stopped', 's', 0.0, 86400.0),
    Param('autostart', True, 'Start stepping as soon as the graph is connected (its readers '
          'matched, and one motor command publisher, paired by the deployment key); set it true '
          'at runtime to start a node launched with autostart false', live=True),
    Param('finish', False, 'Set true on a running plant to end the trial at the current step, '
          'as reaching duration does (no more samples); refused before the trial has started, '
          'and false is refused once it has finished (a finished trial does not restart)',
          live=True),
    Param('min_subscribers', 1, 'Wait for at least this many matched subscribers of '
          '/joint_states and /ground_truth/joint_states together before the first step',
          '', *SUBSCRIBERS_RANGE),
    Param('command_timeout', 1.0, "Lockstep: wall time to wait for a step's motor command "
          'before counting it missed and stepping with zero torque',
          's', *ANSWER_TIMEOUT_RANGE, live=True),
    Param('resend_period', 0.05, 'Lockstep: republish the current sample if its command has not '
          'come back within this wall time (covers discovery at start-up)',
          's', *RESEND_PERIOD_RANGE,
          live=True),
    Param('initial_angle', 0.0, 'Elbow angle at t = 0', 'rad', -1.0, 2.4),
    Param('payload_mass', 0.0, 'Payload M held in the hand', 'kg', *PAYLOAD_RANGE,
          live=True),
    Param('payload_step_time', -1.0, 'Sim time at which the payload becomes payload_step_mass '
          '(picked up or put down); < 0: never', 's', *PAYLOAD_STEP_TIME_RANGE, live=True),
    Param('payload_step_mass', 0.0, 'Payload from payload_step_time on',
          'kg', *PAYLOAD_RANGE, live=True),
    Param('payload_inertia', ArmParams.payload_inertia,
          "Add the payload's point-mass inertia M·(l_e + l_w)² "
          "(not in the paper's Eq. 1)"),
    Param('forearm_mass', ArmParams.forearm_mass, 'm_e, forearm mass', 'kg', *FOREARM_MASS_RANGE),
    Param('forearm_length', ArmParams.forearm_length, 'l_e, forearm length',
          'm', *FOREARM_LENGTH_RANGE),
    Param('com_distance', ArmParams.com_distance,
          'l_c, elbow to forearm centre of gravity', 'm', *COM_DISTANCE_RANGE),
    Param('wrist_distance', ArmParams.wrist_distance,
          'l_w, end of forearm to wrist centre', 'm', *WRIST_DISTANCE_RANGE),
    Param('inertia', ArmParams.inertia,
          'I_e, forearm inertia about the elbow', 'kg·m²', 1e-4, 5.0),
    Param('damping', ArmParams.damping, 'b_e, elbow damping', 'N·m·s/rad', 0.0, 5.0),
    *JOINT_LIMIT_PARAMETERS,
    *CABLE_PARAMETERS,
    Param('human.kp', HumanParams.kp,
          'Human tracking position gain k_p', '1/s²', 0.0, 1e6, live=True),
    Param('human.kd', HumanParams.kd,
          'Human tracking velocity gain k_d', '1/s', 0.0, 1e4, live=True),
    Param('human.gravity_feedforward', HumanParams.gravity_feedforward,
          'The human also supplies the gravity moment '
          '(needed without assistance)', live=True),
    Param('reference.kind', Reference.kind,
          'Reference trajectory', choices=REFERENCE_KINDS, live=True),
    Param('reference.amplitude', Reference.amplitude, 'θ_max', 'rad', 0.0, 2.4, live=True),
    Param('reference.frequency', Reference.frequency, 'ω', 'rad/s', 0.0, 20.0, live=True),
    Param('reference.rest', Reference.rest, 'lifts: time at rest (arm hanging) after each lift',
          's', 0.0, 3600.0, live=True),
    Param('fault.stream', SensorFault.stream, 'Inject a sensor fault into this stream (a test '
          'of the safety chain): none, joint (elbow angle), acceleration or human (torque)',
          choices=FAULT_STREAMS),
    Param('fault.kind', SensorFault.kind, 'not_finite: publish the value as NaN; drop: publish '
          'nothing',
          choices=FAULT_KINDS),
    Param('fault.start', SensorFault.start, 'Sim time of the first faulty sample', 's', 0.0,
          1e6),
    Param('fault.duration', SensorFault.duration, 'How long the fault lasts; 0: none', 's', 0.0,
          1e6),
    *ENVELOPE_PARAMETERS,
    Param('motor.max_torque', MotorLimits.max_torque, "The motor driver's own torque limit, "
          'whatever it is sent (read-only: no request can raise it)', 'N·m', 0.0, 20.0),
    Param('motor.max_torque_rate', MotorLimits.max_torque_rate, "The motor driver's own limit "
          'on the rise of the torque it applies, per second of sim time (lockstep) or wall '
          'time (realtime)', 'N·m/s', 0.0, 1e6),
    Param('motor.source_hold', MotorLimits.source_hold, 'A new motor command publisher must be '
          'the only one, unchanged, for this long before its commands are followed', 's', 0.0,
          60.0),
    Param('motor.stop', False, "STOP at the motor stage (the driver's own, independent of "
          "cable_transmission's estop): true applies zero motor torque from the next step on, "
          'latched until it is set false on purpose, whatever the commands; then torque rises '
          'from zero within motor.max_torque_rate. Set by POST /api/stop with estop, or '
          '`ros2 param set <ns>/arm_plant motor.stop true` (docs/safety.md: who may release)',
          live=True),
    KEY_PARAMETER,
    *SENSOR_PARAMETERS,
)


def check_limits(values: ArmPlantParameters) -> str | None:
    """Why the joint limit and the envelope parameters do not fit together, or None."""
    lower, upper = values.joint_limit_lower, values.joint_limit_upper
    if not lower < upper:
        return (f'joint_limit.lower must be below joint_limit.upper, got {lower:g} >= '
                f'{upper:g} rad')
    if not lower <= values.initial_angle <= upper:
        return (f'initial_angle must be within the joint limits [{lower:g}, {upper:g}] rad, '
                f'got {values.initial_angle:g}')
    rom_lower, rom_upper = values.motor_rom_lower, values.motor_rom_upper
    if not rom_lower < rom_upper:
        return (f'motor.rom_lower must be below motor.rom_upper, got {rom_lower:g} >= '
                f'{rom_upper:g} rad')
    if rom_upper > upper:
        return (f'motor.rom_upper must be at most joint_limit.upper ({upper:g} rad): the motor '
                f'must stop assisting before the elbow reaches its limit, got {rom_upper:g}')
    return None
