"""The measures of a projectile's work on a laminate (sphdmg.analysis.laminate_impact)
against shapes whose answer is known: a half-sine pulse, an ellipse of points at a
known angle, a face with a known damaged patch, broken bonds across chosen
interfaces."""

import numpy as np
import pytest

from sphdmg.analysis.laminate_impact import (angle_between_directions, contact_pulse, face_damage_area,
                                             interface_delamination, passed_through, principal_direction)


def test_a_half_sine_pulse_has_its_peak_and_its_duration():
    t = np.linspace(0.0, 100e-6, 10001)
    force = np.where((t > 20e-6) & (t < 70e-6), 8e3 * np.sin(np.pi * (t - 20e-6) / 50e-6), 0.0)
    force[50] = 30.0  # one particle touching early, below 2 % of the peak
    pulse = contact_pulse(t, force)
    assert pulse["peak"] == pytest.approx(8e3, rel=1e-6)
    # above 2 % of the peak: from asin(0.02) / pi of the half period in, to as far before its end
    lost = 2 * 50e-6 * np.arcsin(0.02) / np.pi
    assert pulse["duration"] == pytest.approx(50e-6 - lost, abs=2e-8)
    assert pulse["ended"]
    assert not contact_pulse(t[:5000], force[:5000])["ended"]


@pytest.mark.parametrize("angle", [0.0, 30.0, 90.0, -45.0])
def test_an_ellipse_of_points_lies_along_its_major_axis(angle):
    rng = np.random.default_rng(1)
    p = rng.normal(size=(4000, 2)) * [3.0, 1.0]
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    turned = p @ np.array([[c, s], [-s, c]]) + [5.0, -2.0]
    found, ratio = principal_direction(turned)
    assert angle_between_directions(found, angle) < 2.0
    assert ratio == pytest.approx(9.0, rel=0.1)


def test_directions_are_undirected():
    assert angle_between_directions(89.0, -89.0) == pytest.approx(2.0)
    assert angle_between_directions(0.0, 180.0) == pytest.approx(0.0)
    assert angle_between_directions(45.0, -45.0) == pytest.approx(90.0)


def test_the_damaged_area_of_a_face_counts_its_layer_only():
    s = 1e-3
    g = np.arange(10) * s
    X = np.stack(np.meshgrid(g, g, [0.0, s, 2 * s], indexing="ij"), axis=-1).reshape(-1, 3)
    damaged = (X[:, 0] < 3.5 * s) & (X[:, 1] < 1.5 * s)  # 4 x 2 particles in every layer
    damaged |= (X[:, 2] > 1.5 * s)  # and the whole top layer
    assert face_damage_area(X, damaged, s, 0.0) == pytest.approx(8 * s * s)
    assert face_damage_area(X, damaged, s, 2 * s) == pytest.approx(100 * s * s)


def test_delamination_counts_broken_bonds_between_neighbouring_plies():
    ply = np.array([0, 0, 1, 1, 2, 2, -1])
    broken = np.array([[0, 2], [1, 2], [3, 4], [0, 1], [0, 4], [5, 6]])  # 0-1, 0-1, 1-2, within 0, across two, none
    area = interface_delamination(ply, broken, 2.0)
    assert area.tolist() == [8.0, 4.0]  # particles 0 and 1 of ply 0; particle 3 of ply 1


def test_a_projectile_has_passed_when_it_is_below_the_back_face_or_no_back_face_is_left_under_it():
    s = 1e-3
    g = np.arange(-5, 6) * s
    panel_X = np.stack(np.meshgrid(g, g, [0.5 * s, 1.5 * s], indexing="ij"), axis=-1).reshape(-1, 3)
    ball_X = np.array([[0.0, 0.0, 3.0 * s], [0.0, 0.0, 4.0 * s]])
    X = np.vstack([panel_X, ball_X])
    panel = np.arange(len(X)) < len(panel_X)
    ball = ~panel
    fragment = np.where(panel, 0, 1)
    x = X.copy()
    assert not passed_through(X, x, panel, ball, fragment, s, 2 * s)
    x[ball, 2] -= 3.2 * s  # its lowest particle at -0.2 mm, the back face at 0.5 mm
    assert passed_through(X, x, panel, ball, fragment, s, 2 * s)
    x = X.copy()
    under = panel & (np.hypot(X[:, 0], X[:, 1]) < 2 * s) & (X[:, 2] < s)
    fragment[under] = 7  # the back face under it broke off
    assert passed_through(X, x, panel, ball, fragment, s, 2 * s)
