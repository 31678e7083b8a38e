# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The same sensor fault offline and through the node graph gives the same commands.

On each plant back end (``rigid_1dof``, ``opensim_arm26``).

The offline loop (``harness.offline.run_loop``) runs the nodes' own decisions
(``control.supervision``) and the motor guard; the plant's ``fault.*`` parameters inject the
same fault into the real graph (plant, controller and cable as processes, lockstep). Every
sample's first motor command (or its absence: the motor side then times out and applies zero)
and every sample the plant then produced must be the same to the last bit.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import stamp_to_ns
from exosuit_sim.arm import ArmParams
from exosuit_sim.faults import SensorFault
from exosuit_sim.plant_backend import PLANT_MODELS
from faultkit import graph_and_context
from geometry_msgs.msg import WrenchStamped
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from waiting import spin_until

MS_NS = 1_000_000
DURATION = 0.5


class Listener(Node):
    def __init__(self, context) -> None:
        super().__init__('listener', context=context)
        self.commands: dict[int, float] = {}
        self.samples: dict[int, tuple[float, float]] = {}
        self.command_sub = self.create_subscription(WrenchStamped, '/motor_torque_cmd',
                                                    self._on_command, qos.COMMAND)
        self.reports: dict[str, str] = {}
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, qos.COMMAND)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.reports[status.name] = status.message + ' ' + str(
                {kv.key: kv.value for kv in status.values if kv.value not in ('0',)
                 and not kv.key.startswith('published')})
        self.create_subscription(JointState, '/joint_states', self._on_joint, qos.OBSERVE)

    def _on_command(self, msg: WrenchStamped) -> None:
        self.commands.setdefault(stamp_to_ns(msg.header.stamp), msg.wrench.torque.z)

    def _on_joint(self, msg: JointState) -> None:
        self.samples.setdefault(stamp_to_ns(msg.header.stamp),
                                (msg.velocity[0], msg.effort[1]))


@pytest.mark.parametrize('fault', [
    SensorFault('human', 'not_finite', 0.2, 0.005),
    SensorFault('joint', 'not_finite', 0.2, 0.005),
    SensorFault('joint', 'drop', 0.2, 0.003),
], ids=lambda f: f'{f.stream} {f.kind}')
@pytest.mark.parametrize('plant_model', PLANT_MODELS)
def test_a_fault_offline_and_through_the_graph_gives_the_same_commands(
        fault, plant_model, request):
    if plant_model == 'opensim_arm26':
        request.getfixturevalue('arm26_model')  # fails saying how to install what it needs
    plant = {'duration': DURATION, 'min_subscribers': 3, 'payload_mass': 3.0, 'autostart': False,
             'plant.model': plant_model,
             # A sample nobody can answer (its joint state dropped) waits this long; any other
             # must never time out, however loaded the machine (lockstep: late is not lost).
             'command_timeout': 1.0 if fault.kind == 'drop' else 30.0,
             'fault.stream': fault.stream, 'fault.kind': fault.kind,
             'fault.start': fault.start, 'fault.duration': fault.duration}
    nodes = {'arm_plant': plant, 'agc_controller': {'gc.payload_mass': 3.0},
             # The cable's one wall-clock rule (a plant silent for this long) must not fire
             # while the plant waits out its timeouts: what is compared is sample-counted.
             'cable_transmission': {'silence_timeout': 30.0}}
    steps = round(DURATION * 1000)
    with graph_and_context(nodes) as (graph, ctx):
        listener = Listener(ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(listener)
        # Start the plant once the listener hears every node (commands are volatile).
        spin_until(executor, lambda: listener.command_sub.get_publisher_count() >= 1
                   and listener.count_subscribers('/joint_states') >= 3, timeout=30,
                   what='the graph')
        client = AsyncParameterClient(listener, 'arm_plant')
        spin_until(executor, client.services_are_ready, timeout=30, what='the plant')
        future = client.set_parameters([Parameter('autostart', value=True)])
        spin_until(executor, future.done, what='autostart')
        try:
            spin_until(executor, lambda: steps * MS_NS in listener.samples
                       and steps * MS_NS in listener.commands, timeout=60, what='the trial')
        except BaseException:
            print('last sample', max(listener.samples, default=None), 'last command',
                  max(listener.commands, default=None))
            for proc in graph.processes:
                print(proc.name, proc.log_tail(15))
            raise
        graph.check_alive()
        reports = listener.reports
        executor.remove_node(listener)
        listener.destroy_node()
    expected = run_loop(LoopConfig(controller='agc', arm=ArmParams(payload_mass=3.0),
                                   duration=DURATION, sensor_fault=fault,
                                   plant_model=plant_model))
    assert not all(expected.answered) or fault.kind == 'not_finite'
    # The listener's command reader may match the cable a moment after the plant started (a
    # volatile stream has no history; the listener seeing the cable's writer does not mean the
    # writer has seen the listener: 75 ms late once in CI): compare from the first command it
    # heard on, which must leave at least 50 steps before the fault.
    first = min(listener.commands)
    assert first // MS_NS <= round(fault.start * 1000) - 50, first
    zeros = 0
    last = steps
    if fault.kind == 'drop':
        # A dropped joint state leaves two streams of its sample, which DDS does not order
        # across topics; which of them comes first decides whether the controller answers the
        # sample at once or the plant times it out, and so whether recovery starts one step
        # earlier or later (seen under load: once in about five full runs, and two steps later
        # once, at load 5: each of the dropped samples may fall either way). Exact up to the
        # recovery; then it must come within that many steps of the offline loop's and hold.
        def resumed(commands: list[float | None], start: int) -> int:
            return next(k for k in range(start, steps + 1) if (commands[k] or 0.0) > 0.0)

        after = round((fault.start + fault.duration) * 1000)
        graph_cmds = [listener.commands.get(k * MS_NS) for k in range(steps + 1)]
        offline, graph_at = resumed(expected.motor_commands, after), resumed(graph_cmds, after)
        dropped = round(fault.duration * 1000)
        assert abs(graph_at - offline) <= dropped, (
            graph_at, offline, 'where they differ (step, graph, offline):',
            [(k, graph_cmds[k], expected.motor_commands[k]) for k in range(after, graph_at + 1)
             if graph_cmds[k] != expected.motor_commands[k]], 'the nodes:', reports)
        assert all(c is not None and 0.0 < c < 1.0 for c in graph_cmds[graph_at:])
        last = min(offline, graph_at) - 1
    for k in range(first // MS_NS, last + 1):
        want = expected.motor_commands[k] if expected.answered[k] else None
        assert listener.commands.get(k * MS_NS) == want, (
            f'sample {k}: graph '
            f'{[listener.commands.get(i * MS_NS) for i in range(k - 3, k + 3)]}, '
            f'offline {expected.motor_commands[k - 3:k + 3]}; the nodes: {reports}')
        zeros += want == 0.0
        if fault.affects('joint', k, 1e-3) and fault.kind == 'drop':
            assert k * MS_NS not in listener.samples
            continue
        sample = expected.samples[k]
        got = listener.samples[k * MS_NS]
        assert got == (sample.velocity, sample.motor_torque), f'sample {k}'
    assert zeros >= 100  # the fault tripped the chain, which then recovered
    assert expected.motor_commands[-1] > 0.0 and not math.isnan(expected.motor_commands[-1])
