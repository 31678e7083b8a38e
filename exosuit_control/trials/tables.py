# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The nodes' parameter tables, for the trial tooling to check values before a node starts.

A node's table lives in the node's own module, beside the class whose datasheet it is
(``ros.params``); this is the one module of the tooling that imports node modules, for nothing
but those tables. It brings rclpy: import it where a value is checked, not at the top of a
command-line module (``exosuit-trial --help`` stays fast).
"""

from __future__ import annotations

from exosuit_control.ros.nodes import (
    agc_controller,
    arm_plant,
    cable_transmission,
    metabolic_monitor,
    trial_player,
    trial_recorder,
)
from exosuit_control.ros.params import Param

TABLES: dict[str, tuple[Param, ...]] = {
    'arm_plant': arm_plant.PARAMETERS,
    'agc_controller': agc_controller.PARAMETERS,
    'cable_transmission': cable_transmission.PARAMETERS,
    'metabolic_monitor': metabolic_monitor.PARAMETERS,
    'trial_recorder': trial_recorder.PARAMETERS,
    'trial_player': trial_player.PARAMETERS,
}
"""Node name → its parameter table."""
