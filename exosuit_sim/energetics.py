# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Muscle heat and work rates: Umberger et al. 2003/Umberger 2010, and Bhargava et al. 2004.

Both give a muscle's metabolic power as heat rates plus the contractile element's mechanical
work rate, Ė = Ȧ + Ṁ + Ṡ + Ẇ (the paper's Eq. mct, with the basal rate Ḃ added once for the
body). The versions here are those of OpenSim 4.6's ``Umberger2010MuscleMetabolicsProbe`` and
``Bhargava2004MuscleMetabolicsProbe`` with their default settings, which the paper's
co-simulation used; each switch below is one of those probes' properties, with its default.

Sign convention: fibre velocity v_M > 0 lengthening, v_M < 0 shortening.

Muscle mass (both probes): m = F_max/σ·ρ·l_o, specific tension σ = 0.25 MPa and density
ρ = 1059.7 kg/m³, i.e. the volume of a fibre bundle of physiological cross-section F_max/σ and
length l_o.

Basal rate (both probes, Umberger et al. 2003, p. 105): Ḃ = 1.2 W/kg · body mass.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple

SPECIFIC_TENSION = 0.25e6
"""σ (Pa), specific tension of mammalian muscle (OpenSim's probes' default)."""
DENSITY = 1059.7
"""ρ (kg/m³), density of mammalian muscle (OpenSim's probes' default)."""
BASAL_COEFFICIENT = 1.2
"""W/kg, basal rate for standing (Umberger et al. 2003, p. 105)."""
MINIMUM_HEAT_RATE = 1.0
"""W/kg: a muscle's heat rate never falls below this (Umberger et al. 2003, p. 104)."""

# Bhargava et al. 2004 (W/kg): activation and maintenance heat rates of slow- and fast-twitch
# fibres at full excitation (OpenSim's defaults).
BHARGAVA_ACTIVATION = (40.0, 133.0)
BHARGAVA_MAINTENANCE = (74.0, 111.0)
# Bhargava et al. 2004: maintenance heat against normalised fibre length (OpenSim's default).
BHARGAVA_LENGTH_DEPENDENCE = ((0.0, 0.5), (0.5, 0.5), (1.0, 1.0), (1.5, 0.0), (2.0, 0.0))


class HeatRates(NamedTuple):
    """One muscle's metabolic power, term by term (W)."""

    activation: float
    maintenance: float
    shortening: float
    work: float

    @property
    def total(self) -> float:
        return self.activation + self.maintenance + self.shortening + self.work


class MuscleInstant(NamedTuple):
    """What the energy models need from one muscle at one instant (SI units)."""

    excitation: float
    """u, neural excitation."""
    activation: float
    """a, muscle activation."""
    norm_fibre_length: float
    """l̃ = l_M/l_o."""
    fibre_velocity: float
    """v_M (m/s), positive when lengthening."""
    active_fibre_force: float
    """a·f_L·f_V·F_max (N), along the fibre."""
    total_fibre_force: float
    """Active plus passive fibre force (N), along the fibre."""
    active_force_length: float
    """f_L(l̃)."""
    mass: float
    """m (kg)."""
    slow_twitch_ratio: float
    """Fraction of slow-twitch fibres."""
    optimal_fibre_length: float
    """l_o (m)."""
    max_contraction_velocity: float
    """v_max (optimal fibre lengths per second)."""


@dataclass(frozen=True)
class HeatOptions:
    """The probes' switches (defaults as in OpenSim 4.6)."""

    aerobic_factor: float = 1.5
    """S (Umberger): 1.5 for aerobic activity, 1.0 for anaerobic."""
    use_bhargava_recruitment: bool = True
    """Umberger: the slow-twitch share of the active fibres grows as excitation falls
    (Bhargava's recruitment model) instead of being the muscle's fibre ratio."""
    include_negative_work: bool = True
    """Count the work done on a lengthening fibre (negative), and for Umberger raise the
    lengthening heat coefficient from 0.3 to 4 (Umberger 2010)."""
    forbid_negative_total_power: bool = True
    """Raise the shortening heat so that a muscle's total power is never negative."""
    enforce_minimum_heat_rate: bool = True
    """Hold a muscle's heat rate at 1 W/kg or more; the top-up is booked as maintenance."""


