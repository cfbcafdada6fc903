"""Which particles still hang together: connected components of the intact bonds.

A body has come apart where no chain of intact bonds (damage < 1) joins two of its
particles, whatever shape the crack took; a plane test (analysis.spall) sees only
cracks that run along one lattice plane. Symmetry ghosts stand for their real images,
so a bond to a ghost joins a particle to the image's fragment: in a quarter model a
piece and its mirror images are one fragment.
"""

from __future__ import annotations

import numpy as np


def fragment_labels(scene, damage: np.ndarray) -> np.ndarray:
    """For every real particle, the smallest index of the particles it is joined to by
    intact bonds: equal labels, one fragment."""
    rows = np.repeat(np.arange(scene.n), np.diff(scene.offsets))
    ends = scene.neighbours.astype(np.int64)
    ghost = ends >= scene.n
    ends[ghost] = scene.ghost_source[ends[ghost] - scene.n]
    intact = damage < 1.0
    return components(scene.n, rows[intact], ends[intact])


def fragments(scene, damage: np.ndarray, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The fragments of the real particles at positions `x`, velocities `v`: each
    particle's fragment number (0 the heaviest, then by falling mass, ties by the
    smallest particle index) and per fragment its mass, centre of mass, velocity (of its
    centre of mass) and particle count. Of the part of the scene that is modelled: in a
    quarter model a fragment on a symmetry plane stands for it and its images."""
    n = scene.n
    label = fragment_labels(scene, damage)
    roots, member = np.unique(label, return_inverse=True)
    member = member.ravel()
    mass = np.bincount(member, weights=scene.mass[:n])
    order = np.lexsort((roots, -mass))  # heaviest first; the sort keys make it unique
    number = np.empty(len(roots), np.int64)
    number[order] = np.arange(len(roots))
    fragment = number[member]
    mass = mass[order]
    m = scene.mass[:n]
    centre = np.stack([np.bincount(fragment, weights=m * x[:n, a]) for a in range(3)], axis=1)
    velocity = np.stack([np.bincount(fragment, weights=m * v[:n, a]) for a in range(3)], axis=1)
    table = {"mass": mass, "centre_of_mass": centre / mass[:, None], "velocity": velocity / mass[:, None],
             "particles": np.bincount(fragment).astype(np.int64)}
    return fragment.astype(np.int32), table


def components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected components of the graph on 0..n-1 with edges (i[k], j[k]), as the
    smallest node of each: union–find in whole-array steps (each edge hooks the larger
    root under the smaller, then paths are halved until every node points at its root)."""
    label = np.arange(n)
    while True:
        a, b = label[i], label[j]
        apart = a != b
        if not apart.any():
            return label
        np.minimum.at(label, np.maximum(a[apart], b[apart]), np.minimum(a[apart], b[apart]))
        while True:
            up = label[label]
            if np.array_equal(up, label):
                break
            label = up


def radial_cracks(scene, damage: np.ndarray, body: str, centre, r_in: float, r_out: float, open_arc: bool = True,
                  normal_axis: int = 2, smallest_piece: float = 0.02) -> int:
    """Cracks through the thickness of a plate that cross the annulus r_in <= r <= r_out
    around `centre` (in the plane normal to `normal_axis`): the pieces the body's
    particles in the annulus fall into, joined only by intact bonds between two of them.
    A crack that does not run through the thickness leaves the layers beside it joined,
    so it splits nothing. Pieces with fewer than `smallest_piece` of the annulus'
    particles are debris, not the ground between two cracks. In a model cut by symmetry
    planes through the centre (a quarter) the annulus is an open arc and k cracks make
    k + 1 pieces (`open_arc`); a whole ring needs two cracks to fall apart, and k >= 2
    make k. Bonds to ghosts do not count: they would close the arc."""
    n = scene.n
    in_plane = [a for a in range(3) if a != normal_axis][: scene.dim - 1]
    X = scene.X[:n]
    r = np.sqrt(sum((X[:, a] - centre[k]) ** 2 for k, a in enumerate(in_plane)))
    inside = (scene.body[:n] == scene.body_names.index(body)) & (r >= r_in) & (r <= r_out)
    rows = np.repeat(np.arange(n), np.diff(scene.offsets))
    ends = scene.neighbours.astype(np.int64)
    joined = (ends < n) & (damage < 1.0)
    joined[joined] &= inside[rows[joined]] & inside[ends[joined]]
    members = np.flatnonzero(inside)
    if not len(members):
        return 0
    _, sizes = np.unique(components(n, rows[joined], ends[joined])[members], return_counts=True)
    pieces = int((sizes >= smallest_piece * len(members)).sum())
    if open_arc:
        return max(pieces - 1, 0)
    return pieces if pieces >= 2 else 0
