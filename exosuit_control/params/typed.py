# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The nodes' typed parameters, generated from their tables by tools/generate_docs.py.

Do not edit: change the table (``exosuit_control/params/<node>.py``) and regenerate.
A node holds a fresh frozen instance after each accepted change (``ros.params``);
a parameter's field is its name with each dot an underscore (``table.field_name``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class ArmPlantParameters:
    """arm_plant's parameters, typed: one field per row of its table."""

    plant_model: Literal['rigid_1dof', 'opensim_arm26']
    """
    ``plant.model`` (rigid_1dof, opensim_arm26; read-only): The dynamics back end
    (docs/modelling.md): rigid_1dof, the paper's Eq. 1 with a computed-torque human;
    opensim_arm26, OpenSim's arm26 with six muscles (needs OpenSim 4.6 and the arm26 model);
    read-only.
    """
    timing: Literal['lockstep', 'realtime']
    """
    ``timing`` (lockstep, realtime; read-only): lockstep: advance when the motor command for the
    current step arrives; realtime: advance on a wall timer and apply the latest command.
    """
    rate_hz: float
    """``rate_hz`` (Hz; [1, 10000]; read-only): Simulation and sample rate."""
    duration: float
    """``duration`` (s; [0, 86400]; read-only): Trial length; 0 runs until stopped."""
    autostart: bool
    """
    ``autostart`` (live): Start stepping as soon as the graph is connected (its readers matched,
    and one motor command publisher, paired by the deployment key); set it true at runtime to
    start a node launched with autostart false.
    """
    finish: bool
    """
    ``finish`` (live): Set true on a running plant to end the trial at the current step, as
    reaching duration does (no more samples); refused before the trial has started, and false is
    refused once it has finished (a finished trial does not restart).
    """
    min_subscribers: int
    """
    ``min_subscribers`` ([0, 64]; read-only): Wait for at least this many matched subscribers of
    /joint_states and /ground_truth/joint_states together before the first step.
    """
    command_timeout: float
    """
    ``command_timeout`` (s; [0.001, 60]; live): Lockstep: wall time to wait for a step's motor
    command before counting it missed and stepping with zero torque.
    """
    resend_period: float
    """
    ``resend_period`` (s; [0.001, 10]; live): Lockstep: republish the current sample if its
    command has not come back within this wall time (covers discovery at start-up).
    """
    initial_angle: float
    """``initial_angle`` (rad; [-1, 2.4]; read-only): Elbow angle at t = 0."""
    payload_mass: float
    """``payload_mass`` (kg; [0, 25]; live): Payload M held in the hand."""
    payload_step_time: float
    """
    ``payload_step_time`` (s; [-1, 1e+06]; live): Sim time at which the payload becomes
    payload_step_mass (picked up or put down); < 0: never.
    """
    payload_step_mass: float
    """``payload_step_mass`` (kg; [0, 25]; live): Payload from payload_step_time on."""
    payload_inertia: bool
    """
    ``payload_inertia`` (read-only): Add the payload's point-mass inertia M·(l_e + l_w)² (not in
    the paper's Eq. 1).
    """
    forearm_mass: float
    """``forearm_mass`` (kg; [0.1, 10]; read-only): m_e, forearm mass."""
    forearm_length: float
    """``forearm_length`` (m; [0.05, 1]; read-only): l_e, forearm length."""
    com_distance: float
    """``com_distance`` (m; [0.01, 1]; read-only): l_c, elbow to forearm centre of gravity."""
    wrist_distance: float
    """``wrist_distance`` (m; [0, 0.5]; read-only): l_w, end of forearm to wrist centre."""
    inertia: float
    """``inertia`` (kg·m²; [0.0001, 5]; read-only): I_e, forearm inertia about the elbow."""
    damping: float
    """``damping`` (N·m·s/rad; [0, 5]; read-only): b_e, elbow damping."""
    joint_limit_lower: float
    """
    ``joint_limit.lower`` (rad; [-1, 1]; read-only): θ_l, the elbow's extension limit: beyond it
    a stiff, damped torque pushes back (OpenSim's CoordinateLimitForce; docs/modelling.md);
    read-only, as every joint_limit.* (no request can remove the elbow's range of motion).
    """
    joint_limit_upper: float
    """``joint_limit.upper`` (rad; [0.5, 3.1]; read-only): θ_u, the elbow's flexion limit."""
    joint_limit_lower_stiffness: float
    """
    ``joint_limit.lower_stiffness`` (N·m/rad; [100, 100000]; read-only): K_l, stiffness beyond
    the extension limit, once past the transition.
    """
    joint_limit_upper_stiffness: float
    """
    ``joint_limit.upper_stiffness`` (N·m/rad; [100, 100000]; read-only): K_u, stiffness beyond
    the flexion limit, once past the transition.
    """
    joint_limit_damping: float
    """
    ``joint_limit.damping`` (N·m·s/rad; [0, 1000]; read-only): d, damping beyond either limit,
    once past the transition.
    """
    joint_limit_transition: float
    """
    ``joint_limit.transition`` (rad; [0.001, 0.5]; read-only): w, the angle beyond a limit over
    which its stiffness and damping ramp in.
    """
    strap_half_width: float
    """
    ``strap_half_width`` (m; [0.005, 0.2]; read-only): a, half width of the forearm at the
    strap.
    """
    strap_distance: float
    """``strap_distance`` (m; [0.01, 0.5]; read-only): b, elbow to strap."""
    spool_radius: float
    """``spool_radius`` (m; [0.001, 0.2]; read-only): R_m, spool radius."""
    gear_ratio: float
    """``gear_ratio`` ([1, 500]; read-only): N, gear ratio."""
    friction: float
    """``friction`` ([0, 1]; read-only): μ, cable-sheath friction coefficient."""
    sheath_curvature: float
    """``sheath_curvature`` (rad; [0, 12.5664]; read-only): φ, sheath wrap angle."""
    human_kp: float
    """``human.kp`` (1/s²; [0, 1e+06]; live): Human tracking position gain k_p."""
    human_kd: float
    """``human.kd`` (1/s; [0, 10000]; live): Human tracking velocity gain k_d."""
    human_gravity_feedforward: bool
    """
    ``human.gravity_feedforward`` (live): The human also supplies the gravity moment (needed
    without assistance).
    """
    reference_kind: Literal['flex', 'lifts', 'paper_sine']
    """``reference.kind`` (flex, lifts, paper_sine; live): Reference trajectory."""
    reference_amplitude: float
    """``reference.amplitude`` (rad; [0, 2.4]; live): θ_max."""
    reference_frequency: float
    """``reference.frequency`` (rad/s; [0, 20]; live): ω."""
    reference_rest: float
    """
    ``reference.rest`` (s; [0, 3600]; live): lifts: time at rest (arm hanging) after each lift.
    """
    fault_stream: Literal['none', 'joint', 'acceleration', 'human']
    """
    ``fault.stream`` (none, joint, acceleration, human; read-only): Inject a sensor fault into
    this stream (a test of the safety chain): none, joint (elbow angle), acceleration or human
    (torque).
    """
    fault_kind: Literal['not_finite', 'drop']
    """
    ``fault.kind`` (not_finite, drop; read-only): not_finite: publish the value as NaN; drop:
    publish nothing.
    """
    fault_start: float
    """``fault.start`` (s; [0, 1e+06]; read-only): Sim time of the first faulty sample."""
    fault_duration: float
    """``fault.duration`` (s; [0, 1e+06]; read-only): How long the fault lasts; 0: none."""
    motor_max_elbow_torque: float
    """
    ``motor.max_elbow_torque`` (N·m; [0, 200]; read-only): The motor stage's elbow-torque cap:
    the elbow torque G·τ_m (the cable's gain at the measured angle and motor speed) is at most
    this, whatever the motor is sent; default 1.1 × the gravity moment of the default forearm
    with the largest payload (docs/safety.md); read-only, as every envelope parameter.
    """
    motor_rom_lower: float
    """
    ``motor.rom_lower`` (rad; [-0.5, 1]; read-only): The envelope's extension end: below it
    flexion torque is allowed (it pulls the elbow back) but capped with the gain at this angle.
    """
    motor_rom_upper: float
    """
    ``motor.rom_upper`` (rad; [0.5, 3.1]; read-only): The envelope's flexion end: no motor
    torque at or beyond it (at most joint_limit.upper).
    """
    motor_max_elbow_speed: float
    """
    ``motor.max_elbow_speed`` (rad/s; [0, 50]; read-only): Zero motor torque while the measured
    elbow speed |θ̇| is above this.
    """
    motor_max_torque: float
    """
    ``motor.max_torque`` (N·m; [0, 20]; read-only): The motor driver's own torque limit,
    whatever it is sent (read-only: no request can raise it).
    """
    motor_max_torque_rate: float
    """
    ``motor.max_torque_rate`` (N·m/s; [0, 1e+06]; read-only): The motor driver's own limit on
    the rise of the torque it applies, per second of sim time (lockstep) or wall time
    (realtime).
    """
    motor_source_hold: float
    """
    ``motor.source_hold`` (s; [0, 60]; read-only): A new motor command publisher must be the
    only one, unchanged, for this long before its commands are followed.
    """
    motor_stop: bool
    """
    ``motor.stop`` (live): STOP at the motor stage (the driver's own, independent of
    cable_transmission's estop): true applies zero motor torque from the next step on, latched
    until it is set false on purpose, whatever the commands; then torque rises from zero within
    motor.max_torque_rate. Set by POST /api/stop with estop, or `ros2 param set <ns>/arm_plant
    motor.stop true` (docs/safety.md: who may release).
    """
    auth_key_file: str
    """
    ``auth.key_file`` (read-only): The deployment key that proves a command publisher may
    command the motor (docs/safety.md); empty: $EXOSUIT_KEY_FILE, else
    $ROS_HOME/exosuit_control/deployment.key (ROS_HOME defaults to ~/.ros). Created with mode
    0600 if it does not exist; a file the group or others may read is refused.
    """
    sensors_preset: Literal['ideal', 'realistic', 'harsh']
    """
    ``sensors.preset`` (ideal, realistic, harsh; read-only): Sensor models the control topics
    are measured with (docs/sensors.md): ideal (the truth, exactly), realistic or harsh; the
    sensors.* parameters below default to its values.
    """
    sensors_seed: int
    """
    ``sensors.seed`` ([0, 2147483647]; read-only): Seed of the sensor noise (same seed, same
    measurements).
    """
    sensors_elbow_encoder_bits: int
    """
    ``sensors.elbow_encoder.bits`` (bit; [0, 32]; live): Elbow encoder resolution per turn; 0:
    exact (default: the value of the preset; the table shows ideal's).
    """
    sensors_motor_encoder_bits: int
    """
    ``sensors.motor_encoder.bits`` (bit; [0, 32]; live): Motor encoder resolution per turn; 0:
    exact (default: the value of the preset; the table shows ideal's).
    """
    sensors_velocity_source: Literal['gyro', 'encoder']
    """
    ``sensors.velocity.source`` (gyro, encoder; read-only): Elbow velocity from the rate gyro or
    the differentiated elbow encoder (default: the value of the preset; the table shows
    ideal's).
    """
    sensors_velocity_cutoff: float
    """
    ``sensors.velocity.cutoff`` (Hz; [0, 5000]; live): Low-pass cutoff of the differentiated
    encoder (velocity.source encoder); 0: none (default: the value of the preset; the table
    shows ideal's).
    """
    sensors_gyro_noise: float
    """
    ``sensors.gyro.noise`` (rad/s; [0, 10]; live): Gyro white noise σ per sample (default: the
    value of the preset; the table shows ideal's).
    """
    sensors_gyro_bias: float
    """
    ``sensors.gyro.bias`` (rad/s; [-10, 10]; live): Gyro constant bias (default: the value of
    the preset; the table shows ideal's).
    """
    sensors_gyro_bias_walk: float
    """
    ``sensors.gyro.bias_walk`` (rad/s/√s; [0, 1]; live): Gyro bias random walk (default: the
    value of the preset; the table shows ideal's).
    """
    sensors_acceleration_mode: Literal['exact', 'finite_difference', 'none']
    """
    ``sensors.acceleration.mode`` (exact, finite_difference, none; read-only): Elbow
    acceleration on /elbow/acceleration: exact (ideal only), finite_difference of the measured
    velocity (low-passed), or none (not published) (default: the value of the preset; the table
    shows ideal's).
    """
    sensors_acceleration_cutoff: float
    """
    ``sensors.acceleration.cutoff`` (Hz; [0, 5000]; live): Low-pass cutoff of the finite
    difference; 0: none (default: the value of the preset; the table shows ideal's).
    """
    sensors_human_torque_gain_noise: float
    """
    ``sensors.human_torque.gain_noise`` ([0, 2]; live): Multiplicative white noise of the
    human-torque estimate (1σ fraction) (default: the value of the preset; the table shows
    ideal's).
    """
    sensors_human_torque_noise: float
    """
    ``sensors.human_torque.noise`` (N·m; [0, 50]; live): Additive white noise σ of the
    human-torque estimate (default: the value of the preset; the table shows ideal's).
    """
    sensors_human_torque_bias: float
    """
    ``sensors.human_torque.bias`` (N·m; [-50, 50]; live): Bias of the human-torque estimate
    (default: the value of the preset; the table shows ideal's).
    """
    sensors_human_torque_cutoff: float
    """
    ``sensors.human_torque.cutoff`` (Hz; [0, 5000]; live): Low-pass cutoff of the human-torque
    estimate; 0: none (default: the value of the preset; the table shows ideal's).
    """
    sensors_human_torque_delay: float
    """
    ``sensors.human_torque.delay`` (s; [0, 1]; read-only): Delay of the human-torque estimate
    (whole samples) (default: the value of the preset; the table shows ideal's).
    """
    sensors_load_cell_noise: float
    """
    ``sensors.load_cell.noise`` (N·m; [0, 50]; live): Cable load cell white noise σ on τ_a
    (/joint_states elbow effort) (default: the value of the preset; the table shows ideal's).
    """
    sensors_load_cell_offset: float
    """
    ``sensors.load_cell.offset`` (N·m; [-50, 50]; live): Cable load cell offset on τ_a (default:
    the value of the preset; the table shows ideal's).
    """
    sensors_motor_command_delay: float
    """
    ``sensors.motor_command.delay`` (s; [0, 0.1]; read-only): Motor command transport delay: the
    command for sample k is applied this much later (whole steps; zero before the first)
    (default: the value of the preset; the table shows ideal's).
    """


