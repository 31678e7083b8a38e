# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
rcl nodes kept from one trial to the next (``ros.kept``): new Python nodes on them, nothing left.

A warm node process (test_host) and the sweep's observer make each trial's nodes on the rcl
nodes of the last; these check the hand-over itself, in this process: what is kept (the rcl
node, its name in the graph), what is not (every entity, every parameter, the lifecycle state),
and that it fails loudly, never silently, if rclpy changes under it.
"""

from __future__ import annotations

from exosuit_control.ros.kept import KeptNodes, node_options
import pytest
import rclpy
from rclpy.lifecycle import LifecycleNode
from rclpy.node import Node
from std_msgs.msg import Float64
from waiting import spin_until


class Probe(Node):
    def __init__(self, **options):
        super().__init__('kept_probe', **options)
        self.declare_parameter('gain', 1.0)
        self.pub = self.create_publisher(Float64, 'kept_topic', 10)
        self.timer = self.create_timer(10.0, lambda: None)


def test_a_node_made_again_is_new_on_the_same_rcl_node(context, executor, tmp_path):
    kept = KeptNodes()
    params = tmp_path / 'p.yaml'
    observer = rclpy.create_node('_kept_observer', context=context)
    executor.add_node(observer)
    seen = []
    observer.create_subscription(Float64, 'kept_topic', lambda m: seen.append(m.data), 10)
    pointers = []
    for gain in (2.0, 3.0, 4.0):
        pointers.append(_one_trial(kept, context, executor, observer, seen, params, gain))
    assert len(set(pointers)) == 1  # one rcl node, three Python nodes on it
    assert len(kept) == 1
    kept.destroy()
    spin_until(executor, lambda: 'kept_probe' not in [
        n for n, _ in observer.get_node_names_and_namespaces()], timeout=10,
        what='the rcl node gone')


def _one_trial(kept, context, executor, observer, seen, params, gain):
    """Make the probe with ``gain`` in its file, publish once, release it; its rcl node's id."""
    params.write_text(f'/**/kept_probe:\n  ros__parameters:\n    gain: {gain}\n')
    args, overrides = node_options(['--ros-args', '--params-file', str(params)], 'kept_probe')
    node = kept.make('probe', args, lambda: Probe(context=context, cli_args=args,
                                                  parameter_overrides=overrides))
    assert node.get_parameter('gain').value == gain  # this trial's file, not the first's
    assert len(list(node.publishers)) == 2 and len(list(node.timers)) == 1  # its own, afresh
    executor.add_node(node)
    spin_until(executor, lambda: node.pub.get_subscription_count() == 1, timeout=10,
               what='the observer matched')
    node.pub.publish(Float64(data=gain))
    spin_until(executor, lambda: gain in seen, timeout=10, what='the sample')
    executor.remove_node(node)
    pointer = node.handle.pointer
    kept.release(node)
    assert not list(node.publishers) and not list(node.timers)  # all it made is gone
    names = [n for n, _ in observer.get_node_names_and_namespaces()]
    assert names.count('kept_probe') == 1  # still in the graph, once
    spin_until(executor, lambda: observer.count_publishers('kept_topic') == 0, timeout=10,
               what='its publisher gone')
    return pointer


def test_a_lifecycle_node_made_again_starts_unconfigured_with_its_services(context, executor):
    kept = KeptNodes()
    for _ in range(2):
        node = kept.make('lc', (), lambda: LifecycleNode('kept_lifecycle', context=context))
        assert node._state_machine.current_state[1] == 'unconfigured'
        services = {s.srv_name for s in node.services}
        assert '/kept_lifecycle/change_state' in services, services
        node.trigger_configure()
        node.trigger_activate()
        assert node._state_machine.current_state[1] == 'active'
        kept.release(node)
    kept.destroy()


def test_other_arguments_a_failed_build_or_another_name_never_reuse_a_kept_node(context):
    kept = KeptNodes()
    node = kept.make('probe', ('a',), lambda: Probe(context=context))
    pointer = node.handle.pointer
    kept.release(node)
    node = kept.make('probe', ('b',), lambda: Probe(context=context))  # made with others
    assert node.handle.pointer != pointer
    kept.release(node)

    def failing():
        Probe(context=context)
        raise ValueError('refused')
    with pytest.raises(ValueError):
        kept.make('probe', ('b',), failing)
    assert len(kept) == 0  # the failed build took it

    kept.release(kept.make('probe', (), lambda: Probe(context=context)))
    other = kept.make('probe', (), lambda: rclpy.create_node('another_name', context=context))
    assert other.get_name() == 'another_name'  # an rcl node of its own
    assert len(kept) == 0  # and the kept one, not its, gone
    kept.release(other)
    again = kept.make('probe', (), lambda: rclpy.create_node('another_name', context=context))
    assert again.handle.pointer == other.handle.pointer  # kept under the caller's name
    kept.release(again)
    kept.destroy()


def test_a_reserved_rcl_node_is_the_first_nodes(context):
    kept = KeptNodes()
    kept.reserve('probe', 'kept_probe', ['--ros-args'], context=context)
    assert len(kept) == 1
    node = kept.make('probe', ['--ros-args'], lambda: Probe(context=context,
                                                            cli_args=['--ros-args']))
    assert len(kept) == 0 and node.get_parameter('gain').value == 1.0
    kept.release(node)
    kept.destroy()


def test_a_node_not_made_by_the_keeper_is_destroyed_whole(context, executor):
    """Released, a node made elsewhere leaves the graph: its rcl node may hold its files."""
    kept = KeptNodes()
    observer = rclpy.create_node('_kept_observer', context=context)
    executor.add_node(observer)

    def listed():
        return [n for n, _ in observer.get_node_names_and_namespaces()].count('kept_probe')
    kept.release(kept.make('probe', (), lambda: Probe(context=context)))
    spin_until(executor, lambda: listed() == 1, timeout=10, what='the kept one listed')
    kept.destroy()
    spin_until(executor, lambda: listed() == 0, timeout=10, what='the kept one gone')
    other = Probe(context=context)  # held here: gone by its release, not by the collector
    kept.release(other)
    assert len(kept) == 0
    spin_until(executor, lambda: listed() == 0, timeout=10, what='the other one gone')
