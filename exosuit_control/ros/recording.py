# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What a trial's summary and plots are computed from, filled the same way live and from a bag.

``Recording`` holds the trial's samples by stamp. The live trial fills it from the messages its
observer node receives; ``recording_from_bag`` fills it from a bag's messages, decoded by
``rosbags``. Both go through ``record_message`` and the same parsers (``conversions``), so a bag
that holds every message bit-exactly gives the same ``Recording`` and so the same summary.

The joints and the human torque are the truth (``/ground_truth/*``), whatever the sensors: every
figure is of what happened, not of what the controller measured. A bag recorded before the plant
published the truth has only the measured topics, which were the truth then; it is read from
those (``LEGACY_TOPICS``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import json
from typing import Any

from exosuit_control.data.bags import Bag, decode
from exosuit_control.ros.conversions import (
    ELBOW,
    JointSample,
    named_value_parser,
    named_values_parser,
    stamp_to_ns,
    stamped_joint_sample,
    torque_from_msg,
)
from exosuit_sim.energy import ENERGY_NAMES

ESTIMATE_NAMES = ('inertia', 'damping', 'sigma', 'prediction_error')
"""Entries of /agc/estimate: Θ̂ = [I (kg·m²), b (N·m·s/rad), σ (kg·m)] and ξ (N·m)."""
TRIAL_TOPICS = (
    '/joint_states', '/elbow/acceleration', '/human_torque',
    '/ground_truth/joint_states', '/ground_truth/human_torque', '/human/reference',
    '/assist_torque_cmd', '/agc/estimate', '/motor_torque_cmd',
    '/metabolic/energy', '/metabolic/activation', '/metabolic/reserve_torque',
)
"""Every topic the trial's nodes exchange or report results on."""
DEFAULT_TOPICS = (*TRIAL_TOPICS, '/clock', '/parameter_events', '/diagnostics')
"""What the trial recorder records unless told otherwise."""
GLOBAL_TOPICS = ('/parameter_events', '/diagnostics')
"""Of ``DEFAULT_TOPICS``, those a graph in a namespace still has at the root."""
MUSCLE_TRUTH_TOPICS = ('/ground_truth/metabolic_power', '/ground_truth/activations')
"""What a muscle-driven plant (``opensim_arm26``) publishes beyond ``TRIAL_TOPICS``: the
muscles' metabolic power (Umberger 2010 probe, W) and activations; recorded when it runs."""
TRIAL_METADATA_KEY = 'exosuit.trial'
"""Bag custom data: the trial's configuration (JSON), as ``TrialConfig`` fields."""
RECORDER_METADATA_KEY = 'exosuit.recorder'
"""Bag custom data: the recorder's message counts and loss check (JSON)."""


def recorded_topic(namespace: str, topic: str) -> str:
    """Return the name ``topic`` has in a graph under ``namespace`` (what its recorder records)."""
    return topic if topic in GLOBAL_TOPICS else f'{namespace}{topic}'


@dataclass
class Recording:
    """Everything observed, keyed by sample stamp (a resent sample is stored once)."""

    joints: dict[int, JointSample] = field(default_factory=dict)
    human_torque: dict[int, float] = field(default_factory=dict)
    reference: dict[int, float] = field(default_factory=dict)
    estimates: dict[int, list[float]] = field(default_factory=dict)
    energy: dict[int, list[float]] = field(default_factory=dict)
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)
    metabolic_power: dict[int, float] = field(default_factory=dict)
    """The plant's true metabolic power (W), a muscle-driven back end only."""

    def add_diagnostics(self, name: str, values: dict[str, str]) -> None:
        """
        Keep each node's latest report, except that a report of a finished trial stays.

        The plant reports once when it finishes and at 1 Hz after; later reports can count a
        late command as stale, so the summary reads the one made at the end, whoever observes.
        """
        if self.diagnostics.get(name, {}).get('finished') == 'true':
            return
        self.diagnostics[name] = values


STREAMS: tuple[tuple[str, str, Callable[[Any], tuple[int, object]], str], ...] = (
    ('/ground_truth/joint_states', 'sensor_msgs/msg/JointState', stamped_joint_sample, 'joints'),
    ('/ground_truth/human_torque', 'geometry_msgs/msg/WrenchStamped', torque_from_msg,
     'human_torque'),
    ('/human/reference', 'sensor_msgs/msg/JointState', named_value_parser(ELBOW), 'reference'),
    ('/agc/estimate', 'sensor_msgs/msg/JointState', named_values_parser(ESTIMATE_NAMES),
     'estimates'),
    ('/metabolic/energy', 'sensor_msgs/msg/JointState', named_values_parser(ENERGY_NAMES),
     'energy'),
)
"""(topic, type, parser, ``Recording`` field) of every sample stream a recording keeps."""
MUSCLE_TRUTH_STREAMS: tuple[tuple[str, str, Callable[[Any], tuple[int, object]], str], ...] = (
    ('/ground_truth/metabolic_power', 'sensor_msgs/msg/JointState',
     named_value_parser('metabolic_power'), 'metabolic_power'),
)
"""The streams of ``MUSCLE_TRUTH_TOPICS`` a recording keeps (when the plant publishes them)."""
_PARSERS = {topic: (parse, attr) for topic, _, parse, attr in (*STREAMS, *MUSCLE_TRUTH_STREAMS)}
LEGACY_TOPICS = {'/ground_truth/joint_states': '/joint_states',
                 '/ground_truth/human_torque': '/human_torque'}
"""Truth topic → the measured topic that held the truth in bags recorded before it existed."""


def record_sample(rec: Recording, topic: str, msg: object) -> None:
    """
    Parse one sample message (an rclpy or a rosbags message) into ``rec``.

    Raises ``MalformedMessage`` like the parsers do.
    """
    parse, attr = _PARSERS[topic]
    stamp, value = parse(msg)
    getattr(rec, attr)[stamp] = value


def record_diagnostics(rec: Recording, msg: Any, prefix: str = '') -> None:
    """
    Record a DiagnosticArray's statuses into ``rec.diagnostics`` (values, message, stamp).

    With ``prefix`` (a graph in a namespace: ``left_arm/``), only the statuses of that graph's
    nodes, by their names without it; another graph on the domain is not this trial's.
    """
    for status in msg.status:
        if prefix:
            if not status.name.startswith(prefix):
                continue
            status.name = status.name[len(prefix):]
        values = {kv.key: kv.value for kv in status.values}
        values['_message'] = status.message
        values['_stamp'] = str(stamp_to_ns(msg.header.stamp))
        rec.add_diagnostics(status.name, values)


def record_message(rec: Recording, topic: str, msg: object) -> None:
    if topic == '/diagnostics':
        record_diagnostics(rec, msg)
    elif topic in _PARSERS:
        record_sample(rec, topic, msg)


def recording_from_bag(bag: Bag) -> Recording:
    """Return the ``Recording`` a live observer would have made of the trial in ``bag``."""
    rec = Recording()
    # A graph in a namespace (the trial's description says which): its topics under it.
    text = bag.custom_data.get(TRIAL_METADATA_KEY)
    ns = str(json.loads(text).get('namespace', '')) if text else ''
    # Where each stream is read from: a bag without the truth topics predates them.
    source = {f'{ns}{topic}': topic for topic in _PARSERS}
    for truth, measured in LEGACY_TOPICS.items():
        if f'{ns}{truth}' not in bag.topics and f'{ns}{measured}' in bag.topics:
            source[f'{ns}{measured}'] = source.pop(f'{ns}{truth}')
    prefix = f'{ns.strip("/")}/' if ns else ''
    for m in bag.messages:
        if m.topic == '/diagnostics':
            record_diagnostics(rec, decode(bag.topics[m.topic].msgtype, m.data), prefix)
        elif m.topic in source:
            record_sample(rec, source[m.topic], decode(bag.topics[m.topic].msgtype, m.data))
    return rec


def trial_metadata(bag: Bag) -> dict[str, object]:
    """Return the trial configuration stored in ``bag`` (``TrialConfig`` fields)."""
    text = bag.custom_data.get(TRIAL_METADATA_KEY)
    if text is None:
        raise ValueError(f'{bag.path} holds no trial description ({TRIAL_METADATA_KEY}); '
                         'was it recorded by exosuit-trial and closed?')
    return dict(json.loads(text))
