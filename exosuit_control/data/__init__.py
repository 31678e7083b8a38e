# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What the nodes and the trial tools both read and write, free of ROS.

``bags``: the rosbag2 layout (MCAP and sqlite3, through ``rosbags``), reading, writing and
recovering bags; ``delivery``: the recorder's bookkeeping of what each publisher reported
sending against what arrived. Below ``params`` and ``ros``: the recorder node, the player node
and the tools use them, and they use nothing of those (test_layers).
"""
