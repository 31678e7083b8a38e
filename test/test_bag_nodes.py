# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of trial_recorder and trial_player at node level.

In this process on one executor (and the recorder once as its own process, for SIGTERM). Waits are
conditions with deadlines.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
from exosuit_control.data.bags import BagWriter, decode, qos_profile, read_bag, Topic
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import fill_torque, stamp_to_ns
from exosuit_control.ros.nodes.common import CountingNode, diagnostics
from exosuit_control.ros.nodes.trial_player import TrialPlayerNode
from exosuit_control.ros.nodes.trial_recorder import TrialRecorderNode
from exosuit_control.ros.params import ParameterError
from exosuit_control.ros.recording import RECORDER_METADATA_KEY
from exosuit_control.trials.graph import executable, ros_environment
from faultkit import tried
from geometry_msgs.msg import WrenchStamped
import pytest
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from test_bags import wrench
from waiting import spin_until

MS_NS = 1_000_000
WRENCH = 'geometry_msgs/msg/WrenchStamped'


class Talker(CountingNode):
    """Publishes /x (command QoS) and /s (state QoS), and diagnostics with its counts."""

    def __init__(self, context, name='talker', extra_report=0):
        super().__init__(name, context=context)
        self.x = self.create_publisher(WrenchStamped, '/x', qos.COMMAND)
        self.s = self.create_publisher(JointState, '/s', qos.STATE)
        self.diag = self.create_publisher(DiagnosticArray, '/diagnostics', qos.COMMAND)
        self.extra_report = extra_report
        self.create_timer(0.1, self.report, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def report(self):
        msg = diagnostics(self, 'ok', {})
        for kv in msg.status[0].values:  # a publisher that claims more than it sent
            if kv.key == 'published /x':
                kv.value = str(int(kv.value) + self.extra_report)
        self.diag.publish(msg)

    def send(self, k):
        self.x.publish(fill_torque(WrenchStamped(), k * MS_NS, 0.25 * k))
        msg = JointState(name=['elbow'], position=[0.01 * k])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * MS_NS, 10**9)
        self.s.publish(msg)


def recorder(context, path, **params):
    overrides = {'path': str(path), 'topics': '/x /s /diagnostics', 'flush_period': 0.05,
                 **params}
    return TrialRecorderNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_recorder_records_wire_bytes_and_checks_counts(context, executor, tmp_path, storage):
    talker = Talker(context)
    rec = recorder(context, tmp_path / 'bag', storage=storage)
    for node in (talker, rec):
        executor.add_node(node)
    spin_until(executor, rec.ready, what='the recorder to connect and see a report')
    for k in range(100):
        talker.send(k)
    spin_until(executor, lambda: rec.check.received.get('/x') == 100
               and rec.check.received.get('/s') == 100 and rec.check.complete(),
               what='every message and a report covering them')
    executor.remove_node(rec)
    rec.destroy_node()  # closes the bag
    bag = read_bag(tmp_path / 'bag')
    assert bag.complete and bag.storage == storage
    assert [decode(WRENCH, m.data).wrench.torque.z for m in bag.on('/x')] == [
        0.25 * k for k in range(100)]
    assert [m.data for m in bag.on('/x')] == [wrench(k * MS_NS, 0.25 * k) for k in range(100)]
    assert bag.topics['/s'].qos[0].durability.name == talker.s.qos_profile.durability.name
    stamps = [m.timestamp for m in bag.messages]
    assert stamps == sorted(stamps)
    report = json.loads(bag.custom_data[RECORDER_METADATA_KEY])
    assert report['complete'] and report['lost'] == 0
    assert report['topics']['/x']['checked'] and report['topics']['/x']['publisher'] == 'talker'
    assert report['topics']['/diagnostics from talker']['checked']


def test_recorder_counts_a_loss_it_is_told_about(context, executor, tmp_path):
    talker = Talker(context)
    rec = recorder(context, tmp_path / 'bag')
    for node in (talker, rec):
        executor.add_node(node)
    spin_until(executor, rec.ready, what='the recorder to connect')
    talker.extra_report = 4  # from now on the talker says it sent 4 more than it did
    for k in range(10):
        talker.send(k)
    spin_until(executor, lambda: rec.check.deliveries()['/x'].lost == 4, what='the loss')
    executor.remove_node(rec)
    rec.destroy_node()
    report = json.loads(read_bag(tmp_path / 'bag').custom_data[RECORDER_METADATA_KEY])
    assert not report['complete'] and report['topics']['/x']['lost'] == 4


