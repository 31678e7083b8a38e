# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""trial_player's parameters: the bag, what of it to play, and how."""

from __future__ import annotations

from exosuit_control.params.common import (
    ANSWER_TIMEOUT_RANGE,
    RESEND_PERIOD_RANGE,
    SUBSCRIBERS_RANGE,
)
from exosuit_control.params.table import Param

MODES = ('timed', 'lockstep')
"""timed: at the recorded times; lockstep: one sample stamp at a time, answered."""

PARAMETERS = (
    Param('bag', '', 'Bag directory to play (closed, or cut short: read up to its last flush)'),
    Param('mode', 'timed', 'timed: publish at the recorded times (scaled by rate); lockstep: '
          'publish one sample stamp at a time and wait for its answer on lockstep_topic',
          choices=MODES),
    Param('topics', '', 'Topics to play, separated by spaces or commas; empty: every topic of '
          'the bag but /parameter_events, /diagnostics and /rosout'),
    Param('remap', '', 'Renames, FROM:=TO separated by spaces or commas, applied after selection'),
    Param('rate', 1.0, 'timed: playback speed factor', '', 0.01, 100.0),
    Param('start_offset', 0.0, 'Skip what the bag holds before its start plus this (timed: bag '
          'time; lockstep: sample stamps)', 's', 0.0, 1e6),
    Param('lockstep_topic', 'motor_torque_cmd', 'lockstep: the answer that lets the next sample '
          'go (a stamped message carrying the current sample stamp)'),
    Param('lockstep_timeout', 1.0, 'lockstep: wall time to wait for an answer before counting it '
          'missed and going on (the first sample waits until answered)',
          's', *ANSWER_TIMEOUT_RANGE,
          live=True),
    Param('resend_period', 0.05, 'lockstep: publish the current sample again if its answer has '
          'not come within this wall time (covers discovery at start-up)',
          's', *RESEND_PERIOD_RANGE,
          live=True),
    Param('autostart', True, 'Start when every known subscriber has matched; set it true at '
          'runtime to start a player launched with autostart false', live=True),
    Param('min_subscribers', 0, 'Also wait for at least this many matched subscribers on every '
          'played topic', '', *SUBSCRIBERS_RANGE),
    Param('exit_when_done', True, 'End the process once the play has finished (after a grace '
          'of exit_grace for the last messages to be delivered); false: keep the node up, '
          'e.g. for a tool that watches its diagnostics and stops it itself', live=True),
    Param('exit_grace', 0.5, 'exit_when_done: wall time between finishing and exiting', 's',
          0.0, 60.0, live=True),
)
