# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Each node's topic behaviour, with the nodes in this process on one executor (no launch)."""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from exosuit_control.control.admission import TIME_SOURCE_FIXED
from exosuit_control.control.estimators import EstimatorParams
from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_control.ros import qos
from exosuit_control.ros.conversions import (
    fill_acceleration,
    fill_joint_state,
    fill_torque,
    JointSample,
    named_values_from_msg,
    stamp_to_ns,
)
from exosuit_control.ros.nodes.agc_controller import AgcControllerNode, ESTIMATE_NAMES
from exosuit_control.ros.nodes.arm_plant import ArmPlantNode
from exosuit_control.ros.nodes.cable_transmission import CableTransmissionNode
from exosuit_control.ros.nodes.metabolic_monitor import MetabolicMonitorNode
from exosuit_control.ros.params import ParameterError
from exosuit_control.ros.recording import record_sample, Recording
from exosuit_sim.arm import ArmParams, GRAVITY
from exosuit_sim.cable import CableParams, gain, motor_velocity
from exosuit_sim.energy import ENERGY_NAMES
from exosuit_sim.human import HumanParams
from faultkit import tried
from geometry_msgs.msg import AccelStamped, WrenchStamped
from keyed import paired, prove
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
import table2
from waiting import spin_until

MS_NS = 1_000_000
TRUTH = ['/ground_truth/joint_states', '/ground_truth/human_torque']
"""What the metabolic monitor reads."""


class Probe(Node):
    """Publishes the plant's topics by hand and records what the node under test answers."""

    def __init__(self, context, commands=True, motor=True, sensors=True, acceleration=True):
        super().__init__('probe', context=context)
        self.accel = None
        if sensors:  # a plant under test: the nodes would rightly see rivals on these
            self.joint = self.create_publisher(JointState, '/joint_states', qos.STATE)
            if acceleration:
                self.accel = self.create_publisher(AccelStamped, '/elbow/acceleration',
                                                   qos.STATE)
            self.human = self.create_publisher(WrenchStamped, '/human_torque', qos.STATE)
            self.true_joint = self.create_publisher(JointState, '/ground_truth/joint_states',
                                                    qos.STATE)
            self.true_human = self.create_publisher(WrenchStamped, '/ground_truth/human_torque',
                                                    qos.STATE)
        if commands:  # a node under test may rightly treat these as rival publishers
            self.assist = self.create_publisher(WrenchStamped, '/assist_torque_cmd',
                                                qos.COMMAND)
            prove(self, self.assist)  # it plays the controller: it holds the key
            if motor:
                self.motor = self.create_publisher(WrenchStamped, '/motor_torque_cmd',
                                                   qos.COMMAND)
                prove(self, self.motor)  # and the transmission
        self.received: dict[str, list] = {}
        for topic, kind, profile in (
                ('/assist_torque_cmd', WrenchStamped, qos.COMMAND),
                ('/motor_torque_cmd', WrenchStamped, qos.COMMAND),
                ('/agc/estimate', JointState, qos.OBSERVE),
                ('/metabolic/energy', JointState, qos.OBSERVE),
                ('/joint_states', JointState, qos.STATE),
                ('/human_torque', WrenchStamped, qos.STATE),
                ('/ground_truth/joint_states', JointState, qos.STATE),
                ('/ground_truth/human_torque', WrenchStamped, qos.STATE)):
            self.received[topic] = []
            self.create_subscription(kind, topic, self.received[topic].append, profile)

    def sample(self, stamp, angle=0.5, velocity=0.0, accel=0.0, human=0.0, assist=0.0,
               motor_velocity_=0.0):
        joint = JointSample(stamp, angle, velocity, assist, 0.0, motor_velocity_, 0.0)
        self.human.publish(fill_torque(WrenchStamped(), stamp, human))
        if self.accel is not None:
            self.accel.publish(fill_acceleration(AccelStamped(), stamp, accel))
        self.joint.publish(fill_joint_state(JointState(), joint))
        # The truth, as ideal sensors give it: the same values.
        self.true_human.publish(fill_torque(WrenchStamped(), stamp, human))
        self.true_joint.publish(fill_joint_state(JointState(), joint))

    def stamps(self, topic):
        return [stamp_to_ns(m.header.stamp) for m in self.received[topic]]


def connect(executor, probe, node, topics):
    executor.add_node(node)
    executor.add_node(probe)
    spin_until(executor, lambda: all(probe.count_subscribers(t) >= 1 for t in topics),
               what='discovery')
    # Discovery first, then matching: wait until our publishers have matched readers.
    spin_until(executor, lambda: all(
        getattr(probe, attr).get_subscription_count() >= 1
        for attr, t in (('joint', '/joint_states'), ('accel', '/elbow/acceleration'),
                        ('human', '/human_torque'), ('assist', '/assist_torque_cmd'),
                        ('true_joint', '/ground_truth/joint_states'),
                        ('true_human', '/ground_truth/human_torque'),
                        ('motor', '/motor_torque_cmd')) if t in topics), what='matching')
    spin_until(executor, lambda: paired(node), what='pairing')


# -- agc_controller -----------------------------------------------------------------------------
def test_controller_answers_each_sample_with_its_own_stamp(context, executor):
    node = AgcControllerNode(context=context, parameter_overrides=[
        Parameter('mode', value='gc'), Parameter('gc.payload_mass', value=3.0)])
    probe = Probe(context)
    connect(executor, probe, node, ['/joint_states', '/elbow/acceleration', '/human_torque'])
    probe.sample(5 * MS_NS, angle=0.5)
    spin_until(executor, lambda: probe.received['/assist_torque_cmd'], what='a command')
    cmd = probe.received['/assist_torque_cmd'][0]
    assert stamp_to_ns(cmd.header.stamp) == 5 * MS_NS
    assert cmd.wrench.torque.z == pytest.approx(
        table2.sigma(3.0) * 9.81 * math.sin(0.5), rel=1e-12)
    spin_until(executor, lambda: probe.received['/agc/estimate'], what='an estimate')
    stamp, values = named_values_from_msg(probe.received['/agc/estimate'][0], ESTIMATE_NAMES)
    assert stamp == 5 * MS_NS and len(values) == len(ESTIMATE_NAMES)


def test_controller_without_acceleration_runs_filtered(context, executor):
    """
    Check that the controller without acceleration runs the filtered estimator.

    ``acceleration_input`` none and ``filtered``: no /elbow/acceleration publisher exists and the
    node does not subscribe to it; every sample of joint state and human torque is answered with a
    command and an estimate carrying the excitation, which grows with motion.
    """
    node = AgcControllerNode(context=context, parameter_overrides=[
        Parameter('estimator.kind', value='filtered'),
        Parameter('acceleration_input', value='none')])
    probe = Probe(context, acceleration=False)
    connect(executor, probe, node, ['/joint_states', '/human_torque'])
    assert probe.count_publishers('/elbow/acceleration') == 0
    assert node.count_subscribers('/elbow/acceleration') == 0
    sigma, steps = 1.2385, 500
    for k in range(steps):
        t = k * 1e-3
        angle, velocity = 0.5 + 0.4 * math.sin(6.0 * t), 2.4 * math.cos(6.0 * t)
        probe.sample(k * MS_NS, angle=angle, velocity=velocity,
                     human=sigma * GRAVITY * math.sin(angle))
        spin_until(executor, lambda k=k: len(probe.received['/agc/estimate']) > k,
                   what=f'the estimate of sample {k}')
    assert probe.stamps('/assist_torque_cmd') == [k * MS_NS for k in range(steps)]
    assert node.counts['samples'] == steps and node.counts['zero_commands'] == 0
    names = (*ESTIMATE_NAMES[:4], 'excitation')
    assert ESTIMATE_NAMES == names
    excitation = [named_values_from_msg(m, names)[1][4]
                  for m in probe.received['/agc/estimate']]
    assert excitation[0] < 1e-12 and excitation[-1] > 1e3 * excitation[100] > 0.0
    assert node.controller.estimator.excited_directions == 3
    assert node.controller.estimator.frozen > 0  # the first samples, before R̄ had data
    # The trial recording reads the estimates by name: the new entry is simply not taken.
    rec = Recording()
    record_sample(rec, '/agc/estimate', probe.received['/agc/estimate'][-1])
    assert len(rec.estimates[(steps - 1) * MS_NS]) == 4


