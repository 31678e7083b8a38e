# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Umberger 2010 and Bhargava 2004 heat and work rates against hand-computed values."""

import math

from exosuit_sim.energetics import (
    basal_rate,
    bhargava2004,
    HeatOptions,
    muscle_mass,
    MuscleInstant,
    recruited_fibres,
    umberger2010,
)
import pytest

MASS = 0.3          # kg
L_OPT = 0.1         # m
V_MAX = 10.0        # l_o/s
PLAIN = HeatOptions(use_bhargava_recruitment=False, enforce_minimum_heat_rate=False,
                    forbid_negative_total_power=False)


def instant(**changes):
    values = {'excitation': 1.0, 'activation': 1.0, 'norm_fibre_length': 0.9,
              'fibre_velocity': 0.0, 'active_fibre_force': 100.0, 'total_fibre_force': 100.0,
              'active_force_length': 0.98, 'mass': MASS, 'slow_twitch_ratio': 0.5,
              'optimal_fibre_length': L_OPT, 'max_contraction_velocity': V_MAX}
    values.update(changes)
    return MuscleInstant(**values)


def test_muscle_mass_and_basal_rate():
    # TRIlong: 798.52 N / 0.25 MPa · 1059.7 kg/m³ · 0.134 m.
    assert muscle_mass(798.52, 0.134) == pytest.approx(798.52 / 0.25e6 * 1059.7 * 0.134)
    assert muscle_mass(798.52, 0.134) == pytest.approx(0.45356, abs=1e-5)
    assert basal_rate(3.398887) == pytest.approx(1.2 * 3.398887)
    assert basal_rate(10.0, 2.0, 0.5) == pytest.approx(2.0 * math.sqrt(10.0))


def test_recruitment_favours_slow_fibres_at_low_excitation():
    slow, fast = recruited_fibres(1.0, 0.5)
    assert (slow, fast) == pytest.approx((0.5, 0.5))
    slow, fast = recruited_fibres(0.2, 0.5)
    assert slow / (slow + fast) == pytest.approx(
        math.sin(math.pi / 10) / (math.sin(math.pi / 10) + 1 - math.cos(math.pi / 10)))
    assert slow / (slow + fast) > 0.85
    assert recruited_fibres(0.0, 0.5) == (0.0, 0.0)


def test_umberger_isometric_activation_maintenance():
    rates = umberger2010(instant(), PLAIN)
    # ḣ_AM = 128·0.5 + 25 = 89 W/kg, times S = 1.5 at full activation, l̃ ≤ 1.
    assert rates.activation + rates.maintenance == pytest.approx(1.5 * 89.0 * MASS)
    assert rates.activation / (rates.activation + rates.maintenance) == pytest.approx(
        (40 * 0.5 + 133 * 0.5) / (114 * 0.5 + 244 * 0.5))
    assert rates.shortening == 0.0 and rates.work == 0.0


def test_umberger_activation_maintenance_scales_with_activation_and_long_fibres():
    half = umberger2010(instant(excitation=0.5, activation=0.5), PLAIN)
    assert half.activation + half.maintenance == pytest.approx(1.5 * 89.0 * 0.5 ** 0.6 * MASS)
    long = umberger2010(instant(norm_fibre_length=1.2, active_force_length=0.8), PLAIN)
    assert long.activation + long.maintenance == pytest.approx(1.5 * 89.0 * (0.4 + 0.6 * 0.8)
                                                               * MASS)


def test_umberger_activation_scale_uses_excitation_when_rising():
    rising = umberger2010(instant(excitation=0.6, activation=0.2), PLAIN)
    falling = umberger2010(instant(excitation=0.2, activation=0.6), PLAIN)
    assert rising.activation + rising.maintenance == pytest.approx(1.5 * 89 * 0.6 ** 0.6 * MASS)
    assert falling.activation + falling.maintenance == pytest.approx(
        1.5 * 89 * 0.4 ** 0.6 * MASS)


def test_umberger_shortening_heat_and_work():
    # v_M = −0.05 m/s = −0.5 l_o/s; α_ST = 100/(10/2.5) = 25, α_FT = 153/10 = 15.3.
    rates = umberger2010(instant(fibre_velocity=-0.05), PLAIN)
    per_kg = 0.5 * 25 * 0.5 + 15.3 * 0.5 * 0.5
    assert rates.shortening == pytest.approx(1.5 * per_kg * MASS)
    assert rates.work == pytest.approx(100.0 * 0.05)


