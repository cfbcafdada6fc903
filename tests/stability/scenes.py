"""Scenes and measures of the numerical stress tests (tests/stability).

Decks are built as plain dicts and validated here, so that the impact runner, which
runs in a subprocess of its own (impact_runner.py), builds exactly the scenes the
tests name.
"""

from __future__ import annotations

import contextlib

import numpy as np
import pytest

from sphdmg.deck.load import parse_deck
from sphdmg.setup import geometry

# docs/architecture.md §8.3: elastic steel, and Al 6061-T6 of the flyer plate
STEEL = {"model": "linear_elastic", "density": 7850, "youngs_modulus": "200 GPa", "poisson_ratio": 0.3}
AL6061 = {"model": "elastic_plastic_hydro", "density": 2703, "shear_modulus": "27.6 GPa", "yield_stress": "0.29 GPa",
          "hardening_modulus": 0,
          "eos": {"type": "mie_gruneisen", "c0": 5240, "s1": 1.4, "s2": 0, "s3": 0, "gamma0": 1.97, "b": 0.48}}
# a brittle elastic plate for the max-stress law (soda-lime glass, assumed values)
GLASS = {"model": "linear_elastic", "density": 2500, "youngs_modulus": "70 GPa", "poisson_ratio": 0.22}

# the damage laws of the examples: Cochran-Banner spall as in examples/flyer_plate_3d.json,
# and the brittle maximum stress with immediate failure
LAWS = {
    "cochran_banner": ("al", {"initiation": {"law": "cochran_banner", "spall_strength": "1.2 GPa"},
                              "growth": {"law": "cochran_banner", "critical_damage": "0.007 mm"},
                              "visibility": {"rule": "neighbour_shadow", "mode": 3, "cone": 30}}),
    "max_stress": ("glass", {"initiation": {"law": "max_stress", "strength": "100 MPa"},
                             "growth": {"law": "immediate"},
                             "visibility": {"rule": "neighbour_shadow", "mode": 3, "cone": 30}}),
}

STEEL_WAVE_SPEED = float(np.sqrt(200e9 * 0.7 / (1.3 * 0.4) / 7850))  # longitudinal, (lambda + 2 mu) / rho


def deck(data: dict):
    data = dict(data)
    data.setdefault("output", {"file": "unused.h5"})
    return parse_deck(data)


# ---------------------------------------------------------------- an irregular reference lattice


@contextlib.contextmanager
def noisy_lattice(amplitude: float, seed: int):
    """Scenes built inside have every reference position moved by a uniform random
    offset of up to `amplitude` spacings per component (seeded). The deck has no
    irregular lattice, and moving the current positions instead would stress the
    body; the reference itself must be irregular, as in tensile-instability studies."""
    regular = geometry.lattice
    rng = np.random.default_rng(seed)

    def irregular(geom, spacing, dim):
        pos, volume = regular(geom, spacing, dim)
        pos = np.array(pos)
        pos[:, :dim] += amplitude * spacing * rng.uniform(-1.0, 1.0, (len(pos), dim))
        return pos, volume

    geometry.lattice = irregular
    try:
        yield
    finally:
        geometry.lattice = regular


# ---------------------------------------------------------------- measures of a particle cloud


def nearest_neighbour_ratio(x: np.ndarray, spacing: float) -> float:
    """The smallest distance between any two particles, in spacings."""
    from scipy.spatial import cKDTree

    distance, _ = cKDTree(x).query(x, k=2)
    return float(distance[:, 1].min() / spacing)


def bond_ratio(scene, x: np.ndarray) -> tuple[float, float]:
    """Smallest and largest current / reference length over the reference bonds."""
    n = scene.n
    i = np.repeat(np.arange(n), np.diff(scene.offsets))
    j = scene.neighbours.astype(np.int64)
    ratio = np.linalg.norm(x[i] - x[j], axis=1) / np.linalg.norm(scene.X[i] - scene.X[j], axis=1)
    return float(ratio.min()), float(ratio.max())


