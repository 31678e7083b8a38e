# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The sensor models (``exosuit_sim.sensors``) against their own parameters, no ROS.

Statistics use a fixed seed and 20 000 samples: a sample σ's relative standard error is then
1/√(2N) = 0.5 %, so the 3 % tolerances below fail only on a wrong model, not on chance.
"""

from __future__ import annotations

from dataclasses import replace
import math
import statistics
import struct

from exosuit_control.harness.offline import LoopConfig, run_loop
from exosuit_sim.arm import ArmParams
from exosuit_sim.plant import PlantSample
from exosuit_sim.reference import ReferenceSample
from exosuit_sim.sensors import (
    BLOCK,
    low_pass_gain,
    quantise,
    SENSOR_PRESETS,
    SensorParams,
    Sensors,
)
import pytest

DT = 1e-3
N = 20000
REF = ReferenceSample(0.0, 0.0, 0.0)


def sample(k: int, angle: float = 0.5, velocity: float = 0.3, acceleration: float = 0.0,
           human: float = 0.0, assist: float = 0.0) -> PlantSample:
    return PlantSample(time=k * DT, angle=angle, velocity=velocity, acceleration=acceleration,
                       motor_angle=2.0 * angle, motor_velocity=2.0 * velocity,
                       human_torque=human, assist_torque=assist, motor_torque=0.1,
                       reference=REF)


def run(params: SensorParams, samples: list[PlantSample], seed: int = 0) -> list:
    sensors = Sensors(params, seed, DT)
    return [sensors.measure(s) for s in samples]


def bits(x: float | None) -> bytes:
    return struct.pack('<d', x) if x is not None else b'none'


def test_ideal_sensors_return_the_true_floats_bit_for_bit_and_draw_nothing():
    record = run_loop(LoopConfig(controller='agc', arm=ArmParams(payload_mass=3.0),
                                 duration=0.5))
    samples = [*record.samples, replace(record.samples[-1], velocity=-0.0, human_torque=-0.0)]
    sensors = Sensors(SENSOR_PRESETS['ideal'], 1, DT)
    for s in samples:
        m = sensors.measure(s)
        for name in ('angle', 'velocity', 'acceleration', 'motor_angle', 'motor_velocity',
                     'human_torque', 'assist_torque', 'motor_torque'):
            assert bits(getattr(m, name)) == bits(getattr(s, name)), name
    assert sensors._noise == []  # the generator never ran
    assert [sensors.delay_command(c) for c in (0.5, None, -0.0)] == [0.5, None, -0.0]


def test_encoder_quantises_to_its_step_from_below():
    for nbits in (12, 14):
        step = 2.0 * math.pi / 2 ** nbits
        for k in range(2000):
            angle = -1.0 + k * 1.7e-3
            q = quantise(angle, nbits)
            assert 0.0 <= angle - q < step * (1 + 1e-9)
            assert abs(q / step - round(q / step)) < 1e-6
    m = run(replace(SensorParams(), elbow_encoder_bits=14, motor_encoder_bits=12),
            [sample(0, angle=0.5)])[0]
    assert m.angle == quantise(0.5, 14) and m.motor_angle == quantise(1.0, 12)
    assert m.angle != 0.5


def test_gyro_white_noise_and_bias_have_their_sigma_and_mean():
    params = SensorParams(gyro_noise=0.01, gyro_bias=0.002)
    errors = [m.velocity - 0.3 for m in run(params, [sample(k) for k in range(N)])]
    assert statistics.pstdev(errors) == pytest.approx(0.01, rel=0.03)
    assert statistics.fmean(errors) == pytest.approx(0.002, abs=4 * 0.01 / math.sqrt(N))


def test_gyro_bias_random_walk_grows_with_sqrt_time():
    params = SensorParams(gyro_bias_walk=1e-3)
    errors = [m.velocity - 0.3 for m in run(params, [sample(k) for k in range(N)])]
    steps = [b - a for a, b in zip(errors, errors[1:])]
    assert statistics.pstdev(steps) == pytest.approx(1e-3 * math.sqrt(DT), rel=0.03)
    assert errors[0] == 0.0


def test_encoder_velocity_is_the_low_passed_difference_of_the_quantised_angle():
    params = SensorParams(velocity_source='encoder', elbow_encoder_bits=14,
                          velocity_cutoff=20.0)
    omega = 1.0
    ms = run(params, [sample(k, angle=0.1 + omega * k * DT, velocity=omega) for k in range(N)])
    tail = [m.velocity for m in ms[N // 2:]]
    assert statistics.fmean(tail) == pytest.approx(omega, rel=1e-3)
    # The first-order law itself, one step: y1 = y0 + α (x1 − y0) with y0 = x0 = 0.
    alpha = low_pass_gain(20.0, DT)
    step = (quantise(0.1 + omega * DT, 14) - quantise(0.1, 14)) / DT
    assert ms[1].velocity == pytest.approx(alpha * step, rel=1e-12)


def test_finite_difference_acceleration_tracks_a_constant_acceleration():
    params = SensorParams(acceleration='finite_difference', acceleration_cutoff=20.0)
    ms = run(params, [sample(k, velocity=2.0 * k * DT, acceleration=2.0) for k in range(2000)])
    assert ms[0].acceleration == 0.0
    assert ms[-1].acceleration == pytest.approx(2.0, rel=1e-6)
    assert run(SensorParams(acceleration='none'), [sample(0)])[0].acceleration is None


def test_human_torque_delay_is_exact_in_samples():
    params = SensorParams(human_torque_delay=0.030)
    ms = run(params, [sample(k, human=float(k >= 100)) for k in range(300)])
    delayed = [m.human_torque for m in ms]
    assert delayed.index(1.0) == 130
    assert set(delayed[:130]) == {0.0} and set(delayed[130:]) == {1.0}


def test_human_torque_errors_have_their_parameters():
    gain = run(SensorParams(human_torque_gain_noise=0.10),
               [sample(k, human=10.0) for k in range(N)])
    assert statistics.pstdev(m.human_torque for m in gain) == pytest.approx(1.0, rel=0.03)
    assert statistics.fmean(m.human_torque for m in gain) == pytest.approx(10.0, abs=0.03)
    add = run(SensorParams(human_torque_noise=0.5, human_torque_bias=1.0),
              [sample(k, human=0.0) for k in range(N)])
    assert statistics.pstdev(m.human_torque for m in add) == pytest.approx(0.5, rel=0.03)
    assert statistics.fmean(m.human_torque for m in add) == pytest.approx(1.0, abs=0.02)


def test_human_torque_low_pass_step_response():
    ms = run(SensorParams(human_torque_cutoff=6.0), [sample(k, human=float(k >= 1))
                                                     for k in range(400)])
    alpha = low_pass_gain(6.0, DT)
    assert ms[0].human_torque == 0.0
    assert ms[1].human_torque == pytest.approx(alpha, rel=1e-12)
    # The discrete step response 1 − (1 − α)ⁿ = 1 − exp(−2π f_c n dt): 1 − 1/e after the time
    # constant 1/(2π f_c).
    for n in (10, 100, 399):
        assert ms[n].human_torque == pytest.approx(1.0 - (1.0 - alpha) ** n, rel=1e-9)
    k = round(1.0 / (2.0 * math.pi * 6.0) / DT)
    assert ms[k].human_torque == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)


def test_load_cell_noise_and_offset():
    ms = run(SensorParams(load_cell_noise=0.2, load_cell_offset=0.05),
             [sample(k, assist=3.0) for k in range(N)])
    errors = [m.assist_torque - 3.0 for m in ms]
    assert statistics.pstdev(errors) == pytest.approx(0.2, rel=0.03)
    assert statistics.fmean(errors) == pytest.approx(0.05, abs=0.01)


def test_motor_command_delay_is_exact_in_steps_and_nothing_before_the_first():
    sensors = Sensors(SensorParams(command_delay=0.003), 0, DT)
    assert sensors.command_delay_steps == 3
    applied = [sensors.delay_command(c) for c in (1.0, 2.0, None, 4.0, 5.0, 6.0)]
    assert applied == [None, None, None, 1.0, 2.0, None]


def test_same_seed_same_measurements_other_seed_other_ones_and_reset_repeats():
    samples = [sample(k, human=5.0, assist=1.0) for k in range(3 * BLOCK + 7)]
    params = SENSOR_PRESETS['harsh']
    first, again, other = run(params, samples, 7), run(params, samples, 7), run(params, samples, 8)
    assert first == again and first != other
    sensors = Sensors(params, 7, DT)
    once = [sensors.measure(s) for s in samples]
    sensors.reset()
    assert [sensors.measure(s) for s in samples] == once == first


def test_a_noise_level_change_scales_its_channel_and_keeps_the_sequence():
    samples = [sample(k) for k in range(100)]
    low, high = SensorParams(gyro_noise=0.01), SensorParams(gyro_noise=0.02)
    a, b = run(low, samples), run(high, samples)
    assert [2 * (m.velocity - 0.3) for m in a] == pytest.approx([m.velocity - 0.3 for m in b])
    sensors = Sensors(low, 0, DT)
    sensors.measure(samples[0])
    sensors.update(high)
    assert sensors.measure(samples[1]) == b[1]
    with pytest.raises(ValueError, match='fixed'):
        sensors.update(replace(high, human_torque_delay=0.01))


@pytest.mark.parametrize('bad', [{'gyro_noise': -1.0}, {'velocity_source': 'magic'},
                                 {'acceleration': 'guess'}, {'human_torque_delay': math.nan},
                                 {'elbow_encoder_bits': 40}])
def test_bad_parameters_are_refused(bad):
    with pytest.raises(ValueError):
        SensorParams(**bad)


def test_realistic_and_harsh_are_at_least_as_hard_as_the_brief():
    r, h = SENSOR_PRESETS['realistic'], SENSOR_PRESETS['harsh']
    assert r.elbow_encoder_bits <= 14 and r.gyro_noise >= 0.01
    assert r.human_torque_gain_noise >= 0.10 and r.human_torque_noise >= 0.5
    assert r.human_torque_delay >= 0.020 and r.load_cell_noise >= 0.2
    assert h.human_torque_gain_noise >= 0.25 and h.human_torque_noise >= 2.0
    assert h.human_torque_delay >= 0.050 and h.human_torque_bias >= 1.0
    assert h.gyro_bias_walk > 0.0


def test_a_trial_knows_whether_its_plant_publishes_the_acceleration():
    from exosuit_control.trials.config import node_parameters, TrialConfig

    assert TrialConfig().acceleration_published
    assert TrialConfig(sensors='harsh').acceleration_published
    config = TrialConfig(sensors='realistic', seed=4,
                         plant={'sensors.acceleration.mode': 'none'})
    assert not config.acceleration_published
    plant = node_parameters(config)['arm_plant']
    assert (plant['sensors.preset'], plant['sensors.seed']) == ('realistic', 4)
    assert plant['sensors.acceleration.mode'] == 'none'
