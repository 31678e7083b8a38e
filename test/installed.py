# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The installed tools as a user runs them: their path in the ROS layout, their environment."""

from __future__ import annotations

import os

from exosuit_control.trials.graph import package_prefix


def tool_env() -> dict[str, str]:
    """Return this environment for a tool's process (without the wheels' bootstrap mark)."""
    env = os.environ.copy()
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)  # see graph.ros_environment
    return env


def tool(name: str) -> str:
    """Return the path of executable ``name`` where ``ros2 run`` looks."""
    prefix = package_prefix()
    assert prefix is not None, 'package not installed in the ROS layout (run scripts/bootstrap)'
    return str(prefix / 'lib' / 'exosuit_control' / name)
