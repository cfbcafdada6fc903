"""Where a body spalls: the first cross-section that no intact bond crosses.

A spall plane is a new free surface, so it exists once every bond across some
plane between two particle layers has failed. This is the measure by which the 3D
flyer-plate column is compared with the 1D bar (tests/test_spall.py,
docs/decisions.md); the first failed bond is not, since in 3D the first bonds to
fail are long ones whose neighbours may never follow. The run keeps the first cut
itself (solver.cuts); `crossing_bonds` and `cut_planes` look at given planes.
"""

from __future__ import annotations

import numpy as np


def crossing_bonds(scene, body: str, axis: int, planes) -> list[np.ndarray]:
    """For each plane `X[axis] = p`, the bonds of `body` that cross it, each pair once
    (ghost neighbours included, so a column with symmetry planes counts its mirrored
    bonds too)."""
    rows = np.repeat(np.arange(scene.n), np.diff(scene.offsets))  # only real particles have rows
    lo, hi = scene.X[rows, axis], scene.X[scene.neighbours, axis]
    mine = (scene.body[rows] == scene.body_names.index(body)) & (lo < hi)
    index = np.flatnonzero(mine)
    return [index[(lo[mine] < p) & (hi[mine] > p)] for p in planes]


def cut_planes(damage: np.ndarray, crossing: list[np.ndarray]) -> np.ndarray:
    """Indices of the planes whose crossing bonds have all failed (a plane no bond
    crosses is not a cut)."""
    return np.array([k for k, bonds in enumerate(crossing) if len(bonds) and np.all(damage[bonds] >= 1.0)], int)


def first_cut(sim, body: str, until: float) -> tuple[float, np.ndarray] | None:
    """Step `sim` until `body` is cut through (solver.cuts: a plane between particle
    layers normal to the scene's last axis, x in 1D, z in 3D), or until time `until`.
    Returns the time and the cut planes' positions, or None."""
    while body not in sim.first_cuts and sim.time < until:
        sim.step(sim.stable_dt())
    if body not in sim.first_cuts:
        return None
    time, planes = sim.first_cuts[body]
    return time, np.asarray(planes)


def first_layers_reaching(sim, body: str, stress: float, until: float) -> tuple[float, np.ndarray] | None:
    """Step `sim` until the mean axial stress (along the scene's last axis) of a particle
    layer of `body` first reaches `stress`, or until time `until`. Returns the time and
    the reference positions of every layer that reached it in that step, or None.
    Run on a deck without damage laws, it says where the undamaged wave field first
    asks a spall strength `stress` to fail (docs/decisions.md, Damage: *The bar and the
    column differ before any bond fails*)."""
    scene, axis = sim.scene, sim.scene.dim - 1
    members = np.flatnonzero(scene.body[: scene.n] == scene.body_names.index(body))
    layers, layer_of = np.unique(np.round(scene.X[members, axis], 12), return_inverse=True)
    size = np.bincount(layer_of)
    while sim.time < until:
        sim.step(sim.stable_dt())
        mean = np.bincount(layer_of, sim.state.sigma[members, axis, axis]) / size
        if (mean >= stress).any():
            return sim.time, layers[mean >= stress]
    return None
