# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""Hill-type muscle curves at known points, rigid-tendon fibre kinematics, the path tables."""

import math

from exosuit_sim.muscles import (
    active_force_length,
    ElbowPathTable,
    fibre_state,
    force_velocity,
    load_arm26,
    passive_force_length,
)
import pytest

ARM26 = load_arm26()
WIDTH, SHAPE, STRAIN, AF, FLEN = 0.5, 4.0, 0.6, 0.3, 1.8  # arm26's Thelen2003Muscle values


def test_packaged_parameters_are_arm26s():
    names = [m.name for m in ARM26.muscles]
    assert names == ['TRIlong', 'TRIlat', 'TRImed', 'BIClong', 'BICshort', 'BRA']
    bra = ARM26.muscles[5]
    assert (bra.max_isometric_force, bra.optimal_fiber_length, bra.tendon_slack_length) == (
        987.26, 0.0858, 0.0535)
    assert all((m.active_force_width, m.passive_force_shape, m.passive_strain_at_max_force,
                m.force_velocity_shape, m.max_lengthening_force)
               == (WIDTH, SHAPE, STRAIN, AF, FLEN)
               for m in ARM26.muscles)
    assert ARM26.model_mass == pytest.approx(1.864572 + 1.534315, abs=1e-9)
    assert ARM26.source['fixed_coordinates_rad'] == {'r_shoulder_elev': 0.0}


def test_active_force_length_is_a_gaussian_of_width_gamma():
    assert active_force_length(1.0, WIDTH) == 1.0
    for side in (-1.0, 1.0):
        assert active_force_length(1.0 + side * math.sqrt(WIDTH), WIDTH) == pytest.approx(
            math.exp(-1.0), rel=1e-14)
    assert active_force_length(0.5, WIDTH) == pytest.approx(math.exp(-0.5), rel=1e-14)


def test_passive_force_length_known_points():
    assert passive_force_length(0.7, SHAPE, STRAIN) == 0.0
    assert passive_force_length(1.0, SHAPE, STRAIN) == 0.0
    assert passive_force_length(1.0 + STRAIN, SHAPE, STRAIN) == pytest.approx(1.0, rel=1e-14)
    # Halfway in strain: (e^{k/2} − 1)/(e^k − 1) = 1/(e^{k/2} + 1).
    assert passive_force_length(1.0 + STRAIN / 2, SHAPE, STRAIN) == pytest.approx(
        1.0 / (math.exp(SHAPE / 2) + 1.0), rel=1e-13)
    assert math.isfinite(passive_force_length(1e6, SHAPE, STRAIN))


def test_force_velocity_known_points():
    assert force_velocity(0.0, AF, FLEN) == 1.0
    assert force_velocity(-1.0, AF, FLEN) == 0.0
    assert force_velocity(-3.0, AF, FLEN) == 0.0
    # Hill's hyperbola with a/F0 = A_f: half the maximum speed, (1 − ½)/(1 + ½/A_f).
    assert force_velocity(-0.5, AF, FLEN) == pytest.approx(0.5 / (1.0 + 0.5 / AF), rel=1e-14)
    assert force_velocity(1e9, AF, FLEN) == pytest.approx(FLEN, rel=1e-6)
    assert force_velocity(0.05, AF, FLEN) < FLEN


@pytest.mark.parametrize('norm_velocity', [-0.9, -0.5, -0.1, -0.01, 0.01, 0.1, 0.5, 2.0])
def test_force_velocity_inverts_thelens_velocity_equation(norm_velocity):
    # Thelen (2003): ṽ = (0.25 + 0.75a)·(F − a·f_L)/b; at a = f_L = 1, b = 1 + F/A_f when
    # shortening and b = (2 + 2/A_f)·(F_len − F)/(F_len − 1) when lengthening.
    force = force_velocity(norm_velocity, AF, FLEN)
    if force <= 1.0:
        b = 1.0 + force / AF
    else:
        b = (2.0 + 2.0 / AF) * (FLEN - force) / (FLEN - 1.0)
    assert (force - 1.0) / b == pytest.approx(norm_velocity, rel=1e-12)


