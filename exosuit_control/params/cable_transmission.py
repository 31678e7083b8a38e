# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""cable_transmission's parameters: the drive's limits, watchdog, STOP and cable model."""

from __future__ import annotations

from exosuit_control.control.drive import DriveLimits
from exosuit_control.control.supervision import LoopTiming, SILENCE_TIMEOUT, WatchdogSettings
from exosuit_control.params.common import (
    AUTOSTART,
    CABLE_PARAMETERS,
    KEY_PARAMETER,
    RATE_RANGE,
    RECOVERY_HOLD_RANGE,
    RECOVERY_STEPS_RANGE,
    STAMP_TOLERANCE_RANGE,
    WATCHDOG_STEPS_RANGE,
    WATCHDOG_TIMEOUT_RANGE,
)
from exosuit_control.params.table import Param, TIMINGS

PARAMETERS = (
    Param('timing', 'lockstep', 'lockstep: the watchdog counts plant steps; realtime: wall time',
          choices=TIMINGS),
    Param('rate_hz', 1000.0, 'Nominal sample rate', 'Hz', *RATE_RANGE),
    Param('max_motor_torque', DriveLimits.max_motor_torque,
          'Largest motor torque ever sent', 'N·m', 0.0, 20.0,
          live=True),
    Param('max_torque_rate', DriveLimits.max_torque_rate,
          'Largest rise of motor torque, from what the motor applied '
          'over the last step (the friction switch at a reversal of motion is a legitimate step '
          'of up to 55 %); falls are never held back', 'N·m/s', 0.0, 1e5,
          live=True),
    Param('slack_tolerance', DriveLimits.slack_tolerance,
          'Motor speed it may pay out beyond what the elbow explains '
          'before the cable counts as slack', 'rad/s', 0.0, 1e4, live=True),
    Param('slack_samples', DriveLimits.slack_samples,
          'Consecutive samples beyond slack_tolerance before the cable counts as slack (one '
          "sample of the elbow gyro's noise is not a slack cable)", '', 1, 1000, live=True),
    Param('watchdog_timeout', WatchdogSettings.watchdog_timeout,
          'Realtime: input older than this trips the watchdog', 's',
          *WATCHDOG_TIMEOUT_RANGE, live=True),
    Param('recovery_hold', WatchdogSettings.recovery_hold,
          'Realtime: fresh valid input needed before torque resumes', 's',
          *RECOVERY_HOLD_RANGE, live=True),
    Param('watchdog_steps', WatchdogSettings.watchdog_steps,
          'Lockstep: steps without a valid command that trip the watchdog',
          '', *WATCHDOG_STEPS_RANGE, live=True),
    Param('recovery_steps', WatchdogSettings.recovery_steps,
          'Lockstep: valid steps needed before torque resumes',
          '', *RECOVERY_STEPS_RANGE, live=True),
    Param('silence_timeout', SILENCE_TIMEOUT, 'Lockstep: a running plant silent this long '
          '(wall time, no sample or resend) trips the watchdog and takes the last command back',
          's', 1e-3, 60.0, live=True),
    Param('stamp_tolerance', LoopTiming.stamp_tolerance,
          "Realtime: input stamped farther than this from the node's "
          'clock is refused', 's', *STAMP_TOLERANCE_RANGE),
    Param('estop', False, 'STOP: true holds the motor torque at zero from the next answer '
          'on, latched whatever else happens (lifecycle transitions, recoveries, a console '
          'that dies), until it is set false on purpose; then torque resumes through the '
          "watchdog's recovery, ramping up at max_torque_rate. `ros2 param set "
          "<ns>/cable_transmission estop true`, the console's STOP button and POST /api/stop "
          "all set it; one of STOP's two paths, with arm_plant's motor.stop", live=True),
    *CABLE_PARAMETERS,
    KEY_PARAMETER,
    AUTOSTART,
)
