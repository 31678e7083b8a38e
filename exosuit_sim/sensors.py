# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
What the suit's sensors make of the plant's true state (no ROS): encoders, gyro, EMG, load cell.

The plant (``exosuit_sim.plant``) computes the truth; a real suit's controller sees only
measurements. ``Sensors`` turns each true ``PlantSample`` into the ``Measurement`` the plant
publishes on the control topics, one sample at a time, with state (filters, delay lines, the
gyro's drifting bias, the noise generator) and time passed in as the fixed step ``dt``. It also
holds the motor command's transport delay (``delay_command``).

Models (k: sample index, dt: step, n ~ N(0, 1) drawn per sample, LP: first-order low-pass
y_k = y_{k-1} + α·(x_k − y_{k-1}), α = 1 − exp(−2π·f_c·dt), none for f_c = 0):

* encoders (elbow θ, motor θ_m): q = 2π / 2^bits, θ̂ = q·⌊θ/q⌋ (0 bits: exact);
* elbow velocity, ``gyro``: ω̂_k = θ̇_k + b₀ + β_k + σ_g·n_k, β_{k+1} = β_k + σ_β·√dt·n'_k;
  ``encoder``: LP_{f_v}((θ̂_k − θ̂_{k-1}) / dt);
* acceleration, ``exact``: θ̈; ``finite_difference``: LP_{f_a}((ω̂_k − ω̂_{k-1}) / dt);
  ``none``: not measured (None);
* human torque (an EMG-driven estimate): τ̂_h,k = (1 + σ_m·n_k)·y_{k−d} + b_h + σ_h·n'_k,
  y = LP_{f_h}(τ_h), d = round(delay / dt) samples (the first value before that);
* the cable's load cell (τ_a): τ̂_a = τ_a + offset + σ_l·n_k;
* the motor command: the command answering sample k is applied d_c steps later, nothing (zero)
  before the first one arrives.

``ideal`` is the exact pass-through: every model whose parameters are all zero is skipped, so
each measured float *is* the true one (not a true one plus 0.0, which would turn −0.0 into 0.0)
and no random number is drawn. Noise comes from ``numpy.random.Generator(PCG64(seed))`` in
blocks of ``BLOCK`` samples per channel, so the same seed gives the same measurements whatever
the parameters' noise levels (each level only scales its channel).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, fields, replace
import math
from typing import NamedTuple

from exosuit_sim.plant import PlantSample
import numpy as np

VELOCITY_SOURCES = ('gyro', 'encoder')
ACCELERATION_MODES = ('exact', 'finite_difference', 'none')
BLOCK = 1024
"""Samples of noise drawn at once per channel (one numpy call per block, floats after)."""
_CHANNELS = 5
"""Noise channels, in this order: gyro white, gyro bias walk, τ_h multiplicative, τ_h additive,
load cell."""


@dataclass(frozen=True)
class SensorParams:
    """Every sensor model's parameters (SI; 0 switches a term off). docs/sensors.md: sources."""

    elbow_encoder_bits: int = 0
    """Elbow encoder resolution, bits per turn (0: exact)."""
    motor_encoder_bits: int = 0
    """Motor encoder resolution, bits per turn (0: exact)."""
    velocity_source: str = 'gyro'
    """``gyro``: the rate gyro's ω̂; ``encoder``: the elbow encoder differentiated, low-passed."""
    gyro_noise: float = 0.0
    """σ_g, white noise of each gyro sample (rad/s)."""
    gyro_bias: float = 0.0
    """b₀, constant gyro bias (rad/s)."""
    gyro_bias_walk: float = 0.0
    """σ_β, gyro bias random walk (rad/s/√s)."""
    velocity_cutoff: float = 0.0
    """f_v, low-pass of the differentiated encoder (Hz; 0: none)."""
    acceleration: str = 'exact'
    """``exact`` (ideal only), ``finite_difference`` of the measured velocity, or ``none``."""
    acceleration_cutoff: float = 0.0
    """f_a, low-pass of the finite difference (Hz; 0: none)."""
    human_torque_gain_noise: float = 0.0
    """σ_m, multiplicative white noise of the τ_h estimate (1σ, fraction)."""
    human_torque_noise: float = 0.0
    """σ_h, additive white noise of the τ_h estimate (N·m)."""
    human_torque_bias: float = 0.0
    """b_h, bias of the τ_h estimate (N·m)."""
    human_torque_cutoff: float = 0.0
    """f_h, low-pass of the τ_h estimate (Hz; 0: none)."""
    human_torque_delay: float = 0.0
    """Delay of the τ_h estimate (s; whole samples)."""
    load_cell_noise: float = 0.0
    """σ_l, white noise of the cable load cell's τ_a (N·m)."""
    load_cell_offset: float = 0.0
    """Offset of the load cell's τ_a (N·m)."""
    command_delay: float = 0.0
    """Motor command transport delay (s; whole steps)."""

    def __post_init__(self) -> None:
        if self.velocity_source not in VELOCITY_SOURCES:
            raise ValueError(f'velocity_source must be one of {", ".join(VELOCITY_SOURCES)}, '
                             f'got {self.velocity_source!r}')
        if self.acceleration not in ACCELERATION_MODES:
            raise ValueError(f'acceleration must be one of {", ".join(ACCELERATION_MODES)}, '
                             f'got {self.acceleration!r}')
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, (int, float)) and not math.isfinite(value):
                raise ValueError(f'{f.name} must be finite, got {value}')
            if (isinstance(value, (int, float)) and value < 0
                    and f.name not in ('gyro_bias', 'human_torque_bias', 'load_cell_offset')):
                raise ValueError(f'{f.name} must be >= 0, got {value}')
        if not 0 <= self.elbow_encoder_bits <= 32 or not 0 <= self.motor_encoder_bits <= 32:
            raise ValueError('encoder resolution must be within [0, 32] bits')

    @property
    def noisy(self) -> bool:
        """Return whether any term draws random numbers."""
        return bool(self.gyro_noise or self.gyro_bias_walk or self.human_torque_gain_noise
                    or self.human_torque_noise or self.load_cell_noise)


