# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The safety chain under attack, against the real node processes.

Crafted messages and requests from other processes on the domain.

Every attack here once broke the chain (the numbers are the review's); each is now part of the
fault catalogue: the node survives, the torque at the motor stays within its limits and goes to
zero within the watchdog time, and assistance resumes once the attack stops.
"""

from __future__ import annotations

import math
import signal
import time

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
from faultkit import (
    FakePlant,
    graph_and_context,
    LOOP,
    MS_NS,
    resumes,
    survived,
    tried,
    zero_within_watchdog,
)
from geometry_msgs.msg import AccelStamped, WrenchStamped
from keyed import prove
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    ListParameters,
    SetParameters,
    SetParametersAtomically,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from suitkit import Observer, PLANT, publish_triple, Rogue, TruthPlant
from waiting import spin_until

S_NS = 1_000_000_000


def alive_and_answering(graph: NodeGraph, plant: FakePlant, executor) -> None:
    graph.check_alive()
    resumes(plant, executor)
    graph.check_alive()


# -- 1 and 5: stamps that would have ended or locked out a node -------------------------------
@pytest.mark.parametrize('ahead, what', [
    (400 * S_NS, 'sample triple 400 s ahead, arm at rest'),
    (10**6 * S_NS, 'plausible sample 1e6 s ahead'),
])
def test_a_far_future_sample_neither_crashes_nor_locks_out(loop, ahead, what):
    """
    Check that a far-future sample neither crashes the controller nor locks it out.

    Once: RLS divided by λ + Z·P·Z = 0 (the forgetting factor underflowed, Z = 0) and the
    controller died; or the stamp became the newest and every real sample after it was stale.
    """
    graph, plant, executor = loop
    publish_triple(plant, plant.step * MS_NS + ahead, angle=0.0 if ahead < 10**5 * S_NS else 0.8)
    attack = plant.run(executor, 3)
    survived(what, graph, plant, executor, attack, 'agc_controller', ('not the next sample',))
    with tried(f'{what}: assistance resumes'):
        alive_and_answering(graph, plant, executor)


def test_nanosec_beyond_a_second_is_refused(loop):
    graph, plant, executor = loop

    def bad_nanosec(msgs):
        msgs['joint'].header.stamp.nanosec = 0xFFFFFFFF

    attack = plant.run(executor, 3, mutate=bad_nanosec)
    # A sample whose stamp cannot be trusted cannot be answered: the motor side steps with
    # zero on its own timeout (None here); the next good samples are answered with zero.
    assert set(attack) <= {None, 0.0}, attack
    survived('nanosec = 0xFFFFFFFF', graph, plant, executor, plant.run(executor, 3),
             'cable_transmission', ('joint state',))
    with tried('nanosec = 0xFFFFFFFF: assistance resumes'):
        alive_and_answering(graph, plant, executor)


def test_a_future_human_torque_does_not_block_the_controller_and_is_blamed(loop):
    graph, plant, executor = loop
    future = plant.step * MS_NS + 10 * S_NS
    plant.pub_human.publish(fill_torque(WrenchStamped(), future, 5.0))
    torques = plant.run(executor, 3)
    survived('future-stamped /human_torque', graph, plant, executor, torques, 'agc_controller',
             ('/human_torque', 'not the next sample'))
    with tried('future-stamped /human_torque: assistance resumes'):
        alive_and_answering(graph, plant, executor)


def test_a_restarted_plant_is_followed_again(loop):
    graph, plant, executor = loop
    plant.restart()  # stamps back to 0, the arm back at rest
    torques = plant.run(executor, 3)
    survived('plant restart (stamps back to 0)', graph, plant, executor, torques,
             'cable_transmission', ('not the next sample',))
    with tried('plant restart: assistance resumes'):
        # The arm starts again at rest, where g·sin θ ≈ 0 tells AGC little about σ: its
        # request can stay at zero a while after both watchdogs have re-armed.
        graph.check_alive()
        resumes(plant, executor, within=2000)


# -- 4: a second publisher on a sensor topic ---------------------------------------------------
SPOOFED = {
    '/joint_states': lambda node: node.create_publisher(JointState, '/joint_states', qos.STATE),
    '/elbow/acceleration': lambda node: node.create_publisher(AccelStamped,
                                                              '/elbow/acceleration', qos.STATE),
    '/human_torque': lambda node: node.create_publisher(WrenchStamped, '/human_torque',
                                                        qos.STATE),
}


def spoof(topic: str, pub, stamp: int) -> None:
    """Publish the next sample, before the plant does, with values that would teach AGC σ̂ ≈ 10."""
    if topic == '/joint_states':
        pub.publish(fill_joint_state(JointState(), JointSample(stamp, 1.2, 0.0, 0.0, 0.0, 0.0,
                                                               0.0)))
    elif topic == '/elbow/acceleration':
        pub.publish(fill_acceleration(AccelStamped(), stamp, -300.0))
    else:
        pub.publish(fill_torque(WrenchStamped(), stamp, 90.0))


@pytest.mark.parametrize('topic', list(SPOOFED))
def test_a_spoofed_sensor_stream_is_a_fault(loop, topic):
    graph, plant, executor = loop
    estimates: list[JointState] = []
    plant.create_subscription(JointState, '/agc/estimate', estimates.append, qos.STATE)
    rival = Node('spoofer', context=plant.context)
    executor.add_node(rival)
    pub = SPOOFED[topic](rival)
    spin_until(executor, lambda: plant.count_publishers(topic) >= 2, what='the spoofer')
    spin_until(executor, lambda: pub.get_subscription_count() >= 1, what='the spoofer matched')
    reports = plant.diagnostics.setdefault('agc_controller', [])
    seen = len(reports)
    # The nodes notice once their own readers have matched the spoofer: step until then.
    before: list[float | None] = []
    while not before or before[-1] != 0.0:
        assert len(before) < 500, 'no node noticed the second publisher'
        before += plant.run(executor, 1, before=lambda stamp: spoof(topic, pub, stamp))
    attack = plant.run(executor, 30, before=lambda stamp: spoof(topic, pub, stamp))
    node = 'cable_transmission' if topic == '/joint_states' else 'agc_controller'
    survived(f'second publisher on {topic}', graph, plant, executor, attack, node,
             ('publishers on', topic))
    # The estimator did not learn the spoofed data: the first publisher it noticed made it
    # forget (back to the prior, σ̂(0) = 0.1 kg·m), and it saw nothing while both published; so
    # its σ̂ in the next report (1 Hz) is what it was in the report its trip sent.
    errors = [values for level, _, values in reports[seen:] if level == DiagnosticStatus.ERROR]
    spin_until(executor, lambda: errors or [
        values for level, _, values in reports[seen:] if level == DiagnosticStatus.ERROR],
        what="the controller's trip report")
    at_trip = [values for level, _, values in reports[seen:]
               if level == DiagnosticStatus.ERROR][0]
    count = len(reports)
    spin_until(executor, lambda: len(reports) > count, what='a report after the attack')
    sigma = float(plant.last_report('agc_controller')['sigma'])
    assert sigma == pytest.approx(float(at_trip['sigma']), rel=1e-3) and sigma < 0.5
    executor.remove_node(rival)
    rival.destroy_node()
    with tried(f'second publisher on {topic}: assistance resumes'):
        alive_and_answering(graph, plant, executor)


# -- 8: the first reason stays -----------------------------------------------------------------
def test_the_first_fault_is_reported_and_later_ones_counted(loop):
    graph, plant, executor = loop
    rival = plant.create_publisher(WrenchStamped, '/assist_torque_cmd', qos.COMMAND)
    spin_until(executor, lambda: rival.get_subscription_count() >= 1, what='the rival')
    torques: list[float | None] = []
    while not torques or torques[-1] != 0.0:
        assert len(torques) < 500, 'the cable never noticed the rival publisher'
        torques += plant.run(executor, 1)
    plant.destroy_publisher(rival)
    # Then the controller's commands stop too (it is frozen): a second, different fault.
    controller = next(p for p in graph.processes if p.name == 'agc_controller')
    controller.signal(signal.SIGSTOP)
    try:
        with tried('first reason kept (rival, then stale)'):
            zero_within_watchdog(plant.run(executor, 6))
            spin_until(executor, lambda: 'then stale' in plant.last_report('cable_transmission')
                       or 'then rival_publisher' in plant.last_report('cable_transmission'),
                       what='the later fault counted')
            assert 'publishers on /assist_torque_cmd' in plant.errors('cable_transmission')[-1]
    finally:
        controller.signal(signal.SIGCONT)


# -- 6: memory a remote party can feed ---------------------------------------------------------
def rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as status:
        for line in status:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    raise AssertionError('no VmRSS')


def test_distinct_joint_names_cost_bounded_memory(loop):
    graph, plant, executor = loop
    pids = {p.name: p.pid for p in graph.processes}
    before = {name: rss_mb(pid) for name, pid in pids.items()}
    stamp = plant.step * MS_NS + 100 * S_NS  # refused by its stamp anyway: only parsing costs
    msg = JointState(position=[0.0, 0.0, 0.0], velocity=[0.0, 0.0, 0.0], effort=[0.0] * 3)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, S_NS)
    for k in range(20_000):
        msg.name = ['elbow', 'motor', f'joint_{k:05d}_{"x" * 200}']
        plant.pub_joint.publish(msg)
        if k % 500 == 0:
            executor.spin_once(timeout_sec=0.0)
    with tried('20 000 joint states with distinct names'):
        torques = plant.run(executor, 3, timeout=30)
        # Each flood message that still comes in is a fault of its own (the reliable writer
        # keeps delivering its history): recovery starts after the last one.
        resumes(plant, executor, within=5000)
        graph.check_alive()
        growth = {name: rss_mb(pid) - before[name] for name, pid in pids.items()}
        print(f'RSS growth after 20 000 distinct names: {growth} MB')
        # Unbounded caches cost ~75 MB per node here; what remains is allocator slack.
        assert all(g < 30.0 for g in growth.values()), growth
        assert torques


# -- /diagnostics readers that come and go (issue 23's prompt reports) ------------------------
def test_diagnostics_readers_coming_and_going_cost_bounded_reports(loop):
    """
    Readers of /diagnostics made one after another: each new one makes the nodes report.

    Those prompt reports are bounded: one a look (``Reports.QUIET``) and ``common.REPORT_RATE``
    (the rest wait for the period, counted ``reports refused``); the loop runs on meanwhile and
    assistance holds.
    """
    from exosuit_control.ros.nodes.common import REPORT_RATE

    graph, plant, executor = loop
    churn = Node('diagnostics_churn', context=plant.context)
    readers = []
    nodes = ('agc_controller', 'cable_transmission')
    try:
        with tried('100 /diagnostics readers one after another: prompt reports bounded, loop '
                   'runs on'):
            before = {n: len(plant.diagnostics.get(n, [])) for n in nodes}
            began = time.monotonic()
            for _ in range(100):
                readers.append(churn.create_subscription(
                    DiagnosticArray, '/diagnostics', lambda _: None, qos.COMMAND))
                plant.run(executor, 10, timeout=5)  # the loop runs on meanwhile
            for reader in readers:
                churn.destroy_subscription(reader)
            alive_and_answering(graph, plant, executor)
            assert (plant.run(executor, 20, timeout=5)[-1] or 0.0) > 0.0
            elapsed = time.monotonic() - began
            reports = {n: len(plant.diagnostics.get(n, [])) - before[n] for n in nodes}
            refused = {n: plant.last_report(n).get('reports refused') for n in nodes}
            print(f'100 readers in {elapsed:.1f} s: reports {reports}, refused {refused}')
            # The burst and its refill, the 1 s period, and a few of the node's own events.
            bound = REPORT_RATE.burst + (REPORT_RATE.rate + 1.0) * elapsed + 5
            assert all(r <= bound for r in reports.values()), (reports, bound)
    finally:
        churn.destroy_node()


# -- 2: parameter requests rclpy itself cannot take --------------------------------------------
def bad_value() -> ParameterMsg:
    return ParameterMsg(name='payload_mass', value=ParameterValue(type=77, double_value=3.0))


REQUESTS = [
    ('SetParameters, type 77', SetParameters, 'set_parameters',
     lambda: SetParameters.Request(parameters=[bad_value()])),
    ('SetParametersAtomically, type 77', SetParametersAtomically,
     'set_parameters_atomically',
     lambda: SetParametersAtomically.Request(parameters=[bad_value()])),
    ('GetParameters, 2000 unknown names', GetParameters, 'get_parameters',
     lambda: GetParameters.Request(names=[f'nope_{k}' for k in range(2000)])),
    ('DescribeParameters, bad names', DescribeParameters, 'describe_parameters',
     lambda: DescribeParameters.Request(names=['', '..', 'a' * 10000, 'ü/?*'])),
    ('ListParameters, huge depth', ListParameters, 'list_parameters',
     lambda: ListParameters.Request(prefixes=['x' * 5000, ''], depth=2**64 - 1)),
]


def test_crafted_parameter_requests_are_answered_and_end_nothing():
    nodes = {'arm_plant': {'autostart': False}, **LOOP, 'metabolic_monitor': {}}
    with graph_and_context(nodes) as (graph, ctx):
        probe = Node('param_attacker', context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(probe)
        for node in nodes:
            for what, srv, service, request in REQUESTS:
                client = probe.create_client(srv, f'/{node}/{service}')
                spin_until(executor, client.service_is_ready, timeout=30,
                           what=f'{node} {service}')
                with tried(f'parameter request: {what}'):
                    future = client.call_async(request())
                    spin_until(executor, future.done, timeout=10, what=f'{node}: {what}')
                    response = future.result()
                    if srv is SetParameters:
                        assert not response.results[0].successful
                        assert '77' in response.results[0].reason
                    elif srv is SetParametersAtomically:
                        assert not response.result.successful
                    graph.check_alive()
                probe.destroy_client(client)
            # ... and it still serves ordinary requests.
            params = AsyncParameterClient(probe, node)
            spin_until(executor, params.services_are_ready, timeout=30, what='parameters')
            future = params.get_parameters(['use_sim_time'])
            spin_until(executor, future.done, what='get')
            assert future.result().values
        executor.remove_node(probe)
        probe.destroy_node()


# -- 3 and 7: the motor side, with the cable node gone -----------------------------------------
# The cable gone and impostors by its name (or the controller's): test_impostors.py; the suit,
# its observer and the rogue stand-in: suitkit.py.


def test_the_motor_rate_limit_holds_in_wall_time():
    """
    Check that the motor rate limit holds in wall time.

    Real time, one tick's command from a keyed stand-in for the cable each tick (it holds the
    graph's key, so it is followed): the applied torque rises by at most motor.max_torque_rate
    per second of wall time between two ticks.
    """
    rate = 20.0
    plant = {'timing': 'realtime', 'rate_hz': 200.0, 'motor.max_torque_rate': rate,
             'motor.source_hold': 0.0}
    nodes = {'arm_plant': {**PLANT, **plant, 'min_subscribers': 2}}
    with graph_and_context(nodes) as (graph, ctx):
        observer = Observer(ctx)
        rogue = Rogue(ctx, name='cable_transmission', torque=50.0)
        prove(rogue, rogue.pub, graph.key_file)
        executor = SingleThreadedExecutor(context=ctx)
        for node in (observer, rogue):
            executor.add_node(node)
        with tried('motor rate limit in wall time (real time)'):
            spin_until(executor, lambda: len(observer.samples) > 200, timeout=60,
                       what='200 real-time samples')
            pairs = zip(observer.samples, observer.samples[1:])
            for (t0, tau0, _), (t1, tau1, _) in pairs:
                # The plant reads its clock once per tick, for the stamp and the motor alike.
                assert tau1 - tau0 <= rate * (t1 - t0) * 1e-9 + 1e-9, (tau0, tau1)
            assert max(t for _, t, _ in observer.samples) > 0.0
            graph.check_alive()
        for node in (observer, rogue):
            executor.remove_node(node)
            node.destroy_node()


# -- readers that come and go: the writers' matched events (issue 21) --------------------------
def test_readers_coming_and_going_cost_a_bounded_number_of_reports(loop):
    """
    Check that readers made and destroyed in a flood cost the controller few reports.

    The estimate's writer reports its matched readers at once when they change (``matched
    /agc/estimate``, what a trial waits for before its first sample); any process can make
    readers come and go, so those reports are limited (``nodes.common.MATCH_REPORTS``) and the
    periodic one carries the count past the limit. The loop steps on, assisting.
    """
    from exosuit_control.ros.nodes.common import MATCH_REPORTS

    graph, plant, executor = loop
    rogue = Node('rogue_reader', context=plant.context)
    executor.add_node(rogue)
    reports = plant.diagnostics.setdefault('agc_controller', [])
    with tried('readers of /agc/estimate coming and going: status reports limited, the loop '
               'unaffected'):
        before, start = len(reports), time.monotonic()
        readers: list = []
        torques: list[float | None] = []
        made = 0
        while time.monotonic() - start < 2.0:
            readers.append(rogue.create_subscription(JointState, '/agc/estimate',
                                                     lambda _: None, qos.OBSERVE))
            made += 1
            if len(readers) > 5:
                rogue.destroy_subscription(readers.pop(0))
            torques += plant.run(executor, 1, timeout=2.0)
        for reader in readers:
            rogue.destroy_subscription(reader)
        flood = time.monotonic() - start
        # The periodic report, past the limit, tells the count as it is: no reader left.
        spin_until(executor, lambda: plant.last_report('agc_controller').get(
            'matched /agc/estimate') == '0', timeout=5.0, what='the count back to 0')
        sent = len(reports) - before
        elapsed = time.monotonic() - start
        print(f'{made} readers made and destroyed in {flood:.1f} s; {sent} status reports of '
              f'the controller in {elapsed:.1f} s')
        assert sent <= MATCH_REPORTS.burst + MATCH_REPORTS.rate * elapsed + elapsed + 2
        assert all(t is not None and t > 0.0 for t in torques), torques
        graph.check_alive()
    executor.remove_node(rogue)
    rogue.destroy_node()


# -- 5: huge but finite values at the metabolic monitor ---------------------------------------
def test_the_monitor_survives_huge_finite_values():
    with graph_and_context({'metabolic_monitor': {}}) as (graph, ctx):
        plant = TruthPlant(ctx)
        energy = plant.energy
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(plant)
        plant.wait_for_monitor(executor)
        for k in range(10):
            publish_triple(plant, k * MS_NS, angle=0.3, human=2.0)
        with tried('elbow angle = -1e308 at the monitor'):
            publish_triple(plant, 10 * MS_NS, angle=-1e308, velocity=1e308, human=1e308)
            for k in range(11, 30):
                publish_triple(plant, k * MS_NS, angle=0.3, human=2.0)
            spin_until(executor, lambda: energy and stamp_to_ns(energy[-1].header.stamp)
                       == 29 * MS_NS, timeout=20, what='energy up to the last sample')
            assert all(math.isfinite(v) for v in energy[-1].position)
            graph.check_alive()
        executor.remove_node(plant)
        plant.destroy_node()
