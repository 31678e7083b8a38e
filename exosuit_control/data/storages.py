# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The rosbag2 storage plugins a bag is written in (``bags``), apart: a check loads nothing."""

from __future__ import annotations

STORAGES = ('mcap', 'sqlite3')
"""The rosbag2 storage plugins the recorder writes (``data.bags``)."""
