# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The paper's Table 2 forearm written out: expected values independent of ``exosuit_sim.arm``.

A test that expects ``ArmParams(payload_mass=M).sigma`` from the code under test computes the
same expression twice and passes whatever it says; these numbers are typed in from the table,
and σ = m_e·l_c + M·(l_e + l_w) is the paper's Eq. 1, so a changed default or formula fails.
"""

FOREARM_MASS_KG = 1.5343
"""m_e."""
COM_DISTANCE_M = 0.1815
"""l_c, elbow to the forearm's centre of gravity."""
FOREARM_LENGTH_M = 0.28
"""l_e, elbow to the end of the forearm."""
WRIST_DISTANCE_M = 0.04
"""l_w, end of the forearm to the wrist, where the payload sits."""
INERTIA_KG_M2 = 0.0201
"""I_e, about the elbow."""


def sigma(payload_kg: float) -> float:
    """σ (kg·m) of the Table 2 forearm holding ``payload_kg``: m_e·l_c + M·(l_e + l_w)."""
    return FOREARM_MASS_KG * COM_DISTANCE_M + payload_kg * (FOREARM_LENGTH_M + WRIST_DISTANCE_M)


def theta(payload_kg: float) -> tuple[float, float, float]:
    """Θ = [I_e, b_e, σ] the estimator looks for: no damping, no payload inertia (Table 2)."""
    return (INERTIA_KG_M2, 0.0, sigma(payload_kg))