@dataclass(frozen=True)
class AgcControllerParameters:
    """agc_controller's parameters, typed: one field per row of its table."""

    mode: Literal['none', 'gc', 'agc']
    """``mode`` (none, gc, agc; live): Assistance law."""
    rate_hz: float
    """
    ``rate_hz`` (Hz; [1, 10000]; read-only): Nominal sample rate (step size of the first
    sample).
    """
    max_assist_torque: float
    """``max_assist_torque`` (N·m; [0, 200]; live): Largest elbow torque requested."""
    timing: Literal['lockstep', 'realtime']
    """
    ``timing`` (lockstep, realtime; read-only): lockstep: the watchdog counts plant steps;
    realtime: wall time.
    """
    watchdog_timeout: float
    """
    ``watchdog_timeout`` (s; [0.0001, 10]; live): Realtime: no valid sample for this long trips
    the watchdog (zero assistance).
    """
    recovery_hold: float
    """
    ``recovery_hold`` (s; [0, 60]; live): Realtime: fresh valid input needed before assistance
    resumes.
    """
    recovery_steps: int
    """
    ``recovery_steps`` ([0, 100000]; live): Lockstep: valid samples needed before assistance
    resumes.
    """
    watchdog_steps: int
    """
    ``watchdog_steps`` ([1, 10000]; live): Lockstep: incomplete samples (a sensor stream
    missing) in a row that trip the watchdog.
    """
    stamp_tolerance: float
    """
    ``stamp_tolerance`` (s; [0.001, 10]; read-only): Realtime: a sample stamped farther than
    this from the node's clock is refused.
    """
    estimator_kind: Literal['gradient', 'least_squares', 'filtered']
    """``estimator.kind`` (gradient, least_squares, filtered; read-only): Parameter estimator."""
    estimator_initial_inertia: float
    """``estimator.initial_inertia`` (kg·m²; [0, 5]; read-only): Θ̂₁(0), inertia."""
    estimator_initial_damping: float
    """``estimator.initial_damping`` (N·m·s/rad; [0, 5]; read-only): Θ̂₂(0), damping."""
    estimator_initial_sigma: float
    """``estimator.initial_sigma`` (kg·m; [0, 10]; read-only): Θ̂₃(0), σ."""
    estimator_gain_weight: float
    """
    ``estimator.gain_weight`` ([1e-06, 1000]; live): Λ = diag(gain_weight); gradient gain Λ⁻¹,
    RLS P(0).
    """
    estimator_forgetting_time: float
    """
    ``estimator.forgetting_time`` (s; [0.001, 10000]; live): RLS forgetting time constant T_f.
    """
    estimator_covariance_max: float
    """``estimator.covariance_max`` ([1e-06, 1e+09]; live): RLS covariance bound p_max."""
    estimator_covariance_min: float
    """``estimator.covariance_min`` ([1e-12, 1e+06]; live): RLS covariance floor p_min."""
    estimator_reset_error: float
    """
    ``estimator.reset_error`` (N·m; [0, 1000]; live): RLS covariance reset when |ξ| exceeds this
    (the arm changed, e.g. a new payload); 0 turns it off. Keep it above the noise of τ_h + τ_a.
    """
    estimator_reset_time: float
    """
    ``estimator.reset_time`` (s; [0, 60]; live): RLS covariance reset only once |ξ| has stayed
    above reset_error this long (a changed arm keeps it up, sensor noise does not); 0: at the
    first such sample. Trials on measured signals (sensors other than ideal) set it to 0.1 s.
    """
    estimator_filter_cutoff: float
    """
    ``estimator.filter_cutoff`` (Hz; [0.001, 1000]; live): filtered: cutoff f_c of the
    regression filter H(s) = a/(s + a), a = 2π·f_c.
    """
    estimator_noise_level: float
    """
    ``estimator.noise_level`` (N·m; [0, 1000]; live): filtered: standard deviation of the
    per-sample noise in τ_h + τ_a; no update while |ξ_f| is within 3 of its standard deviations
    after the filter; 0: no dead zone.
    """
    estimator_excitation_time: float
    """
    ``estimator.excitation_time`` (s; [0.001, 10000]; live): filtered: window T_w of the
    excitation monitor (information matrix R̄).
    """
    estimator_excitation_threshold: float
    """
    ``estimator.excitation_threshold`` ([0, 1e+06]; live): filtered: eigenvalue of R̄ at or
    below which a direction of Θ̂ is frozen.
    """
    estimator_offset_time: float
    """
    ``estimator.offset_time`` (s; [0, 10000]; live): filtered: memory T_o of the constant torque
    offset (a bias of the τ_h estimate or load cell) removed from the regression and reported as
    ĉ; 0: none (taken as 0).
    """
    estimator_delay: float
    """
    ``estimator.delay`` (s; [0, 10]; read-only): The τ_h estimate's known delay: the regression
    pairs each τ_h with Z and τ_a of this much earlier (rounded to samples at rate_hz); 0: no
    alignment.
    """
    acceleration_input: Literal['topic', 'none']
    """
    ``acceleration_input`` (topic, none; read-only): topic: join /elbow/acceleration (θ̈); none:
    do not subscribe to it (estimator.kind 'filtered' only).
    """
    gc_payload_mass: float
    """``gc.payload_mass`` (kg; [0, 25]; live): Payload GC is told about."""
    gc_payload_step_time: float
    """
    ``gc.payload_step_time`` (s; [-1, 1e+06]; live): Sim time at which GC is told the payload
    becomes gc.payload_step_mass (the plant's payload_step_time); < 0: never.
    """
    gc_payload_step_mass: float
    """
    ``gc.payload_step_mass`` (kg; [0, 25]; live): Payload GC is told about from
    gc.payload_step_time.
    """
    gc_forearm_mass: float
    """``gc.forearm_mass`` (kg; [0.1, 10]; read-only): m_e GC is told about."""
    gc_forearm_length: float
    """``gc.forearm_length`` (m; [0.05, 1]; read-only): l_e GC is told about."""
    gc_com_distance: float
    """``gc.com_distance`` (m; [0.01, 1]; read-only): l_c GC is told about."""
    gc_wrist_distance: float
    """``gc.wrist_distance`` (m; [0, 0.5]; read-only): l_w GC is told about."""
    auth_key_file: str
    """
    ``auth.key_file`` (read-only): The deployment key that proves a command publisher may
    command the motor (docs/safety.md); empty: $EXOSUIT_KEY_FILE, else
    $ROS_HOME/exosuit_control/deployment.key (ROS_HOME defaults to ~/.ros). Created with mode
    0600 if it does not exist; a file the group or others may read is refused.
    """
    autostart: bool
    """
    ``autostart`` (read-only): Configure and activate at start-up, as an unmanaged node would
    (what `ros2 run` users expect); false: wait unconfigured, commanding zero, for a lifecycle
    manager (`ros2 lifecycle set <node> configure`, then `activate`).
    """


