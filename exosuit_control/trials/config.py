# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A trial's configuration and the parameters it gives each node (no ROS).

``TrialConfig`` is what a trial is (controller, payload, duration, rate, deployment, explicit
parameter overrides); ``node_parameters`` turns it into each node's parameters, the same for a
node process, a shared process or a node built in the trial's own process. A bag stores the
configuration (``recording.TRIAL_METADATA_KEY``), so a recorded trial can be summarised and
replayed from the bag alone.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from exosuit_control.control.estimators import MEASURED_RESET_TIME
from exosuit_control.params.common import payload_parameters
from exosuit_control.params.table import Value
from exosuit_sim.arm import ArmParams
from exosuit_sim.plant_backend import PLANT_MODELS
from exosuit_sim.sensors import SENSOR_PRESETS

ParameterValue = Value
"""A parameter's value on the trial side (``params.table.Value``)."""
NodeParameters = dict[str, dict[str, ParameterValue]]
"""Node name → parameter name → value."""


class TrialError(RuntimeError):
    """A trial that could not run or finish (a node died, a timeout, a sample never seen)."""


class DomainBusy(TrialError):
    """Another ROS graph shares the trial's domain: the trial could not be its own."""


GC_ERROR_RANGE = (-0.9, 5.0)
"""The fractions GC's m_e and l_c may be off by (``TrialConfig.gc_error``): a sweep's and a
study's bound."""


