# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A watcher for test_two_hosts.py, run inside a network namespace: one line per sample.

    hostprobe.py        prints "<stamp ns> <motor torque N·m>" for every /joint_states sample

It runs until it gets SIGTERM or SIGINT; the test reads its standard output.
"""

from __future__ import annotations

import sys

from exosuit_control.ros import qos
from exosuit_control.ros.conversions import stamp_to_ns
import rclpy
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState


def main() -> int:
    rclpy.init()
    node = rclpy.create_node('host_probe')

    def on_joint(msg: JointState) -> None:
        print(stamp_to_ns(msg.header.stamp), msg.effort[1], flush=True)

    node.create_subscription(JointState, '/joint_states', on_joint, qos.LOOP_INPUT)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


if __name__ == '__main__':
    sys.exit(main())
