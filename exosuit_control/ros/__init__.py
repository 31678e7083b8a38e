# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""ROS plumbing: the wire codec, message conversions, QoS, parameter tables and the nodes."""