SENSOR_PRESETS: dict[str, SensorParams] = {
    'ideal': SensorParams(),
    # docs/sensors.md gives each figure's source.
    'realistic': SensorParams(
        elbow_encoder_bits=14, motor_encoder_bits=14, velocity_source='gyro',
        gyro_noise=0.01, gyro_bias=0.002, gyro_bias_walk=1e-4, velocity_cutoff=50.0,
        acceleration='finite_difference', acceleration_cutoff=20.0,
        human_torque_gain_noise=0.10, human_torque_noise=0.5, human_torque_bias=0.2,
        human_torque_cutoff=6.0, human_torque_delay=0.030,
        load_cell_noise=0.2, load_cell_offset=0.05, command_delay=0.001),
    'harsh': SensorParams(
        elbow_encoder_bits=12, motor_encoder_bits=12, velocity_source='gyro',
        gyro_noise=0.03, gyro_bias=0.0087, gyro_bias_walk=1e-3, velocity_cutoff=30.0,
        acceleration='finite_difference', acceleration_cutoff=10.0,
        human_torque_gain_noise=0.25, human_torque_noise=2.0, human_torque_bias=1.0,
        human_torque_cutoff=3.0, human_torque_delay=0.050,
        load_cell_noise=0.5, load_cell_offset=0.2, command_delay=0.003),
}
"""Named parameter sets: ``ideal`` (exact, today's results), ``realistic``, ``harsh``."""
SENSOR_PRESET_NAMES = tuple(SENSOR_PRESETS)


class Measurement(NamedTuple):
    """
    What the sensors report for one sample (SI); ``acceleration`` None: not measured.

    A named tuple, not a frozen dataclass: it is made once per sample, on the hot path, and a
    tuple is made several times faster.
    """

    angle: float
    velocity: float
    acceleration: float | None
    motor_angle: float
    motor_velocity: float
    human_torque: float
    assist_torque: float
    motor_torque: float


def delay_steps(delay: float, dt: float) -> int:
    """Return a delay in whole steps of ``dt``."""
    return max(0, round(delay / dt))


def low_pass_gain(cutoff: float, dt: float) -> float:
    """Return α of the first-order low-pass with cutoff ``cutoff`` Hz at step ``dt`` (1: none)."""
    return 1.0 if cutoff <= 0.0 else 1.0 - math.exp(-2.0 * math.pi * cutoff * dt)


def quantise(angle: float, bits: int) -> float:
    """Return an absolute encoder's reading of ``angle`` with ``bits`` per turn (0: exact)."""
    if bits <= 0:
        return angle
    step = 2.0 * math.pi / (1 << bits)
    return math.floor(angle / step) * step