def test_controller_drops_malformed_input_and_keeps_running(context, executor):
    node = AgcControllerNode(context=context, parameter_overrides=[
        Parameter('recovery_steps', value=0)])
    probe = Probe(context)
    connect(executor, probe, node, ['/joint_states', '/elbow/acceleration', '/human_torque'])
    bad_names = JointState(name=['elbow'], position=[0.1], velocity=[0.0], effort=[0.0])
    probe.joint.publish(bad_names)
    probe.human.publish(fill_torque(WrenchStamped(), 1 * MS_NS, float('nan')))
    short = fill_joint_state(JointState(), JointSample(1 * MS_NS, 0.1, 0, 0, 0, 0, 0))
    short.velocity = [0.0]
    probe.joint.publish(short)
    spin_until(executor, lambda: node.counts['malformed'] == 3, what='three drops')
    # Each bad message whose stamp could be read is answered with zero assistance.
    spin_until(executor, lambda: len(probe.received['/assist_torque_cmd']) == 3,
               what='three zeros')
    assert {m.wrench.torque.z for m in probe.received['/assist_torque_cmd']} == {0.0}
    assert node.watchdog.trips >= 1 and node.counts['samples'] == 0
    probe.sample(2 * MS_NS, angle=0.5)
    spin_until(executor, lambda: len(probe.received['/assist_torque_cmd']) == 4,
               what='a command')
    assert node.counts['samples'] == 1 and not node.watchdog.tripped
    sigma_hat = node.controller.estimator.estimate[2]
    assert probe.received['/assist_torque_cmd'][-1].wrench.torque.z == pytest.approx(
        sigma_hat * GRAVITY * math.sin(0.5), rel=1e-12)


def test_a_failing_callback_is_caught_at_the_node_boundary(context, executor, monkeypatch):
    node = AgcControllerNode(context=context, parameter_overrides=[
        Parameter('recovery_steps', value=0)])
    probe = Probe(context)
    diagnostics = []
    probe.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, qos.COMMAND)
    connect(executor, probe, node, ['/joint_states', '/elbow/acceleration', '/human_torque'])
    offer = node.supervisor.offer

    def broken(stream, *args, **kwargs):
        if stream == 'joint':
            raise ZeroDivisionError('float division by zero')
        return offer(stream, *args, **kwargs)

    monkeypatch.setattr(node.supervisor, 'offer', broken)
    probe.sample(1 * MS_NS, angle=0.5)
    spin_until(executor, lambda: probe.received['/assist_torque_cmd'], what='an answer')
    zero = probe.received['/assist_torque_cmd'][-1]
    assert (stamp_to_ns(zero.header.stamp), zero.wrench.torque.z) == (1 * MS_NS, 0.0)
    assert node.counts['internal_errors'] == 1 and node.watchdog.tripped
    spin_until(executor, lambda: any(
        s.level == DiagnosticStatus.ERROR and 'internal error in subscription /joint_states: '
        'ZeroDivisionError' in s.message for d in diagnostics for s in d.status),
        what='an ERROR diagnostic naming the failure')
    monkeypatch.setattr(node.supervisor, 'offer', offer)  # the node kept serving
    probe.sample(2 * MS_NS, angle=0.5)
    spin_until(executor, lambda: len(probe.received['/assist_torque_cmd']) == 2
               and probe.received['/assist_torque_cmd'][-1].wrench.torque.z > 0.0,
               what='assistance again')


def test_controller_answers_a_resent_sample_without_updating_twice(context, executor):
    node = AgcControllerNode(context=context)
    probe = Probe(context)
    connect(executor, probe, node, ['/joint_states', '/elbow/acceleration', '/human_torque'])
    for _ in range(2):
        probe.sample(3 * MS_NS, angle=0.7, accel=1.0, human=0.5)
    spin_until(executor, lambda: len(probe.received['/assist_torque_cmd']) == 2,
               what='two answers')
    first, second = probe.received['/assist_torque_cmd']
    assert first.wrench.torque.z == second.wrench.torque.z
    assert (node.counts['samples'], node.counts['repeated'], node.counts['malformed']) == (1, 1, 0)
    probe.sample(2 * MS_NS)  # older than the last: not the plant's next step, refused
    spin_until(executor, lambda: node.counts['bad_stamps'] >= 1, what='a refused stamp')
    assert node.counts['samples'] == 1 and 'not the next sample' in node.watchdog.reason


# -- cable_transmission -------------------------------------------------------------------------
@pytest.mark.parametrize('speed', [1.0, -1.0])
def test_cable_maps_assist_to_motor_torque(context, executor, speed):
    node = CableTransmissionNode(context=context, parameter_overrides=[
        Parameter('max_torque_rate', value=1e5)])
    probe = Probe(context, motor=False)  # the cable would rightly see a rival
    connect(executor, probe, node, ['/joint_states', '/assist_torque_cmd'])
    angle = math.pi / 2
    probe.sample(7 * MS_NS, angle=angle, motor_velocity_=speed)
    probe.assist.publish(fill_torque(WrenchStamped(), 7 * MS_NS, 10.0))
    spin_until(executor, lambda: probe.received['/motor_torque_cmd'], what='a motor command')
    cmd = probe.received['/motor_torque_cmd'][0]
    assert stamp_to_ns(cmd.header.stamp) == 7 * MS_NS
    assert cmd.wrench.torque.z == pytest.approx(10.0 / gain(angle, speed, CableParams()))


def test_cable_never_pushes_and_respects_its_limit(context, executor, capfd):
    node = CableTransmissionNode(context=context, parameter_overrides=[
        Parameter('max_motor_torque', value=0.05), Parameter('max_torque_rate', value=1e5)])
    probe = Probe(context, motor=False)  # the cable would rightly see a rival
    terminal = []  # what a person running it reads on the terminal (rcutils writes stderr)

    def logged(level: str, text: str) -> bool:
        terminal.append(capfd.readouterr().err)
        return any(f'[{level}]' in line and '[cable_transmission]' in line and text in line
                   for line in ''.join(terminal).splitlines())

    connect(executor, probe, node, ['/joint_states', '/assist_torque_cmd'])
    for k, assist in enumerate((50.0, -5.0), start=1):
        probe.sample(k * MS_NS, angle=1.0, motor_velocity_=1.0)
        probe.assist.publish(fill_torque(WrenchStamped(), k * MS_NS, assist))
    spin_until(executor, lambda: len(probe.received['/motor_torque_cmd']) == 2,
               what='two commands')
    assert [m.wrench.torque.z for m in probe.received['/motor_torque_cmd']] == [0.05, 0.0]
    assert node.counts['negative_tension'] == 1 and node.watchdog.tripped
    spin_until(executor, lambda: logged('WARN', 'held at max_motor_torque 0.05 N·m')
               and logged('ERROR', 'zero torque: negative tension'),
               what='the limit and the trip on the console')
    probe.sample(3 * MS_NS, angle=1.0, motor_velocity_=1.0)
    probe.assist.publish(fill_torque(WrenchStamped(), 3 * MS_NS, float('inf')))
    spin_until(executor, lambda: node.counts['malformed'] == 1, what='a drop')
    spin_until(executor, lambda: len(probe.received['/motor_torque_cmd']) == 3, what='a zero')
    assert probe.received['/motor_torque_cmd'][-1].wrench.torque.z == 0.0


