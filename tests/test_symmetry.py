"""Symmetry planes: a quarter model reproduces the full model, and a column with
four symmetry planes reproduces the 1D uniaxial-strain history."""

import copy

import numpy as np
import pytest

from conftest import deck_from, example
from sphdmg.analysis.elastic_impact import relative_l1
from sphdmg.solver import run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

QUARTER = example("elastic_bar_impact_3d.json")


def _full_model(quarter: dict) -> dict:
    full = copy.deepcopy(quarter)
    full["boundaries"] = []
    for body in full["bodies"].values():
        g = body["geometry"]
        g["min"] = [-g["max"][0], -g["max"][1], g["min"][2]]
    return full


def _history_difference(a, b, quantity, gauge):
    t = a.gauges[gauge]["time"]
    other = np.interp(t, b.gauges[gauge]["time"], b.gauges[gauge][quantity])
    scale = np.abs(a.gauges[gauge][quantity]).max()
    return relative_l1(t, a.gauges[gauge][quantity], other, scale, (t[0], t[-1]))


def test_quarter_model_reproduces_full_model():
    coarse = {"bodies.flyer.spacing": "0.5 mm", "bodies.target.spacing": "0.5 mm", "time.end": "2 us",
              "gauges.axis.at": [0.00025, 0.00025, 0.005], "gauges.edge.at": [0.00175, 0.00075, 0.003]}
    quarter = run(deck_from(QUARTER, **coarse), write=False, progress=False)
    full = run(deck_from(_full_model(QUARTER), **coarse), write=False, progress=False)
    assert full.simulation.scene.n == 4 * quarter.simulation.scene.n
    for gauge, quantities in (("axis", ["stress_zz", "velocity_z"]), ("edge", ["stress_zz", "stress_xx", "velocity_x"])):
        for q in quantities:
            diff = _history_difference(quarter, full, q, gauge)
            assert diff < 0.01, f"{gauge}/{q}: L1 difference {100 * diff:.3f} % of its peak"


def test_column_with_four_symmetry_planes_is_uniaxial_strain():
    """Both models carry the same artificial viscosity: without it each rings behind
    the front with its own lattice dispersion (1D and 3D kernels differ), and the
    comparison would measure that instead of the boundary condition (8.5 % then)."""
    one_d = example("elastic_bar_impact_1d.json")
    one_d["viscosity"] = {"linear": 1.0, "quadratic": 2.0}
    s = 1e-4
    w = 4 * s
    column = copy.deepcopy(one_d)
    column["dimension"] = 3
    for body in column["bodies"].values():
        body["spacing"] = s
        g = body["geometry"]
        g["min"], g["max"] = [0, 0, g["min"][0]], [w, w, g["max"][0]]
        if "velocity" in body:
            body["velocity"] = [0, 0, body["velocity"][0]]
    column["boundaries"] = [{"type": "symmetry", "point": p, "normal": n}
                            for p, n in (([0, 0, 0], [1, 0, 0]), ([w, 0, 0], [-1, 0, 0]),
                                         ([0, 0, 0], [0, 1, 0]), ([0, w, 0], [0, -1, 0]))]
    column["gauges"] = {"mid": {"body": "target", "at": [w / 2, w / 2, 0.005], "record": ["stress_zz"]}}
    end = {"time.end": "2.8 us"}
    r3 = run(deck_from(column, **end), write=False, progress=False)
    r1 = run(deck_from(one_d, **end, **{"bodies.flyer.spacing": s, "bodies.target.spacing": s}), write=False, progress=False)
    t = r1.gauges["mid"]["time"]
    s3 = np.interp(t, r3.gauges["mid"]["time"], r3.gauges["mid"]["stress_zz"])
    s1 = r1.gauges["mid"]["stress_xx"]
    c = 5856.4
    plateau = 0.5 * 7850 * c * 100.0
    diff = relative_l1(t, s3, s1, plateau, (0.0, (0.005 + 2 * 0.005) / c))
    assert diff < 0.02, f"L1 difference {100 * diff:.2f} % of the plateau"
    lateral = np.abs(r3.simulation.state.v[: r3.simulation.scene.n, :2]).max()
    assert lateral < 1e-6 * 100.0, f"lateral velocity {lateral:.2e} m/s: the column is not in uniaxial strain"


def test_a_pair_across_a_symmetry_plane_shares_its_damage_with_its_mirror_image():
    """A bond from i to the image of j and the bond from j to the image of i through the
    same planes are one pair seen from either side: each is the other's damage partner,
    and their reference bond vectors are mirror images (R (X_j' - X_i) = X_i' - X_j)."""
    from sphdmg.setup.scene import build_scene
    from test_impact_stability import ball_on_cross_ply

    s = build_scene(ball_on_cross_ply(4))
    rows = np.repeat(np.arange(s.n), np.diff(s.offsets))
    to_ghost = np.flatnonzero(s.neighbours >= s.n)
    partner = s.damage_partner[to_ghost]
    assert len(to_ghost) > 0 and np.all(partner >= 0)
    assert np.array_equal(s.damage_partner[partner], to_ghost)
    ghost = s.neighbours[to_ghost].astype(np.int64) - s.n
    assert np.array_equal(rows[partner], s.ghost_source[ghost])
    own = s.X[s.neighbours[to_ghost]] - s.X[rows[to_ghost]]
    mirrored = s.X[s.neighbours[partner]] - s.X[rows[partner]]
    assert np.allclose(np.einsum("kab,kb->ka", s.ghost_R[ghost], own), -mirrored, atol=1e-12)
    real = np.flatnonzero(s.neighbours < s.n)
    assert np.array_equal(s.damage_partner[real], s.reverse[real])