def muscle_mass(max_isometric_force: float, optimal_fibre_length: float,
                specific_tension: float = SPECIFIC_TENSION, density: float = DENSITY) -> float:
    """Muscle mass m = F_max/σ·ρ·l_o (kg), as OpenSim's metabolic probes compute it."""
    return max_isometric_force / specific_tension * density * optimal_fibre_length


def basal_rate(body_mass: float, coefficient: float = BASAL_COEFFICIENT,
               exponent: float = 1.0) -> float:
    """Ḃ = coefficient·body_mass^exponent (W)."""
    return coefficient * math.pow(body_mass, exponent)


def recruited_fibres(excitation: float, slow_twitch_ratio: float) -> tuple[float, float]:
    """
    Slow- and fast-twitch excitations (Bhargava et al. 2004).

    u_ST = f_ST·sin(π/2·u), u_FT = (1 − f_ST)·(1 − cos(π/2·u)): slow fibres are recruited
    first.
    """
    phase = 0.5 * math.pi * excitation
    return slow_twitch_ratio * math.sin(phase), (1.0 - slow_twitch_ratio) * (1.0 - math.cos(phase))


def _finish(activation: float, maintenance: float, shortening: float, work: float,
            mass: float, options: HeatOptions) -> HeatRates:
    """Apply the non-negative-total and minimum-heat rules (all terms in W)."""
    if options.forbid_negative_total_power:
        total = activation + maintenance + shortening + work
        if total < 0.0:
            shortening -= total
    if options.enforce_minimum_heat_rate:
        shortfall = MINIMUM_HEAT_RATE * mass - (activation + maintenance + shortening)
        if shortfall > 0.0:
            maintenance += shortfall
    return HeatRates(activation, maintenance, shortening, work)


def umberger2010(m: MuscleInstant, options: HeatOptions = HeatOptions()) -> HeatRates:
    """
    Return the heat and work rates (W) of Umberger et al. (2003), revised by Umberger (2010).

    Umberger et al. (2003, CMBBE 6:99-111), revised by Umberger (2010, J R Soc Interface
    7:1329-40).

    Per kilogram of muscle, with S the aerobic factor, f_ST the slow-twitch share, v_max in l_o/s
    and ṽ = v_M/l_o (Umberger normalises by l_o, not by v_max):

    * activation + maintenance: ḣ_AM = 128·(1 − f_ST) + 25, Ȧ + Ṁ = S·A^0.6·ḣ_AM for l̃ ≤ 1
      and S·A^0.6·(0.4 + 0.6·f_L)·ḣ_AM for l̃ > 1, with A = u if u > a else (u + a)/2;
    * shortening (ṽ ≤ 0): S·A²·(f_ST·min(−α_ST·ṽ, 100) − α_FT·ṽ·(1 − f_ST)),
      α_ST = 100/(v_max/2.5), α_FT = 153/v_max; lengthening: S·A·k·α_ST·ṽ with k = 4 (2010) or
      0.3 (2003); multiplied by f_L when l̃ > 1;
    * work: −F_active·v_M (only while shortening unless negative work is included).

    Umberger lumps activation and maintenance heat into ḣ_AM; OpenSim reports the sum. We split
    it in the ratio of Bhargava et al.'s (2004) activation to maintenance constants for the same
    fibre mix, (40·f_ST + 133·(1 − f_ST)) : (74·f_ST + 111·(1 − f_ST)), about 48 : 52 at
    f_ST = 0.5. The split is ours; the sum is Umberger's.
    """
    u, a = m.excitation, m.activation
    scale = u if u > a else 0.5 * (u + a)
    slow = m.slow_twitch_ratio
    if options.use_bhargava_recruitment:
        u_slow, u_fast = recruited_fibres(u, slow)
        slow = 1.0 if u == 0.0 else u_slow / (u_slow + u_fast)
    fast = 1.0 - slow
    h_am = 128.0 * fast + 25.0
    length_factor = 1.0 if m.norm_fibre_length <= 1.0 else 0.4 + 0.6 * m.active_force_length
    act_maint = options.aerobic_factor * scale ** 0.6 * h_am * length_factor
    v_max = m.max_contraction_velocity
    alpha_slow = 100.0 / (v_max / 2.5)
    alpha_fast = 153.0 / v_max
    v_norm = m.fibre_velocity / m.optimal_fibre_length
    if v_norm <= 0.0:
        unscaled = slow * min(-alpha_slow * v_norm, 100.0) - alpha_fast * v_norm * fast
        shortening = options.aerobic_factor * scale * scale * unscaled
    else:
        coefficient = 4.0 if options.include_negative_work else 0.3
        shortening = options.aerobic_factor * scale * coefficient * alpha_slow * v_norm
    if m.norm_fibre_length > 1.0:
        shortening *= m.active_force_length
    work = 0.0
    if options.include_negative_work or m.fibre_velocity <= 0.0:
        work = -max(m.active_fibre_force, 0.0) * m.fibre_velocity
    act_share = ((40.0 * slow + 133.0 * fast)
                 / (40.0 * slow + 133.0 * fast + 74.0 * slow + 111.0 * fast))
    mass = m.mass
    return _finish(act_maint * act_share * mass, act_maint * (1.0 - act_share) * mass,
                   shortening * mass, work, mass, options)


