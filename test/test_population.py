# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The population of wearers: de Leva's segments, the sampled adults, the average arm.

de Leva's (1996) reference man (73.0 kg, 1.741 m) must give his table's segment lengths back,
and his forearm and hand together the paper's centre-of-mass distance (Table 2: l_c = 0.1815 m,
which the paper took from the same table); the inertia about the elbow is checked against a
numerical integration of the two segments as uniform rods with the same radius of gyration.
"""

from __future__ import annotations

import math

from exosuit_sim.arm import ArmParams
from exosuit_sim.population import (
    ADULTS,
    average_arm,
    BMI_RANGE,
    distance_from_average,
    sample_wearers,
    SEGMENTS,
    STATURE_SDS,
    wearer_arm,
)
import pytest


def test_de_levas_reference_man_gives_the_tables_lengths_and_the_papers_com():
    arm = wearer_arm('male', 73.0, 1.741)
    assert arm.forearm_length == pytest.approx(0.2689, abs=1e-9)
    assert arm.wrist_distance == pytest.approx(0.790 * 0.0862, abs=1e-9)
    assert arm.forearm_mass == pytest.approx((0.0162 + 0.0061) * 73.0)
    assert arm.com_distance == pytest.approx(ArmParams.com_distance, abs=5e-4)


@pytest.mark.parametrize('sex', ['male', 'female'])
def test_inertia_about_the_elbow_is_the_parallel_axis_sum(sex):
    mass, stature = 68.0, 1.70
    arm = wearer_arm(sex, mass, stature)
    total = 0.0
    start = 0.0
    for name in ('forearm', 'hand'):
        seg = SEGMENTS[sex][name]
        m, length = seg.mass * mass, seg.length * stature
        com = start + seg.com * length
        # The segment as two point masses ±r·L about its centre of mass: the same inertia.
        r = seg.gyration * length
        total += 0.5 * m * ((com - r) ** 2 + (com + r) ** 2)
        start += length
    assert arm.inertia == pytest.approx(total, rel=1e-12)
    assert arm.inertia > arm.forearm_mass * arm.com_distance ** 2  # the CoM's own inertia adds


def test_the_same_seed_gives_the_same_wearers_and_a_larger_draw_extends_a_smaller():
    assert sample_wearers(5, 7) == sample_wearers(5, 7)
    assert sample_wearers(8, 7)[:5] == sample_wearers(5, 7)
    assert sample_wearers(5, 8) != sample_wearers(5, 7)


def test_wearers_stay_within_the_stated_distribution():
    wearers = sample_wearers(400, 3)
    assert {w.sex for w in wearers} == {'male', 'female'}
    for w in wearers:
        people = ADULTS[w.sex]
        assert abs(w.stature_m - people.stature_mean_m) <= STATURE_SDS * people.stature_sd_m
        bmi = w.body_mass_kg / w.stature_m ** 2
        assert BMI_RANGE[0] - 1e-9 <= bmi <= BMI_RANGE[1] + 1e-9
        assert w.arm == wearer_arm(w.sex, w.body_mass_kg, w.stature_m)
    men = [w.stature_m for w in wearers if w.sex == 'male']
    assert sum(men) / len(men) == pytest.approx(ADULTS['male'].stature_mean_m, abs=0.02)


def test_the_average_arm_is_the_populations_mean_gravity_moment():
    average = average_arm()
    others = sample_wearers(4000, 11)
    mean_sigma = math.fsum(w.arm.sigma for w in others) / len(others)
    assert average.sigma == pytest.approx(mean_sigma, rel=0.02)
    assert distance_from_average(average, average) == 0.0


def test_bad_people_are_refused():
    with pytest.raises(ValueError, match='>= 0'):
        sample_wearers(-1, 0)
    with pytest.raises(ValueError, match='sex'):
        wearer_arm('other', 70.0, 1.7)
    with pytest.raises(ValueError, match='> 0'):
        wearer_arm('male', 0.0, 1.7)