def test_recorder_opens_the_next_bag_when_told_but_never_while_a_trial_runs(
        context, executor, tmp_path):
    """
    A new ``path`` closes the bag and opens the next (a warm sweep's recorder, issue 23).

    Any process may ask: refused while the plant reports a trial running (the bag it records
    goes on), for a path that exists and with custom data that is not a JSON object.
    """
    talker = Talker(context)
    plant = CountingNode('arm_plant', context=context)  # only its status: running or not
    plant_diag = plant.create_publisher(DiagnosticArray, '/diagnostics', qos.COMMAND)
    rec = recorder(context, tmp_path / 'first')
    asker = CountingNode('asker', context=context)
    client = AsyncParameterClient(asker, 'trial_recorder')
    for node in (talker, plant, rec, asker):
        executor.add_node(node)
    spin_until(executor, rec.ready, what='the recorder to connect and see a report')
    spin_until(executor, client.services_are_ready, what='the parameter services')

    def plant_says(step: int, finished: bool) -> None:
        plant_diag.publish(diagnostics(plant, 'plant', {'step': step,
                                                        'finished': str(finished).lower()}))
        spin_until(executor, lambda: rec._running.get('arm_plant') == (step > 0 and not finished),
                   what='the recorder to read the plant status')

    def ask(**values):
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        spin_until(executor, future.done, what='an answer')
        return future.result().results

    plant_says(5, False)
    for k in range(10):
        talker.send(k)
    with tried('trial_recorder: a new bag asked for while the trial runs: refused, the bag goes '
               'on'):
        (answer,) = ask(path=str(tmp_path / 'elsewhere'))
        assert not answer.successful and 'running' in answer.reason
        assert not (tmp_path / 'elsewhere').exists() and rec.path == tmp_path / 'first'
        for k in range(10, 20):
            talker.send(k)
        spin_until(executor, lambda: rec.check.received.get('/x') == 20, what='the messages')
    plant_says(1000, True)
    with tried('trial_recorder: a new bag at a path that exists, or custom data not a JSON '
               'object: refused'):
        (tmp_path / 'taken').mkdir()
        (answer,) = ask(path=str(tmp_path / 'taken'))
        assert not answer.successful and 'exists' in answer.reason
        (answer,) = ask(custom_data='[1, 2]')
        assert not answer.successful and 'JSON object' in answer.reason
        assert rec.path == tmp_path / 'first' and rec.writer is not None
    spin_until(executor, rec.check.complete, what='a report covering the messages')
    # Complete, nothing new: its status goes out on its period, not on its own status coming
    # back to it on /diagnostics (that fed itself once: the drain on stop never went quiet).
    sent, began = rec._pub_diag.published, time.monotonic()
    spin_until(executor, lambda: time.monotonic() - began > 0.5, what='half a second')
    assert rec._pub_diag.published - sent <= 3
    answers = ask(custom_data=json.dumps({'trial': 'second'}), path=str(tmp_path / 'second'))
    assert all(a.successful for a in answers), answers
    first = read_bag(tmp_path / 'first')
    assert first.complete and len(list(first.on('/x'))) == 20
    assert json.loads(first.custom_data[RECORDER_METADATA_KEY])['complete']
    spin_until(executor, rec.ready, what='the recorder ready for the second bag')
    for k in range(5):
        talker.send(k)
    spin_until(executor, lambda: rec.check.received.get('/x') == 5 and rec.check.complete(),
               what="the second bag's messages and a report covering them")
    (answer,) = ask(path='')
    assert answer.successful and rec.writer is None and not rec.ready()
    second = read_bag(tmp_path / 'second')
    assert [m.data for m in second.on('/x')] == [wrench(k * MS_NS, 0.25 * k) for k in range(5)]
    assert second.custom_data['trial'] == 'second'
    assert json.loads(second.custom_data[RECORDER_METADATA_KEY])['complete']
    for node in (talker, plant, rec, asker):
        executor.remove_node(node)
        node.destroy_node()


