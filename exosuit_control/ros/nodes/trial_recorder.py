# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""trial_recorder: records topics of the graph into a rosbag2 bag, wire bytes as received."""

from __future__ import annotations

from datetime import datetime
import json
from pathlib import Path
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from exosuit_control.data.bag_process import BagProcess, ChildBag
from exosuit_control.data.bags import BagWriter, qos_profile, Topic
from exosuit_control.data.delivery import DeliveryCheck, reported_counts
from exosuit_control.params.trial_recorder import PARAMETERS
from exosuit_control.params.typed import TrialRecorderParameters
from exosuit_control.ros.nodes.common import (
    CountingNode,
    diagnostics,
    message_class,
    Reports,
    starts_with_time,
)
from exosuit_control.ros.nodes.runner import run
from exosuit_control.ros.params import ParameterError, ParameterSet
from exosuit_control.ros.recording import DEFAULT_TOPICS, RECORDER_METADATA_KEY
from exosuit_control.ros.wire import cdr_stamp
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.topic_endpoint_info import TopicEndpointInfo

UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'


def _record_qos(infos: list[TopicEndpointInfo], depth: int) -> QoSProfile:
    """Reliable / transient-local only if every publisher offers it, so every one matches."""
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _can_match(info: TopicEndpointInfo, reader: QoSProfile) -> bool:
    offered = info.qos_profile
    return not ((reader.reliability == ReliabilityPolicy.RELIABLE
                 and offered.reliability != ReliabilityPolicy.RELIABLE)
                or (reader.durability == DurabilityPolicy.TRANSIENT_LOCAL
                    and offered.durability != DurabilityPolicy.TRANSIENT_LOCAL))


