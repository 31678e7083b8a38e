# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The real suit under attack: its processes with an observer, rogue answerers, sensor samples.

What test_attacks.py, test_impostors.py and test_overload.py share: ``running_suit`` (the real
plant, controller and cable processes, assisting, with an ``Observer`` of what the plant
applied), ``Rogue`` (a stand-in that answers every plant sample with a command of its own),
``stop`` (a node process ended by a signal), ``publish_triple`` and ``TruthPlant`` (the fake
plant of faultkit, sending samples by hand, the metabolic monitor's ground truth among them).
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import (
    fill_acceleration,
    fill_joint_state,
    fill_torque,
    JointSample,
    stamp_to_ns,
)
from exosuit_control.trials.graph import NodeGraph
from faultkit import FakePlant, LOOP, spinning
from geometry_msgs.msg import AccelStamped, WrenchStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from waiting import spin_until

MOTOR = '/motor_torque_cmd'
PLANT = {'duration': 0.0, 'min_subscribers': 3, 'payload_mass': 3.0,
         # With the cable gone nobody answers: keep stepping (with zero) instead of waiting.
         'command_timeout': 0.05}
"""The real plant's parameters in a suit under attack."""


def publish_triple(plant: FakePlant, stamp: int, angle: float = 0.0, velocity: float = 0.0,
                   accel: float = 0.0, human: float = 0.0) -> None:
    """One sample on the three sensor topics, from the plant's own publishers."""
    plant.pub_human.publish(fill_torque(WrenchStamped(), stamp, human))
    plant.pub_accel.publish(fill_acceleration(AccelStamped(), stamp, accel))
    plant.pub_joint.publish(fill_joint_state(JointState(), JointSample(
        stamp, angle, velocity, 0.0, 0.0, 0.0, 0.0)))


class Rogue(Node):
    """Answers every plant sample with a command of its own (``torque`` N·m on ``topic``)."""

    def __init__(self, context: Context, name: str = 'rogue', torque: float = 50.0,
                 topic: str = MOTOR) -> None:
        super().__init__(name, context=context)
        self.topic, self.torque = topic, torque
        self.pub = self.create_publisher(WrenchStamped, topic, qos.COMMAND)
        self.answered = 0
        self.first: int | None = None
        """The stamp of the first sample it answered."""
        self.create_subscription(JointState, '/joint_states', self._answer, qos.LOOP_INPUT)

    def _answer(self, msg: JointState) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        self.pub.publish(fill_torque(WrenchStamped(), stamp, self.torque))
        self.answered += 1
        if self.first is None:
            self.first = stamp


class Observer(Node):
    """What the plant applied (``/joint_states``: motor effort) and what it reports."""

    def __init__(self, context: Context) -> None:
        super().__init__('observer', context=context)
        self.samples: list[tuple[int, float, float]] = []  # stamp, τ_m applied, θ̇
        self.reports: list[tuple[bytes, str]] = []
        self.latest: dict[str, tuple[bytes, str, dict[str, str]]] = {}
        """Each node's newest status (level, message, values): what a failing test prints."""
        self.create_subscription(JointState, '/joint_states', self._on_joint, qos.OBSERVE)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, qos.COMMAND)

    def _on_joint(self, msg: JointState) -> None:
        self.samples.append((stamp_to_ns(msg.header.stamp), msg.effort[1], msg.velocity[0]))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        self.reports += [(s.level, s.message) for s in msg.status if s.name == 'arm_plant']
        for status in msg.status:
            self.latest[status.name] = (status.level, status.message,
                                        {kv.key: kv.value for kv in status.values})

    def plant_errors(self) -> list[str]:
        return [m for level, m in self.reports if level == DiagnosticStatus.ERROR]

    def assisted(self) -> bool:
        return any(t > 0.0 for _, t, _ in self.samples[-50:])


@contextlib.contextmanager
def observed_suit(nodes: dict[str, dict]) -> Iterator[
        tuple[NodeGraph, Observer, SingleThreadedExecutor]]:
    """Start ``nodes`` (name -> parameters), observe the plant; yield once the suit assists."""
    with spinning(nodes, Observer) as (graph, observer, executor):
        spin_until(executor, observer.assisted, timeout=60, what='the suit assisting')
        yield graph, observer, executor


def running_suit(plant: dict | None = None) -> contextlib.AbstractContextManager[
        tuple[NodeGraph, Observer, SingleThreadedExecutor]]:
    """Run the real plant (``PLANT``, ``plant`` on top), controller and cable, assisting."""
    return observed_suit({'arm_plant': {**PLANT, **(plant or {})}, **LOOP})


def stop(graph: NodeGraph, name: str, sig: int) -> None:
    """End the node process ``name`` with ``sig``; wait for it and forget it."""
    proc = next(p for p in graph.processes if p.name == name)
    proc.signal(sig)
    proc.popen.wait(timeout=15)
    graph.processes.remove(proc)
    proc.close()


class TruthPlant(FakePlant):
    """The fake plant publishing the ground truth, as the metabolic monitor reads it."""

    def __init__(self, context: Context) -> None:
        super().__init__(context, sensors=False)
        self.pub_joint = self.create_publisher(JointState, '/ground_truth/joint_states',
                                               qos.STATE)
        self.pub_human = self.create_publisher(WrenchStamped, '/ground_truth/human_torque',
                                               qos.STATE)
        self.pub_accel = self.create_publisher(AccelStamped, '/elbow/acceleration', qos.STATE)
        self.energy: list[JointState] = []
        self.create_subscription(JointState, '/metabolic/energy', self.energy.append, qos.STATE)

    def energy_at(self, stamp: int) -> bool:
        return bool(self.energy) and stamp_to_ns(self.energy[-1].header.stamp) == stamp

    def wait_for_monitor(self, executor: SingleThreadedExecutor) -> None:
        spin_until(executor, lambda: self.pub_joint.get_subscription_count() >= 1
                   and self.pub_human.get_subscription_count() >= 1, timeout=30,
                   what='the monitor')
