# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A warm node process (``exosuit_suit --warm``): orders obeyed, bad ones answered, never fatal.

A sweep's warm graph (``trials.live.WarmGraph``) makes each trial's nodes in processes started
once; test_bag_trials checks that its trials give the same bags as fresh ones. Here: the order
protocol itself (``exosuit_control.ros.nodes.host``), against a real host process.
"""

from __future__ import annotations

import json
import signal

from exosuit_control.ros.domain import visible_nodes
from exosuit_control.trials.graph import isolated_domain, NodeGraph, ros_context
from faultkit import tried
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from waiting import spin_until

NODE = 'metabolic_monitor'
LIFECYCLE_NODE = 'agc_controller'


@pytest.fixture(scope='module')
def host():
    with isolated_domain() as domain, NodeGraph(domain) as graph, ros_context(domain) as ctx:
        warm = graph.start_host([NODE, LIFECYCLE_NODE])
        probe = rclpy.create_node('_host_probe', context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(probe)
        try:
            yield warm, probe, executor
        finally:
            executor.shutdown()
            probe.destroy_node()


def names_seen(probe, executor):
    executor.spin_once(timeout_sec=0.05)
    return {name.lstrip('/') for name in visible_nodes(probe)}


@pytest.mark.parametrize('line, words', [
    (b'not json', 'not JSON'),
    (b'[1, 2]', 'an order is a JSON object'),
    (b'{"launch": true}', 'unknown order'),
    (b'{"build": {"cable_transmission": []}}', 'build takes'),
    (b'{"build": {"metabolic_monitor": "--ros-args"}}', 'build takes'),
    (b'{"build": {}}', 'build takes'),
    (b'{"clear": 1}', 'unknown order'),
])
def test_a_bad_order_is_answered_and_the_host_goes_on(host, line, words):
    warm, probe, executor = host
    popen = warm.process.popen
    with tried(f'warm node process: bad order ({words}): answered, the process goes on'):
        popen.stdin.write(line + b'\n')
        popen.stdin.flush()
        answer = warm.answer(timeout=60)
        assert words in answer['error'], answer
        assert warm.process.alive()


def test_a_refused_parameter_is_the_answer_and_nothing_is_left_built(host, tmp_path):
    warm, probe, executor = host
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'/**/{NODE}:\n  ros__parameters:\n    publish_rate_hz: -5.0\n')
    with tried('warm node process: a refused parameter: answered, nothing left built'):
        answer = warm.order(60, build={NODE: ['--ros-args', '--params-file', str(bad)]})
        assert 'publish_rate_hz' in answer['error'], answer
        assert warm.order(60, build={NODE: []}) == {'up': [NODE]}  # nothing was left built


def endpoints(probe, name):
    """Return the topics and services node ``name`` offers, as ``probe`` sees them."""
    try:
        return _endpoints(probe, name)
    except rclpy_implementation.NodeNameNonExistentError:  # not discovered yet
        return set()


def _endpoints(probe, name):
    return ({t for t, _ in probe.get_publisher_names_and_types_by_node(name, '/')}
            | {t for t, _ in probe.get_subscriber_names_and_types_by_node(name, '/')}
            | {s for s, _ in probe.get_service_names_and_types_by_node(name, '/')})


def test_nodes_built_cleared_and_built_again_keep_their_rcl_nodes(host):
    """
    Cleared, a node keeps its name in the graph and nothing else; built again, it is one node.

    Its rcl node is kept (``ros.kept``): its publishers, subscriptions, parameter and lifecycle
    services go at the clear and come back at the next build, on the same node (what stays is
    the rcl node's own: ``/rosout`` and its type description service). Before it was
    kept, a lifecycle node left to a later collection took the next one's name out of the ROS
    graph with it.
    """
    warm, probe, executor = host
    warm.order(60, clear=True)
    names = (NODE, LIFECYCLE_NODE)
    first: dict[str, set[str]] = {}
    for _ in range(3):
        assert warm.order(60, build={NODE: [], LIFECYCLE_NODE: []}) == {
            'up': [NODE, LIFECYCLE_NODE]}
        assert json.dumps(warm.order(60, build={NODE: []})).count('already built') == 1
        spin_until(executor, lambda: all(
            f'/{n}/get_parameters' in endpoints(probe, n) for n in names),
            timeout=30, what='both nodes built, their parameter services offered')
        first = first or {n: endpoints(probe, n) for n in names}
        assert f'/{LIFECYCLE_NODE}/get_state' in first[LIFECYCLE_NODE]
        spin_until(executor, lambda first=first: {n: endpoints(probe, n) for n in names} == first,
                   timeout=30, what='the same endpoints as at the first build')
        assert warm.order(60, clear=True) == {'idle': True}
        spin_until(executor, lambda: all(  # but the rcl node's own: rosout, type descriptions
            endpoints(probe, n) <= {'/rosout', f'/{n}/get_type_description'} for n in names),
            timeout=30, what="the nodes' endpoints gone")
        listed = [name.lstrip('/') for name in visible_nodes(probe)]
        assert sorted(listed) == sorted(names), listed  # kept, each once


def test_the_end_of_its_orders_ends_the_host(tmp_path):
    with isolated_domain() as domain, NodeGraph(domain) as graph:
        warm = graph.start_host([NODE])
        assert warm.order(60, build={NODE: []}) == {'up': [NODE]}
        warm.process.popen.stdin.close()
        assert warm.process.popen.wait(timeout=60) == 0


@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('state', ['idle', 'built'])
def test_a_signal_ends_the_host_cleanly_idle_or_built(sig, state):
    """
    SIGINT or SIGTERM ends a host with 0, whatever it is doing: never a lock-up or an abort.

    Raised at once, the signal once landed in a finaliser the collector ran and was dropped (the
    host then waited for SIGKILL: a sweep's end took 7 s); with its orders read from a buffered
    standard input, the interpreter's finalisation aborted (exit -6).
    """
    with isolated_domain() as domain, NodeGraph(domain) as graph:
        warm = graph.start_host([NODE, LIFECYCLE_NODE])
        for _ in range(2):  # a trial's garbage to collect, as after a sweep's trials
            assert warm.order(60, build={NODE: [], LIFECYCLE_NODE: []}) == {
                'up': [NODE, LIFECYCLE_NODE]}
            assert warm.order(60, clear=True) == {'idle': True}
        if state == 'built':
            assert warm.order(60, build={NODE: []}) == {'up': [NODE]}
        warm.process.signal(getattr(signal, sig))
        assert warm.process.popen.wait(timeout=60) == 0, warm.process.log_tail()