def test_umberger_slow_twitch_shortening_heat_is_capped():
    rates = umberger2010(instant(fibre_velocity=-1.0), PLAIN)  # −10 l_o/s: 25·10 > 100
    assert rates.shortening == pytest.approx(1.5 * (0.5 * 100.0 + 15.3 * 10 * 0.5) * MASS)


def test_umberger_lengthening_heat_2010_and_2003():
    rates = umberger2010(instant(fibre_velocity=0.05), PLAIN)
    assert rates.shortening == pytest.approx(1.5 * 4.0 * 25 * 0.5 * MASS)
    assert rates.work == pytest.approx(-100.0 * 0.05)
    old = umberger2010(instant(fibre_velocity=0.05),
                       HeatOptions(use_bhargava_recruitment=False, include_negative_work=False,
                                   enforce_minimum_heat_rate=False,
                                   forbid_negative_total_power=False))
    assert old.shortening == pytest.approx(1.5 * 0.3 * 25 * 0.5 * MASS)
    assert old.work == 0.0


def test_umberger_shortening_heat_scales_with_force_length_on_long_fibres():
    short = umberger2010(instant(fibre_velocity=-0.05), PLAIN)
    long = umberger2010(instant(fibre_velocity=-0.05, norm_fibre_length=1.3,
                                active_force_length=0.7), PLAIN)
    assert long.shortening == pytest.approx(0.7 * short.shortening)


def test_umberger_recruitment_shifts_heat_to_slow_fibres():
    plain = umberger2010(instant(excitation=0.3, activation=0.3), PLAIN)
    recruited = umberger2010(instant(excitation=0.3, activation=0.3),
                             HeatOptions(enforce_minimum_heat_rate=False,
                                         forbid_negative_total_power=False))
    slow, fast = recruited_fibres(0.3, 0.5)
    share_fast = fast / (slow + fast)
    assert recruited.activation + recruited.maintenance == pytest.approx(
        1.5 * 0.3 ** 0.6 * (128 * share_fast + 25) * MASS)
    assert recruited.activation + recruited.maintenance < plain.activation + plain.maintenance


def test_minimum_heat_rate_tops_up_maintenance():
    idle = instant(excitation=0.0, activation=0.0, active_fibre_force=0.0)
    for rates in (umberger2010(idle), bhargava2004(idle)):
        assert rates.activation == 0.0
        assert rates.maintenance == pytest.approx(1.0 * MASS)
        assert rates.total == pytest.approx(1.0 * MASS)


def test_negative_total_power_is_forbidden():
    # Stretching a fully active muscle fast: the work done on it outweighs its heat.
    braking = instant(fibre_velocity=0.4, active_fibre_force=2000.0, total_fibre_force=2000.0)
    for model in (umberger2010, bhargava2004):
        free = model(braking, HeatOptions(forbid_negative_total_power=False,
                                          enforce_minimum_heat_rate=False))
        assert free.total < 0.0
        clamped = model(braking)
        assert clamped.total == pytest.approx(0.0, abs=1e-9)
        assert clamped.work == free.work
        assert clamped.shortening > free.shortening


def test_bhargava_isometric_activation_and_maintenance():
    rates = bhargava2004(instant(norm_fibre_length=1.0), HeatOptions())
    # u = 1: u_ST = u_FT = 0.5; Ȧ = m·(40·0.5 + 133·0.5), Ṁ = m·1·(74·0.5 + 111·0.5).
    assert rates.activation == pytest.approx(86.5 * MASS)
    assert rates.maintenance == pytest.approx(92.5 * MASS)
    assert rates.shortening == 0.0 and rates.work == 0.0


@pytest.mark.parametrize('norm_length, factor', [
    (0.2, 0.5), (0.5, 0.5), (0.75, 0.75), (1.0, 1.0), (1.25, 0.5), (1.5, 0.0), (2.5, 0.0)])
def test_bhargava_maintenance_length_dependence(norm_length, factor):
    rates = bhargava2004(instant(norm_fibre_length=norm_length), PLAIN)
    assert rates.maintenance == pytest.approx(92.5 * MASS * factor, abs=1e-12)


def test_bhargava_shortening_heat_and_work():
    rates = bhargava2004(instant(fibre_velocity=-0.05, active_fibre_force=80.0,
                                 total_fibre_force=100.0), PLAIN)
    assert rates.shortening == pytest.approx(0.25 * 100.0 * 0.05)
    assert rates.work == pytest.approx(80.0 * 0.05)
    lengthening = bhargava2004(instant(fibre_velocity=0.05, active_fibre_force=80.0), PLAIN)
    assert lengthening.shortening == 0.0
    assert lengthening.work == pytest.approx(-80.0 * 0.05)
