# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The graph's rclpy nodes, one per module, each with its own ``main()``."""