class Sensors:
    """
    Stateful sensor layer: ``measure(sample)`` once per sample, in order; ``reset()``.

    ``update(params)`` changes the noise levels, biases, offsets, cut-offs and resolutions
    between two samples (the filters, the bias walk and the noise sequence carry on); the
    velocity source, the acceleration mode and the delays are fixed at construction.
    """

    def __init__(self, params: SensorParams, seed: int = 0, dt: float = 1e-3) -> None:
        if not dt > 0.0:
            raise ValueError(f'dt must be > 0 s, got {dt}')
        self.seed = seed
        self.dt = dt
        self._structure = (params.velocity_source, params.acceleration,
                           params.human_torque_delay, params.command_delay)
        self.human_delay_steps = delay_steps(params.human_torque_delay, dt)
        self.command_delay_steps = delay_steps(params.command_delay, dt)
        self.params = params
        self._apply(params)
        self.reset()

    def update(self, params: SensorParams) -> None:
        """Take new levels from the next sample on; refuse a change of the fixed structure."""
        structure = (params.velocity_source, params.acceleration, params.human_torque_delay,
                     params.command_delay)
        if structure != self._structure:
            raise ValueError('velocity_source, acceleration and the delays are fixed once the '
                             'sensors run')
        self.params = params
        self._apply(params)

    def _apply(self, p: SensorParams) -> None:
        self._velocity_alpha = low_pass_gain(p.velocity_cutoff, self.dt)
        self._accel_alpha = low_pass_gain(p.acceleration_cutoff, self.dt)
        self._human_alpha = low_pass_gain(p.human_torque_cutoff, self.dt)
        self._walk_scale = p.gyro_bias_walk * math.sqrt(self.dt)
        self._gyro_on = bool(p.gyro_noise or p.gyro_bias or p.gyro_bias_walk)
        self._human_on = bool(p.human_torque_gain_noise or p.human_torque_noise
                              or p.human_torque_bias or p.human_torque_cutoff
                              or self.human_delay_steps)
        self._load_on = bool(p.load_cell_noise or p.load_cell_offset)
        self._noisy = p.noisy
        self._ideal = p == SensorParams()

    def reset(self) -> None:
        """Go back to the state before the first sample (same seed: the same noise again)."""
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        self._noise: list[list[float]] = []
        self._index = BLOCK
        self._walk = 0.0
        self._first = True
        self._prev_angle = self._raw_velocity = 0.0
        self._prev_velocity = self._accel = 0.0
        self._human_filtered = 0.0
        self._human_line: deque[float] = deque(maxlen=self.human_delay_steps + 1)
        self._commands: deque[float | None] = deque(
            [None] * self.command_delay_steps, maxlen=self.command_delay_steps + 1)

    @property
    def exact(self) -> bool:
        """Return whether every measurement is the truth itself (the ideal pass-through)."""
        return self._ideal

    def _draws(self) -> int:
        """
        Return the index of this sample's draws in the current block.

        A new block is drawn when the current one is used up.
        """
        if self._index >= BLOCK:
            self._noise = self._rng.standard_normal((_CHANNELS, BLOCK)).tolist()
            self._index = 0
        i = self._index
        self._index = i + 1
        return i

    def measure(self, s: PlantSample) -> Measurement:
        """Return the measurements of sample ``s`` (the next one in time after the last)."""
        if self._ideal:
            return Measurement(s.angle, s.velocity, s.acceleration, s.motor_angle,
                               s.motor_velocity, s.human_torque, s.assist_torque, s.motor_torque)
        p, dt = self.params, self.dt
        first, self._first = self._first, False
        i = self._draws() if self._noisy else -1
        noise = self._noise
        angle = quantise(s.angle, p.elbow_encoder_bits)
        motor_angle = quantise(s.motor_angle, p.motor_encoder_bits)

        if p.velocity_source == 'gyro':
            velocity = s.velocity
            if self._gyro_on:
                white = p.gyro_noise * noise[0][i] if i >= 0 else 0.0
                velocity = velocity + p.gyro_bias + self._walk + white
                if i >= 0:
                    self._walk += self._walk_scale * noise[1][i]
        else:
            raw = 0.0 if first else (angle - self._prev_angle) / dt
            self._raw_velocity = (raw if first else self._raw_velocity
                                  + self._velocity_alpha * (raw - self._raw_velocity))
            velocity = self._raw_velocity
        self._prev_angle = angle

        acceleration: float | None = s.acceleration
        if p.acceleration == 'none':
            acceleration = None
        elif p.acceleration == 'finite_difference':
            raw = 0.0 if first else (velocity - self._prev_velocity) / dt
            self._accel = (raw if first
                           else self._accel + self._accel_alpha * (raw - self._accel))
            acceleration = self._accel
        self._prev_velocity = velocity

        human = s.human_torque
        if self._human_on:
            self._human_filtered = (human if first else self._human_filtered
                                    + self._human_alpha * (human - self._human_filtered))
            line = self._human_line
            if first:
                line.extend([self._human_filtered] * (self.human_delay_steps + 1))
            else:
                line.append(self._human_filtered)
            human = line[0]
            if i >= 0:
                human = (human * (1.0 + p.human_torque_gain_noise * noise[2][i])
                         + p.human_torque_noise * noise[3][i])
            human = human + p.human_torque_bias

        assist = s.assist_torque
        if self._load_on:
            assist = assist + p.load_cell_offset
            if i >= 0:
                assist = assist + p.load_cell_noise * noise[4][i]

        return Measurement(angle, velocity, acceleration, motor_angle, s.motor_velocity, human,
                           assist, s.motor_torque)

    def delay_command(self, command: float | None) -> float | None:
        """
        Return the command to apply now: the one from ``command_delay`` steps ago, None before any.

        ``command`` is the one that answered the current sample (None: none came).
        """
        if not self.command_delay_steps:
            return command
        line = self._commands
        line.append(command)
        return line.popleft()


def sensor_params(preset: str, **overrides: float | int | str) -> SensorParams:
    """Return the preset's parameters with some replaced (``SensorParams`` field names)."""
    if preset not in SENSOR_PRESETS:
        raise ValueError(f'sensor preset must be one of {", ".join(SENSOR_PRESETS)}, '
                         f'got {preset!r}')
    return replace(SENSOR_PRESETS[preset], **overrides)  # type: ignore[arg-type]