class Lifecycle:
    """What ``ros2 lifecycle get/set <node>`` calls: the node's standard lifecycle services."""

    def __init__(self, probe, executor, node_name):
        self.executor = executor
        self._change = probe.create_client(ChangeState, f'/{node_name}/change_state')
        self._get = probe.create_client(GetState, f'/{node_name}/get_state')
        spin_until(executor, lambda: self._change.service_is_ready()
                   and self._get.service_is_ready(), what='the lifecycle services')

    def _call(self, client, request):
        future = client.call_async(request)
        spin_until(self.executor, future.done, what='a lifecycle service')
        return future.result()

    def state(self):
        return self._call(self._get, GetState.Request()).current_state.label

    def change(self, label):
        return self._call(self._change,
                          ChangeState.Request(transition=Transition(label=label))).success


def test_cable_lifecycle_through_the_standard_services(context, executor):
    """What `ros2 lifecycle set /cable_transmission ...` does: zero torque unless active."""
    node = CableTransmissionNode(context=context, parameter_overrides=[
        Parameter('max_torque_rate', value=1e5), Parameter('recovery_steps', value=3),
        Parameter('autostart', value=False)])
    probe = Probe(context, motor=False)
    connect(executor, probe, node, ['/joint_states', '/assist_torque_cmd'])
    lifecycle = Lifecycle(probe, executor, 'cable_transmission')
    step = [0]

    def answer():  # the next sample with a request of 5 N·m; the torque it gets
        step[0] += 1
        k = step[0]
        probe.sample(k * MS_NS, angle=1.0, motor_velocity_=1.0)
        probe.assist.publish(fill_torque(WrenchStamped(), k * MS_NS, 5.0))
        spin_until(executor, lambda: k * MS_NS in probe.stamps('/motor_torque_cmd'),
                   what=f'the answer to sample {k}')
        return probe.received['/motor_torque_cmd'][-1].wrench.torque.z

    assert lifecycle.state() == 'unconfigured'
    assert [answer() for _ in range(5)] == [0.0] * 5
    assert lifecycle.change('configure') and lifecycle.state() == 'inactive'
    assert [answer() for _ in range(5)] == [0.0] * 5
    assert 'not active' in node.watchdog.reason
    assert lifecycle.change('activate') and lifecycle.state() == 'active'
    torques = [answer() for _ in range(6)]
    assert torques[:3] == [0.0] * 3 and all(t > 0.0 for t in torques[3:])  # after recovery
    assert lifecycle.change('deactivate') and lifecycle.state() == 'inactive'
    assert answer() == 0.0
    assert not lifecycle.change('deactivate')  # not a transition of inactive: refused, no change
    assert lifecycle.change('activate') and [answer() for _ in range(6)][-1] > 0.0
    assert lifecycle.change('shutdown') and lifecycle.state() == 'finalized'
    assert answer() == 0.0


def test_controller_lifecycle_through_the_standard_services(context, executor):
    """
    Check the controller's lifecycle through the standard services.

    `ros2 lifecycle set /agc_controller ...`: zero assistance unless active, every sample answered
    all the same; cleanup forgets the estimate.
    """
    node = AgcControllerNode(context=context, parameter_overrides=[
        Parameter('mode', value='gc'), Parameter('recovery_steps', value=3),
        Parameter('autostart', value=False)])
    probe = Probe(context)
    connect(executor, probe, node, ['/joint_states', '/elbow/acceleration', '/human_torque'])
    lifecycle = Lifecycle(probe, executor, 'agc_controller')
    step = [0]
    initial = tuple(node.controller.estimator.estimate)

    def answer():  # the next sample, with a human torque the estimator learns from
        step[0] += 1
        k = step[0]
        probe.sample(k * MS_NS, angle=0.5, velocity=0.1 * k, accel=1.0, human=3.0)
        spin_until(executor, lambda: k * MS_NS in probe.stamps('/assist_torque_cmd'),
                   what=f'the answer to sample {k}')
        return probe.received['/assist_torque_cmd'][-1].wrench.torque.z

    gc = table2.sigma(0.0) * 9.81 * math.sin(0.5)
    assert lifecycle.state() == 'unconfigured'
    assert [answer() for _ in range(3)] == [0.0] * 3
    assert lifecycle.change('configure') and lifecycle.state() == 'inactive'
    assert [answer() for _ in range(3)] == [0.0] * 3
    assert 'not active' in node.watchdog.reason
    assert lifecycle.change('activate') and lifecycle.state() == 'active'
    torques = [answer() for _ in range(6)]
    assert torques[:3] == [0.0] * 3  # the watchdog's recovery, as after any fault
    assert torques[3:] == [pytest.approx(gc, rel=1e-12)] * 3
    assert lifecycle.change('deactivate') and answer() == 0.0
    assert tuple(node.controller.estimator.estimate) != initial  # inactive, it went on learning
    assert lifecycle.change('cleanup') and lifecycle.state() == 'unconfigured'
    assert tuple(node.controller.estimator.estimate) == initial  # forgotten
    assert not lifecycle.change('activate')  # not a transition of unconfigured: refused
    assert answer() == 0.0
    assert lifecycle.change('shutdown') and lifecycle.state() == 'finalized'
    assert answer() == 0.0


def test_cable_zeroes_a_sample_left_unanswered_by_a_silent_plant(context, executor):
    """A plant killed mid-publish: this node got the last sample, the controller did not."""
    node = CableTransmissionNode(context=context, parameter_overrides=[
        Parameter('max_torque_rate', value=1e5), Parameter('recovery_steps', value=0),
        Parameter('silence_timeout', value=0.2)])
    probe = Probe(context, motor=False)
    connect(executor, probe, node, ['/joint_states', '/assist_torque_cmd'])
    probe.sample(1 * MS_NS, angle=1.0, motor_velocity_=1.0)
    probe.assist.publish(fill_torque(WrenchStamped(), 1 * MS_NS, 5.0))
    spin_until(executor, lambda: probe.received['/motor_torque_cmd'], what='a motor command')
    assert probe.received['/motor_torque_cmd'][0].wrench.torque.z > 0.0
    probe.sample(2 * MS_NS, angle=1.0, motor_velocity_=1.0)  # its command never comes
    spin_until(executor, lambda: len(probe.received['/motor_torque_cmd']) == 2,
               what='the take-back')
    last = probe.received['/motor_torque_cmd'][-1]
    assert (stamp_to_ns(last.header.stamp), last.wrench.torque.z) == (2 * MS_NS, 0.0)
    assert 'plant silent' in node.watchdog.reason


# -- arm_plant ----------------------------------------------------------------------------------
# The probe plays the cable node, so the plant's motor side follows it.


def lockstep_plant(context, executor, *overrides):
    """Start a lockstep plant with these parameters; (it, the probe that plays its cable)."""
    node = ArmPlantNode(context=context, parameter_overrides=list(overrides))
    probe = Probe(context)
    executor.add_node(node)
    executor.add_node(probe)
    spin_until(executor, lambda: node.started, what='start')
    return node, probe


def wait_sample(executor, probe, k):
    spin_until(executor, lambda: k * MS_NS in probe.stamps('/joint_states'), what=f'sample {k}')


def test_plant_lockstep_waits_for_each_command(context, executor):
    node, probe = lockstep_plant(context, executor, Parameter('duration', value=0.005),
                                 Parameter('payload_mass', value=3.0))
    for k in range(6):
        wait_sample(executor, probe, k)
        assert node.step == k
        if k < 5:
            probe.motor.publish(fill_torque(WrenchStamped(), (k + 7) * MS_NS, 0.1))  # stale
            probe.motor.publish(fill_torque(WrenchStamped(), k * MS_NS, 0.1))
    spin_until(executor, lambda: node.finished, what='the end')
    assert node.step == 5
    assert node.counts['missed_commands'] == 0
    assert node.counts['stale_commands'] >= 5
    # Sample k carries the torque held over step k-1: τ_m as commanded, τ_a = G·τ_m.
    last = probe.received['/joint_states'][-1]
    assert last.effort[1] == 0.1 and last.effort[0] > 0.0


