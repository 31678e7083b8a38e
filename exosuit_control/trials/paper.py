# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""The paper's figures our trials are compared with (no ROS)."""

from __future__ import annotations

PAPER_TABLE_5 = {0.0: (35.0, 28.0), 3.0: (65.0, 50.0), 5.0: (67.0, 66.0), 10.0: (67.0, 66.0)}
"""The paper's Table 5: % reduction of RMS human torque, (GC, AGC), by payload (kg)."""
PAPER_FIG_8_HIGH_PAYLOAD = (67.0, 63.0)
"""The paper's Fig. 8: % metabolic reduction GC, AGC, where it levels off at high payloads."""