@dataclass(frozen=True)
class CableTransmissionParameters:
    """cable_transmission's parameters, typed: one field per row of its table."""

    timing: Literal['lockstep', 'realtime']
    """
    ``timing`` (lockstep, realtime; read-only): lockstep: the watchdog counts plant steps;
    realtime: wall time.
    """
    rate_hz: float
    """``rate_hz`` (Hz; [1, 10000]; read-only): Nominal sample rate."""
    max_motor_torque: float
    """``max_motor_torque`` (N·m; [0, 20]; live): Largest motor torque ever sent."""
    max_torque_rate: float
    """
    ``max_torque_rate`` (N·m/s; [0, 100000]; live): Largest rise of motor torque, from what the
    motor applied over the last step (the friction switch at a reversal of motion is a
    legitimate step of up to 55 %); falls are never held back.
    """
    slack_tolerance: float
    """
    ``slack_tolerance`` (rad/s; [0, 10000]; live): Motor speed it may pay out beyond what the
    elbow explains before the cable counts as slack.
    """
    slack_samples: int
    """
    ``slack_samples`` ([1, 1000]; live): Consecutive samples beyond slack_tolerance before the
    cable counts as slack (one sample of the elbow gyro's noise is not a slack cable).
    """
    watchdog_timeout: float
    """
    ``watchdog_timeout`` (s; [0.0001, 10]; live): Realtime: input older than this trips the
    watchdog.
    """
    recovery_hold: float
    """
    ``recovery_hold`` (s; [0, 60]; live): Realtime: fresh valid input needed before torque
    resumes.
    """
    watchdog_steps: int
    """
    ``watchdog_steps`` ([1, 10000]; live): Lockstep: steps without a valid command that trip the
    watchdog.
    """
    recovery_steps: int
    """
    ``recovery_steps`` ([0, 100000]; live): Lockstep: valid steps needed before torque resumes.
    """
    silence_timeout: float
    """
    ``silence_timeout`` (s; [0.001, 60]; live): Lockstep: a running plant silent this long (wall
    time, no sample or resend) trips the watchdog and takes the last command back.
    """
    stamp_tolerance: float
    """
    ``stamp_tolerance`` (s; [0.001, 10]; read-only): Realtime: input stamped farther than this
    from the node's clock is refused.
    """
    estop: bool
    """
    ``estop`` (live): STOP: true holds the motor torque at zero from the next answer on, latched
    whatever else happens (lifecycle transitions, recoveries, a console that dies), until it is
    set false on purpose; then torque resumes through the watchdog's recovery, ramping up at
    max_torque_rate. `ros2 param set <ns>/cable_transmission estop true`, the console's STOP
    button and POST /api/stop all set it; one of STOP's two paths, with arm_plant's motor.stop.
    """
    strap_half_width: float
    """
    ``strap_half_width`` (m; [0.005, 0.2]; read-only): a, half width of the forearm at the
    strap.
    """
    strap_distance: float
    """``strap_distance`` (m; [0.01, 0.5]; read-only): b, elbow to strap."""
    spool_radius: float
    """``spool_radius`` (m; [0.001, 0.2]; read-only): R_m, spool radius."""
    gear_ratio: float
    """``gear_ratio`` ([1, 500]; read-only): N, gear ratio."""
    friction: float
    """``friction`` ([0, 1]; read-only): μ, cable-sheath friction coefficient."""
    sheath_curvature: float
    """``sheath_curvature`` (rad; [0, 12.5664]; read-only): φ, sheath wrap angle."""
    auth_key_file: str
    """
    ``auth.key_file`` (read-only): The deployment key that proves a command publisher may
    command the motor (docs/safety.md); empty: $EXOSUIT_KEY_FILE, else
    $ROS_HOME/exosuit_control/deployment.key (ROS_HOME defaults to ~/.ros). Created with mode
    0600 if it does not exist; a file the group or others may read is refused.
    """
    autostart: bool
    """
    ``autostart`` (read-only): Configure and activate at start-up, as an unmanaged node would
    (what `ros2 run` users expect); false: wait unconfigured, commanding zero, for a lifecycle
    manager (`ros2 lifecycle set <node> configure`, then `activate`).
    """