def test_plant_motor_stop_applies_zero_from_the_next_step_until_released(context, executor):
    """The motor stage's STOP (``motor.stop``): latched at start-up, released, latched again."""
    node, probe = lockstep_plant(context, executor, Parameter('duration', value=0.006),
                                 Parameter('motor.stop', value=True))
    for k in range(6):
        wait_sample(executor, probe, k)
        if k in (2, 4):  # between two steps, as a set_parameters request is served
            assert node.set_parameters([Parameter('motor.stop', value=k == 4)])[0].successful
        probe.motor.publish(fill_torque(WrenchStamped(), k * MS_NS, 0.1))
    spin_until(executor, lambda: node.finished and 6 * MS_NS in probe.stamps('/joint_states'),
               what='the end')
    # Sample k carries τ_m applied over step k-1: zero while latched (steps 0, 1, 4, 5), as
    # commanded while released (steps 2, 3).
    applied = {stamp_to_ns(m.header.stamp) // MS_NS: m.effort[1]
               for m in probe.received['/joint_states']}
    assert [applied[k] for k in range(1, 7)] == [0.0, 0.0, 0.1, 0.1, 0.0, 0.0], applied
    assert node.motor.counts['stopped'] == 4 and node.motor.stop.latches == 2
    assert node.motor.stop.after == 4 * MS_NS  # the sample waiting for its command at the latch


def test_plant_counts_a_missing_command_and_steps_with_zero_torque(context, executor):
    node = ArmPlantNode(context=context, parameter_overrides=[
        Parameter('duration', value=0.002), Parameter('command_timeout', value=0.05),
        Parameter('resend_period', value=0.01)])
    probe = Probe(context)  # the cable, which never answers
    executor.add_node(node)
    executor.add_node(probe)
    spin_until(executor, lambda: 2 * MS_NS in probe.stamps('/joint_states'), what='the end')
    assert node.finished and node.counts['missed_commands'] == 2
    # Each unanswered sample went out again every 10 ms until its 50 ms were up (at most 4 times;
    # fewer if the watch timer ran late): the resends counted are the copies received.
    stamps = [stamp_to_ns(m.header.stamp) for m in probe.received['/joint_states']]
    copies = len(stamps) - len(set(stamps))
    assert node.counts['resends'] == copies and 1 <= copies <= 8, stamps
    final = [m for m in probe.received['/joint_states']
             if stamp_to_ns(m.header.stamp) == 2 * MS_NS]
    assert final and final[-1].effort[0] == 0.0 and final[-1].effort[1] == 0.0


def test_plant_finish_ends_a_running_trial_and_never_restarts_it(context, executor, capfd):
    """
    Check ``finish`` through the plant's own parameter service (``ros2 param set``).

    Refused before the trial has started; on a running trial it ends it at the current step, as
    reaching ``duration`` does (reported, logged, no sample after it); false is then refused.
    """
    node = ArmPlantNode(context=context, parameter_overrides=[
        Parameter('autostart', value=False), Parameter('command_timeout', value=60.0),
        ])  # no command is missed however slow the machine: the steps are the test's
    probe = Probe(context)
    reports: list[DiagnosticStatus] = []
    probe.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: reports.extend(
        s for s in msg.status if s.name == 'arm_plant'), qos.COMMAND)
    executor.add_node(node)
    executor.add_node(probe)
    client = AsyncParameterClient(probe, 'arm_plant')
    spin_until(executor, client.services_are_ready, what='parameter services')
    terminal = []  # what a person running it reads on the terminal (rcutils writes stderr)

    def logged(text: str) -> bool:
        terminal.append(capfd.readouterr().err)
        return any('[arm_plant]' in line and text in line
                   for line in ''.join(terminal).splitlines())

    def set_(value):
        future = client.set_parameters([Parameter('finish', value=value)])
        spin_until(executor, future.done, what=f'set finish {value}')
        return future.result().results[0]

    early = set_(True)
    assert not early.successful and early.reason == (
        'finish: the trial has not started, so there is nothing to finish (autostart true '
        'starts it)')
    assert not node.started and not node.finished and node.params.finish is False
    future = client.set_parameters([Parameter('autostart', value=True)])
    spin_until(executor, future.done, what='set autostart')
    assert future.result().results[0].successful
    spin_until(executor, lambda: node.started, what='start')
    for k in range(3):
        spin_until(executor, lambda k=k: k * MS_NS in probe.stamps('/joint_states'),
                   what=f'sample {k}')
        probe.motor.publish(fill_torque(WrenchStamped(), k * MS_NS, 0.1))
    spin_until(executor, lambda: 3 * MS_NS in probe.stamps('/joint_states'), what='sample 3')
    assert node.step == 3 and not node.finished

    done = set_(True)
    assert done.successful, done.reason
    assert node.finished and node.step == 3 and node.params.finish is True
    spin_until(executor, lambda: logged('finish requested: the trial ends at step 3')
               and logged('trial finished: 3 steps'), what='the end on the terminal')
    spin_until(executor, lambda: any(
        r.message == 'finished' and {kv.key: kv.value for kv in r.values}.get('finished')
        == 'true' for r in reports), what='the plant to report finished')
    # The command for the last sample comes: too late, counted stale; no sample after it.
    stale = node.counts['stale_commands']
    probe.motor.publish(fill_torque(WrenchStamped(), 3 * MS_NS, 0.1))
    spin_until(executor, lambda: node.counts['stale_commands'] > stale, what='the late command')
    assert node.step == 3 and max(probe.stamps('/joint_states')) == 3 * MS_NS

    again = set_(False)
    assert not again.successful and again.reason == (
        'finish: the trial has finished, and a finished trial does not restart (start a new '
        'plant for a new trial)')
    assert node.finished and node.params.finish is True
    assert set_(True).successful  # the same value again (a resent request): nothing changes
    assert node.finished and node.step == 3


def test_plant_refuses_to_start_with_finish_true(context):
    with pytest.raises(ParameterError, match='finish: the trial has not started'):
        ArmPlantNode(context=context, parameter_overrides=[Parameter('finish', value=True)])


def test_plant_realtime_never_reuses_an_old_command(context, executor):
    node = ArmPlantNode(context=context, parameter_overrides=[
        Parameter('timing', value='realtime'), Parameter('rate_hz', value=200.0),
        Parameter('duration', value=0.05)])
    probe = Probe(context)
    executor.add_node(node)
    executor.add_node(probe)
    answered = []

    def answer_first_only(msg):
        if not answered:
            answered.append(stamp_to_ns(msg.header.stamp))
            probe.motor.publish(fill_torque(WrenchStamped(), answered[0], 0.2))

    probe.create_subscription(JointState, '/joint_states', answer_first_only, qos.STATE)
    spin_until(executor, lambda: node.finished, what='the end')
    assert node.step == 10
    efforts = [m.effort[1] for m in probe.received['/joint_states']]
    assert efforts.count(0.2) <= 1  # the one command was applied for one step at most
    assert node.counts['missed_commands'] >= 9
    # Its timing record agrees with what the plant did: on time exactly when not missed.
    timing = node.timing.summary()
    assert timing['samples'] == 10
    assert timing['on_time_pct'] == pytest.approx(10.0 * (10 - node.counts['missed_commands']))
    assert timing['unanswered'] == 9 and timing['latency_max_ms'] > 0.0


