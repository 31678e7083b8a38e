# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""metabolic_monitor: the human's metabolic power and energy, live from the graph."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from exosuit_control.control.safety import (
    InputLimits,
    REJECTED,
    RESYNC,
    SourceGate,
    StampGate,
    StampRules,
)
from exosuit_control.control.sync import StampJoin
from exosuit_control.params.metabolic_monitor import PARAMETERS
from exosuit_control.params.typed import MetabolicMonitorParameters
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import (
    MalformedMessage,
    named_values_out,
    reader,
    stamped_joint_sample,
    torque_from_msg,
    torque_out,
)
from exosuit_control.ros.inputs import Input
from exosuit_control.ros.nodes.common import CountingNode, diagnostics, Matches, Reports
from exosuit_control.ros.nodes.runner import run
from exosuit_control.ros.params import ParameterSet
from exosuit_sim.energy import (
    ENERGY_NAMES,
    EnergyAccumulator,
    make_energy_model,
)
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.expand_topic_name import expand_topic_name
from rclpy.timer import Timer
from sensor_msgs.msg import JointState


class MetabolicMonitorNode(CountingNode):
    """
    Metabolic monitor: Ė = Ḃ + Ȧ + Ṁ + Ṡ + Ẇ of the human's elbow muscles, per sample.

    Default model (``exosuit_sim.metabolics``): the six arm26 elbow muscles share τ_h by static
    optimisation (min Σa², exact closed form, a reserve torque takes what they cannot produce),
    Hill-type force–length–velocity, rigid tendon, Umberger 2010 or Bhargava 2004 heat and work
    rates. ``lumped`` is the first, joint-level model (``exosuit_sim.metabolic_lumped``).

    Subscribes (``qos.OBSERVE``, joined by stamp): ``/ground_truth/joint_states`` (elbow θ, θ̇)
    and ``/ground_truth/human_torque`` (τ_h, N·m): the human's true effort, whatever the
    sensors the controller works with (``arm_plant``'s ``sensors.*``).

    Publishes (``qos.STATE``: volatile; each writer's count of matched readers in /diagnostics,
    ``matched <topic>``, reported at once when it changes, ``nodes.common.CountingNode``):

    * ``/metabolic/energy`` sensor_msgs/JointState as a stamped, named array: names ``basal``,
      ``activation``, ``maintenance``, ``shortening``, ``work``, ``total``; ``position`` is each
      term's energy since the trial started (J), ``velocity`` its rate (W) — energy and power
      are exactly position and its derivative.
    * ``/metabolic/activation`` sensor_msgs/JointState: per-muscle activation (``position``, 0–1).
    * ``/metabolic/reserve_torque`` geometry_msgs/WrenchStamped: torque.z, the part of τ_h the
      muscles could not produce (N·m).
    * ``/diagnostics`` diagnostic_msgs/DiagnosticArray, ``qos.COMMAND``, 1 Hz and when a writer's
      matches change: counts; ERROR naming the topic when samples were dropped for a second
      publisher since the last report.

    Energy integrates the power of sample k over the step that ended at sample k, so the result
    depends only on the samples, never on how they were delivered or batched. With
    ``publish_rate_hz`` = 0 every sample is published; otherwise the newest at that wall rate.

    Bad input: malformed or non-finite messages are counted and dropped, so are implausible
    ones (``safety.InputLimits``: joint range, speed, torque — finite is not enough, the muscle
    model must never see θ = −1e308); a repeated stamp (plant resend) is ignored; a stamp more
    than ``max_stamp_jump`` after the newest is refused (``rejected_stamps``) unless the next
    sample continues from it, so one far-future stamp cannot end the integration, and a plant
    that restarts (stamps go back) is followed after two samples, its energy counting on.
    The truth is trusted from one publisher only (``safety.SourceGate``): while a second one is
    matched on either topic, every sample of that topic is dropped before its stamp is read
    (``rival_publishers``), so a rival can neither restart the integration (a stamp that goes
    back) nor feed it; the energy counts on once the rival is gone. A publisher replaced by
    another is followed (``publisher_changes``), as a restarted plant.
    A callback that fails is counted and logged (the node boundary); the monitor drives no
    torque, so nothing else needs to go safe.

    Parameters: see ``PARAMETERS``.
    """

    @property
    def params(self) -> MetabolicMonitorParameters:
        """Return the node's parameters, typed: a fresh frozen instance after each change."""
        return self.parameter_set.current

    def __init__(self, **node_options: object) -> None:
        super().__init__('metabolic_monitor', **node_options)
        self.parameter_set = ParameterSet(self, PARAMETERS, MetabolicMonitorParameters,
                                          on_change=self._retime)
        self.model = make_energy_model(self.params.model, self.params.body_mass,
                                       self.params.minimum_activation)
        self.energy = EnergyAccumulator(self.model)
        self._join = StampJoin(('joint', 'human'))
        rules = StampRules(max_jump_ns=round(self.params.max_stamp_jump * 1e9))
        self._stamps = {'joint': StampGate(rules), 'human': StampGate(rules)}
        self._last = -1
        """The stamp last integrated; -1 before the first (and after a restart)."""
        self.limits = InputLimits()
        self.counts = {'samples': 0, 'malformed': 0, 'stale': 0, 'implausible': 0,
                       'rejected_stamps': 0, 'restarts': 0}
        self._pub_energy = self.create_publisher(JointState, 'metabolic/energy', qos.STATE,
                                                 report_matches=True)
        self._pub_act = self.create_publisher(JointState, 'metabolic/activation', qos.STATE,
                                              report_matches=True)
        self._pub_reserve = self.create_publisher(WrenchStamped, 'metabolic/reserve_torque',
                                                  qos.STATE, report_matches=True)
        # The human torque first: discovery announces a participant's readers in order, so a
        # plant that has matched this node's joint-state reader (its ``min_subscribers``) has
        # seen the torque reader too, and waits for it (the topics are volatile).
        # The truth is trusted only from one publisher, the same one (``safety.SourceGate``):
        # a second publisher's samples are dropped before they reach the stamp gates, so a rival
        # can neither restart nor feed the integration.
        self._matches = Matches(self.inputs)
        self._sources: dict[str, tuple[Input, str, SourceGate]] = {}
        self._rival_reported = 0
        self._rival_reason = ''
        self.counts.update(rival_publishers=0, publisher_changes=0)
        for stream, msg_type, topic, parse in (
                ('human', WrenchStamped, 'ground_truth/human_torque', torque_from_msg),
                ('joint', JointState, 'ground_truth/joint_states', stamped_joint_sample)):
            read, raw = reader(parse)
            name = expand_topic_name(topic, self.get_name(), self.get_namespace())
            subscription = self.create_input(
                msg_type, topic, self._on_message(stream, read), qos.OBSERVE, raw=raw,
                steady=True, event_callbacks=self._matches.events(name))
            self._sources[stream] = (subscription, name, SourceGate(name))
        self._msgs = (JointState(), JointState(), WrenchStamped())
        self._timer: Timer | None = None
        self._retime(set())
        self.reports = Reports(self, self._publish_diagnostics)
        self._pub_diag = self.reports.publisher
        self.create_timer(1.0, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_message(self, stream: str, read: Callable[[Any], tuple[int, object]]
                    ) -> Callable[[Any], None]:
        total = self._matches.total

        def callback(msg: Any) -> None:
            subscription, topic, source = self._sources[stream]
            fault = source.check(subscription.get_publisher_count(), total[topic])
            if fault is not None:
                if fault.kind == 'rival_publisher':
                    self.counts['rival_publishers'] += 1
                    self._rival_reason = fault.message
                    return  # neither publisher is trusted while both are there
                self.counts['publisher_changes'] += 1  # the one publisher was replaced
            try:
                stamp, value = read(msg)
            except MalformedMessage:
                self.counts['malformed'] += 1
                return
            self._offer(stream, stamp, value)
        return callback

    def _publish_diagnostics(self) -> None:
        rivals = self.counts['rival_publishers']
        if rivals > self._rival_reported:  # samples dropped for a rival since the last report
            self._rival_reported = rivals
            report = diagnostics(self, f'{self._rival_reason}: samples dropped', self.counts,
                                 DiagnosticStatus.ERROR)
        else:
            report = diagnostics(self, 'ok', self.counts)
        self._pub_diag.publish(report)

    def _retime(self, changed: set[str]) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        rate = self.params.publish_rate_hz
        if rate > 0.0:
            self._timer = self.create_timer(1.0 / rate, self._publish,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _offer(self, stream: str, stamp: int, value: object) -> None:
        gate = self._stamps[stream]
        verdict = gate.check(stamp)
        if verdict == REJECTED:
            self.counts['rejected_stamps'] += 1
            return
        if verdict == RESYNC:
            # The stamps started again elsewhere (a restarted plant, or samples lost): what
            # happened in between is unknown, so the energy counts on from the next sample.
            self.counts['restarts'] += 1
            self._join.discard_after(stamp)
            self.energy.restart()
            self._last = -1
        if stamp <= self._last:
            if stamp < self._last:
                self.counts['stale'] += 1
            return
        joined = self._join.put(stream, stamp, value)
        if joined is None:
            return
        joint, torque = joined
        lim = self.limits
        if (lim.angle(joint.angle) or lim.velocity(joint.velocity)
                or lim.torque(torque, 'human torque')):
            self.counts['implausible'] += 1
            return
        self._last = stamp
        self.energy.add(stamp, joint.angle, joint.velocity, torque)
        self.counts['samples'] += 1
        if self._timer is None:
            self._publish()

    def _publish(self) -> None:
        e = self.energy
        if e.stamp_ns is None:
            return
        energy_msg, act_msg, reserve_msg = self._msgs
        self._pub_energy.publish(named_values_out(
            energy_msg, e.stamp_ns, ENERGY_NAMES, e.energy, e.rates))
        self._pub_act.publish(named_values_out(
            act_msg, e.stamp_ns, self.model.muscle_names, e.activations))
        self._pub_reserve.publish(torque_out(reserve_msg, e.stamp_ns, e.reserve_torque))


def main(args: list[str] | None = None) -> int:
    return run(MetabolicMonitorNode, args, PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())
