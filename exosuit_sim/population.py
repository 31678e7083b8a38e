# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
A population of simulated wearers: each one's forearm and hand as an ``ArmParams`` (no ROS).

Segment parameters are de Leva's (1996) adjustments of Zatsiorsky–Seluyanov's (``SEGMENTS``):
mass as a fraction of body mass, length as a fraction of stature (de Leva's segment length
over the reference subject's stature), centre of mass and radius of gyration as fractions of
the segment's length. The plant's ``forearm`` is de Leva's forearm and hand as one rigid
body, the elbow to the hand's centre of mass straight (the paper's Fig. 1):

    m_e = m_fa + m_h
    l_c = (m_fa·c_fa·L_fa + m_h·(L_fa + c_h·L_h)) / m_e
    I_e = m_fa·(r_fa·L_fa)² + m_fa·(c_fa·L_fa)² + m_h·(r_h·L_h)² + m_h·(L_fa + c_h·L_h)²

about the elbow, with the radius of gyration about the transverse (medio-lateral) axis, the
elbow's flexion axis; l_e is L_fa (elbow to wrist joint centre) and l_w is c_h·L_h (wrist joint
centre to the hand's centre of mass, where the payload is held).

Wearers are drawn (``sample_wearers``) from ``ADULTS``: sex 1 : 1, stature normal by sex and
body mass from a log-normal body-mass index, both truncated (docs/studies.md gives the
sources). ``average_arm`` is the population's average arm, what GC is told.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import functools
import math

from exosuit_sim.arm import ArmParams
import numpy as np


@dataclass(frozen=True)
class Segment:
    """One segment of de Leva's table, for one sex (fractions, as in the table)."""

    mass: float
    """Segment mass / body mass."""
    length: float
    """Segment length / stature."""
    com: float
    """Centre of mass from the proximal end / segment length."""
    gyration: float
    """Radius of gyration about the transverse axis through the centre of mass / length."""


# de Leva (1996), Table 4: forearm (elbow joint centre to wrist joint centre) and hand (wrist
# joint centre to the third metacarpale), the reference subjects' stature 1741 mm (men) and
# 1735 mm (women); segment lengths 268.9/262.6 mm (forearm) and 86.2/78.0 mm (hand).
SEGMENTS: dict[str, dict[str, Segment]] = {
    'male': {
        'forearm': Segment(mass=0.0162, length=268.9 / 1741.0, com=0.4574, gyration=0.265),
        'hand': Segment(mass=0.0061, length=86.2 / 1741.0, com=0.7900, gyration=0.513),
    },
    'female': {
        'forearm': Segment(mass=0.0138, length=262.6 / 1735.0, com=0.4559, gyration=0.257),
        'hand': Segment(mass=0.0056, length=78.0 / 1735.0, com=0.7474, gyration=0.454),
    },
}
SEXES = ('female', 'male')


@dataclass(frozen=True)
class Anthropometry:
    """One sex's stature (normal) and body-mass index (log-normal) in the population."""

    stature_mean_m: float
    stature_sd_m: float
    bmi_median: float
    """Median body-mass index, kg/m²."""
    bmi_log_sd: float
    """Standard deviation of ln(BMI)."""


ADULTS: dict[str, Anthropometry] = {
    'male': Anthropometry(stature_mean_m=1.754, stature_sd_m=0.075,
                          bmi_median=27.5, bmi_log_sd=0.18),
    'female': Anthropometry(stature_mean_m=1.617, stature_sd_m=0.070,
                            bmi_median=27.0, bmi_log_sd=0.22),
}
"""The adult population wearers are drawn from (docs/studies.md: where the numbers come from)."""
STATURE_SDS = 2.5
"""Statures are truncated to the mean ± this many standard deviations."""
BMI_RANGE = (17.0, 40.0)
"""Body-mass indices are truncated to this range (kg/m²)."""
AVERAGE_SAMPLE = 20000
"""Wearers in the fixed reference sample whose mean arm is ``average_arm``."""
AVERAGE_SEED = 0


@dataclass(frozen=True)
class Wearer:
    """One simulated wearer: who they are and the arm the plant simulates."""

    index: int
    sex: str
    stature_m: float
    body_mass_kg: float
    arm: ArmParams