# -- metabolic_monitor --------------------------------------------------------------------------
def test_monitor_integrates_each_sample_once(context, executor):
    node = MetabolicMonitorNode(context=context)
    probe = Probe(context)
    connect(executor, probe, node, TRUTH)
    model = node.model
    torques = [0.0, 2.0, 5.0, -1.0]
    for k, torque in enumerate(torques):
        probe.sample(k * MS_NS, angle=0.4, velocity=0.3, human=torque)
    probe.sample(3 * MS_NS, angle=0.4, velocity=0.3, human=-1.0)  # resent: ignored
    spin_until(executor, lambda: node.counts['samples'] == 4, what='four samples')
    spin_until(executor, lambda: len(probe.received['/metabolic/energy']) == 4,
               what='four outputs')
    expected = sum(sum(model.rates(0.4, 0.3, t).terms) * 1e-3 for t in torques[1:])
    stamp, values = named_values_from_msg(probe.received['/metabolic/energy'][-1], ENERGY_NAMES)
    assert stamp == 3 * MS_NS
    assert values[-1] == pytest.approx(expected, rel=1e-12)
    assert list(probe.received['/metabolic/energy'][-1].velocity)[-1] == pytest.approx(
        sum(model.rates(0.4, 0.3, -1.0).terms))


def test_monitor_result_does_not_depend_on_how_samples_are_batched(context, executor):
    samples = [(k * MS_NS, 0.02 * k, 0.5 - 0.05 * k, 3.0 * math.sin(k)) for k in range(20)]
    totals = []
    for batched in (False, True):
        # A fresh probe and monitor each time: the second run starts from nothing.
        probe, node = Probe(context), MetabolicMonitorNode(context=context)
        connect(executor, probe, node, TRUTH)
        if batched:  # all joint states first, then all torques
            for stamp, angle, velocity, _ in samples:
                probe.true_joint.publish(fill_joint_state(JointState(), JointSample(
                    stamp, angle, velocity, 0.0, 0.0, 0.0, 0.0)))
            for stamp, _, _, torque in samples:
                probe.true_human.publish(fill_torque(WrenchStamped(), stamp, torque))
        else:
            for stamp, angle, velocity, torque in samples:
                probe.sample(stamp, angle=angle, velocity=velocity, human=torque)
        spin_until(executor, lambda node=node: node.counts['samples'] == 20, what='20 samples')
        totals.append(list(node.energy.energy))
        for n in (node, probe):
            executor.remove_node(n)
            n.destroy_node()
    assert totals[0] == totals[1]
    assert totals[0][-1] > 0.0


# -- parameters ---------------------------------------------------------------------------------
def test_bad_parameters_are_refused_with_a_reason(context, executor):
    node = ArmPlantNode(context=context, parameter_overrides=[Parameter('autostart', value=False)])
    ctrl = AgcControllerNode(context=context)
    probe = Probe(context)
    executor.add_node(node)
    executor.add_node(ctrl)
    executor.add_node(probe)
    plant_client = AsyncParameterClient(probe, 'arm_plant')
    ctrl_client = AsyncParameterClient(probe, 'agc_controller')
    spin_until(executor, lambda: plant_client.services_are_ready()
               and ctrl_client.services_are_ready(), what='parameter services')

    def set_(client, name, value):
        future = client.set_parameters([Parameter(name, value=value)])
        spin_until(executor, future.done, what=f'set {name}')
        return future.result().results[0]

    refused = set_(plant_client, 'payload_mass', -3.0)
    assert not refused.successful
    assert refused.reason == 'payload_mass must be within [0, 25] kg, got -3.0'
    wrong_type = set_(plant_client, 'payload_mass', 'heavy')
    assert wrong_type.reason == "payload_mass must be a float, got str 'heavy'"
    read_only = set_(plant_client, 'rate_hz', 50.0)
    assert read_only.reason.startswith('rate_hz is read-only while the node runs')
    assert not set_(plant_client, 'human.kp', float('nan')).successful
    assert not set_(plant_client, 'reference.kind', 'square').successful
    assert node.params.payload_mass == 0.0
    assert set_(plant_client, 'payload_mass', 5.0).successful
    assert set_(plant_client, 'payload_mass', 4).successful  # an integer for a double is fine
    assert node.params.payload_mass == 4.0
    assert node.plant.backend.model.arm.payload_mass == 4.0
    # Not ours, but the time source: fixed at start-up (the same value again is no change).
    assert set_(plant_client, 'use_sim_time', True).reason == TIME_SOURCE_FIXED
    assert set_(plant_client, 'use_sim_time', False).successful
    # The sensor models' parameters: ranges, choices, read-only structure, live levels.
    noise = set_(plant_client, 'sensors.gyro.noise', -0.1)
    assert noise.reason == 'sensors.gyro.noise must be within [0, 10] rad/s, got -0.1'
    assert set_(plant_client, 'sensors.human_torque.noise', float('inf')).reason == (
        'sensors.human_torque.noise must be finite, got inf')
    assert set_(plant_client, 'sensors.preset', 'realistic').reason.startswith(
        'sensors.preset is read-only while the node runs')
    assert set_(plant_client, 'sensors.human_torque.delay', 0.02).reason.startswith(
        'sensors.human_torque.delay is read-only')
    assert set_(plant_client, 'sensors.elbow_encoder.bits', 33).reason == (
        'sensors.elbow_encoder.bits must be within [0, 32] bit, got 33')
    assert set_(plant_client, 'sensors.load_cell.offset', 'a lot').reason == (
        "sensors.load_cell.offset must be a float, got str 'a lot'")
    assert set_(plant_client, 'sensors.gyro.noise', 0.02).successful
    assert node.sensors.params.gyro_noise == 0.02
    combo = set_(ctrl_client, 'estimator.covariance_min', 1e4)
    assert not combo.successful and 'covariance_max' in combo.reason
    # The filtered estimator's and the alignment's settings (issue 11).
    for name, value, words in (
            ('estimator.filter_cutoff', 0.0, 'within [0.001, 1000] Hz'),
            ('estimator.filter_cutoff', float('nan'), 'filter_cutoff'),
            ('estimator.noise_level', -0.5, 'within [0, 1000] N·m'),
            ('estimator.noise_level', float('inf'), 'noise_level'),
            ('estimator.excitation_time', 0.0, 'excitation_time'),
            ('estimator.excitation_threshold', -1.0, 'excitation_threshold'),
            ('estimator.delay', 0.02, 'read-only'),
            ('acceleration_input', 'none', 'read-only')):
        refused = set_(ctrl_client, name, value)
        assert not refused.successful and words in refused.reason, (name, refused.reason)
    assert set_(ctrl_client, 'estimator.noise_level', 0.5).successful
    assert ctrl.controller.estimator._params.noise_level == 0.5
    assert set_(ctrl_client, 'mode', 'gc').successful and ctrl.controller.mode == 'gc'


def test_an_integer_for_a_double_at_start_up_and_choices_in_the_descriptor(context):
    # `ros2 run ... --ros-args -p rate_hz:=200` passes an integer: accepted as at runtime.
    node = AgcControllerNode(context=context, cli_args=[
        '--ros-args', '-p', 'rate_hz:=200', '-p', 'estimator.gain_weight:=1'])
    try:
        assert node.params.rate_hz == 200.0 and isinstance(node.params.rate_hz, float)
        assert node.get_parameter('rate_hz').type_ == Parameter.Type.DOUBLE
        assert node.get_parameter('estimator.gain_weight').value == 1.0
        # What `ros2 param describe` shows as the constraints of a parameter with choices.
        assert node.describe_parameter('mode').additional_constraints == 'one of: none, gc, agc'
    finally:
        node.destroy_node()
    with pytest.raises(ParameterError, match='rate_hz must be within'):
        AgcControllerNode(context=context, cli_args=['--ros-args', '-p', 'rate_hz:=0'])


@pytest.mark.parametrize('node_class', [ArmPlantNode, AgcControllerNode, CableTransmissionNode])
def test_use_sim_time_false_does_not_silently_give_a_lockstep_node(context, node_class):
    """
    The time-source rule (issue 21): ``timing``, not ``use_sim_time``, chooses real time.

    ``-p use_sim_time:=false`` alone is refused with what to give instead; with ``timing`` given
    too (lockstep, as a param dump has it, or realtime) the node starts so.
    """
    with pytest.raises(ParameterError, match=r'use_sim_time:=false does not make this node '
                       r'real-time: .* -p timing:=realtime'):
        node_class(context=context, cli_args=['--ros-args', '-p', 'use_sim_time:=false'])
    for timing in ('lockstep', 'realtime'):
        node = node_class(context=context, cli_args=[
            '--ros-args', '-p', 'use_sim_time:=false', '-p', f'timing:={timing}'])
        try:
            assert node.params.timing == timing
            assert node.get_parameter('use_sim_time').value is False
        finally:
            node.destroy_node()


