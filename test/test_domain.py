# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A trial's domain is its own: probed empty before, watched for another graph during the trial.

Other ROS users on the host take none of the project's lock files; a graph of theirs on the
trial's domain must fail the trial at once with the reason (which node, which topic), never
leave it waiting for commands that do not come.
"""

from __future__ import annotations

from dataclasses import replace
import time

from exosuit_control.ros import qos
from exosuit_control.ros.domain import foreign_graph, visible_nodes
from exosuit_control.trials.config import DomainBusy, TrialConfig
from exosuit_control.trials.graph import isolated_domain, probe_domain, ros_context
from exosuit_control.trials.live import LiveTrial
import pytest
import rclpy
from sensor_msgs.msg import JointState


class _Endpoint:
    def __init__(self, name, namespace):
        self.node_name, self.node_namespace = name, namespace


class _Graph:
    def __init__(self, nodes, publishers):
        self.nodes, self.publishers = nodes, publishers

    def get_node_names_and_namespaces(self):
        return self.nodes

    def count_publishers(self, topic_name):
        return len(self.publishers.get(topic_name, ()))

    def get_publishers_info_by_topic(self, topic_name):
        return [_Endpoint(*who) for who in self.publishers.get(topic_name, ())]


def test_the_watch_names_a_second_node_of_ours_and_a_second_publisher():
    alone = _Graph([('arm_plant', '/left'), ('agc_controller', '/left'), ('_ros2cli', '/')],
                   {'/left/joint_states': [('arm_plant', '/left')]})
    assert foreign_graph(alone, '/left', ['/joint_states']) is None
    twice = _Graph([('arm_plant', '/left'), ('arm_plant', '/left'), ('arm_plant', '/right')],
                   {'/left/joint_states': [('arm_plant', '/left'), ('rival', '/')],
                    '/right/joint_states': [('arm_plant', '/right')] * 5})
    assert foreign_graph(twice, '/left', ['/joint_states', '/clock']) == (
        'another ROS graph shares this domain: '
        '2 publishers on /left/joint_states (nodes /left/arm_plant, /rival)')
    # A name alone (a destroyed node the graph still lists) publishes nothing: not a graph.
    assert foreign_graph(twice, '/left', ['/clock']) is None
    assert visible_nodes(twice, leave_out=['/right/arm_plant']) == ['/left/arm_plant',
                                                                    '/left/arm_plant']


def test_a_probe_sees_a_node_on_the_domain_and_none_on_an_empty_one():
    with isolated_domain() as domain:
        assert probe_domain(domain) is None  # handed out: verified empty
        with ros_context(domain) as context:
            node = rclpy.create_node('intruder', context=context)
            try:
                assert probe_domain(domain, wait=5.0) == 'nodes /intruder on it'
            finally:
                node.destroy_node()


def test_another_graph_appearing_mid_trial_fails_it_with_the_reason():
    # The node processes: an in-process trial runs whole within one spin of its executor, and
    # the rival would only appear after it (the watch, a timer of the observer, is the same).
    config = TrialConfig(controller='gc', payload_kg=3.0, duration_s=600.0, rate_hz=200.0)
    with LiveTrial(config) as trial:
        trial.start()
        trial.spin_until(lambda: len(trial.recording.joints) > 100, 'the trial to run')
        with ros_context(trial.graph.domain) as context:
            rival = rclpy.create_node('arm_plant', context=context)  # another suit's plant
            rival.create_publisher(JointState, '/joint_states', qos.STATE)
            appeared = time.monotonic()
            try:
                with pytest.raises(DomainBusy) as caught:
                    trial.wait_finished()
                noticed = time.monotonic() - appeared
            finally:
                rival.destroy_node()
        steps = len(trial.recording.joints)
    message = str(caught.value)
    # Which topic; which node too, once discovery has told its name (it may lag the endpoint).
    assert '2 publishers on /joint_states (nodes ' in message, message
    assert f'ROS domain {trial.graph.domain}' in message
    assert steps < config.steps  # failed while it ran, not at its end
    print(f'another graph noticed {noticed:.2f} s after it appeared: {message}')


def test_a_trial_given_a_domain_refuses_another_graph_on_it_at_start_not_a_watcher():
    with isolated_domain() as domain, ros_context(domain) as context:
        watcher = rclpy.create_node('watcher', context=context)  # reads, as an echo would
        watcher.create_subscription(JointState, '/joint_states', lambda _: None, qos.OBSERVE)
        try:
            with LiveTrial(TrialConfig(duration_s=0.2, deployment='in-process'),
                           domain=domain) as trial:
                trial.start()
                trial.wait_finished()
        finally:
            watcher.destroy_node()


def test_a_trial_on_a_busy_domain_given_to_it_refuses_at_start():
    with isolated_domain() as domain, ros_context(domain) as context:
        rival = rclpy.create_node('arm_plant', context=context)
        rival.create_publisher(JointState, '/joint_states', qos.STATE)
        try:
            config = TrialConfig(duration_s=1.0, deployment='in-process')
            with pytest.raises(DomainBusy, match=r'another ROS graph shares this domain: .*a '
                               r'publisher on /joint_states \(nodes .*\) '
                               rf'\(ROS domain {domain}\): choose another ROS_DOMAIN_ID'):
                with LiveTrial(replace(config), domain=domain):
                    pass  # refused before any node starts
        finally:
            rival.destroy_node()