def _length_dependence(norm_length: float) -> float:
    """Bhargava's maintenance-heat length factor, piecewise linear, constant past its ends."""
    points = BHARGAVA_LENGTH_DEPENDENCE
    if norm_length <= points[0][0]:
        return points[0][1]
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        if norm_length <= x1:
            return y0 + (y1 - y0) * (norm_length - x0) / (x1 - x0)
    return points[-1][1]


def bhargava2004(m: MuscleInstant, options: HeatOptions = HeatOptions()) -> HeatRates:
    """
    Heat and work rates (W) of Bhargava, Pandy & Anderson (2004, J Biomech 37:81-88).

    With u_ST, u_FT from ``recruited_fibres`` and m the muscle mass:

    * activation: Ȧ = m·φ·(40·u_ST + 133·u_FT), φ = 1 (Anderson & Pandy 1999; OpenSim
      leaves out Bhargava's decay function too);
    * maintenance: Ṁ = m·L(l̃)·(74·u_ST + 111·u_FT), L piecewise linear through (0, 0.5),
      (0.5, 0.5), (1, 1), (1.5, 0), (2, 0);
    * shortening: Ṡ = −0.25·F_M·v_M while shortening (F_M the total fibre force), 0 while
      lengthening;
    * work: −F_active·v_M (only while shortening unless negative work is included).
    """
    u_slow, u_fast = recruited_fibres(m.excitation, m.slow_twitch_ratio)
    mass = m.mass
    activation = mass * (BHARGAVA_ACTIVATION[0] * u_slow + BHARGAVA_ACTIVATION[1] * u_fast)
    maintenance = (mass * _length_dependence(m.norm_fibre_length)
                   * (BHARGAVA_MAINTENANCE[0] * u_slow + BHARGAVA_MAINTENANCE[1] * u_fast))
    velocity = m.fibre_velocity
    shortening = -0.25 * m.total_fibre_force * velocity if velocity <= 0.0 else 0.0
    work = 0.0
    if options.include_negative_work or velocity <= 0.0:
        work = -m.active_fibre_force * velocity
    return _finish(activation, maintenance, shortening, work, mass, options)