def test_recorder_refuses_an_existing_path(context, tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(ParameterError, match='exists'):
        recorder(context, tmp_path / 'bag')


def test_recorder_closes_its_bag_on_sigterm(context, executor, tmp_path):
    env = ros_environment(int(os.environ['ROS_DOMAIN_ID']))
    cmd = [*executable('trial_recorder', env), '--ros-args', '-p', f'path:={tmp_path / "bag"}',
           '-p', 'topics:=/x /diagnostics', '-p', 'flush_period:=0.1']
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        talker = Talker(context)
        executor.add_node(talker)
        status = {}

        def on_diag(msg):
            for s in msg.status:
                if s.name == 'trial_recorder':
                    status.update({kv.key: kv.value for kv in s.values})

        talker.create_subscription(DiagnosticArray, '/diagnostics', on_diag, qos.COMMAND)
        spin_until(executor, lambda: status.get('ready') == 'true', timeout=30,
                   what='the recorder process to connect')
        for k in range(200):
            talker.send(k)
        spin_until(executor, lambda: status.get('complete') == 'true'
                   and status.get('recorded /x') == '200', timeout=30,
                   what='the recorder to get all 200 and a report')
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    bag = read_bag(tmp_path / 'bag')
    assert bag.complete and len(bag.on('/x')) == 200
    report = json.loads(bag.custom_data[RECORDER_METADATA_KEY])
    assert report['complete'] and report['topics']['/x']['expected'] == 200


# -- player -------------------------------------------------------------------------------------
def bag_with(path, messages):
    """``messages``: (topic, timestamp, wire bytes); topics are WrenchStamped, command QoS."""
    writer = BagWriter(path)
    for topic in sorted({t for t, _, _ in messages}):
        writer.add_topic(Topic(topic, WRENCH, (qos_profile(True, False),)))
    for topic, timestamp, data in messages:
        writer.write(topic, timestamp, data)
    writer.close()
    return path


def player(context, bag, **params):
    return TrialPlayerNode(context=context, parameter_overrides=[
        Parameter('bag', value=str(bag)), *(Parameter(k, value=v) for k, v in params.items())])


def test_player_plays_a_selection_renamed_from_an_offset(context, executor, tmp_path):
    messages = [('/a', k * 10 * MS_NS, wrench(k * MS_NS, float(k))) for k in range(20)]
    messages += [('/b', k * 10 * MS_NS + 1, wrench(k * MS_NS, -1.0)) for k in range(20)]
    bag = bag_with(tmp_path / 'bag', sorted(messages, key=lambda m: m[1]))
    got = []
    probe = CountingNode('probe', context=context)
    probe.create_subscription(WrenchStamped, '/renamed', got.append, qos.COMMAND)
    probe.create_subscription(WrenchStamped, '/b', lambda m: got.append(None), qos.COMMAND)
    node = player(context, bag, topics='/a', remap='/a:=/renamed', rate=20.0,
                  start_offset=0.05, min_subscribers=1)
    for n in (probe, node):
        executor.add_node(n)
    spin_until(executor, lambda: node.finished and len(got) == 15, what='the play')
    assert [m.wrench.torque.z for m in got] == [float(k) for k in range(5, 20)]
    assert None not in got  # /b was not selected


def test_player_refuses_what_the_bag_lacks(context, tmp_path):
    bag = bag_with(tmp_path / 'bag', [('/a', 0, wrench(0, 1.0))])
    with pytest.raises(ParameterError, match='no /nothing'):
        player(context, bag, topics='/nothing')
    with pytest.raises(ParameterError, match='FROM:=TO'):
        player(context, bag, remap='/a')
    with pytest.raises(ParameterError, match='cannot read'):
        player(context, tmp_path / 'missing')


def test_player_lockstep_waits_for_each_answer_and_plays_a_stamp_once(context, executor,
                                                                      tmp_path):
    messages = []
    for k in range(30):
        messages.append(('/s', k * MS_NS, wrench(k * MS_NS, float(k))))
        if k == 7:  # the plant resent sample 7: played once
            messages.append(('/s', k * MS_NS + 5, wrench(k * MS_NS, float(k))))
    bag = bag_with(tmp_path / 'bag', messages)
    probe = CountingNode('probe', context=context)
    answer = probe.create_publisher(WrenchStamped, '/motor_torque_cmd', qos.COMMAND)
    seen, ahead = [], []

    def on_sample(msg):
        stamp = stamp_to_ns(msg.header.stamp)
        if seen and stamp > seen[-1] + MS_NS:
            ahead.append(stamp)  # a sample before the previous one was answered
        if stamp not in seen:
            seen.append(stamp)
        answer.publish(fill_torque(WrenchStamped(), stamp, 0.0))

    probe.create_subscription(WrenchStamped, '/s', on_sample, qos.COMMAND)
    node = player(context, bag, mode='lockstep', topics='/s', lockstep_topic='/motor_torque_cmd')
    for n in (probe, node):
        executor.add_node(n)
    spin_until(executor, lambda: node.finished, timeout=30, what='the lockstep play')
    assert seen == [k * MS_NS for k in range(30)] and not ahead
    assert node.counts['missed'] == 0
    assert node.position == 30


def test_player_resends_the_first_sample_until_answered(context, executor, tmp_path):
    """An answerer that is not there yet (discovery) must not cost the first sample."""
    bag = bag_with(tmp_path / 'bag',
                   [('/s', k * MS_NS, wrench(k * MS_NS, float(k))) for k in range(3)])
    probe = CountingNode('probe', context=context)
    answer = probe.create_publisher(WrenchStamped, '/motor_torque_cmd', qos.COMMAND)
    copies = []

    def on_sample(msg):
        stamp = stamp_to_ns(msg.header.stamp)
        copies.append(stamp)
        # Ignore sample 0 for five copies: longer than lockstep_timeout.
        if stamp > 0 or copies.count(0) > 5:
            if stamp == 0:  # the rest may take long on a loaded machine: not what is tested
                node.set_parameters([Parameter('lockstep_timeout', value=30.0)])
            answer.publish(fill_torque(WrenchStamped(), stamp, 0.0))

    probe.create_subscription(WrenchStamped, '/s', on_sample, qos.COMMAND)
    node = player(context, bag, mode='lockstep', topics='/s', lockstep_timeout=0.05,
                  resend_period=0.02)
    for n in (probe, node):
        executor.add_node(n)
    spin_until(executor, lambda: node.finished, timeout=30, what='the lockstep play')
    assert node.counts['missed'] == 0 and copies.count(0) > 5
    assert sorted(set(copies)) == [0, MS_NS, 2 * MS_NS]


def test_player_process_exits_when_done_and_stays_with_exit_when_done_false(
        context, executor, tmp_path):
    bag = bag_with(tmp_path / 'bag',
                   [('/a', k * MS_NS, wrench(k * MS_NS, float(k))) for k in range(50)])
    got, finished = [], []
    probe = CountingNode('probe', context=context)
    probe.create_subscription(WrenchStamped, '/a', got.append, qos.COMMAND)
    probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: finished.extend(
        s for s in m.status if s.name == 'trial_player' and s.message == 'finished'),
        qos.COMMAND)
    client = AsyncParameterClient(probe, 'trial_player')
    executor.add_node(probe)
    env = ros_environment(int(os.environ['ROS_DOMAIN_ID']))
    for exit_when_done in (True, False):
        got.clear()
        finished.clear()
        cmd = [*executable('trial_player', env), '--ros-args', '-p', f'bag:={bag}',
               '-p', 'min_subscribers:=1', '-p', 'exit_grace:=0.0',
               '-p', f'exit_when_done:={str(exit_when_done).lower()}']
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        try:
            if exit_when_done:
                deadline = time.monotonic() + 30
                while proc.poll() is None:
                    assert time.monotonic() < deadline, 'the player did not exit'
                    executor.spin_once(timeout_sec=0.05)
                out, _ = proc.communicate(timeout=30)
                assert proc.returncode == 0, out
                assert b'exiting: the play has finished' in out
            else:
                spin_until(executor, lambda: bool(finished), timeout=30, what='the finish')
                # Still serving after it finished: its parameter service answers.
                spin_until(executor, client.services_are_ready, what='its parameter service')
                future = client.get_parameters(['exit_when_done'])
                spin_until(executor, future.done, what='an answer')
                assert future.result().values[0].bool_value is False
                assert proc.poll() is None
                proc.send_signal(signal.SIGINT)
                proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        spin_until(executor, lambda: len(got) == 50, what='all 50 messages')
