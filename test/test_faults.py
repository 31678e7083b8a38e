# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Fault catalogue: every fault against the real node processes ends in zero motor torque.

Each test starts real `agc_controller` / `cable_transmission` (and, where the fault needs it,
`arm_plant`) processes on a ROS domain of its own. `FakePlant` plays the plant in lockstep from
the pure model inside the test process, so a test can corrupt exactly what the nodes receive.
A fault is *tried* when injected and *survived* when the motor torque went to zero within the
watchdog time, no node process died, and a diagnostic named the fault. The run prints the
catalogue's tried/survived counts (see `conftest.pytest_terminal_summary`).
"""

from __future__ import annotations

import math
import os
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from exosuit_control.ros import qos
from exosuit_sim.plant_backend import PLANT_MODELS
from faultkit import (
    FakePlant,
    FAULTS,
    graph_and_context,
    LOOP,
    MS_NS,
    resumes,
    running_loop,
    survived,
    tried,
    WATCHDOG_STEPS,
)
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from waiting import spin_until


@pytest.fixture(scope='module')
def one_loop():
    """One controller and cable for the transient faults below: each must leave them assisting."""
    with running_loop(LOOP) as running:
        yield running


@pytest.fixture
def shared_loop(one_loop):
    """
    ``faultkit.loop``, shared: the nodes back to assisting after the last test's fault.

    The graph is started once for the module's transient faults (a message corrupted, a stream
    paused, a burst: nothing left behind), not once per fault: the same nodes survive every
    fault in turn, which a fresh graph per fault does not show either. Before each test:
    assistance back (the last fault gone) and both nodes reporting OK again, then the plant's
    diagnostics forgotten, so that the fault a test names is its own.
    """
    graph, plant, executor = one_loop
    graph.check_alive()
    resumes(plant, executor)
    nodes = ('agc_controller', 'cable_transmission')

    def reporting_ok():
        return all(plant.diagnostics.get(n) and plant.diagnostics[n][-1][0] == DiagnosticStatus.OK
                   for n in nodes)

    caught_up_with_a_new_report(plant, executor, nodes)
    # Not OK in that report: step until each says OK (at once on a change), within a deadline.
    deadline = time.monotonic() + 10.0
    while not reporting_ok() and time.monotonic() < deadline:
        plant.run(executor, 10, timeout=2.0)
    # Not OK again: the last fault is not over, and the next test's would be mistaken for it.
    assert reporting_ok(), {n: plant.diagnostics.get(n, [])[-1:] for n in nodes}
    plant.diagnostics.clear()
    yield one_loop


def caught_up_with_a_new_report(plant, executor, nodes, timeout=10.0):
    """
    Return once the plant holds a report of each of ``nodes`` made after this call began.

    A new reader of /diagnostics makes each node report within 50 ms (``common.Reports``), not
    up to its 1 s period later; once the plant's own reader has that report too, it has every
    report sent before it (one writer, reliable, in order): none of an earlier fault still on
    its way. Past ``timeout`` the caller's wait goes on by the nodes' periods.
    """
    fresh: dict[str, dict[str, str]] = {}

    def heard(msg: DiagnosticArray) -> None:
        for status in msg.status:
            fresh.setdefault(status.name, {kv.key: kv.value for kv in status.values})

    reader = plant.create_subscription(DiagnosticArray, '/diagnostics', heard, qos.COMMAND)
    try:
        deadline = time.monotonic() + timeout

        def held(node: str) -> bool:
            return node in fresh and any(values == fresh[node]
                                         for *_, values in plant.diagnostics.get(node, []))

        while time.monotonic() < deadline and not all(held(n) for n in nodes):
            executor.spin_once(timeout_sec=0.01)
    finally:
        plant.destroy_subscription(reader)


FIELDS = {
    'elbow position': lambda m, v: m['joint'].position.__setitem__(0, v),
    'elbow velocity': lambda m, v: m['joint'].velocity.__setitem__(0, v),
    'elbow effort': lambda m, v: m['joint'].effort.__setitem__(0, v),
    'motor velocity': lambda m, v: m['joint'].velocity.__setitem__(1, v),
    'acceleration': lambda m, v: setattr(m['accel'].accel.angular, 'z', v),
    'human torque': lambda m, v: setattr(m['human'].wrench.torque, 'z', v),
}


@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf], ids=['nan', 'inf', '-inf'])
@pytest.mark.parametrize('field', list(FIELDS))
def test_non_finite_input(shared_loop, field, value):
    graph, plant, executor = shared_loop
    torques = plant.run(executor, 5, mutate=lambda m: FIELDS[field](m, value))
    node = 'agc_controller' if field in ('acceleration', 'human torque') else 'cable_transmission'
    if field == 'elbow effort':
        node = 'agc_controller'
    survived(f'{field} = {value}', graph, plant, executor, torques, node, ('not finite',))


@pytest.mark.parametrize('field,value,words', [
    ('elbow position', 3.5, ('elbow angle',)),
    ('elbow position', -1.5, ('elbow angle',)),
    ('elbow velocity', 1e4, ('elbow velocity',)),
])
def test_implausible_input(shared_loop, field, value, words):
    graph, plant, executor = shared_loop
    torques = plant.run(executor, 5, mutate=lambda m: FIELDS[field](m, value))
    survived(f'{field} = {value:g}', graph, plant, executor, torques, 'cable_transmission',
             words)


def test_stale_joint_state(shared_loop):
    graph, plant, executor = shared_loop
    torques = plant.run(executor, 5, mutate=lambda m: m.__setitem__('joint', None))
    survived('stale joint state', graph, plant, executor, torques, 'agc_controller',
             ('/joint_states stale',))


def test_stale_command(shared_loop):
    """The controller freezes (SIGSTOP): its commands stop coming."""
    graph, plant, executor = shared_loop
    controller = next(p for p in graph.processes if p.name == 'agc_controller')
    os.kill(controller.pid, signal.SIGSTOP)
    try:
        torques = plant.run(executor, 2 * WATCHDOG_STEPS + 2)
        survived('stale command', graph, plant, executor, torques, 'cable_transmission',
                 ('input stale',))
    finally:
        os.kill(controller.pid, signal.SIGCONT)


def test_second_publisher_on_assist_torque_cmd(loop):
    graph, plant, executor = loop
    rival = plant.create_publisher(WrenchStamped, '/assist_torque_cmd', qos.COMMAND)
    spin_until(executor, lambda: rival.get_subscription_count() >= 1, what='the rival')
    # The fault begins for the cable when its own subscription has matched the rival (DDS
    # matching is not symmetric in time): step until then, within a bound.
    before = []
    while not before or before[-1] != 0.0:
        assert len(before) < 500, 'the cable never noticed the rival publisher'
        before += plant.run(executor, 1)
    torques = plant.run(executor, 5)
    survived('second publisher on /assist_torque_cmd', graph, plant, executor, torques,
             'cable_transmission', ('publishers on /assist_torque_cmd',))


def test_second_publisher_on_motor_torque_cmd(loop):
    graph, plant, executor = loop
    plant.create_publisher(WrenchStamped, '/motor_torque_cmd', qos.COMMAND)
    spin_until(executor, lambda: plant.count_publishers('/motor_torque_cmd') >= 2,
               what='the rival in the graph')
    # The cable looks at its output topic every 20 ms (the motor side, arm_plant, refuses
    # rival commands at once: test_nodes): step until it has, within a bound.
    before = []
    while not before or before[-1] != 0.0:
        assert len(before) < 500, 'the cable never noticed the rival publisher'
        before += plant.run(executor, 1)
    torques = plant.run(executor, 5)
    survived('second publisher on /motor_torque_cmd', graph, plant, executor, torques,
             'cable_transmission', ('another publisher',))


def test_burst_of_10000_messages(shared_loop):
    graph, plant, executor = shared_loop
    bad = JointState(name=['elbow'], position=[0.0], velocity=[0.0], effort=[0.0])
    for k in range(10_000):
        bad.header.stamp.sec, bad.header.stamp.nanosec = divmod(plant.step * MS_NS + k, 10**9)
        plant.pub_joint.publish(bad)
    torques = plant.run(executor, 5)
    # The first of them the cable reads may be refused for its stamp (its reader keeps only
    # the newest few), the rest as malformed: either way a fault of /joint_states.
    survived('burst of 10 000 malformed joint states', graph, plant, executor, torques,
             'cable_transmission', ('joint_states',))


def test_controller_killed_and_restarted(loop):
    graph, plant, executor = loop
    controller = next(p for p in graph.processes if p.name == 'agc_controller')
    controller.signal(signal.SIGKILL)
    controller.popen.wait(timeout=10)
    torques = plant.run(executor, 2 * WATCHDOG_STEPS + 2)
    graph.processes.remove(controller)
    controller.close()
    survived('controller SIGKILL', graph, plant, executor, torques, 'cable_transmission',
             ('input stale',))
    graph.start('agc_controller', LOOP['agc_controller'])
    # Safe restart: Θ̂ starts again at Θ̂(0); the cable re-arms after recovery_steps valid
    # commands and ramps torque back in.
    deadline = time.monotonic() + 60
    resumed = []
    while not resumed or not (resumed[-1] or 0.0) > 0.0:
        graph.check_alive()  # a new controller that died says so, with its log
        if time.monotonic() > deadline:  # what the two nodes said, to tell why
            logs = {p.name: p.log_tail() for p in graph.processes
                    if p.name in ('agc_controller', 'cable_transmission')}
            raise AssertionError(f'assistance never resumed: last torques {resumed[-5:]}, '
                                 f'{plant.missed} steps missed; logs {logs}')
        resumed += plant.run(executor, 20, timeout=5)
    graph.check_alive()
    tried, ok = FAULTS.get('controller restart', (0, 0))
    FAULTS['controller restart'] = (tried + 1, ok + 1)


@pytest.mark.parametrize('plant_model', PLANT_MODELS)
def test_plant_killed(plant_model, request):
    """The real arm_plant in lockstep dies mid-trial: the cable sends zero and says why."""
    if plant_model == 'opensim_arm26':
        request.getfixturevalue('arm26_model')  # fails saying how to install what it needs
    nodes = {'arm_plant': {'duration': 0.0, 'min_subscribers': 3, 'payload_mass': 3.0,
                           'plant.model': plant_model}, **LOOP}
    with graph_and_context(nodes) as (graph, ctx):
        probe = FakePlant(ctx, sensors=False)  # only listens here
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(probe)
        samples = []
        probe.create_subscription(JointState, '/joint_states', samples.append, qos.STATE)
        spin_until(executor, lambda: len(samples) > 500 and len(probe.commands) > 100,
                   timeout=60, what='the trial running')
        plant = next(p for p in graph.processes if p.name == 'arm_plant')
        plant.signal(signal.SIGKILL)
        plant.popen.wait(timeout=10)
        executor.spin_once(timeout_sec=0.05)
        before = len(probe.log)  # whatever came in until the kill, and a moment after
        graph.processes.remove(plant)
        plant.close()
        spin_until(executor, lambda: any(t == 0.0 for _, t in probe.log[before:]), timeout=10,
                   what='a zero motor command after the kill')
        torques = [t for _, t in probe.log[before:]]
        torques = torques[torques.index(0.0):]  # commands answering samples sent before death
        survived('plant SIGKILL', graph, probe, executor, torques, 'cable_transmission',
                 ('plant silent',))
        executor.remove_node(probe)
        probe.destroy_node()


BAD_VALUES = {
    'arm_plant': [('payload_mass', -3.0), ('payload_mass', 'heavy'), ('payload_mass', 99.0),
                  ('human.kp', math.nan), ('autostart', 3), ('reference.kind', 'square'),
                  ('reference.frequency', True), ('rate_hz', 10.0),
                  # The sensor models (issue 11): ranges, choices, types, read-only structure.
                  ('sensors.preset', 'perfect'), ('sensors.preset', 'harsh'),
                  ('sensors.seed', 7), ('sensors.gyro.noise', -0.1),
                  ('sensors.human_torque.gain_noise', math.inf),
                  ('sensors.human_torque.delay', 0.05), ('sensors.acceleration.mode', 'guess'),
                  ('sensors.load_cell.offset', 'x'), ('sensors.elbow_encoder.bits', 64),
                  # issue 13: stop a trial — a string, and before the trial has started
                  ('finish', 'yes'), ('finish', True),
                  # issue 17: remove the elbow's range of motion, raise the motor's envelope
                  ('joint_limit.upper_stiffness', 0.0), ('joint_limit.upper', 5.0),
                  ('joint_limit.damping', math.nan), ('motor.max_elbow_torque', 1000.0),
                  ('motor.max_elbow_torque', 'x'), ('motor.rom_upper', 3.0),
                  ('motor.max_elbow_speed', math.inf), ('motor.rom_lower', -5.0)],
    'agc_controller': [('mode', 'pid'), ('mode', 1), ('estimator.gain_weight', 0.0),
                       ('estimator.covariance_min', 1e4), ('max_assist_torque', -1.0),
                       ('estimator.kind', 'gradient'), ('recovery_steps', 2.5),
                       # issue 11: the filtered estimator, the delay, the acceleration input
                       ('estimator.kind', 'filtered'), ('estimator.filter_cutoff', 0.0),
                       ('estimator.filter_cutoff', math.nan), ('estimator.noise_level', -1.0),
                       ('estimator.noise_level', math.inf), ('estimator.excitation_time', 0.0),
                       ('estimator.excitation_threshold', -1.0), ('estimator.delay', 0.02),
                       ('acceleration_input', 'none'), ('acceleration_input', 3),
                       ('estimator.offset_time', -1.0), ('estimator.offset_time', math.inf),
                       ('estimator.reset_time', -1.0), ('estimator.reset_time', math.nan),
                       ('estimator.reset_time', 1e9), ('estimator.reset_time', 'soon')],
    'cable_transmission': [('max_motor_torque', 50.0), ('max_motor_torque', 'x'),
                           ('watchdog_steps', 0), ('watchdog_steps', 1.5),
                           ('slack_tolerance', -1.0), ('gear_ratio', 30.0),
                           ('slack_samples', 0), ('slack_samples', 2.5)],
    'metabolic_monitor': [('publish_rate_hz', -5.0), ('publish_rate_hz', 'fast'),
                          ('model', 'umberger2011')],
}


def test_invalid_parameters_are_refused_and_nodes_keep_their_values():
    nodes = {name: {} for name in BAD_VALUES}
    nodes['arm_plant'] = {'autostart': False}
    with graph_and_context(nodes) as (graph, ctx):
        probe = Node('param_probe', context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(probe)
        for node, cases in BAD_VALUES.items():
            client = AsyncParameterClient(probe, node)
            spin_until(executor, client.services_are_ready, timeout=30,
                       what=f'{node} parameter services')
            for name, value in cases:
                before = client.get_parameters([name])
                spin_until(executor, before.done, what='get')
                future = client.set_parameters([Parameter(name, value=value)])
                spin_until(executor, future.done, what=f'set {name}')
                result = future.result().results[0]
                after = client.get_parameters([name])
                spin_until(executor, after.done, what='get')
                fault = f'parameter {node}.{name} = {value!r}'
                tried, ok = FAULTS.get('invalid parameter values', (0, 0))
                FAULTS['invalid parameter values'] = (tried + 1, ok)
                assert not result.successful, fault
                assert name in result.reason or 'must' in result.reason, result.reason
                assert after.result().values == before.result().values, fault
                FAULTS['invalid parameter values'] = (tried + 1, ok + 1)
        graph.check_alive()
        executor.remove_node(probe)
        probe.destroy_node()


@pytest.mark.parametrize('value', [math.nan, 1e9], ids=['nan', 'implausible'])
def test_acceleration_not_subscribed_is_not_read(value):
    """
    Check that an acceleration that is not subscribed is not read.

    acceleration_input none (with ``filtered``): the controller has no subscription on
    /elbow/acceleration, so whatever is published there — non-finite, implausible, a rival's —
    cannot trip it or reach its estimator: assistance goes on, nothing counted.
    """
    nodes = {'agc_controller': {'gc.payload_mass': 3.0, 'estimator.kind': 'filtered',
                                'acceleration_input': 'none'}, 'cable_transmission': {}}
    with running_loop(nodes) as (graph, plant, executor):
        with tried(f'acceleration = {value:g} while not subscribed: assistance goes on'):
            assert plant.count_subscribers('/elbow/acceleration') == 0
            torques = plant.run(executor, 50, timeout=5, mutate=lambda m: FIELDS[
                'acceleration'](m, value))
            assert plant.missed == 0
            assert all((t or 0.0) > 0.0 for t in torques), torques
            graph.check_alive()


def test_negative_commanded_tension():
    """A controller (played here) asks the cable to push."""
    with graph_and_context({'cable_transmission': {}}) as (graph, ctx):
        plant = FakePlant(ctx, controller=True, key_file=graph.key_file)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(plant)
        spin_until(executor, lambda: plant.pub_joint.get_subscription_count() >= 1
                   and plant.pub_assist.get_subscription_count() >= 1
                   and plant.prover.prover.counts['proofs'] >= 1, timeout=30,
                   what='the cable, and the played controller paired with it')
        plant.run(executor, 1, timeout=30)
        healthy = plant.run(executor, 200, timeout=5)
        assert plant.missed == 0 and healthy[-1] > 0.0
        torques = plant.run(executor, 5, mutate=lambda m: setattr(
            m['assist'].wrench.torque, 'z', -5.0))
        survived('negative commanded tension', graph, plant, executor, torques,
                 'cable_transmission', ('negative tension',))
        executor.remove_node(plant)
        plant.destroy_node()


@pytest.mark.parametrize('node, who', [('cable_transmission', 'the cable'),
                                       ('agc_controller', 'the controller')])
def test_hostile_lifecycle_requests(loop, node, who):
    """
    Check that the nodes withstand hostile lifecycle requests.

    Any process may call a managed node's ~/change_state: nonsense is refused and ends nothing; a
    deactivate is a fault like any other (zero at once), and assistance resumes on activate.
    """
    graph, plant, executor = loop
    client = plant.create_client(ChangeState, f'/{node}/change_state')
    spin_until(executor, client.service_is_ready, timeout=30, what='the lifecycle service')
    of = '' if node == 'cable_transmission' else f' of {who}'

    def call(transition):
        future = client.call_async(ChangeState.Request(transition=transition))
        spin_until(executor, future.done, timeout=10, what='an answer')
        return future.result().success

    for what, transition in (('unknown transition id 200', Transition(id=200)),
                             ('a 10 000-character label', Transition(label='x' * 10_000)),
                             ('configure while active', Transition(label='configure'))):
        with tried(f'lifecycle request{of}: {what}'):
            assert not call(transition)
            graph.check_alive()
            assert (plant.run(executor, 5)[-1] or 0.0) > 0.0  # refused: nothing changed
    assert call(Transition(label='deactivate'))
    survived(f'rogue lifecycle deactivate of {who}', graph, plant, executor,
             plant.run(executor, 5), node, ('not active',))
    assert call(Transition(label='activate'))
    with tried(f'rogue lifecycle deactivate{of}: assistance resumes on activate'):
        resumes(plant, executor)


def test_stop_latches_zero_until_released_on_purpose(loop):
    """
    Check that STOP latches zero until it is released on purpose.

    STOP is the cable's ``estop`` parameter, settable by anyone who can set parameters (the
    console, ``ros2 param set``): a value that is not a bool is refused and changes nothing; true
    holds zero from the next answer on, through the watchdog's recovery time and lifecycle
    requests, whoever set it; only false releases it, and assistance then resumes.
    """
    graph, plant, executor = loop
    client = AsyncParameterClient(plant, '/cable_transmission')
    lifecycle = plant.create_client(ChangeState, '/cable_transmission/change_state')
    spin_until(executor, lambda: client.services_are_ready() and lifecycle.service_is_ready(),
               timeout=30, what='the parameter and lifecycle services')

    def set_stop(value):
        future = client.set_parameters([Parameter('estop', value=value)])
        spin_until(executor, future.done, timeout=10, what='an answer')
        return future.result().results[0]

    def transition(label):
        future = lifecycle.call_async(ChangeState.Request(transition=Transition(label=label)))
        spin_until(executor, future.done, timeout=10, what='an answer')
        return future.result().success

    for what, value in (('a string', 'true'), ('an integer', 1), ('a double', 1.0)):
        with tried(f'STOP parameter set to {what}'):
            result = set_stop(value)
            assert not result.successful and 'estop must be a bool' in result.reason
            graph.check_alive()
            assert (plant.run(executor, 5)[-1] or 0.0) > 0.0  # refused: nothing changed
    assert set_stop(True).successful
    survived('STOP (estop true)', graph, plant, executor, plant.run(executor, 5),
             'cable_transmission', ('STOP latched',))
    with tried('STOP held through the recovery time, a second STOP and a lifecycle cycle'):
        assert all(t == 0.0 for t in plant.run(executor, 300))  # recovery_steps: long past
        assert set_stop(True).successful
        assert transition('deactivate') and transition('activate')
        assert all(t == 0.0 for t in plant.run(executor, 300))
        graph.check_alive()
    assert set_stop(False).successful
    with tried('STOP released on purpose: assistance resumes'):
        resumes(plant, executor)