@dataclass(frozen=True)
class MetabolicMonitorParameters:
    """metabolic_monitor's parameters, typed: one field per row of its table."""

    model: Literal['umberger2010', 'bhargava2004', 'lumped']
    """
    ``model`` (umberger2010, bhargava2004, lumped; read-only): Metabolic energy model: the
    six-muscle arm26 model with Umberger 2010 or Bhargava 2004 heat rates, or the first,
    joint-level lumped model.
    """
    body_mass: float
    """
    ``body_mass`` (kg; [0, 300]; read-only): Mass the basal rate applies to (arm26's arm,
    without payload: a held load does not raise the basal rate).
    """
    minimum_activation: float
    """
    ``minimum_activation`` ([0, 0.5]; read-only): Lower bound of every muscle activation in the
    load sharing (arm26: 0.01).
    """
    publish_rate_hz: float
    """
    ``publish_rate_hz`` (Hz; [0, 10000]; live): Publish rate; 0 publishes every sample
    (lockstep).
    """
    max_stamp_jump: float
    """
    ``max_stamp_jump`` (s; [0.001, 3600]; read-only): A sample stamped more than this after the
    newest is refused unless the next one continues from it (a restart, or samples lost).
    """


@dataclass(frozen=True)
class TrialRecorderParameters:
    """trial_recorder's parameters, typed: one field per row of its table."""

    path: str
    """
    ``path`` (live): Bag directory to create (it must not exist); empty: bag_<date>-<time> in
    the working directory. Set while it runs: the bag is closed (as on SIGINT) and, unless
    empty, a new one opened there (refused while the trial it records runs, and for a path that
    exists).
    """
    storage: Literal['mcap', 'sqlite3']
    """``storage`` (mcap, sqlite3; read-only): rosbag2 storage plugin."""
    topics: str
    """
    ``topics`` (read-only): Topics to record, separated by spaces or commas; empty: every trial
    topic, /clock, /parameter_events and /diagnostics.
    """
    flush_period: float
    """
    ``flush_period`` (s; [0.01, 60]; read-only): Wall time between flushes to disk: at most what
    a hard kill loses.
    """
    history_depth: int
    """
    ``history_depth`` ([1, 1000000]; read-only): History depth of every subscription: how many
    messages the recorder may fall behind a publisher before it loses one.
    """
    discovery_period: float
    """
    ``discovery_period`` (s; [0.01, 10]; read-only): Wall time between looks at the graph for
    the topics to record.
    """
    custom_data: str
    """
    ``custom_data`` (live): JSON object of strings for the bag metadata custom_data (the trial
    stores its configuration there); set while it runs: for the next bag.
    """