def test_force_velocity_slopes_at_isometric():
    h = 1e-7
    left = (force_velocity(0.0, AF, FLEN) - force_velocity(-h, AF, FLEN)) / h
    right = (force_velocity(h, AF, FLEN) - force_velocity(0.0, AF, FLEN)) / h
    assert left == pytest.approx(1.0 + 1.0 / AF, rel=1e-5)
    assert right == pytest.approx(2.0 + 2.0 / AF, rel=1e-5)


def test_fibre_state_with_fixed_width_pennation():
    tri = ARM26.muscles[0]
    height = tri.optimal_fiber_length * math.sin(tri.pennation_angle_at_optimal)
    # At l_MT = l_s + l_o·cos α_o the fibre is at its optimal length and pennation.
    mt_length = tri.tendon_slack_length + tri.optimal_fiber_length * math.cos(
        tri.pennation_angle_at_optimal)
    fibre = fibre_state(tri, mt_length, 0.2)
    assert fibre.length == pytest.approx(tri.optimal_fiber_length, rel=1e-14)
    assert fibre.cos_pennation == pytest.approx(math.cos(tri.pennation_angle_at_optimal),
                                                rel=1e-14)
    assert fibre.velocity == pytest.approx(0.2 * fibre.cos_pennation, rel=1e-14)
    # Rigid tendon: d/dt √((l_MT − l_s)² + h²) = v_MT·cos α.
    dt = 1e-7
    later = fibre_state(tri, mt_length + 0.2 * dt, 0.2)
    assert (later.length - fibre.length) / dt == pytest.approx(fibre.velocity, rel=1e-6)
    assert math.hypot(fibre.length * fibre.cos_pennation, height) == pytest.approx(fibre.length)


def test_fibre_state_clamps_a_path_too_short_for_the_fibre():
    bra = ARM26.muscles[5]
    fibre = fibre_state(bra, bra.tendon_slack_length - 0.05, -1.0)
    assert fibre.length == pytest.approx(0.01 * bra.optimal_fiber_length)
    assert fibre.velocity == 0.0
    tri = ARM26.muscles[0]
    clamped = fibre_state(tri, 0.0, -1.0)
    assert math.acos(clamped.cos_pennation) == pytest.approx(tri.maximum_pennation_angle)


def test_path_table_reproduces_its_grid_points():
    paths = ARM26.paths
    for k in (0, 1, 45, 90, 129, 130):
        lengths, arms = paths.evaluate(paths.angle_min + k * paths.angle_step)
        assert lengths == pytest.approx([row[k] for row in paths.lengths], abs=1e-15)
        assert arms == pytest.approx([row[k] for row in paths.moment_arms], abs=1e-15)


@pytest.mark.parametrize('angle_deg', [0.3, 17.5, 44.6, 71.2, 100.9, 129.7])
def test_moment_arm_interpolates_linearly_and_nearly_matches_the_length_slope(angle_deg):
    paths = ARM26.paths
    angle, h = math.radians(angle_deg), 1e-6
    k = int((angle - paths.angle_min) / paths.angle_step)
    s = (angle - paths.angle_min) / paths.angle_step - k
    _, arms = paths.evaluate(angle)
    assert arms == pytest.approx([r[k] + s * (r[k + 1] - r[k]) for r in paths.moment_arms],
                                 abs=1e-15)
    lengths_up, _ = paths.evaluate(angle + h)
    lengths_down, _ = paths.evaluate(angle - h)
    slope = [(down - up) / (2 * h) for up, down in zip(lengths_up, lengths_down)]
    # OpenSim's wrapped paths: length and moment arm disagree by up to 1.5e-4 m (BRA).
    assert arms == pytest.approx(slope, abs=3e-4)
    assert arms[3:5] == pytest.approx(slope[3:5], abs=1e-5)  # the biceps do not wrap here


def test_path_table_extends_linearly_past_its_ends():
    paths = ARM26.paths
    for k, beyond in ((0, -0.2), (len(paths.lengths[0]) - 1, 0.2)):
        edge = paths.angle_min + k * paths.angle_step
        lengths, arms = paths.evaluate(edge + beyond)
        assert arms == tuple(row[k] for row in paths.moment_arms)
        assert lengths == pytest.approx(
            [row[k] - arm[k] * beyond for row, arm in zip(paths.lengths, paths.moment_arms)])


def test_path_table_rejects_ragged_rows():
    with pytest.raises(ValueError):
        ElbowPathTable(0.0, 0.1, ((1.0, 2.0),), ((0.1,),))