def wearer_arm(sex: str, body_mass_kg: float, stature_m: float,
               base: ArmParams = ArmParams()) -> ArmParams:
    """
    Return a person's forearm and hand as ``ArmParams`` (de Leva 1996; the module's formulas).

    Damping, payload and ``payload_inertia`` are ``base``'s.
    """
    if sex not in SEGMENTS:
        raise ValueError(f'sex must be one of {", ".join(SEXES)}, got {sex!r}')
    if not body_mass_kg > 0.0 or not stature_m > 0.0:
        raise ValueError(f'body mass and stature must be > 0, got {body_mass_kg} kg, '
                         f'{stature_m} m')
    fa, hand = SEGMENTS[sex]['forearm'], SEGMENTS[sex]['hand']
    m_fa, m_h = fa.mass * body_mass_kg, hand.mass * body_mass_kg
    len_fa, len_h = fa.length * stature_m, hand.length * stature_m
    c_fa, c_h = fa.com * len_fa, hand.com * len_h  # from the elbow, from the wrist
    mass = m_fa + m_h
    moment = m_fa * c_fa + m_h * (len_fa + c_h)
    inertia = (m_fa * ((fa.gyration * len_fa) ** 2 + c_fa ** 2)
               + m_h * ((hand.gyration * len_h) ** 2 + (len_fa + c_h) ** 2))
    return replace(base, forearm_mass=mass, forearm_length=len_fa, com_distance=moment / mass,
                   wrist_distance=c_h, inertia=inertia)


def _draw(rng: np.random.Generator, n: int) -> tuple[list[str], list[float], list[float]]:
    """Draw ``n`` people: sexes, statures (m) and body masses (kg), in that order per person."""
    sexes, statures, masses = [], [], []
    for _ in range(n):
        sex = SEXES[int(rng.integers(0, 2))]
        people = ADULTS[sex]
        while True:  # truncated normal by rejection: the draws per person vary, not the order
            z = float(rng.standard_normal())
            if abs(z) <= STATURE_SDS:
                break
        low, high = (math.log(b) for b in BMI_RANGE)
        while True:
            log_bmi = math.log(people.bmi_median) + people.bmi_log_sd * float(
                rng.standard_normal())
            if low <= log_bmi <= high:
                break
        stature = people.stature_mean_m + people.stature_sd_m * z
        sexes.append(sex)
        statures.append(stature)
        masses.append(math.exp(log_bmi) * stature * stature)
    return sexes, statures, masses


def sample_wearers(n: int, seed: int, base: ArmParams = ArmParams()) -> list[Wearer]:
    """
    Return ``n`` wearers drawn from ``ADULTS`` with ``seed`` (numpy PCG64).

    The first k wearers of a larger draw are the k wearers of a smaller one with the same seed.
    """
    if n < 0:
        raise ValueError(f'the number of wearers must be >= 0, got {n}')
    rng = np.random.Generator(np.random.PCG64(seed))
    sexes, statures, masses = _draw(rng, n)
    return [Wearer(k, sex, stature, mass, wearer_arm(sex, mass, stature, base))
            for k, (sex, stature, mass) in enumerate(zip(sexes, statures, masses))]


@functools.lru_cache(maxsize=4)
def average_arm(base: ArmParams = ArmParams()) -> ArmParams:
    """
    Return the population's average arm: what GC is told about every wearer.

    The means of m_e, l_e, l_w and I_e over a fixed sample (``AVERAGE_SAMPLE`` wearers, seed
    ``AVERAGE_SEED``), and l_c such that m_e·l_c is the mean of m_e·l_c: GC's gravity moment
    is then the population's mean one.
    """
    wearers = sample_wearers(AVERAGE_SAMPLE, AVERAGE_SEED, base)
    n = float(len(wearers))
    mass = math.fsum(w.arm.forearm_mass for w in wearers) / n
    moment = math.fsum(w.arm.forearm_mass * w.arm.com_distance for w in wearers) / n
    return replace(
        base, forearm_mass=mass, com_distance=moment / mass,
        forearm_length=math.fsum(w.arm.forearm_length for w in wearers) / n,
        wrist_distance=math.fsum(w.arm.wrist_distance for w in wearers) / n,
        inertia=math.fsum(w.arm.inertia for w in wearers) / n)


def distance_from_average(arm: ArmParams, average: ArmParams) -> float:
    """Return (σ − σ̄)/σ̄ without payload: how far a wearer's gravity moment is from average."""
    mine, theirs = arm.with_payload(0.0).sigma, average.with_payload(0.0).sigma
    return (mine - theirs) / theirs
