# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""trial_player: publishes a bag's topics again, at recorded timing or in lockstep."""

from __future__ import annotations

import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from exosuit_control.data.bags import Bag, BagMessage, read_bag, Topic
from exosuit_control.params.trial_player import PARAMETERS
from exosuit_control.params.typed import TrialPlayerParameters
from exosuit_control.ros import qos
from exosuit_control.ros.lockstep import Handshake, MISSED, RESEND
from exosuit_control.ros.nodes.common import (
    CountingNode,
    diagnostics,
    message_class,
    starts_with_time,
)
from exosuit_control.ros.nodes.runner import run
from exosuit_control.ros.params import ParameterError, ParameterSet
from exosuit_control.ros.wire import cdr_stamp
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosReliability

NOT_REPLAYED = ('/parameter_events', '/diagnostics', '/rosout')
"""Left out unless ``topics`` names them: each node publishes its own."""


def _split(text: str) -> list[str]:
    return text.replace(',', ' ').split()


def _replay_qos(topic: Topic) -> QoSProfile:
    """Return what the recorded publishers offered: reliable / transient-local where all did."""
    reliable = all(q.reliability == QosReliability.RELIABLE for q in topic.qos)
    latched = bool(topic.qos) and all(q.durability == QosDurability.TRANSIENT_LOCAL
                                      for q in topic.qos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=qos.OBSERVER_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def lockstep_steps(bag: Bag, topics: list[str],
                   start_offset_ns: int = 0) -> list[tuple[int, list[BagMessage]]]:
    """
    Return the messages of ``topics`` grouped by sample stamp, in stamp order.

    Each (topic, stamp) once (a resent sample is played once), recorded order within a stamp.
    """
    groups: dict[int, list[BagMessage]] = {}
    seen: set[tuple[str, int]] = set()
    for m in bag.messages:
        if m.topic not in topics:
            continue
        stamp = cdr_stamp(m.data)
        if stamp is None or (m.topic, stamp) in seen:
            continue
        seen.add((m.topic, stamp))
        groups.setdefault(stamp, []).append(m)
    first = min(groups, default=0)
    return [(s, groups[s]) for s in sorted(groups) if s >= first + start_offset_ns]


class TrialPlayerNode(CountingNode):
    """
    Trial player: publishes a bag's messages again, wire bytes as recorded.

    Publishes each played topic (renamed by ``remap``) with its recorded type, and the QoS its
    recorded publishers offered (reliable / transient-local where all of them did), depth
    ``qos.OBSERVER_DEPTH``; and ``/diagnostics`` diagnostic_msgs/DiagnosticArray,
    ``qos.COMMAND``, at 1 Hz and when it finishes: ``step``, ``steps``, ``finished``, ``missed``
    and the publication counts.

    * ``timed``: every message at its recorded time (receive time in the recording graph's
      time) relative to the first one played, divided by ``rate``, on this node's wall clock.
    * ``lockstep``: the played topics must carry sample stamps (a header, or a Clock). The
      player publishes every message of one stamp (each topic once, however often it was
      resent), then waits for ``lockstep_topic`` (subscribed ``qos.COMMAND``) stamped with it
      before the next stamp, publishing the stamp again every ``resend_period`` meanwhile (a
      node answers a resent sample without updating twice, as it does for the plant); after
      ``lockstep_timeout`` it counts the answer missed and goes on. The first stamp is resent
      until it is answered: a late answer then means discovery has not finished, not a loss.
      This is how ``exosuit-replay`` feeds recorded plant samples to a fresh controller.

    Starts when ``autostart`` is true and every subscriber the graph knows of (at least
    ``min_subscribers``) has matched each played topic; in lockstep also a publisher of
    ``lockstep_topic``.

    Bad input: a missing or unreadable bag, a selected topic the bag lacks, a malformed remap,
    lockstep on unstamped topics or on a topic that is also played refuse start-up (exit
    status 2); an answer with another stamp is counted ``stale`` and ignored.

    Parameters: see ``PARAMETERS``.
    """

    @property
    def params(self) -> TrialPlayerParameters:
        """Return the node's parameters, typed: a fresh frozen instance after each change."""
        return self.parameter_set.current

    def __init__(self, **node_options: object) -> None:
        super().__init__('trial_player', **node_options)
        self.parameter_set = ParameterSet(self, PARAMETERS, TrialPlayerParameters,
                                          on_change=self._retime)
        p = self.params
        try:
            self.bag = read_bag(p.bag)
        except (OSError, ValueError) as exc:
            raise ParameterError(f'trial_player: cannot read bag {p.bag!r}: {exc}') from None
        chosen = _split(p.topics) or [t for t in self.bag.topics if t not in NOT_REPLAYED]
        missing = [t for t in chosen if t not in self.bag.topics]
        if missing:
            raise ParameterError(f'trial_player: the bag has no {", ".join(missing)} '
                                 f'(it has {", ".join(sorted(self.bag.topics))})')
        self.remap: dict[str, str] = {}
        for rule in _split(p.remap):
            source, sep, target = rule.partition(':=')
            if not sep or not source or not target:
                raise ParameterError(f'trial_player: remap rules are FROM:=TO, got {rule!r}')
            self.remap[source] = target
        self.lockstep = p.mode == 'lockstep'
        self._handshake = Handshake(p.resend_period, p.lockstep_timeout, first_waits=True)
        self.counts = {'missed': 0, 'stale': 0, 'resends': 0}
        self.started = self.finished = False
        self.position = 0
        self._pubs: dict[str, Publisher] = {}
        for topic in chosen:
            info = self.bag.topics[topic]
            self._pubs[topic] = self.create_publisher(
                message_class(info.msgtype), self.remap.get(topic, topic), _replay_qos(info))
        offset_ns = round(p.start_offset * 1e9)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.lockstep:
            unstamped = [t for t in chosen
                         if not starts_with_time(message_class(self.bag.topics[t].msgtype))]
            answer = p.lockstep_topic
            if unstamped or answer in (self.remap.get(t, t) for t in chosen):
                raise ParameterError(
                    'trial_player: lockstep needs stamped topics other than lockstep_topic '
                    f'({", ".join(unstamped) or answer} cannot be played in lockstep)')
            self.steps = lockstep_steps(self.bag, chosen, offset_ns)
            answer_type = (self.bag.topics[answer].msgtype if answer in self.bag.topics
                           else 'geometry_msgs/msg/WrenchStamped')
            self._answer = self.create_subscription(
                message_class(answer_type), answer, self._on_answer, qos.COMMAND)
            self.create_timer(self._handshake.watch_period(), self._watch, clock=steady)
        else:
            played = [m for m in self.bag.messages if m.topic in self._pubs]
            start = min((m.timestamp for m in played), default=0) + offset_ns
            self.schedule = [m for m in played if m.timestamp >= start]
            self._t0_bag = self.schedule[0].timestamp if self.schedule else 0
            self._t0_wall = 0.0
            self._tick = self.create_timer(0.001, self._play_due, clock=steady)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', qos.COMMAND)
        self._start_timer = self.create_timer(0.01, self._try_start, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.get_logger().info(
            f'{p.mode} play of {len(chosen)} topics from {p.bag}: '
            f'{len(self.steps) if self.lockstep else len(self.schedule)} '
            f'{"samples" if self.lockstep else "messages"}')

    @property
    def total(self) -> int:
        return len(self.steps) if self.lockstep else len(self.schedule)

    def _connected(self) -> bool:
        for topic, pub in self._pubs.items():
            matched = pub.get_subscription_count()
            if (matched < self.params.min_subscribers
                    or matched < self.count_subscribers(self.remap.get(topic, topic))):
                return False
        return not self.lockstep or self._answer.get_publisher_count() > 0

    def _try_start(self) -> None:
        if self.started or not self.params.autostart or not self._connected():
            return
        self._start_timer.cancel()
        self.started = True
        self.get_logger().info('started')
        if self.lockstep:
            self._send_step()
        else:
            self._t0_wall = time.perf_counter()
            self._play_due()

    # -- timed ----------------------------------------------------------------------------------
    def _play_due(self) -> None:
        if not self.started or self.finished:
            return
        elapsed_ns = (time.perf_counter() - self._t0_wall) * 1e9 * self.params.rate
        while (self.position < len(self.schedule)
               and self.schedule[self.position].timestamp - self._t0_bag <= elapsed_ns):
            m = self.schedule[self.position]
            self._pubs[m.topic].publish(m.data)
            self.position += 1
        if self.position >= len(self.schedule):
            self._finish()

    def _retime(self, changed: set[str]) -> None:
        self._handshake.resend_period = self.params.resend_period
        self._handshake.timeout = self.params.lockstep_timeout

    # -- lockstep -------------------------------------------------------------------------------
    def _send_step(self, resend: bool = False) -> None:
        if self.position >= len(self.steps):
            self._finish()
            return
        for m in self.steps[self.position][1]:
            self._pubs[m.topic].publish(m.data)
        if resend:
            self._handshake.resent(time.perf_counter())
        else:
            self._handshake.sent(time.perf_counter())

    def _on_answer(self, msg: Any) -> None:
        if not self.started or self.finished:
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp != self.steps[self.position][0]:
            self.counts['stale'] += 1
            return
        self.position += 1
        self._send_step()

    def _watch(self) -> None:
        if not self.started or self.finished:
            return
        # The first sample is resent until it is answered (Handshake.first_waits).
        due = self._handshake.due(time.perf_counter())
        if due == MISSED:
            self.counts['missed'] += 1
            self.position += 1
            self._send_step()
        elif due == RESEND:
            self.counts['resends'] += 1
            self._send_step(resend=True)

    # -- status ---------------------------------------------------------------------------------
    def _finish(self) -> None:
        if self.finished:
            return
        self.finished = True
        if not self.lockstep:
            self._tick.cancel()
        self.get_logger().info(f'finished: {self.position} of {self.total}, counts {self.counts}')
        self._publish_diagnostics()
        if self.params.exit_when_done:
            self._exit_timer = self.create_timer(self.params.exit_grace, self._exit,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _exit(self) -> None:
        self._exit_timer.cancel()
        if self.params.exit_when_done:  # unless turned off during the grace
            self.get_logger().info('exiting: the play has finished (exit_when_done)')
            self.request_exit()

    def _publish_diagnostics(self) -> None:
        state = 'finished' if self.finished else ('playing' if self.started else 'waiting')
        self._pub_diag.publish(diagnostics(self, state, {
            'step': self.position, 'steps': self.total,
            'finished': str(self.finished).lower(), **self.counts}))


def main(args: list[str] | None = None) -> int:
    return run(TrialPlayerNode, args, PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())
