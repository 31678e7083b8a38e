# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The rows several nodes share: autostart, the deployment key, the cable's geometry."""

from __future__ import annotations

import math

from exosuit_control.params.table import Param
from exosuit_control.params.typed import ArmPlantParameters, CableTransmissionParameters
from exosuit_sim.arm import MAX_PAYLOAD_MASS
from exosuit_sim.cable import CableParams

Range = tuple[float, float]
"""A row's (low, high): the limits several rows share are named here, each written once."""

PAYLOAD_RANGE: Range = (0.0, MAX_PAYLOAD_MASS)
"""kg: the payload the plant may hold and GC may be told about."""
PAYLOAD_STEP_TIME_RANGE: Range = (-1.0, 1e6)
"""s of sim time: when the payload steps (< 0: never), in the plant and as GC is told."""
FOREARM_MASS_RANGE: Range = (0.1, 10.0)
"""kg: m_e, of the plant's forearm and of the one GC is told about."""
FOREARM_LENGTH_RANGE: Range = (0.05, 1.0)
"""m: l_e."""
COM_DISTANCE_RANGE: Range = (0.01, 1.0)
"""m: l_c, elbow to the forearm's centre of gravity."""
WRIST_DISTANCE_RANGE: Range = (0.0, 0.5)
"""m: l_w, end of the forearm to the wrist centre."""
RATE_RANGE: Range = (1.0, 10000.0)
"""Hz: the loop's sample rate, in every loop node."""
WATCHDOG_TIMEOUT_RANGE: Range = (1e-4, 10.0)
"""s: realtime watchdog timeout (controller and cable)."""
RECOVERY_HOLD_RANGE: Range = (0.0, 60.0)
"""s: realtime recovery hold."""
WATCHDOG_STEPS_RANGE: Range = (1, 10000)
"""Lockstep: steps that trip the watchdog."""
RECOVERY_STEPS_RANGE: Range = (0, 100000)
"""Lockstep: valid steps before the output resumes."""
STAMP_TOLERANCE_RANGE: Range = (1e-3, 10.0)
"""s: realtime stamp tolerance."""
ANSWER_TIMEOUT_RANGE: Range = (0.001, 60.0)
"""s of wall time: a lockstep sender's wait for its answer (plant, player)."""
RESEND_PERIOD_RANGE: Range = (0.001, 10.0)
"""s of wall time: a lockstep sender's resend period (plant, player)."""
SUBSCRIBERS_RANGE: Range = (0, 64)
"""Matched subscribers a sender waits for."""


PAYLOAD_HELD, PAYLOAD_TOLD = 'payload_mass', 'gc.payload_mass'
"""The payload's two parameters: what the plant holds, what GC is told about (kg). The one map
of the payload's names, from the command line to the model:

==============================================  ==========================  =====================
command line, launch file, study spec           ``TrialConfig``             node parameter
==============================================  ==========================  =====================
``--payload`` (``--payloads``), ``payload``,    ``payload_kg``              ``payload_mass``
``payloads``                                                                (``ArmParams.
                                                                            payload_mass``), and
                                                                            ``gc.payload_mass``
``--gc-payload``                                ``gc_payload`` (None: the   ``gc.payload_mass``
                                                held one)
==============================================  ==========================  =====================

all through ``payload_parameters``."""


def payload_parameters(held: float, told: float | None = None) -> dict[str, dict[str, float]]:
    """Return the payload as the nodes take it: the plant holds ``held``, GC is told ``told``."""
    return {'arm_plant': {PAYLOAD_HELD: float(held)},
            'agc_controller': {PAYLOAD_TOLD: float(held if told is None else told)}}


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