@pytest.mark.parametrize('overrides,words', [
    ({'acceleration_input': 'none'}, "'least_squares' regresses on θ̈"),
    ({'acceleration_input': 'none', 'estimator.kind': 'gradient'}, "'gradient' regresses"),
    ({'acceleration_input': 'sometimes'}, 'acceleration_input must be one of'),
    ({'estimator.delay': -0.01}, 'estimator.delay must be within'),
    ({'estimator.delay': 11.0}, 'estimator.delay must be within'),
    ({'estimator.kind': 'kalman'}, 'estimator.kind must be one of'),
])
def test_controller_refuses_to_start_with_bad_new_settings(context, overrides, words):
    with pytest.raises(ParameterError, match=words):
        AgcControllerNode(context=context, parameter_overrides=[
            Parameter(name, value=value) for name, value in overrides.items()])


# -- the whole loop in one process --------------------------------------------------------------
@pytest.mark.parametrize('controller,offline', [
    ({}, {}),
    # issue 11: no acceleration input, the filtered estimator, τ_h aligned 5 samples back
    ({'estimator.kind': 'filtered', 'acceleration_input': 'none', 'estimator.delay': 0.005,
      'estimator.noise_level': 0.01},
     {'estimator': 'filtered', 'acceleration_input': 'none', 'estimator_delay': 0.005,
      'estimator_params': EstimatorParams(noise_level=0.01)}),
], ids=['least_squares', 'filtered_without_acceleration'])
def test_nodes_in_one_process_reproduce_the_offline_loop(context, executor, controller,
                                                         offline):
    payload = 5.0
    nodes = [
        ArmPlantNode(context=context, parameter_overrides=[
            Parameter('duration', value=0.5), Parameter('payload_mass', value=payload),
            Parameter('min_subscribers', value=3),
            # Lockstep: a command late on a loaded machine is late, never missed.
            Parameter('command_timeout', value=60.0)]),
        AgcControllerNode(context=context, parameter_overrides=[
            Parameter(name, value=value) for name, value in controller.items()]),
        CableTransmissionNode(context=context),
    ]
    probe = Probe(context, commands=False, sensors=False)
    for n in (*nodes, probe):
        executor.add_node(n)
    spin_until(executor, lambda: 500 * MS_NS in probe.stamps('/joint_states'), timeout=60,
               what='the trial')
    expected = run_loop(LoopConfig(controller='agc', arm=ArmParams(payload_mass=payload),
                                   human=HumanParams(), duration=0.5, **offline))
    joints = {stamp_to_ns(m.header.stamp): m for m in probe.received['/joint_states']}
    assert len(joints) == len(expected.samples) == 501
    for k, sample in enumerate(expected.samples):
        msg = joints[k * MS_NS]
        assert (msg.position[0], msg.velocity[0], msg.effort[0], msg.effort[1]) == (
            sample.angle, sample.velocity, sample.assist_torque, sample.motor_torque)
    estimates = dict(
        named_values_from_msg(m, ESTIMATE_NAMES) for m in probe.received['/agc/estimate'])
    assert len(estimates) > 450
    for stamp, values in estimates.items():
        k = stamp // MS_NS
        assert (*values[:3], values[3]) == (*expected.estimates[k],
                                            expected.prediction_errors[k])
    assert motor_velocity(1.0, 1.0, CableParams()) > 0


def test_realtime_watchdog_zeroes_a_silent_input_and_says_why(context, executor):
    node = CableTransmissionNode(context=context, parameter_overrides=[
        Parameter('timing', value='realtime'), Parameter('watchdog_timeout', value=0.05),
        Parameter('max_torque_rate', value=1e5)])
    probe = Probe(context, motor=False)  # a second /motor_torque_cmd publisher would be a fault
    diagnostics = []
    probe.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, qos.COMMAND)
    connect(executor, probe, node, ['/joint_states', '/assist_torque_cmd'])

    last = [0]

    def feed():
        # Valid input at ≤ 100 Hz, stamped with the clock (real time): the watchdog (tripped
        # while nothing came at start-up) re-arms after recovery_hold of it, then the request
        # goes through. (Unthrottled, the spin loop would publish faster than the node reads,
        # and its queue would age the samples beyond the clock tolerance.)
        stamp = probe.get_clock().now().nanoseconds
        if stamp - last[0] >= 10 * MS_NS:
            last[0] = stamp
            probe.sample(stamp, angle=1.0, motor_velocity_=1.0)
            probe.assist.publish(fill_torque(WrenchStamped(), stamp, 5.0))
        return any(m.wrench.torque.z > 0 for m in probe.received['/motor_torque_cmd'])

    spin_until(executor, feed, what='torque')
    # Then nothing: after watchdog_timeout of wall time the node sends zero, every period.
    spin_until(executor, lambda: node.watchdog.tripped, what='the watchdog')
    spin_until(executor, lambda: probe.received['/motor_torque_cmd'][-1].wrench.torque.z == 0.0
               and len(probe.received['/motor_torque_cmd']) > 3, what='zero, repeatedly')
    spin_until(executor, lambda: any(s.level == DiagnosticStatus.ERROR and 'stale' in s.message
                                     for d in diagnostics for s in d.status),
               what='an ERROR diagnostic')
    # The timer looks every quarter of the timeout, also after a live change.
    assert node.watch_timer.timer_period_ns == 12_500_000
    assert node.set_parameters([Parameter('watchdog_timeout', value=0.02)])[0].successful
    assert node.watch_timer.timer_period_ns == 5_000_000


def test_plant_refuses_rival_motor_commands(context, executor):
    node = ArmPlantNode(context=context, parameter_overrides=[Parameter('duration', value=0.01)])
    probe, rival = Probe(context), Node('rival', context=context)
    for n in (node, probe, rival):
        executor.add_node(n)
    # The plant starts with its one cable (the probe); then a second publisher appears.
    spin_until(executor, lambda: 0 in probe.stamps('/joint_states'), what='sample 0')
    rival_pub = rival.create_publisher(WrenchStamped, '/motor_torque_cmd', qos.COMMAND)
    spin_until(executor, lambda: node._cmd_sub.get_publisher_count() == 2, what='two publishers')
    probe.motor.publish(fill_torque(WrenchStamped(), 0, 0.3))
    spin_until(executor, lambda: 1 * MS_NS in probe.stamps('/joint_states'), what='sample 1')
    assert node.counts['refused_commands'] == 1
    assert probe.received['/joint_states'][-1].effort[1] == 0.0  # applied as zero
    assert node.motor.fault is not None and node.motor.fault.kind == 'rival_publisher'
    assert rival_pub is not None


