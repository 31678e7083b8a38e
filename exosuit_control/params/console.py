# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""exosuit_console's parameters: where the page is served, how often it updates."""

from __future__ import annotations

from exosuit_control.params.table import Param

PARAMETERS = (
    Param('host', '127.0.0.1', 'Address to serve the page on; anything but a loopback address '
          'exposes the page (read-only without the token) beyond this machine'),
    Param('port', 8080, 'TCP port; 0 picks a free one (logged)', '', 0, 65535),
    Param('update_rate', 25.0, 'Page updates per second (each the newest sample of every '
          'stream)', 'Hz', 1.0, 100.0),
    Param('spin_rate', 30.0, 'Wake-ups per second of the ROS side, which takes the newest '
          'sample of each stream (DDS drops the rest)', 'Hz', 1.0, 1000.0),
    Param('url_file', '', 'Once serving, write the page URL with its token into this file '
          '(readable by this user only), for the tools that start a console; empty: do not'),
    Param('bag_dir', '.', 'Directory the bags recorded from the page go in'),
    Param('foxglove', False, 'Also serve the live trial on a read-only Foxglove WebSocket '
          'endpoint (foxglove-sdk) on host, foxglove_port (docs/console.md)'),
    Param('foxglove_port', 8765, 'TCP port of the Foxglove endpoint; 0 picks a free one '
          '(logged)', '', 0, 65535),
    Param('stop_deadline', 3.0, 'How long POST /api/stop and /api/release wait for each STOP '
          'path to confirm before answering 503 naming the path that did not (an unconfirmed '
          'STOP is retried meanwhile, each attempt this long at most)', 's', 0.1, 30.0),
)