class TrialRecorderNode(CountingNode):
    """
    Trial recorder: writes the chosen topics to a rosbag2 bag (``rosbags``, version 9).

    Subscribes to each topic of ``topics`` once a publisher of it appears in the graph, raw
    (the bag holds the CDR bytes as they arrived, nothing re-serialised), with the type the
    graph shows and a QoS every publisher can match: reliable and transient-local only where
    all publishers offer that (a transient-local reader would not match a volatile writer), depth
    ``history_depth``. The bag records the publishers' offered QoS per topic.

    Timestamps are this node's clock at receipt: the graph's time, i.e. sim time with
    ``use_sim_time`` (lockstep trials set it), wall time otherwise; they never decrease.

    Publishes ``/diagnostics`` diagnostic_msgs/DiagnosticArray, ``qos.COMMAND``, at 1 Hz, to a
    new reader (``common.Reports``) and when its state changes (complete again with the
    newest stamps moved on is a change): ``connected`` (every topic subscribed and matched
    with every publisher), ``ready`` (connected, and each topic's publisher has
    reported its count once), ``complete`` (every checked topic received exactly what its
    publisher reports sending, see ``exosuit_control.data.delivery``), ``lost``,
    ``unverified``, ``recorded``, and per topic ``recorded <topic>`` and ``newest <topic>``
    (newest header stamp, ns).

    Closing (SIGINT, SIGTERM, node destruction) first takes in what is still queued or on its way
    (``drain_on_stop``: until nothing came for 50 ms, at most 1 s), then writes the bag's index
    and ``metadata.yaml`` with custom data ``exosuit.recorder``: per-topic received / expected /
    lost / unverified, logged too. Every ``flush_period`` the bag is flushed (an MCAP chunk
    closed, an sqlite3 transaction committed), so a SIGKILL leaves everything up to the last
    flush readable (``exosuit_control.data.bags.read_bag``, ``recover``).

    Made in another program's process (``bags``: a ``data.bag_process.BagProcess``, as a trial
    in-process does), it writes its bags in that child process instead of its own thread: the
    same bags, but the loop beside it in the process pays a list append per message, not the
    MCAP record (``TrialRecorderNode(..., bags=BagProcess())``).

    Bad input: a ``path`` that exists, unknown ``storage`` or bad ``custom_data`` JSON refuse
    start-up (exit status 2); a topic whose publishers disagree on its type is not recorded
    (warned); a publisher whose QoS cannot match the reader chosen earlier is warned about.

    Parameters: see ``PARAMETERS``.
    """

    drain_on_stop = True
    """On SIGINT/SIGTERM the executable spins on until the queues are empty (``runner``)."""

    @property
    def bags(self) -> BagProcess | None:
        """Return the child process that writes the bags, if given one (else: this process)."""
        return self._bags

    @property
    def params(self) -> TrialRecorderParameters:
        """Return the node's parameters, typed: a fresh frozen instance after each change."""
        return self.parameter_set.current

    def __init__(self, bags: BagProcess | None = None, **node_options: object) -> None:
        super().__init__('trial_recorder', **node_options)
        self._bags = bags
        self.writer: BagWriter | ChildBag | None = None
        self.parameter_set = ParameterSet(self, PARAMETERS, TrialRecorderParameters,
                                          on_change=self._rotate, combined=self._check_rotation)
        p = self.params
        self.topics = tuple(p.topics.replace(',', ' ').split()) or DEFAULT_TOPICS
        custom = _custom_data(p.custom_data)
        if isinstance(custom, str):
            raise ParameterError(f'trial_recorder: {custom}')
        path = Path(p.path or f'bag_{datetime.now():%Y%m%d-%H%M%S}')
        if path.exists():
            raise ParameterError(f'trial_recorder: {path} exists; a bag is never overwritten')
        self._ticks, self._slow = 0, max(1, round(1.0 / p.discovery_period))
        # Looked from _discover, not from a 50 ms timer of its own: the drain on stop ends
        # once nothing came for 50 ms, which such a timer would never let happen.
        self.reports = Reports(self, self._publish_status, timer=False)
        self._pub_diag = self.reports.publisher
        self._warned: set[str] = set()
        self._open(path, custom)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p.discovery_period, self._discover, clock=steady)
        self.create_timer(p.flush_period, self._flush, clock=steady)
        self.create_timer(1.0, self._publish_status, clock=steady)
        self._discover()

    def _open(self, path: Path, custom: dict[str, str]) -> None:
        """Start a bag at ``path``: what the recorder knows of the graph starts afresh too."""
        self.path = path
        custom_data = {str(k): str(v) for k, v in custom.items()}
        self.writer = (BagWriter(path, self.params.storage, custom_data) if self._bags is None
                       else self._bags.new_bag(path, self.params.storage, custom_data))
        self.check = DeliveryCheck()
        self._subs: dict[str, Subscription] = {}
        self.newest: dict[str, int] = {}
        self._qos: dict[str, QoSProfile] = {}
        self._unnamed: set[str] = set()
        self._stamped: set[str] = set()
        self._state: tuple[bool, bool, bool, tuple[tuple[str, int], ...]] | None = None
        self._running: dict[str, bool] = {}
        """Per plant (``.../arm_plant``) status: whether its newest report says it steps."""
        self.get_logger().info(f'recording {len(self.topics)} topics to {path} '
                               f'({self.params.storage})')

    def _check_rotation(self, proposed: TrialRecorderParameters) -> str | None:
        """Why a new ``path`` or ``custom_data`` is refused, or None (start-up: checked there)."""
        if not hasattr(self, 'path'):
            return None
        custom = _custom_data(proposed.custom_data)
        if isinstance(custom, str):
            return custom
        new = proposed.path
        if new == self.params.path:
            return None
        running = sorted(name for name, steps in self._running.items() if steps)
        if self.writer is not None and running:
            return (f'path: {", ".join(running)} reports a trial running, which this bag '
                    'records; a new bag once it has finished')
        if new and Path(new).exists():
            return f'path: {new} exists; a bag is never overwritten'
        return None

    def _rotate(self, changed: set[str]) -> None:
        """Close the bag (and its subscriptions) on a new ``path``; open the next unless ''."""
        if 'path' not in changed:
            return
        self.close()
        for sub in self._subs.values():
            self.destroy_subscription(sub)
        self._subs = {}
        if self.params.path:
            custom = _custom_data(self.params.custom_data)
            assert isinstance(custom, dict)  # checked before it was applied
            self._open(Path(self.params.path), custom)
            self._discover()
        else:
            self.path = Path()
        self._publish_status()

    # -- graph ----------------------------------------------------------------------------------
    def _discover(self) -> None:
        self.reports.look()
        if self.writer is None:  # closed, no next bag: nothing to subscribe to
            return
        # Once connected, a look a second is enough (publishers that come later still match).
        self._ticks += 1
        if self._state is not None and self._state[0] and self._ticks % self._slow:
            self._update_state()
            return
        for topic in self.topics:
            try:
                infos = self.get_publishers_info_by_topic(topic)
            except ValueError:  # rclpy cannot express a leaving endpoint's QoS; look again later
                continue
            if not infos:
                continue
            # Until a participant's node names arrive, rmw calls its endpoints' node unknown.
            # Publishers by the name their /diagnostics status has (namespace/node).
            named = [i for i in infos if i.node_name not in (UNKNOWN_NODE, '')]
            known = {f'{i.node_namespace.rstrip("/")}/{i.node_name}'.lstrip('/') for i in named}
            self.check.on_publishers(topic, known)
            if len(named) < len(infos):
                self._unnamed.add(topic)
            else:
                self._unnamed.discard(topic)
            if topic not in self._subs:
                self._subscribe(topic, infos)
            elif topic in self._qos:
                for info in infos:
                    if not _can_match(info, self._qos[topic]):
                        self._warn(f'{topic} {info.node_name}', (
                            f'{topic}: {info.node_name} offers a QoS the reader of the recorder '
                            'cannot match; its messages are not recorded'))
        self._update_state()

    def _update_state(self) -> None:
        # Complete again with the newest stamps moved on (a trial's end) is news too; not what
        # it received (its own status comes back on /diagnostics: that would never end).
        complete = self.check.complete()
        state = (self.connected(), self.ready(), complete,
                 tuple(sorted(self.newest.items())) if complete else ())
        if state != self._state:
            self._state = state
            self._publish_status()

    def _subscribe(self, topic: str, infos: list[TopicEndpointInfo]) -> None:
        types = {i.topic_type for i in infos}
        if len(types) != 1:
            self._warn(topic, f'{topic}: publishers disagree on the type ({sorted(types)}); '
                       'not recorded')
            return
        msgtype = types.pop()
        profile = _record_qos(infos, self.params.history_depth)
        offered = tuple(qos_profile(
            i.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL) for i in infos)
        assert self.writer is not None
        self.writer.add_topic(Topic(topic, msgtype, offered))
        msg_class = message_class(msgtype)
        if starts_with_time(msg_class) and topic != '/diagnostics':
            self._stamped.add(topic)
        self._qos[topic] = profile
        self._subs[topic] = self.create_subscription(
            msg_class, topic, self._receiver(topic), profile, raw=True)

    def _warn(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def connected(self) -> bool:
        """Every topic subscribed, and matched with every publisher the graph shows."""
        if self._unnamed:
            return False
        for topic in self.topics:
            sub = self._subs.get(topic)
            if sub is None:
                return False
            if sub.get_publisher_count() < self.count_publishers(topic):
                return False
        return True

    def ready(self) -> bool:
        """Return whether connected and every single-publisher topic's publisher reported once."""
        return (self.writer is not None and self.connected()
                and not self.check.awaiting_reports(self.topics))

    # -- messages -------------------------------------------------------------------------------
    def _receiver(self, topic: str) -> Any:
        stamped = topic in self._stamped
        diagnostics_topic = topic == '/diagnostics'
        # The clock's own handle, as Clock.now reads it, without a Time made each message:
        # ~3 µs of the ~6 this takes in the loop's thread when the recorder is in-process.
        clock = self.get_clock().handle

        def receive(data: bytes) -> None:
            writer = self.writer
            if writer is None:
                return
            with clock:
                now = clock.get_now().nanoseconds
            writer.write(topic, now, data)
            self.check.on_message(topic)
            if stamped:
                stamp = cdr_stamp(data)
                if stamp is not None and stamp > self.newest.get(topic, -1):
                    self.newest[topic] = stamp
            elif diagnostics_topic:
                self._on_diagnostics(data)
        return receive

    def _on_diagnostics(self, data: bytes) -> None:
        try:
            msg = deserialize_message(data, DiagnosticArray)
        except Exception:  # noqa: BLE001 - a malformed array is recorded, just not read
            return
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            self.check.on_report(status.name, reported_counts(values))
            if status.name.split('/')[-1] == 'arm_plant':
                self._running[status.name] = (values.get('finished') == 'false'
                                              and values.get('step', '0') != '0')
        # A report can make the recorder ready or complete: said now, not at the next look.
        self._update_state()

    def _flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()

    # -- status ---------------------------------------------------------------------------------
    def _publish_status(self) -> None:
        if not self.context.ok():
            return
        deliveries = self.check.deliveries()
        values: dict[str, object] = {
            'path': self.path if self.writer is not None else '',
            'connected': str(self.connected()).lower(),
            'ready': str(self.ready()).lower(),
            'complete': str(all(d.lost == 0 and d.unverified == 0
                                for d in deliveries.values())).lower(),
            'lost': sum(d.lost for d in deliveries.values()),
            'unverified': sum(d.unverified for d in deliveries.values()),
            'recorded': sum(self.check.received.values()),
        }
        for topic in self.topics:
            values[f'recorded {topic}'] = self.check.received.get(topic, 0)
        for topic, stamp in sorted(self.newest.items()):
            values[f'newest {topic}'] = stamp
        self._pub_diag.publish(diagnostics(self, 'recording', values))

    def close(self) -> None:
        """Finish the bag: index, summary, ``metadata.yaml`` with the delivery check."""
        if self.writer is None:
            return
        writer, self.writer = self.writer, None
        deliveries = self.check.deliveries()
        report = {'complete': all(d.lost == 0 and d.unverified == 0
                                  for d in deliveries.values()),
                  'lost': sum(d.lost for d in deliveries.values()),
                  'topics': {k: d.as_dict() for k, d in deliveries.items()}}
        try:
            writer.close({RECORDER_METADATA_KEY: json.dumps(report, sort_keys=True)})
        except Exception as failed:  # noqa: BLE001 - a bag that cannot be closed ends no node
            self._say(f'could not close {self.path}: {failed}; it is left unfinished, readable '
                      'up to its last flush (exosuit_control.data.bags.read_bag, recover)',
                      warning=True)
            return
        checked = [d for d in deliveries.values() if d.checked]
        self._say(f'closed {self.path}: {sum(writer.counts.values())} messages on '
                  f'{len(writer.counts)} topics; {len(checked)} checked against their '
                  f'publishers, lost {report["lost"]}, '
                  f'unverified {sum(d.unverified for d in checked)}')
        for d in checked:
            if d.lost:
                self._say(f'{d.topic}: lost {d.lost} of {d.expected} messages', warning=True)

    def _say(self, text: str, warning: bool = False) -> None:
        # Closing usually follows a shutdown by signal, when the logger can no longer publish to
        # /rosout (and says so on every line); stderr then.
        if self.context.ok():
            # Two call sites: rclpy refuses one site logging at two severities.
            if warning:
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text)
        else:
            print(f'[{"WARN" if warning else "INFO"}] [{self.get_name()}]: {text}',
                  file=sys.stderr)

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def _custom_data(text: str) -> dict[str, Any] | str:
    """Return ``custom_data`` parsed, or why it is refused."""
    try:
        custom = json.loads(text) if text else {}
    except json.JSONDecodeError as exc:
        return f'custom_data is not JSON: {exc}'
    if not isinstance(custom, dict):
        return 'custom_data must be a JSON object'
    return custom


def main(args: list[str] | None = None) -> int:
    return run(TrialRecorderNode, args, PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())
