# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The nodes' parameter tables, for the trial tooling to check values before a node starts.

The tables are ROS-free (``exosuit_control.params``): importing this loads no rclpy, so
``exosuit-trial`` checks a value before any node starts and ``--help`` stays fast.
"""

from __future__ import annotations

from exosuit_control.params import (
    agc_controller,
    arm_plant,
    cable_transmission,
    metabolic_monitor,
    trial_player,
    trial_recorder,
)
from exosuit_control.params.table import Param

TABLES: dict[str, tuple[Param, ...]] = {
    'arm_plant': arm_plant.PARAMETERS,
    'agc_controller': agc_controller.PARAMETERS,
    'cable_transmission': cable_transmission.PARAMETERS,
    'metabolic_monitor': metabolic_monitor.PARAMETERS,
    'trial_recorder': trial_recorder.PARAMETERS,
    'trial_player': trial_player.PARAMETERS,
}
"""Node name → its parameter table."""