@dataclass(frozen=True)
class TrialPlayerParameters:
    """trial_player's parameters, typed: one field per row of its table."""

    bag: str
    """
    ``bag`` (read-only): Bag directory to play (closed, or cut short: read up to its last
    flush).
    """
    mode: Literal['timed', 'lockstep']
    """
    ``mode`` (timed, lockstep; read-only): timed: publish at the recorded times (scaled by
    rate); lockstep: publish one sample stamp at a time and wait for its answer on
    lockstep_topic.
    """
    topics: str
    """
    ``topics`` (read-only): Topics to play, separated by spaces or commas; empty: every topic of
    the bag but /parameter_events, /diagnostics and /rosout.
    """
    remap: str
    """
    ``remap`` (read-only): Renames, FROM:=TO separated by spaces or commas, applied after
    selection.
    """
    rate: float
    """``rate`` ([0.01, 100]; read-only): timed: playback speed factor."""
    start_offset: float
    """
    ``start_offset`` (s; [0, 1e+06]; read-only): Skip what the bag holds before its start plus
    this (timed: bag time; lockstep: sample stamps).
    """
    lockstep_topic: str
    """
    ``lockstep_topic`` (read-only): lockstep: the answer that lets the next sample go (a stamped
    message carrying the current sample stamp).
    """
    lockstep_timeout: float
    """
    ``lockstep_timeout`` (s; [0.001, 60]; live): lockstep: wall time to wait for an answer
    before counting it missed and going on (the first sample waits until answered).
    """
    resend_period: float
    """
    ``resend_period`` (s; [0.001, 10]; live): lockstep: publish the current sample again if its
    answer has not come within this wall time (covers discovery at start-up).
    """
    autostart: bool
    """
    ``autostart`` (live): Start when every known subscriber has matched; set it true at runtime
    to start a player launched with autostart false.
    """
    min_subscribers: int
    """
    ``min_subscribers`` ([0, 64]; read-only): Also wait for at least this many matched
    subscribers on every played topic.
    """
    exit_when_done: bool
    """
    ``exit_when_done`` (live): End the process once the play has finished (after a grace of
    exit_grace for the last messages to be delivered); false: keep the node up, e.g. for a tool
    that watches its diagnostics and stops it itself.
    """
    exit_grace: float
    """
    ``exit_grace`` (s; [0, 60]; live): exit_when_done: wall time between finishing and exiting.
    """


