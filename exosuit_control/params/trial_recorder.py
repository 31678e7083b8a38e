# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""trial_recorder's parameters: where the bag goes, what it holds, how often it is flushed."""

from __future__ import annotations

from exosuit_control.data.storages import STORAGES
from exosuit_control.params.table import Param

PARAMETERS = (
    Param('path', '', 'Bag directory to create (it must not exist); empty: '
          'bag_<date>-<time> in the working directory. Set while it runs: the bag is closed '
          '(as on SIGINT) and, unless empty, a new one opened there (refused while the trial '
          'it records runs, and for a path that exists)', live=True),
    Param('storage', 'mcap', 'rosbag2 storage plugin', choices=STORAGES),
    Param('topics', '', 'Topics to record, separated by spaces or commas; empty: every trial '
          'topic, /clock, /parameter_events and /diagnostics'),
    Param('flush_period', 0.5, 'Wall time between flushes to disk: at most what a hard kill '
          'loses', 's', 0.01, 60.0),
    Param('history_depth', 10000, 'History depth of every subscription: how many messages the '
          'recorder may fall behind a publisher before it loses one', '', 1, 1000000),
    Param('discovery_period', 0.1, 'Wall time between looks at the graph for the topics to '
          'record', 's', 0.01, 10.0),
    Param('custom_data', '', 'JSON object of strings for the bag metadata custom_data (the '
          'trial stores its configuration there); set while it runs: for the next bag',
          live=True),
)
