# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Sensor faults the simulated plant can inject (no ROS): a test of the chain from outside.

A real suit's sensors fail: a cable comes loose (the stream stops) or an amplifier saturates
(the value is garbage). ``SensorFault`` names one stream, what happens to it and when, in plant
steps, so that the same fault runs through the node graph (the plant's ``fault.*`` parameters)
and through the offline loop (``LoopConfig.sensor_fault``), which must give the same commands.
"""

from __future__ import annotations

from dataclasses import dataclass

FAULT_STREAMS = ('none', 'joint', 'acceleration', 'human')
FAULT_KINDS = ('not_finite', 'drop')


@dataclass(frozen=True)
class SensorFault:
    stream: str = 'none'
    """Which measurement fails: ``joint`` (/joint_states), ``acceleration``, ``human``
    (/human_torque), or ``none``."""
    kind: str = 'not_finite'
    """``not_finite``: the value is published as NaN; ``drop``: nothing is published. (Not
    ``nan``: rcl's YAML parser would read that value as a double, and a parameter dump could
    not be loaded again.)"""
    start: float = 0.0
    """Sim time of the first faulty sample (s)."""
    duration: float = 0.0
    """How long it lasts (s); 0: no fault."""

    def __post_init__(self) -> None:
        if self.stream not in FAULT_STREAMS or self.kind not in FAULT_KINDS:
            raise ValueError(f'fault must be one of {FAULT_STREAMS} x {FAULT_KINDS}, got '
                             f'{self.stream!r}, {self.kind!r}')

    def affects(self, stream: str, step: int, dt: float) -> bool:
        """Whether sample ``step`` of ``stream`` is faulty."""
        if stream != self.stream or self.duration <= 0.0:
            return False
        first = round(self.start / dt)
        return first <= step < first + round(self.duration / dt)
