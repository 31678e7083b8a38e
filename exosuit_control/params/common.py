# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The rows several nodes share: autostart, the deployment key, the cable's geometry."""

from __future__ import annotations

import math

from exosuit_control.params.table import Param
from exosuit_control.params.typed import ArmPlantParameters, CableTransmissionParameters
from exosuit_sim.cable import CableParams

AUTOSTART = Param(
    'autostart', True, 'Configure and activate at start-up, as an unmanaged node would (what '
    '`ros2 run` users expect); false: wait unconfigured, commanding zero, for a lifecycle '
    'manager (`ros2 lifecycle set <node> configure`, then `activate`)')
"""A managed node's start-up row."""

KEY_PARAMETER = Param(
    'auth.key_file', '', 'The deployment key that proves a command publisher may command the '
    'motor (docs/safety.md); empty: $EXOSUIT_KEY_FILE, else $ROS_HOME/exosuit_control/'
    'deployment.key (ROS_HOME defaults to ~/.ros). Created with mode 0600 if it does not exist; '
    'a file the group or others may read is refused')
"""The parameter every node on a command hop declares (read-only)."""

CABLE_PARAMETERS = (
    Param('strap_half_width', CableParams.strap_half_width,
          'a, half width of the forearm at the strap', 'm', 0.005, 0.2),
    Param('strap_distance', CableParams.strap_distance, 'b, elbow to strap', 'm', 0.01, 0.5),
    Param('spool_radius', CableParams.spool_radius, 'R_m, spool radius', 'm', 0.001, 0.2),
    Param('gear_ratio', CableParams.gear_ratio, 'N, gear ratio', '', 1.0, 500.0),
    Param('friction', CableParams.friction, 'μ, cable-sheath friction coefficient', '', 0.0, 1.0),
    Param('sheath_curvature', CableParams.sheath_curvature,
          'φ, sheath wrap angle', 'rad', 0.0, 4.0 * math.pi),
)
"""The cable's geometry and drive (Table 2), read-only: the plant's true cable and the drive's
model of it are declared from the same rows."""


def cable_params(p: ArmPlantParameters | CableTransmissionParameters) -> CableParams:
    """Return the cable that a node's ``CABLE_PARAMETERS`` describe."""
    return CableParams(
        strap_half_width=p.strap_half_width, strap_distance=p.strap_distance,
        spool_radius=p.spool_radius, gear_ratio=p.gear_ratio,
        friction=p.friction, sheath_curvature=p.sheath_curvature)