@dataclass(frozen=True)
class ConsoleParameters:
    """exosuit_console's parameters, typed: one field per row of its table."""

    host: str
    """
    ``host`` (read-only): Address to serve the page on; anything but a loopback address exposes
    the page (read-only without the token) beyond this machine.
    """
    port: int
    """``port`` ([0, 65535]; read-only): TCP port; 0 picks a free one (logged)."""
    update_rate: float
    """
    ``update_rate`` (Hz; [1, 100]; read-only): Page updates per second (each the newest sample
    of every stream).
    """
    spin_rate: float
    """
    ``spin_rate`` (Hz; [1, 1000]; read-only): Wake-ups per second of the ROS side, which takes
    the newest sample of each stream (DDS drops the rest).
    """
    url_file: str
    """
    ``url_file`` (read-only): Once serving, write the page URL with its token into this file
    (readable by this user only), for the tools that start a console; empty: do not.
    """
    bag_dir: str
    """``bag_dir`` (read-only): Directory the bags recorded from the page go in."""
    foxglove: bool
    """
    ``foxglove`` (read-only): Also serve the live trial on a read-only Foxglove WebSocket
    endpoint (foxglove-sdk) on host, foxglove_port (docs/console.md).
    """
    foxglove_port: int
    """
    ``foxglove_port`` ([0, 65535]; read-only): TCP port of the Foxglove endpoint; 0 picks a free
    one (logged).
    """
    stop_deadline: float
    """
    ``stop_deadline`` (s; [0.1, 30]; read-only): How long POST /api/stop and /api/release wait
    for each STOP path to confirm before answering 503 naming the path that did not (an
    unconfirmed STOP is retried meanwhile, each attempt this long at most).
    """
