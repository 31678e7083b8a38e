# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Did a subscriber get every message that was published? The recorder's loss check (no ROS).

Publishers that count (``nodes.common.CountingNode``) report ``published <topic>`` in their
diagnostics. ``DeliveryCheck`` compares those reports with what was received:

* a topic is *checked* when one node publishes it (as far as the graph showed) and that node
  reports a count for it; ``/diagnostics`` is checked per reporting node, whose reports count
  themselves. Other topics (``/parameter_events``, written by every node and by rclpy itself)
  are only counted.
* the window runs from a publisher's first report that arrived to its last one: expected is the
  difference of the two counts, received what arrived after the first report. Messages sent
  before the first report (a recorder started late) are neither expected nor lost. In a trial
  nothing is published before the recorder is connected and reporting, so the window is all.
* ``lost`` = expected − received if positive: published and never received. ``unverified`` =
  received − expected if positive: sent after the publisher's last report, not yet vouched for.
  The count is complete when every checked topic has neither.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field

DIAGNOSTICS = '/diagnostics'
PUBLISHED_PREFIX = 'published '


@dataclass(frozen=True)
class Delivery:
    topic: str
    received: int
    """Every message received on the topic (or from the node, for ``/diagnostics``)."""
    checked: bool
    publisher: str = ''
    expected: int = 0
    """Reported published within the check window."""
    received_in_window: int = 0

    @property
    def lost(self) -> int:
        return max(0, self.expected - self.received_in_window) if self.checked else 0

    @property
    def unverified(self) -> int:
        return max(0, self.received_in_window - self.expected) if self.checked else 0

    def as_dict(self) -> dict[str, object]:
        return {**asdict(self), 'lost': self.lost, 'unverified': self.unverified}


def reported_counts(values: Mapping[str, str]) -> dict[str, int]:
    """Return the ``published <topic>`` entries of a diagnostics status, as {topic: count}."""
    counts = {}
    for key, value in values.items():
        if key.startswith(PUBLISHED_PREFIX):
            try:
                counts[key[len(PUBLISHED_PREFIX):]] = int(value)
            except ValueError:
                continue
    return counts


@dataclass
class _Window:
    first_count: int
    first_received: int
    last_count: int


@dataclass
class DeliveryCheck:
    received: dict[str, int] = field(default_factory=dict)
    diagnostics_received: dict[str, int] = field(default_factory=dict)
    publishers: dict[str, set[str]] = field(default_factory=dict)
    _windows: dict[tuple[str, str], _Window] = field(default_factory=dict)

    def on_message(self, topic: str) -> None:
        self.received[topic] = self.received.get(topic, 0) + 1

    def on_publishers(self, topic: str, nodes: Iterable[str]) -> None:
        """Note the nodes the graph shows publishing ``topic`` (accumulated: they come and go)."""
        self.publishers.setdefault(topic, set()).update(nodes)

    def on_report(self, node: str, counts: Mapping[str, int]) -> None:
        """Count a diagnostics array from ``node`` (after ``on_message('/diagnostics')``)."""
        self.diagnostics_received[node] = self.diagnostics_received.get(node, 0) + 1
        for topic, count in counts.items():
            received = (self.diagnostics_received[node] if topic == DIAGNOSTICS
                        else self.received.get(topic, 0))
            window = self._windows.get((node, topic))
            if window is None:
                self._windows[node, topic] = _Window(count, received, count)
            else:
                window.last_count = count

    def deliveries(self) -> dict[str, Delivery]:
        """Per topic (and ``/diagnostics from <node>``), what arrived against what was sent."""
        result = {}
        topics = set(self.received) | {t for _, t in self._windows}
        for topic in sorted(topics - {DIAGNOSTICS}):
            received = self.received.get(topic, 0)
            nodes = self.publishers.get(topic, set())
            window = self._windows.get((next(iter(nodes)), topic)) if len(nodes) == 1 else None
            if window is None:
                result[topic] = Delivery(topic, received, checked=False)
            else:
                result[topic] = Delivery(topic, received, True, next(iter(nodes)),
                                         window.last_count - window.first_count,
                                         received - window.first_received)
        for node, received in sorted(self.diagnostics_received.items()):
            key = f'{DIAGNOSTICS} from {node}'
            window = self._windows.get((node, DIAGNOSTICS))
            if window is None:
                result[key] = Delivery(key, received, checked=False)
            else:
                result[key] = Delivery(key, received, True, node,
                                       window.last_count - window.first_count,
                                       received - window.first_received)
        return result

    def awaiting_reports(self, topics: Iterable[str]) -> list[str]:
        """Topics of ``topics`` with one publisher that has not reported yet (no window)."""
        return [t for t in topics if len(nodes := self.publishers.get(t, set())) == 1
                and (next(iter(nodes)), t) not in self._windows]

    def complete(self) -> bool:
        """Every checked topic received exactly what its publisher reported sending."""
        return all(d.lost == 0 and d.unverified == 0 for d in self.deliveries().values())

    def lost(self) -> int:
        return sum(d.lost for d in self.deliveries().values())
