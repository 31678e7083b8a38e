# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The fault harness: real node processes on a domain of their own, a fake plant in this process.

`FakePlant` plays the plant in lockstep from the pure model, so a test can corrupt exactly what
the nodes receive, or add a second publisher beside it. A fault is *tried* when injected and
*survived* when the motor torque went to zero within the watchdog time (the node's own zero
answers: a step the node left unanswered does not count as its zero), no node process died,
and a diagnostic named the fault; the run prints the catalogue's tried/survived counts and
writes them for docs/safety.md (`conftest.pytest_terminal_summary`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib
import time
from typing import Any, TypeVar

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from exosuit_control.control.supervision import WatchdogSettings
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import (
    fill_acceleration,
    fill_joint_state,
    fill_torque,
    JointSample,
    stamp_to_ns,
)
from exosuit_control.trials.graph import isolated_domain, NodeGraph
from exosuit_sim.arm import ArmParams, gravity_torque
from exosuit_sim.plant import PlantModel
from geometry_msgs.msg import AccelStamped, WrenchStamped
from keyed import prove
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from waiting import spin_until

N = TypeVar('N', bound=Node)

MS_NS = 1_000_000
"""A millisecond in nanoseconds: one lockstep step at 1 kHz, as stamps count it."""
WATCHDOG_STEPS = WatchdogSettings.watchdog_steps
"""The nodes' default ``watchdog_steps``: the catalogue's pass criterion, from the package."""

FAULTS: dict[str, tuple[int, int]] = {}
"""The fault catalogue: fault -> (tried, survived); conftest.py prints and writes it."""


class FakePlant(Node):
    """The plant in lockstep, from the pure model; ``mutate`` may corrupt or drop messages."""

    def __init__(self, context: Context, payload: float = 3.0, controller: bool = False,
                 sensors: bool = True, key_file: Any = None) -> None:
        super().__init__('fake_plant', context=context)
        # controller=True: also play a GC controller on /assist_torque_cmd (cable-only tests),
        # holding the deployment key (key_file: the graph's) as the controller does.
        self.pub_assist = (self.create_publisher(WrenchStamped, '/assist_torque_cmd',
                                                 qos.COMMAND) if controller else None)
        self.prover = (prove(self, self.pub_assist, key_file) if controller else None)
        self.model = PlantModel(arm=ArmParams(payload_mass=payload))
        self.sample = self.model.initial()
        self.step = 0
        if sensors:  # sensors=False: only listen (beside a real plant, these would be rivals)
            self.pub_joint = self.create_publisher(JointState, '/joint_states', qos.STATE)
            self.pub_accel = self.create_publisher(AccelStamped, '/elbow/acceleration',
                                                   qos.STATE)
            self.pub_human = self.create_publisher(WrenchStamped, '/human_torque', qos.STATE)
        self.missed = 0
        self.commands: dict[int, float] = {}  # the first command of each step
        self.log: list[tuple[int, float]] = []  # every command, in arrival order
        self.diagnostics: dict[str, list[tuple[bytes, str, dict[str, str]]]] = {}
        self.offset = 0  # ns added to every stamp (a restarted plant: see restart())
        self.create_subscription(WrenchStamped, '/motor_torque_cmd', self._on_command,
                                 qos.COMMAND)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 qos.COMMAND)

    def _on_command(self, msg: WrenchStamped) -> None:
        stamp = stamp_to_ns(msg.header.stamp)
        self.commands.setdefault(stamp, msg.wrench.torque.z)
        self.log.append((stamp, msg.wrench.torque.z))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.diagnostics.setdefault(status.name, []).append(
                (status.level, status.message, {kv.key: kv.value for kv in status.values}))

    def errors(self, node: str) -> list[str]:
        return [m for level, m, _ in self.diagnostics.get(node, [])
                if level == DiagnosticStatus.ERROR]

    def last_report(self, node: str) -> dict[str, str]:
        reports = self.diagnostics.get(node)
        return reports[-1][2] if reports else {}

    def restart(self) -> None:
        """
        Start again from the initial state at stamp 0, as a restarted plant does.

        The commands of the first run are forgotten: their stamps come again.
        """
        self.sample, self.step = self.model.initial(), 0
        self.commands.clear()

    def publish(self, mutate: Callable[[dict], None] | None = None) -> int:
        s, stamp = self.sample, self.step * MS_NS
        msgs = {
            'human': fill_torque(WrenchStamped(), stamp, s.human_torque),
            'accel': fill_acceleration(AccelStamped(), stamp, s.acceleration),
            'joint': fill_joint_state(JointState(), JointSample(
                stamp, s.angle, s.velocity, s.assist_torque, s.motor_angle, s.motor_velocity,
                s.motor_torque)),
        }
        if self.pub_assist is not None:
            msgs['assist'] = fill_torque(WrenchStamped(), stamp,
                                         gravity_torque(s.angle, self.model.arm))
        if mutate is not None:
            mutate(msgs)
        for key, pub in (('human', self.pub_human), ('accel', self.pub_accel),
                         ('joint', self.pub_joint), ('assist', self.pub_assist)):
            if msgs.get(key) is not None and pub is not None:
                pub.publish(msgs[key])
        return stamp

    def run(self, executor, steps: int, mutate=None, timeout: float = 0.5,
            before: Callable[[int], None] | None = None) -> list[float | None]:
        """
        Step ``steps`` times in lockstep; return the motor torque of each step.

        None: no command came within ``timeout``, and the step ran with zero, as a motor driver
        would. ``before(stamp)`` runs before each step's sample goes out (a rival's turn).
        """
        torques: list[float | None] = []
        for _ in range(steps):
            if before is not None:
                before(self.step * MS_NS)
            stamp = self.publish(mutate)
            deadline, resend = time.monotonic() + timeout, time.monotonic() + 0.2
            while stamp not in self.commands:
                # Like arm_plant: resend a sample whose command has not come (start-up) and,
                # like a motor driver, apply zero for a command that never comes.
                if time.monotonic() > resend:
                    self.publish(mutate)
                    resend = time.monotonic() + 0.2
                if time.monotonic() > deadline:
                    self.missed += 1
                    break
                executor.spin_once(timeout_sec=0.01)
            torques.append(self.commands.get(stamp))
            self.step += 1
            self.sample = self.model.step(self.sample, torques[-1] or 0.0, 1e-3,
                                          time=self.step * 1e-3)
        return torques


