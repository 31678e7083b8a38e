# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The trial's observer: records what the graph publishes, for the summary (not an executable)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from exosuit_control.ros import qos
from exosuit_control.ros.nodes.common import MATCHED_PREFIX, subscribe_parsed
from exosuit_control.ros.recording import record_diagnostics, Recording, STREAMS
from exosuit_control.ros.typed_node import TypedNode
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.expand_topic_name import expand_topic_name
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState

__all__ = ['Recording', 'TrialObserver']
_MESSAGE_CLASSES = {'sensor_msgs/msg/JointState': JointState,
                    'geometry_msgs/msg/WrenchStamped': WrenchStamped}


DERIVED = {'/agc/estimate': 'agc_controller', '/metabolic/energy': 'metabolic_monitor',
           '/metabolic/activation': 'metabolic_monitor',
           '/metabolic/reserve_torque': 'metabolic_monitor'}
"""The streams derived from the plant's samples, and the node that writes each: their writers
answer samples, so they cannot wait for their readers as the plant does (``qos.STATE``)."""


class TrialObserver(TypedNode):
    """
    Observer of a trial: what the nodes publish, recorded in ``recording``.

    It subscribes to the plant's samples, the controller's estimate, the monitor's energy and
    ``/diagnostics`` (all reliable, observer depth) and records them in ``recording``.

    The streams and their parsing are ``exosuit_control.ros.recording``'s, the same that
    read a bag.
    A malformed message is counted in ``counts['malformed']`` and dropped.

    The operator console (``exosuit_control.console``) watches a graph through the same
    observer with its own ``streams`` (more topics), a ``recording`` that keeps only the newest
    sample of each stream, and a ``profile`` that lets DDS drop what it has no time for
    (``qos.CONSOLE``).
    """

    def __init__(self, context: Context | None = None, namespace: str = '',
                 name: str = 'trial_observer', recording: Any = None,
                 streams: Sequence[tuple[str, str, Callable[[Any], tuple[int, object]], str]]
                 = STREAMS, profile: QoSProfile | None = None,
                 cli_args: list[str] | None = None) -> None:
        super().__init__(name, context=context, namespace=namespace or None, cli_args=cli_args)
        self.recording = Recording() if recording is None else recording
        self.counts = {'malformed': 0}
        self._prefix = f'{self.get_namespace().strip("/")}/' if namespace else ''
        """Statuses of this graph's nodes in /diagnostics start with it; others are not ours."""
        # Raw subscriptions where conversions reads the stream's bytes (the wire fast path);
        # the topics relative, so in this node's namespace, as the graph's nodes name them.
        # The truth's joint state last: discovery announces a participant's readers in order,
        # so a plant that has matched that one (its min_subscribers) has seen the others too,
        # and waits for them. The derived streams' writers do not wait: ``derived_matched``.
        self.subs = [subscribe_parsed(self, _MESSAGE_CLASSES[msgtype], topic.lstrip('/'),
                                      profile or qos.OBSERVE,
                                      parse, getattr(self.recording, attr).__setitem__,
                                      self.counts)
                     for topic, msgtype, parse, attr in reversed(streams)]
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 qos.COMMAND)

    def connected(self) -> bool:
        """Every stream has at least one matched publisher."""
        return all(sub.get_publisher_count() > 0 for sub in self.subs)

    def derived_matched(self, recorded: bool, topics: Iterable[str] = DERIVED) -> bool:
        """
        Return whether the writer of each derived stream of ``topics`` has matched its readers.

        A reader cannot tell whether a writer has matched it yet, and what a volatile writer
        sends before it has is lost to that reader (``qos.STATE``): so the writer's node says
        how many it has matched (``matched <topic>`` in its status). Its readers are this
        observer (if it reads the topic), a recorder (if ``recorded``) and every other reader
        of the topic this node's graph shows that a volatile writer can match (a
        transient-local reader, which it never matches, would be waited for in vain).
        """
        own = {sub.topic_name for sub in self.subs}
        for topic in topics:
            name = expand_topic_name(topic.lstrip('/'), self.get_name(), self.get_namespace())
            status = self.recording.diagnostics.get(DERIVED[topic], {})
            matched = status.get(f'{MATCHED_PREFIX}{name}')
            shown = sum(1 for i in self.get_subscriptions_info_by_topic(name)
                        if i.qos_profile.durability != DurabilityPolicy.TRANSIENT_LOCAL)
            if matched is None or int(matched) < max((name in own) + recorded, shown):
                return False
        return True

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        record_diagnostics(self.recording, msg, self._prefix)