def affine_fit(X: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The affine map x ~ A X + b closest in least squares, and each particle's departure from it."""
    design = np.c_[X, np.ones(len(X))]
    coef, *_ = np.linalg.lstsq(design, x, rcond=None)
    return coef[:3].T, np.linalg.norm(x - design @ coef, axis=1)


def energy_figures(energy: dict, e0: float | None = None) -> dict:
    """From an energy history (the keys of /energy): `drift`, the largest |E(t) - E(0)| / E(0)
    of the total less the boundary work; `hourglass_given`, the largest net work the
    hourglass springs did on the motion, -min hourglass(t) / E(0). Springs that start
    unstrained can give back at most what they took, so a positive `hourglass_given`
    is energy they made; the ledger books it as negative absorbed work, which keeps
    the total, and so `drift`, blind to it."""
    total = np.asarray(energy["total"]) - np.asarray(energy["boundary_work"])
    e0 = total[0] if e0 is None else e0
    return {"drift": float(np.max(np.abs(total - e0)) / e0),
            "hourglass_given": float(max(0.0, -np.min(energy["hourglass"])) / e0),
            "finite": bool(all(np.isfinite(np.asarray(v)).all() for v in energy.values()))}


# ---------------------------------------------------------------- the scenes


def tensile_block(cells: int, hourglass: float, strain: float = 0.3, transits: float = 10.0, spacing: float = 1e-3):
    """A steel cube of cells^3 particles pulled along x to `strain` of the distance between
    its two end layers, over `transits` longitudinal wave transits. The end layers move
    at the imposed velocity; the rest starts on the linear velocity field between them,
    so the pull starts without a shock."""
    side = cells * spacing
    span = (cells - 1) * spacing  # between the centres of the gripped layers
    end = transits * side / STEEL_WAVE_SPEED
    v = strain * span / end  # the grips' relative speed
    edge = v * side / (2 * span)  # the linear field, extended to the body's faces
    return deck({
        "title": "tensile block", "dimension": 3, "time": {"end": end}, "hourglass": {"coefficient": hourglass},
        "materials": {"steel": STEEL},
        "bodies": {"block": {"material": "steel", "spacing": spacing,
                             "geometry": {"type": "box", "min": [0, 0, 0], "max": [side, side, side]},
                             "velocity": {"type": "linear", "axis": 0, "from": -edge, "to": edge}}},
        "boundaries": [
            {"type": "velocity", "region": {"min": [-1, -1, -1], "max": [spacing, 1, 1]}, "velocity": [-v / 2, None, None]},
            {"type": "velocity", "region": {"min": [side - spacing, -1, -1], "max": [1, 1, 1]},
             "velocity": [v / 2, None, None]}],
    })


def unstressed_block(cells: int, hourglass: float, spacing: float = 1e-3, cfl: float = 0.3):
    side = cells * spacing
    return deck({
        "title": "unstressed block", "dimension": 3, "time": {"end": 1.0, "cfl": cfl},
        "hourglass": {"coefficient": hourglass}, "materials": {"steel": STEEL},
        "bodies": {"block": {"material": "steel", "spacing": spacing,
                             "geometry": {"type": "box", "min": [0, 0, 0], "max": [side, side, side]}}},
    })


def free_bar(hourglass: float, end: float, cells=(12, 3, 3), spacing: float = 1e-3, speed: float = 1.0):
    """A free steel bar along x whose halves start towards each other at up to `speed`
    (a linear field): it rings in its longitudinal modes, with nothing to absorb them."""
    return deck({
        "title": "free bar", "dimension": 3, "time": {"end": end}, "hourglass": {"coefficient": hourglass},
        "materials": {"steel": STEEL},
        "bodies": {"bar": {"material": "steel", "spacing": spacing,
                           "geometry": {"type": "box", "min": [0, 0, 0], "max": [c * spacing for c in cells]},
                           "velocity": {"type": "linear", "axis": 0, "from": speed, "to": -speed}}},
        "output": {"file": "unused.h5", "every": end},
    })


def wall_impact(cfl: float, hourglass: float, h_factor: float = 1.3, transits: float = 40.0, speed: float = 100.0,
                spacing: float = 1e-3, cells=(4, 4, 12)):
    """A steel bar at `speed` onto a rigid frictionless wall (a symmetry plane, no contact
    springs): an elastic impact whose time step only the CFL limit and the hourglass
    springs set. It runs `transits` longitudinal transits of the bar."""
    length = cells[2] * spacing
    half = [c * spacing / 2 for c in cells[:2]]
    return deck({
        "title": "wall impact", "dimension": 3, "kernel": {"h_factor": h_factor},
        "time": {"end": transits * length / STEEL_WAVE_SPEED, "cfl": cfl}, "hourglass": {"coefficient": hourglass},
        "materials": {"steel": STEEL},
        "bodies": {"bar": {"material": "steel", "spacing": spacing, "velocity": [0, 0, -speed],
                           "geometry": {"type": "box", "min": [-half[0], -half[1], 0], "max": [half[0], half[1], length]}}},
        "boundaries": [{"type": "symmetry", "point": [0, 0, 0], "normal": [0, 0, 1]}],
        "output": {"file": "unused.h5", "every": transits * length / STEEL_WAVE_SPEED},
    })


# (projectile cells per side, plate cells across, plate cells through, end time)
IMPACT_SIZES = {"ci": (4, 10, 3, 2e-6), "slow": (6, 14, 4, 3e-6)}


def impact_deck(law: str, speed: float, h_factor: float, cfl: float, size: str = "ci", spacing: float = 0.25e-3):
    """An Al 6061-T6 cube at `speed` (m/s) onto a plate that carries `law` (LAWS), touching
    it at t = 0, with the light viscosity of the example decks."""
    cube, across, through, end = IMPACT_SIZES[size]
    a, w, t = cube * spacing / 2, across * spacing / 2, through * spacing
    material, damage = LAWS[law]
    return deck({
        "title": f"impact {law} {speed} m/s h {h_factor} cfl {cfl}", "dimension": 3,
        "kernel": {"h_factor": h_factor}, "time": {"end": end, "cfl": cfl},
        "viscosity": {"linear": 0.25, "quadratic": 0.5},
        "materials": {"al": AL6061, "glass": GLASS},
        "bodies": {"projectile": {"material": "al", "spacing": spacing, "velocity": [0, 0, -speed],
                                  "geometry": {"type": "box", "min": [-a, -a, t], "max": [a, a, t + 2 * a]}},
                   "plate": {"material": material, "spacing": spacing, "damage": damage,
                             "geometry": {"type": "box", "min": [-w, -w, 0], "max": [w, w, t]}}},
        "contact": [{"bodies": ["projectile", "plate"]}],
        "output": {"file": "unused.h5", "every": end},
    })


def hourglass_on_and_off(unstable_because: str) -> list:
    """The hourglass coefficients a long 3D run is tried with: the default 10, which 3D runs
    do not survive yet (a strict xfail giving the measured reason), and 0."""
    return [pytest.param(10.0, marks=pytest.mark.xfail(strict=True, reason=unstable_because)), 0.0]