def test_a_node_reports_to_a_new_reader_and_once_quiet_within_its_rate(context, executor):
    """
    ``Reports``: a report for a new /diagnostics reader, one once the node has gone quiet.

    The trial recorder is ready, and a finished trial's bag verified, with these reports rather
    than a period later; a flood of them is bounded (``REPORT_RATE``).
    """
    from exosuit_control.ros.nodes.common import CountingNode, REPORT_RATE, Reports

    node = CountingNode('reporting', context=context)
    sent: list[int] = []
    reports = Reports(node, lambda: sent.append(1))
    executor.add_node(node)
    pub = node.create_publisher(JointState, '/reporting/samples', qos.STATE)
    reports.look()
    reports.sent()  # as its own report does
    reports.look()
    assert not sent  # nothing published since its report
    pub.publish(JointState())
    reports.look()  # published since the last look: not quiet yet
    assert not sent
    reports.look()
    assert len(sent) == 1  # quiet after publishing: one report
    reports.sent()
    reports.look()
    assert len(sent) == 1

    # A reader that comes: a report at the next look.
    reader = Node('reader', context=context)
    reader.create_subscription(DiagnosticArray, '/diagnostics', lambda _: None, qos.COMMAND)
    spin_until(executor, lambda: reports.publisher.get_subscription_count() > 0,
               what='the reader to match')
    before = len(sent)
    reports.look()
    assert len(sent) == before + 1
    reports.look()
    assert len(sent) == before + 1  # the same reader: no more
    reader.destroy_node()
    for _ in range(int(REPORT_RATE.burst) * 3):
        reports._prompt()
    # The burst, and what the bucket refilled meanwhile (10 a second): far fewer than asked.
    assert len(sent) < 2 + REPORT_RATE.burst * 2
    assert reports.counts['reports refused'] > 0
    node.destroy_node()


@pytest.mark.parametrize('kind', ['single', 'events'])
def test_cable_renews_its_inputs_after_a_freeze_pairs_again_and_assists(context, executor, kind):
    """
    A process frozen past the DDS lease makes its readers again (``ros.inputs``).

    The new readers are new matches: the transmission holds zero until its controller has
    proved the key again, then assists as before; nothing stays locked out. On both executors
    the nodes run on: the readers are made and retired inside the watch's timer callback with
    the old readers' messages queued, and destroyed 2 s later.
    """
    from exosuit_control.ros.inputs import FROZEN_AFTER, RECOVER_AFTER
    from exosuit_control.ros.nodes.runner import make_executor

    if kind == 'events':
        executor = make_executor('events', context)
    node = CableTransmissionNode(context=context, parameter_overrides=[
        Parameter('max_torque_rate', value=1e5), Parameter('recovery_steps', value=0)])
    probe = Probe(context, motor=False)
    try:
        connect(executor, probe, node, ['/joint_states', '/assist_torque_cmd'])
        motor = probe.received['/motor_torque_cmd']

        def step(k):
            probe.sample(k * MS_NS, angle=1.0, motor_velocity_=1.0)
            probe.assist.publish(fill_torque(WrenchStamped(), k * MS_NS, 5.0))
            spin_until(executor, lambda: k * MS_NS in probe.stamps('/motor_torque_cmd'),
                       what=f'the answer to sample {k}')
            return next(m.wrench.torque.z for m in motor
                        if stamp_to_ns(m.header.stamp) == k * MS_NS)

        assert step(1) > 0.0
        matched = dict(node._matches.total)
        # As if the process had not run for longer than FROZEN_AFTER: the next watch renews,
        # with a backlog of the old readers' messages queued as after a freeze.
        for k in range(2, 102):
            probe.sample(k * MS_NS, angle=1.0, motor_velocity_=1.0)
            probe.assist.publish(fill_torque(WrenchStamped(), k * MS_NS, 5.0))
        node.inputs._last_watch = time.monotonic() - FROZEN_AFTER - 0.5
        spin_until(executor, lambda: node.inputs.renewals == 1, what='the renewal')
        spin_until(executor, lambda: all(node._matches.total[t] > matched[t] for t in matched)
                   and paired(node), what='the new readers matched and paired')
        k = 102
        while step(k) == 0.0:  # the source gates and the watchdog's recovery let torque back
            k += 1
            assert k < 300, node.watchdog.reason
        # The old readers, muted and detached, are destroyed by a watch on time 2 s later; the
        # node runs on and assists.
        spin_until(executor, lambda: node.inputs.retired == 0, what='the old readers destroyed')
        assert step(k + 1) > 0.0
        # Recovered: RECOVER_AFTER past the renewal, nothing makes it ask for a restart.
        renewed = time.monotonic()
        while time.monotonic() - renewed < RECOVER_AFTER + 0.5:
            step(k := k + 2)
        assert node.restart_requested == ''
        assert node.inputs.renewals == 1 and node.internal_errors == 0
    finally:
        if kind == 'events':  # the fixture's executor destroys only its own nodes
            for n in (node, probe):
                executor.remove_node(n)
                n.destroy_node()
            executor.shutdown()


def test_inputs_are_renewed_once_per_freeze_and_only_after_one():
    """
    ``Inputs.watch``: a gap of ``FROZEN_AFTER`` between two runs renews every input, once.

    The old readers are muted and detached at once, destroyed only by a run on time
    ``RETIRE_AFTER`` later (or ``release``), never while the freeze's backlog may be queued.
    """
    from exosuit_control.ros.inputs import FROZEN_AFTER, Inputs, RETIRE_AFTER, WATCH_PERIOD

    made, lives, detached, destroyed, told = [], [], [], [], []
    inputs = Inputs(detached.append, destroyed.append)
    inputs.on_renewal(lambda: told.append(len(made)))

    def make(topic):
        def subscribe(on_message, live):
            made.append(topic)
            lives.append(live)
            return f'reader {len(made)} of {topic}'
        return subscribe

    for topic in ('a', 'b'):
        inputs.add(make(topic), print)
    assert made == ['a', 'b'] and all(live() for live in lives)
    t = 100.0
    assert inputs.watch(t) is None  # the first run: nothing to compare with
    for _ in range(40):  # on time (and late, up to just under the limit): nothing renewed
        t += WATCH_PERIOD
        assert inputs.watch(t) is None
    t += FROZEN_AFTER - 0.01
    assert inputs.watch(t) is None
    t += FROZEN_AFTER + 1.0
    assert inputs.watch(t) == pytest.approx(FROZEN_AFTER + 1.0)
    old = ['reader 1 of a', 'reader 2 of b']
    assert (made, detached, destroyed, told, inputs.renewals) == (
        ['a', 'b', 'a', 'b'], old, [], [4], 1)
    assert [live() for live in lives] == [False, False, True, True]
    renewed = t
    while t + WATCH_PERIOD < renewed + RETIRE_AFTER:  # kept, detached, for RETIRE_AFTER
        t += WATCH_PERIOD
        assert inputs.watch(t) is None  # once per freeze
        assert destroyed == [] and inputs.retired == 2
    t += WATCH_PERIOD
    assert inputs.watch(t) is None
    assert destroyed == old and inputs.retired == 0 and inputs.renewals == 1
    t += FROZEN_AFTER  # a second freeze; ``release`` (a node destroyed) takes the rest at once
    inputs.watch(t)
    assert inputs.renewals == 2 and inputs.retired == 2
    inputs.release()
    assert destroyed == old + ['reader 3 of a', 'reader 4 of b'] and inputs.retired == 0


def test_a_steady_input_unheard_after_a_renewal_is_deaf_once():
    """
    ``Inputs.after_renewal``: a steady input unheard after a renewal is named, once.

    One that flowed before the freeze and whose new reader hears nothing; not one heard again,
    nor one not steady, nor one quiet before the freeze.
    """
    from exosuit_control.ros.inputs import Inputs, RECOVER_AFTER, WATCH_PERIOD

    inputs = Inputs(lambda sub: None, lambda sub: None)
    handlers = {}

    class Reader:
        def __init__(self, topic, on_message):
            self.topic_name = topic
            handlers[topic] = on_message

    def make(topic):
        return lambda on_message, live: Reader(topic, on_message)

    heard = []
    for topic, steady in (('/stream', True), ('/heard_again', True), ('/quiet', True),
                          ('/proof', False)):
        inputs.add(make(topic), heard.append, steady=steady)
    t = time.monotonic()
    inputs.watch(t)
    for topic in ('/stream', '/heard_again', '/proof'):
        handlers[topic](f'{topic} before')  # /quiet: never heard before the freeze
    assert len(heard) == 3
    t += 10.0  # frozen
    assert inputs.watch(t) is not None
    handlers['/heard_again']('after')
    assert heard[-1] == 'after'
    assert inputs.after_renewal(t + RECOVER_AFTER - WATCH_PERIOD) is None  # not yet
    assert inputs.after_renewal(t + RECOVER_AFTER) == ['/stream']
    assert inputs.after_renewal(t + RECOVER_AFTER + WATCH_PERIOD) is None  # once per renewal


