# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Every node's parameters, declared once and ROS-free (the idea of generate_parameter_library).

``table`` is the row type; one module per node holds that node's table (``common`` the rows
several nodes share); ``typed`` holds the frozen dataclass generated from each table
(``tools/generate_docs.py``). The ROS side (``ros.params``) declares and validates from the same
rows; the trial tooling checks values before a node starts without loading rclpy.
"""
