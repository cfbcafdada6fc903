"""Tensile instability: a steel cube on an irregular reference lattice (every position
moved by up to 1 % of the spacing, seeded) pulled to 30 % engineering strain between
its end layers, with hourglass control (coefficient 10) and without (0).

Figures, at the end of the pull:

- the nearest-neighbour ratio: the smallest distance between any two particles, in
  spacings. SPH's tensile instability shows as particles that clump in tension, i.e. a
  ratio that falls towards 0. Uniaxial stretch contracts the cross-section (by the
  affine lateral stretch, also measured), so a healthy ratio is that stretch less the
  noise;
- the bond ratio: the smallest current / reference length over the reference bonds;
- the non-affine departure: the largest distance of a particle from the best affine
  map of the whole cloud, in spacings. Zero-energy (hourglass) modes show here.

No figure may be NaN and the run must complete (the run loop checks every step).
Tolerances, with hourglass control: nearest-neighbour ratio >= 0.75 (the lateral stretch
of St Venant-Kirchhoff in uniaxial stress, sqrt(1 - 2 nu E_11) = 0.89 at 30 %, less 2 %
noise, with margin for the waves of the pull), non-affine departure <= 0.25 spacings. Without hourglass control the zero-energy modes are free,
so only "no NaN, no particles on top of each other" (ratio > 0) is asserted, and the
hourglass control must shrink the non-affine departure at least twofold.

The default lane pulls 8^3 particles, the slow lane 16^3.
"""

from __future__ import annotations

import numpy as np
import pytest

from sphdmg.solver import run

from .scenes import affine_fit, bond_ratio, nearest_neighbour_ratio, noisy_lattice, tensile_block

pytestmark = pytest.mark.validation  # whole runs (the lanes: tests/conftest.py)

NOISE, SEED, STRAIN = 0.01, 1, 0.3
SPACING = 1e-3
HEALTHY_RATIO = 0.75
HEALTHY_DEPARTURE = 0.25


def _pull(cells: int, hourglass: float) -> dict:
    deck = tensile_block(cells, hourglass, strain=STRAIN, spacing=SPACING)
    with noisy_lattice(NOISE, SEED):
        result = run(deck, write=False, progress=False)
    sim = result.simulation
    n = sim.scene.n
    X, x = sim.scene.X[:n], sim.state.x[:n]
    A, departure = affine_fit(X, x)
    low, high = bond_ratio(sim.scene, sim.state.x)
    grips = np.isin(np.arange(n), sim.scene.constraint_index)
    figures = {
        "status": result.summary["status"], "steps": result.summary["steps"],
        "finite": bool(np.isfinite(sim.state.x[:n]).all() and np.isfinite(sim.state.sigma[:n]).all()),
        "strain": float(np.ptp(x[grips, 0]) / np.ptp(X[grips, 0]) - 1.0),
        "nearest": nearest_neighbour_ratio(x, SPACING), "bond_min": low, "bond_max": high,
        "departure": float(departure.max() / SPACING), "lateral": float(np.sqrt(A[1, 1] * A[2, 2])),
    }
    print(f"{cells}^3, hourglass {hourglass:g}: " + ", ".join(
        f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in figures.items()))
    return figures


def _check_pull(f: dict):
    assert f["status"] == "completed" and f["finite"], f
    # the grips must really have pulled the block to the strain (else the figures mean nothing)
    assert f["strain"] == pytest.approx(STRAIN, abs=0.01), f"the end layers stretched {f['strain']:.4f}"


@pytest.fixture(scope="module")
def pulled():
    return {hourglass: _pull(8, hourglass) for hourglass in (10.0, 0.0)}


def test_with_hourglass_control_particles_keep_their_distance(pulled):
    """8^3, hourglass 10: nearest-neighbour ratio >= 0.75 and non-affine departure
    <= 0.25 spacings at 30 % strain; no NaN."""
    f = pulled[10.0]
    _check_pull(f)
    assert f["nearest"] >= HEALTHY_RATIO, f"nearest-neighbour ratio {f['nearest']:.4f}"
    assert f["bond_min"] >= HEALTHY_RATIO, f"bond ratio {f['bond_min']:.4f}"
    assert f["departure"] <= HEALTHY_DEPARTURE, f"non-affine departure {f['departure']:.4f} spacings"


def test_without_hourglass_control_no_nan_and_no_collapse(pulled):
    """8^3, hourglass 0: no NaN, nearest-neighbour ratio > 0 (no two particles on one
    point), and hourglass control shrinks the non-affine departure at least twofold."""
    f = pulled[0.0]
    _check_pull(f)
    assert f["nearest"] > 0.0, f"nearest-neighbour ratio {f['nearest']:.4f}"
    assert pulled[10.0]["departure"] * 2.0 <= f["departure"], (pulled[10.0]["departure"], f["departure"])


@pytest.mark.slow
def test_tensile_instability_16_cubed():
    """16^3: with hourglass 10, nearest-neighbour ratio >= 0.75 and non-affine departure
    <= 0.25 spacings; without, no NaN and ratio > 0; no NaN in either."""
    with_control, without = _pull(16, 10.0), _pull(16, 0.0)
    for f in (with_control, without):
        _check_pull(f)
    assert with_control["nearest"] >= HEALTHY_RATIO, with_control
    assert with_control["departure"] <= HEALTHY_DEPARTURE, with_control
    assert without["nearest"] > 0.0, without
    assert with_control["departure"] * 2.0 <= without["departure"], (with_control, without)
