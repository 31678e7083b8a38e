# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
arm_plant with sensor models: measurements on the control topics, the truth beside them.

In-process (one executor, lockstep): a probe answers every sample with a zero motor command, so
the truth is the plant model stepped with zero torque and the measurements are ``Sensors`` fed
that truth: both are checked bit for bit.
"""

from __future__ import annotations

import math
import struct

from exosuit_control.ros import qos
from exosuit_control.ros.conversions import fill_torque, stamp_to_ns
from exosuit_control.ros.nodes.arm_plant import ArmPlantNode
from exosuit_control.ros.params import ParameterError
from exosuit_sim.arm import ArmParams
from exosuit_sim.plant import PlantModel
from exosuit_sim.sensors import sensor_params, Sensors
from geometry_msgs.msg import WrenchStamped
from keyed import prove
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from waiting import spin_until

MS_NS = 1_000_000
TOPICS = ('/joint_states', '/human_torque', '/ground_truth/joint_states',
          '/ground_truth/human_torque')


class ZeroCable(Node):
    """Answers each /joint_states sample with τ_m = 0 and records the plant's four streams."""

    def __init__(self, context):
        super().__init__('probe', context=context)
        self.motor = self.create_publisher(WrenchStamped, '/motor_torque_cmd', qos.COMMAND)
        prove(self, self.motor)  # it plays the transmission: it holds the key
        self.received: dict[str, dict[int, object]] = {t: {} for t in TOPICS}
        for topic in TOPICS:
            kind = JointState if topic.endswith('joint_states') else WrenchStamped
            self.create_subscription(kind, topic, lambda m, t=topic: self._on(t, m), qos.STATE)

    def _on(self, topic, msg):
        stamp = stamp_to_ns(msg.header.stamp)
        self.received[topic].setdefault(stamp, msg)
        if topic == '/joint_states':
            self.motor.publish(fill_torque(WrenchStamped(), stamp, 0.0))


def bits(x: float) -> bytes:
    return struct.pack('<d', x)


def test_measurements_on_the_control_topics_truth_on_ground_truth(context, executor):
    steps = 200
    node = ArmPlantNode(context=context, parameter_overrides=[
        Parameter('duration', value=steps * 1e-3), Parameter('payload_mass', value=3.0),
        Parameter('min_subscribers', value=2),
        Parameter('sensors.preset', value='realistic'), Parameter('sensors.seed', value=5),
        Parameter('sensors.acceleration.mode', value='none'),
        Parameter('sensors.human_torque.delay', value=0.01)])
    probe = ZeroCable(context)
    executor.add_node(node)
    executor.add_node(probe)
    final = steps * MS_NS
    spin_until(executor, lambda: all(final in probe.received[t] for t in TOPICS), timeout=60,
               what='the trial')
    # Acceleration 'none': no publisher at all (and the plant started without one).
    assert probe.count_publishers('/elbow/acceleration') == 0
    assert node.params.sensors_gyro_noise == 0.01  # the preset's, not ideal's
    assert node.counts['missed_commands'] == 0

    dt = MS_NS * 1e-9
    model = PlantModel(arm=ArmParams(payload_mass=3.0))
    sensors = Sensors(sensor_params('realistic', acceleration='none', human_torque_delay=0.01),
                      5, dt)
    truth = model.initial()
    differs = 0
    for k in range(steps + 1):
        m = sensors.measure(truth)
        joint = probe.received['/joint_states'][k * MS_NS]
        true_joint = probe.received['/ground_truth/joint_states'][k * MS_NS]
        assert list(map(bits, true_joint.position)) == [bits(truth.angle), bits(truth.motor_angle)]
        assert list(map(bits, true_joint.velocity)) == [bits(truth.velocity),
                                                        bits(truth.motor_velocity)]
        assert list(map(bits, true_joint.effort)) == [bits(truth.assist_torque),
                                                      bits(truth.motor_torque)]
        assert bits(probe.received['/ground_truth/human_torque'][k * MS_NS].wrench.torque.z) == (
            bits(truth.human_torque))
        assert list(map(bits, joint.position)) == [bits(m.angle), bits(m.motor_angle)]
        assert list(map(bits, joint.velocity)) == [bits(m.velocity), bits(m.motor_velocity)]
        assert list(map(bits, joint.effort)) == [bits(m.assist_torque), bits(m.motor_torque)]
        assert bits(probe.received['/human_torque'][k * MS_NS].wrench.torque.z) == (
            bits(m.human_torque))
        differs += m.angle != truth.angle and m.velocity != truth.velocity
        truth = model.step(truth, 0.0, dt, time=(k + 1) * dt)
    assert differs > steps // 2


@pytest.mark.parametrize('name, value, reason', [
    ('sensors.preset', 'perfect', 'sensors.preset must be one of ideal, realistic, harsh'),
    # rclpy checks a declared range itself, and says so in its words.
    ('sensors.seed', -1, 'sensors.seed must be within'),
    ('sensors.velocity.source', 'guess', 'sensors.velocity.source must be one of gyro, encoder'),
    ('sensors.motor_command.delay', 0.5, 'sensors.motor_command.delay must be within'),
])
def test_a_plant_with_a_bad_sensor_parameter_refuses_to_start(context, name, value, reason):
    with pytest.raises(ParameterError, match=reason):
        ArmPlantNode(context=context, parameter_overrides=[Parameter(name, value=value)])


def test_an_injected_fault_acts_on_the_measurement_never_on_the_truth(context, executor):
    """
    Check that an injected fault acts on the measurement, never on the truth.

    Ideal sensors: the truth is the measured message itself, except where a fault is injected
    (fault.*), which only the measured stream carries.
    """
    steps = 60
    node = ArmPlantNode(context=context, parameter_overrides=[
        Parameter('duration', value=steps * 1e-3), Parameter('min_subscribers', value=2),
        Parameter('fault.stream', value='human'),
        Parameter('fault.kind', value='not_finite'), Parameter('fault.start', value=0.02),
        Parameter('fault.duration', value=0.01)])
    probe = ZeroCable(context)
    executor.add_node(node)
    executor.add_node(probe)
    spin_until(executor, lambda: all(steps * MS_NS in probe.received[t] for t in TOPICS),
               timeout=60, what='the trial')
    measured, truth = probe.received['/human_torque'], probe.received['/ground_truth/human_torque']
    faulty = {k * MS_NS for k in range(20, 30)}
    for stamp, msg in truth.items():
        value = msg.wrench.torque.z
        assert math.isfinite(value), stamp
        if stamp in faulty:
            assert math.isnan(measured[stamp].wrench.torque.z), stamp
        else:
            assert bits(measured[stamp].wrench.torque.z) == bits(value), stamp
    for stamp, msg in probe.received['/ground_truth/joint_states'].items():
        assert list(msg.position) == list(probe.received['/joint_states'][stamp].position)
