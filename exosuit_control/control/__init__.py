# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Pure control layer of the exosuit: no ROS.

The assistance laws, estimators, the cable drive, the motor guard, the safety gates and the
nodes' decisions, none of which imports rclpy.
"""
