# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The suit's DDS settings: the Fast DDS participant profile every node process uses.

Fast DDS reads ``FASTRTPS_DEFAULT_PROFILES_FILE`` (the 2.x name Jazzy's rmw_fastrtps uses) once,
when a process creates its first participant, so this is set before ``rclpy.init``. A profile
the user names (under that name or Fast DDS 3's ``FASTDDS_DEFAULT_PROFILES_FILE``) wins.
"""

from __future__ import annotations

from collections.abc import MutableMapping
from pathlib import Path

PROFILE = Path(__file__).with_name('fastdds_profile.xml')
"""Participant lease 5 s, announced every 0.3 s (Fast DDS's defaults: 20 s, 3 s)."""
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def use_suit_profile(env: MutableMapping[str, str]) -> None:
    """Point ``env`` at the suit's profile unless it names a profile of its own."""
    if not any(env.get(name) for name in PROFILE_VARIABLES) and PROFILE.is_file():
        env[PROFILE_VARIABLES[0]] = str(PROFILE)