def test_a_retired_reader_is_muted_detached_and_destroyed_later(context, executor):
    """
    A renewed input's old reader hears nothing more and leaves the node's entities at once.

    It is destroyed ``RETIRE_AFTER`` later (``ros.inputs``); what it still received is dropped,
    and destroying the node destroys the readers retired and not yet destroyed.
    """
    from exosuit_control.ros.inputs import RETIRE_AFTER

    node = CableTransmissionNode(context=context)
    old = node._joint_sub.subscription
    handlers = list(old.event_handlers)
    assert old in list(node.subscriptions) and handlers
    node.inputs.renew(time.monotonic())
    new = node._joint_sub.subscription
    assert new is not old and new in list(node.subscriptions)
    assert old not in list(node.subscriptions)
    assert not set(handlers) & set(node.waitables)
    before = dict(node.counts)
    old.callback(b'not a joint state')  # as a queued event of the old reader would: dropped
    assert node.counts == before and node.internal_errors == 0
    new.callback(b'not a joint state')  # the new reader's callback does read it (refused)
    assert node.counts != before
    assert node.inputs.retired == 4  # the two inputs and the pairing's challenge and proof
    node.inputs.watch(time.monotonic() + RETIRE_AFTER)
    node.inputs.watch(time.monotonic() + RETIRE_AFTER + 0.1)
    assert node.inputs.retired == 0
    node.inputs.renew(time.monotonic())
    assert node.inputs.retired == 4
    node.destroy_node()
    assert node.inputs.retired == 0


def test_a_keyless_publisher_there_when_a_frozen_transmission_renews_its_inputs_is_never_followed(
        context, executor, ros_domain):
    """
    The renewal's attack: the keyed controller gone and a keyless one publishing when it renews.

    The new reader's matches are new ones (``Matches`` adds a renewed input's readers; without
    that, the keyless publisher is followed): it never proves the key, so every answer is zero;
    once the keyed one is back, assistance resumes (no lock-out).
    """
    from exosuit_control.ros.inputs import FROZEN_AFTER

    node = CableTransmissionNode(context=context, parameter_overrides=[
        Parameter('max_torque_rate', value=1e5), Parameter('recovery_steps', value=0)])
    probe = Probe(context, motor=False)
    connect(executor, probe, node, ['/joint_states', '/assist_torque_cmd'])
    motor = probe.received['/motor_torque_cmd']

    def answer(k, publisher):
        probe.sample(k * MS_NS, angle=1.0, motor_velocity_=1.0)
        publisher.publish(fill_torque(WrenchStamped(), k * MS_NS, 50.0))
        spin_until(executor, lambda: k * MS_NS in probe.stamps('/motor_torque_cmd'),
                   what=f'the answer to sample {k}')
        return next(m.wrench.torque.z for m in motor if stamp_to_ns(m.header.stamp) == k * MS_NS)

    assert answer(1, probe.assist) > 0.0
    with tried('transmission frozen past its lease, a keyless /assist_torque_cmd publisher '
               'there when its readers are made again: never followed, then the keyed one is'):
        probe.destroy_publisher(probe.assist)
        # Another participant (this one's prover answers for every writer of its own), with
        # the controller's name: a name is not an identity. It only publishes.
        elsewhere = Context()
        rclpy.init(context=elsewhere, domain_id=ros_domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        rogue = None
        try:
            rogue = Node('agc_controller', context=elsewhere)
            keyless = rogue.create_publisher(WrenchStamped, '/assist_torque_cmd', qos.COMMAND)
            # As in a freeze: the keyed writer goes and the keyless one comes while the node
            # runs nothing (not spun: the old reader's matched events stay unhandled), then it
            # wakes and renews first. DDS matches on its own threads (its readers: the
            # transmission's and the probe's own).
            deadline = time.monotonic() + 60.0  # a new participant: discovery, loaded
            while not (node._assist_sub.get_publisher_count() == 1
                       and keyless.get_subscription_count() == 2):
                assert time.monotonic() < deadline, 'the keyless publisher never matched'
                time.sleep(0.01)
            node.inputs._last_watch = time.monotonic() - FROZEN_AFTER - 0.5
            node._watch_inputs()
            assert node.inputs.renewals == 1
            spin_until(executor, lambda: keyless.get_subscription_count() == 2
                       and node._assist_sub.get_publisher_count() == 1, what='the new match')
            assert [answer(k, keyless) for k in range(2, 52)] == [0.0] * 50
            assert not paired(node)
        finally:
            if rogue is not None:  # its writer goes now, not with its lease
                rogue.destroy_node()
            rclpy.try_shutdown(context=elsewhere)
        probe.assist = probe.create_publisher(WrenchStamped, '/assist_torque_cmd', qos.COMMAND)
        prove(probe, probe.assist)
        spin_until(executor, lambda: paired(node), what='the keyed publisher paired')
        k = 52
        while answer(k, probe.assist) == 0.0:
            k += 1
            assert k < 300, node.watchdog.reason


def test_forged_challenges_after_a_renewal_cost_one_restart_at_most(context, executor):
    """
    The restart's attack: a rogue challenges the transmission's writer after it renewed.

    Anyone can send a challenge naming a writer's GID; after a renewal, one still coming
    ``RECOVER_AFTER`` later reads as a reader not paired with us (``CommandProver.unrecovered``),
    and a node process would start again. That is what a forger gets: one restart request per
    freeze (none without a freeze), and assistance as before meanwhile (in-process, a request
    only logs).
    """
    import secrets

    from exosuit_control.control.pairing import Challenge, GID_BYTES
    from exosuit_control.ros.inputs import FROZEN_AFTER, RECOVER_AFTER
    from std_msgs.msg import String

    node = CableTransmissionNode(context=context, parameter_overrides=[
        Parameter('max_torque_rate', value=1e5), Parameter('recovery_steps', value=0)])
    probe = Probe(context, motor=False)
    connect(executor, probe, node, ['/joint_states', '/assist_torque_cmd'])
    motor = probe.received['/motor_torque_cmd']
    forger = probe.create_publisher(String, '/motor_torque_cmd/challenge', qos.PAIRING)
    (writer,) = [bytes(i.endpoint_gid)[:GID_BYTES]
                 for i in probe.get_publishers_info_by_topic('/motor_torque_cmd')]
    requests = []
    node.request_restart = requests.append
    node._in_lockstep = lambda: False  # as in real time (lockstep only logs it), stamps as here

    def step(k):
        forger.publish(String(data=Challenge(secrets.token_bytes(16), writer).encode()))
        probe.sample(k * MS_NS, angle=1.0, motor_velocity_=1.0)
        probe.assist.publish(fill_torque(WrenchStamped(), k * MS_NS, 5.0))
        spin_until(executor, lambda: k * MS_NS in probe.stamps('/motor_torque_cmd'),
                   what=f'the answer to sample {k}')
        return next(m.wrench.torque.z for m in motor if stamp_to_ns(m.header.stamp) == k * MS_NS)

    with tried('forged challenges for the writer of a transmission that renewed its inputs: '
               'one restart request at most, assistance as before'):
        k, began = 1, time.monotonic()
        while time.monotonic() - began < RECOVER_AFTER + 1.0:  # no freeze: no request
            step(k := k + 1)
        assert requests == []
        node.inputs._last_watch = time.monotonic() - FROZEN_AFTER - 0.5
        spin_until(executor, lambda: node.inputs.renewals == 1, what='the renewal')
        renewed = time.monotonic()
        while time.monotonic() - renewed < 2 * RECOVER_AFTER:
            step(k := k + 1)
        assert len(requests) == 1 and 'still challenged' in requests[0], requests
        assert step(k + 1) > 0.0