@dataclass(frozen=True)
class TrialConfig:
    """One trial: what it runs and how. Stored in its bag as JSON (``to_json``)."""

    controller: str = 'agc'
    payload_kg: float = 0.0
    duration_s: float = 4.0
    rate_hz: float = 1000.0
    reference: str = 'flex'
    estimator: str = 'least_squares'
    gravity_feedforward: str = 'auto'
    """``auto``: the human carries gravity only when unassisted; ``on``/``off`` force it."""
    executor: str = 'events'
    deployment: str = 'separate'
    """Which nodes share a process (``exosuit_control.trials.deployment``); ``in-process`` runs
    every node inside the trial's own process, on the observer's executor."""
    plant: dict[str, ParameterValue] = field(default_factory=dict)
    """Overrides of arm_plant's parameters (and likewise for the other three nodes)."""
    controller_params: dict[str, ParameterValue] = field(default_factory=dict)
    cable: dict[str, ParameterValue] = field(default_factory=dict)
    monitor: dict[str, ParameterValue] = field(default_factory=dict)
    timeout_s: float = 0.0
    """Give up after this wall time (0: 60 s + 30 × duration)."""
    payload_step: tuple[float, float] | None = None
    """(time s, kg): the payload changes then; GC is told (unless ``gc_payload`` is set), AGC is
    not."""
    gc_error: float = 0.0
    """GC's nominal forearm mass m_e and centre-of-mass distance l_c are off by this fraction
    (0.2: 20 % high); the plant's are the true ones. AGC is told nothing."""
    gc_payload: float | None = None
    """The payload GC is told (kg), for the whole trial; None: the true one (and its step)."""
    sensors: str = 'ideal'
    """The plant's sensor preset (``exosuit_sim.sensors.SENSOR_PRESETS``): what the controller
    measures; every figure is of the truth."""
    seed: int = 0
    """The sensor noise's seed: the same seed, the same trial."""
    timing: str = 'lockstep'
    """``lockstep``: the plant steps when the step's command came (every figure reproducible);
    ``realtime``: on its wall timer at ``rate_hz`` (``duration_s`` of wall time, stamps from
    its clock, skipped and late ticks counted in the summary's ``loop``)."""
    namespace: str = ''
    """The graph's ROS namespace ('' : the root), e.g. ``/left_arm``: every node and topic
    under it, so two arms can run side by side on one domain."""
    plant_model: str = PLANT_MODELS[0]
    """The plant's dynamics back end (its ``plant.model``, ``exosuit_sim.plant_backend``):
    ``rigid_1dof`` or ``opensim_arm26``."""

    @property
    def muscle_truth(self) -> bool:
        """Return whether the plant publishes the muscles' truth (/ground_truth/activations...)."""
        return self.plant_model == 'opensim_arm26'

    @property
    def human_gravity(self) -> bool:
        if self.gravity_feedforward == 'auto':
            return self.controller == 'none'
        return self.gravity_feedforward == 'on'

    @property
    def acceleration_published(self) -> bool:
        """Return whether the plant publishes /elbow/acceleration (its sensors measure it)."""
        mode = self.plant.get('sensors.acceleration.mode',
                              SENSOR_PRESETS[self.sensors].acceleration)
        return mode != 'none'

    def arm(self, payload_kg: float | None = None) -> ArmParams:
        """
        Return the plant's true arm: ``ArmParams`` with ``plant``'s overrides of its fields.

        With the payload ``payload_kg`` (None: the trial's starting one).
        """
        names = {f.name for f in fields(ArmParams)} - {'payload_mass'}
        values = {k: v for k, v in self.plant.items() if k in names}
        return ArmParams(**values, payload_mass=float(  # type: ignore[arg-type]
            self.payload_kg if payload_kg is None else payload_kg))

    @property
    def dt_ns(self) -> int:
        return round(1e9 / self.rate_hz)

    @property
    def steps(self) -> int:
        return round(self.duration_s * 1e9 / self.dt_ns)

    def to_json(self) -> dict[str, object]:
        """Return the fields, as a bag's custom data and ``summary.json`` hold them."""
        doc = asdict(self)
        if self.plant_model == PLANT_MODELS[0]:
            del doc['plant_model']  # the default: a rigid trial's bag as before the field
        if self.payload_step is not None:
            doc['payload_step'] = list(self.payload_step)
        return doc

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> TrialConfig:
        """
        Return the configuration ``to_json`` gave (e.g. read back from a bag).

        Raises ValueError for a key that is no field (a bag of another version).
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(doc) - known)
        if unknown:
            raise ValueError(f'not a trial configuration field: {", ".join(unknown)}')
        values = dict(doc)
        step = values.get('payload_step')
        if step is not None:
            at, mass = step
            values['payload_step'] = (float(at), float(mass))
        return cls(**values)


def node_parameters(config: TrialConfig, recorder: bool = False) -> NodeParameters:
    """
    Return the parameters of each node for a trial; explicit overrides win.

    The plant waits for its state readers (``/joint_states`` and ``/ground_truth/joint_states``
    together): controller and cable read the one, monitor and the trial's observer the other,
    and a recorder both.
    """
    step: NodeParameters = {'arm_plant': {}, 'agc_controller': {}}
    if config.payload_step is not None:
        at, mass = float(config.payload_step[0]), float(config.payload_step[1])
        step = {'arm_plant': {'payload_step_time': at, 'payload_step_mass': mass},
                'agc_controller': {'gc.payload_step_time': at, 'gc.payload_step_mass': mass}}
    payload = payload_parameters(config.payload_kg, config.gc_payload)
    told: dict[str, ParameterValue] = {**payload['agc_controller']}
    if config.gc_payload is not None:  # GC is told this, and nothing of a step
        step['agc_controller'] = {}
    if config.gc_error:
        told['gc.forearm_mass'] = ArmParams.forearm_mass * (1.0 + config.gc_error)
        told['gc.com_distance'] = ArmParams.com_distance * (1.0 + config.gc_error)
    # What the suit's builder knows of the sensors and tells the controller: whether there is
    # an acceleration to read, and how late the human-torque estimate comes (its delay).
    sensing: dict[str, ParameterValue] = {}
    if not config.acceleration_published:
        sensing['acceleration_input'] = 'none'
    delay = float(config.plant.get('sensors.human_torque.delay',
                                   SENSOR_PRESETS[config.sensors].human_torque_delay))
    if delay:
        sensing['estimator.delay'] = delay
    if config.sensors != 'ideal':  # that noise is not a changed arm (MEASURED_RESET_TIME)
        sensing['estimator.reset_time'] = MEASURED_RESET_TIME
    # Their watchdogs count steps in lockstep, wall time in real time: set only when it is not
    # their default, so a lockstep trial's parameter files stay as they were.
    timing: dict[str, ParameterValue] = ({} if config.timing == 'lockstep'
                                         else {'timing': config.timing})
    # Said only when it is not the default, so a rigid trial's parameter files stay as they were.
    model: dict[str, ParameterValue] = ({} if config.plant_model == PLANT_MODELS[0]
                                        else {'plant.model': config.plant_model})
    return {
        'arm_plant': {
            **model, 'timing': config.timing, 'rate_hz': float(config.rate_hz),
            'duration': float(config.duration_s), 'autostart': False,
            'min_subscribers': 6 if recorder else 4,
            # Lockstep: a command that takes long on a loaded machine is late, not missing.
            'command_timeout': 5.0,
            **payload['arm_plant'], 'reference.kind': config.reference,
            'human.gravity_feedforward': config.human_gravity,
            'sensors.preset': config.sensors, 'sensors.seed': int(config.seed),
            **step['arm_plant'],
            **config.plant},
        'agc_controller': {
            **timing, 'mode': config.controller, 'rate_hz': float(config.rate_hz),
            'estimator.kind': config.estimator, **told, **sensing,
            **step['agc_controller'], **config.controller_params},
        # Its stamp check knows the rate; said only when it is not its default (1000 Hz).
        'cable_transmission': {**timing, **({} if config.rate_hz == 1000.0
                                            else {'rate_hz': float(config.rate_hz)}),
                               **config.cable},
        'metabolic_monitor': {'publish_rate_hz': 0.0, **config.monitor},
    }
