# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Waiting on a condition with a deadline, spinning an executor meanwhile (never a sleep).

A module of its own so that conftest.py and the fault harness (faultkit.py) both import it and
neither imports the other's: conftest.py imports faultkit for its fixture, and nothing imports
conftest back.
"""

from __future__ import annotations

from collections.abc import Callable
import time

import pytest
from rclpy.executors import Executor


def spin_until(executor: Executor, condition: Callable[[], bool], timeout: float = 10.0,
               what: str = 'condition') -> None:
    """Spin until ``condition()`` holds; fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f'timed out after {timeout} s waiting for {what}')
        executor.spin_once(timeout_sec=0.01)