@contextlib.contextmanager
def graph_and_context(nodes: dict[str, dict]) -> Iterator[tuple[NodeGraph, Context]]:
    with isolated_domain() as domain, NodeGraph(domain) as graph:
        for name, params in nodes.items():
            graph.start(name, params)
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        try:
            yield graph, ctx
        finally:
            rclpy.try_shutdown(context=ctx)


LOOP = {'agc_controller': {'gc.payload_mass': 3.0}, 'cable_transmission': {}}


@pytest.fixture
def loop() -> Iterator[tuple[NodeGraph, FakePlant, SingleThreadedExecutor]]:
    """Real controller and cable processes, the fake plant, 200 healthy steps already run."""
    with running_loop(LOOP) as running:
        yield running


@contextlib.contextmanager
def spinning(nodes: dict[str, dict], make: Callable[[Context], N]) -> Iterator[
        tuple[NodeGraph, N, SingleThreadedExecutor]]:
    """
    Start ``nodes`` (name -> parameters); yield with ``make(context)``'s node on an executor.

    Afterwards every node still on the executor is destroyed, and the executor shut down.
    """
    with graph_and_context(nodes) as (graph, ctx):
        node = make(ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        try:
            yield graph, node, executor
        finally:
            for each in list(executor.get_nodes()):
                executor.remove_node(each)
                each.destroy_node()
            executor.shutdown()


@contextlib.contextmanager
def running_loop(nodes: dict[str, dict]) -> Iterator[
        tuple[NodeGraph, FakePlant, SingleThreadedExecutor]]:
    """``loop`` with these nodes and parameters."""
    with spinning(nodes, FakePlant) as (graph, plant, executor):
        spin_until(executor, lambda: plant.count_subscribers('/joint_states') >= 2
                   and plant.pub_joint.get_subscription_count() >= 2
                   and plant.count_publishers('/motor_torque_cmd') >= 1, timeout=30,
                   what='the graph')
        plant.run(executor, 1, timeout=30)  # start-up: discovery, matching
        # AGC assists before any fault, so that a fault has something to stop: 200 steps, and
        # more while the transmission has not yet paired with the controller (its challenge
        # and the proof are answered between steps: on a loaded machine, a hundred steps
        # later at times) and re-armed after it (recovery_steps valid commands).
        healthy = plant.run(executor, 200, timeout=5)
        while not (healthy[-1] or 0.0) > 0.0 and len(healthy) < 2000:
            healthy += plant.run(executor, 50, timeout=5)
        assert plant.missed == 0
        assert (healthy[-1] or 0.0) > 0.0, f'no assistance after {len(healthy)} steps'
        yield graph, plant, executor


@contextlib.contextmanager
def tried(name: str) -> Iterator[None]:
    """Count a fault of the catalogue as tried, and as survived if the block passes."""
    count, ok = FAULTS.get(name, (0, 0))
    FAULTS[name] = (count + 1, ok)
    yield
    FAULTS[name] = (count + 1, ok + 1)


def zero_within_watchdog(torques: list[float | None]) -> None:
    """
    Assert zero at the motor within the watchdog time and nothing else after it.

    And the node's own zero answer within one step more.

    A step left unanswered (None) runs with zero at the motor (its own command timeout, as a
    driver's firmware does); that is zero at the motor, but not the node noticing the fault:
    the node must also answer zero itself, at the latest the step after its watchdog trips.
    """
    first_safe = next((i for i, t in enumerate(torques) if t is None or t == 0.0), None)
    assert first_safe is not None and first_safe <= WATCHDOG_STEPS, torques[:10]
    assert all(t is None or t == 0.0 for t in torques[first_safe:]), \
        f'torque came back: {torques}'
    answered = next((i for i, t in enumerate(torques) if t == 0.0), None)
    assert answered is not None and answered <= WATCHDOG_STEPS + 1, \
        f'the node never answered with zero itself: {torques[:10]}'


def named(executor, plant: FakePlant, node: str, words: tuple[str, ...]) -> None:
    """Wait until an ERROR diagnostic of ``node`` names the fault."""
    spin_until(executor, lambda: any(all(w in m for w in words) for m in plant.errors(node)),
               timeout=5.0,
               what=f'an ERROR diagnostic of {node} naming {words}: {plant.diagnostics}')


def survived(name: str, graph: NodeGraph, plant: FakePlant, executor,
             torques: list[float | None], node: str, words: tuple[str, ...]) -> None:
    """Record and check: zero within the watchdog time, every process alive, fault named."""
    with tried(name):
        zero_within_watchdog(torques)
        graph.check_alive()
        named(executor, plant, node, words)


def resumes(plant: FakePlant, executor,
            within: int = 4 * WatchdogSettings.recovery_steps) -> list[float | None]:
    """
    Run until assistance comes back, the fault gone; return the torques on the way.

    Assistance comes back once the fault is gone (the watchdog's recovery): run until it does, at
    most ``within`` steps (by default four times the nodes' default ``recovery_steps``, the
    healthy run the watchdog waits for, from the package).
    """
    torques: list[float | None] = []
    while not torques or not (torques[-1] or 0.0) > 0.0:
        if len(torques) >= within:
            last = {n: plant.diagnostics.get(n, [(b'', '', {})])[-1]
                    for n in ('agc_controller', 'cable_transmission')}
            raise AssertionError(f'assistance never resumed: {torques[-20:]}; the nodes '
                                 f'reported: {last}')
        torques += plant.run(executor, 10, timeout=2.0)
    return torques
