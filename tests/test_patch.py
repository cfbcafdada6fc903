"""Patch test: a linear displacement field gives the exact deformation gradient
at every particle, free surfaces and corners included (the corrected gradient
of docs/architecture.md §3.2)."""

import numpy as np
import pytest

from sphdmg.deck.load import parse_deck
from sphdmg.solver import Simulation

TOL = 1e-10


def _block(dim: int, geometry: dict | None = None, material: dict | None = None, axes=None):
    body = {"material": "m", "spacing": 0.1,
            "geometry": geometry or {"type": "box", "min": [0.0] * dim, "max": [1.0, 0.7, 0.5][:dim]}}
    if axes:
        body["axes"] = axes
    return parse_deck({
        "title": "patch", "dimension": dim, "time": {"end": 1e-6},
        "materials": {"m": material or {"model": "linear_elastic", "density": 1000, "youngs_modulus": 1e9, "poisson_ratio": 0.3}},
        "bodies": {"b": body}, "output": {"file": "unused.h5"},
    })


def _affine(dim, seed=1):
    rng = np.random.default_rng(seed)
    A = np.eye(3)
    A[:dim, :dim] += 0.2 * rng.standard_normal((dim, dim))
    b = np.zeros(3)
    b[:dim] = rng.standard_normal(dim)
    return A, b


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_linear_field_gives_exact_F(dim):
    sim = Simulation(_block(dim))
    A, b = _affine(dim)
    sim.state.x[:] = sim.scene.X @ A.T + b
    sim.compute_forces()
    err = np.abs(sim.state.F[: sim.scene.n] - A).max()
    assert err <= TOL, f"max |F - A| = {err:.3e}"


def test_linear_field_on_a_sphere_and_a_laminate():
    """Curved free surfaces and ply-wise material axes do not spoil it either."""
    sphere = _block(3, geometry={"type": "sphere", "center": [0, 0, 0], "radius": 0.35})
    ply = {"model": "orthotropic_elastic", "density": 1580, "e1": 171e9, "e2": 9e9, "e3": 9e9,
           "g12": 5e9, "g13": 5e9, "g23": 3e9, "nu12": 0.32, "nu13": 0.32, "nu23": 0.52}
    laminate = _block(3, geometry={"type": "laminate", "min": [0, 0, 0], "max": [0.6, 0.6, 0.4],
                                   "stacking": [-45, 0, 45, 90], "ply_thickness": 0.1}, material=ply)
    for deck in (sphere, laminate):
        sim = Simulation(deck)
        A, b = _affine(3, seed=7)
        sim.state.x[:] = sim.scene.X @ A.T + b
        sim.compute_forces()
        assert np.abs(sim.state.F[: sim.scene.n] - A).max() <= TOL


@pytest.mark.parametrize("dim", [2, 3])  # 1D has no rotation
def test_rigid_motion_is_stress_free(dim):
    """A rotation (SVK is frame-indifferent) leaves no stress and no force."""
    sim = Simulation(_block(dim))
    t = 0.4
    R = np.eye(3)
    R[:2, :2] = [[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]
    sim.state.x[:] = sim.scene.X @ R.T
    sim.compute_forces()
    assert np.abs(sim.state.sigma).max() < 1e-9 * 1e9
    assert np.abs(sim.state.force).max() < 1e-9 * 1e9 * 0.1 ** (dim - 1)
