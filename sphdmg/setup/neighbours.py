"""Reference bonds: every pair of particles of one body closer than 2h, as CSR rows.

A cell list in two jitted passes (count, then fill), so that a scene of 10^6
particles and 10^8 bonds needs no more memory than the bond array itself
(a k-d tree's per-row Python lists took more than the whole solver state).
"""

import numpy as np
from numba import prange

from .._jit import SERIAL_BELOW_BONDS, jit
from ..core.rows import first_bond_at_least

# particles below which the search runs serial: milliseconds of work either way
SERIAL_SEARCH_BELOW = 2000


@jit(parallel=True)
def _scan(X, radius, body, n, lo, cell, dims, start, order, fill, offsets, neighbours, counts):
    """For each real particle, its neighbours of the same body within its radius:
    counted into `counts`, or (fill=True) written into its row of `neighbours`."""
    for i in prange(n):
        ci = np.empty(3, np.int64)
        for a in range(3):
            ci[a] = min(max(int((X[i, a] - lo[a]) / cell), 0), dims[a] - 1)
        r2 = radius[i] * radius[i]
        k = offsets[i] if fill else 0
        for o0 in range(-1, 2):
            c0 = ci[0] + o0
            if c0 < 0 or c0 >= dims[0]:
                continue
            for o1 in range(-1, 2):
                c1 = ci[1] + o1
                if c1 < 0 or c1 >= dims[1]:
                    continue
                for o2 in range(-1, 2):
                    c2 = ci[2] + o2
                    if c2 < 0 or c2 >= dims[2]:
                        continue
                    c = (c0 * dims[1] + c1) * dims[2] + c2
                    for p in range(start[c], start[c + 1]):
                        j = order[p]
                        if j == i or body[j] != body[i]:
                            continue
                        d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
                        if d0 * d0 + d1 * d1 + d2 * d2 < r2:
                            if fill:
                                neighbours[k] = j
                            k += 1
        if fill:
            neighbours[offsets[i]:k].sort()  # sorted rows: core.rows bisects them (reverse bonds, pair slabs, contact)
        else:
            counts[i] = k


def reference_bonds(X: np.ndarray, h: np.ndarray, body: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(offsets, neighbours) of the real particles 0..n-1 (neighbours may be ghosts)."""
    radius = 2.0 * h * (1.0 - 1e-12)
    cell = float(radius.max())
    lo = X.min(axis=0)
    dims = np.maximum(((X.max(axis=0) - lo) / cell).astype(np.int64) + 1, 1)
    while np.prod(dims) > 8 * len(X) + 64:  # bodies far apart: coarser cells are still correct
        cell *= 2.0
        dims = np.maximum(((X.max(axis=0) - lo) / cell).astype(np.int64) + 1, 1)
    cells = (np.minimum(((X - lo) / cell).astype(np.int64), dims - 1) * np.array([dims[1] * dims[2], dims[2], 1])).sum(1)
    order = np.argsort(cells, kind="stable")
    start = np.zeros(int(np.prod(dims)) + 1, np.int64)
    np.add.at(start, cells + 1, 1)
    start = np.cumsum(start)
    counts = np.zeros(n, np.int64)
    X = np.ascontiguousarray(X, dtype=np.float64)
    body = np.ascontiguousarray(body)
    offsets = np.zeros(n + 1, np.int64)
    # the scene's builds are chosen from its bond count, which this finds: a small
    # scene should not compile the threaded search just to learn that it is small
    scan = _scan.serial if n < SERIAL_SEARCH_BELOW else _scan.threaded
    scan(X, radius, body, n, lo, cell, dims, start, order, False, offsets, np.empty(0, np.uint32), counts)
    np.cumsum(counts, out=offsets[1:])
    # unsigned: an index numba cannot know to be >= 0 costs every array read a
    # wraparound test, 14 % of the deformation gradient's bond loop
    neighbours = np.empty(offsets[-1], np.uint32)
    scan(X, radius, body, n, lo, cell, dims, start, order, True, offsets, neighbours, counts)
    return offsets, neighbours


@jit(parallel=True)
def _reverse_rows(offsets, neighbours, n, reverse):
    for i in prange(n):
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            if j >= n:
                reverse[k] = -1  # a ghost has no row
                continue
            reverse[k] = first_bond_at_least(offsets, neighbours, j, i)


def damage_partners(offsets: np.ndarray, neighbours: np.ndarray, reverse: np.ndarray, n: int,
                    ghost_source: np.ndarray, ghost_R: np.ndarray, ghost_t: np.ndarray) -> np.ndarray:
    """For each bond the bond that must carry the same damage: ji for ij, and for a bond
    from i to the image of j its mirror image, the bond from j to the image of i through
    the same planes (-1 where that image is missing). A ghost carries no row, so without
    this the two halves of a pair across a symmetry plane are damaged independently, and
    a one-sided law (Chang-Chang) breaks one and not the other: their forces then no
    longer cancel and the momentum along the plane drifts."""
    partner = reverse.copy()
    to_ghost = np.flatnonzero(neighbours >= n)
    if not len(to_ghost):
        return partner
    # the planes a ghost went through, as one id per distinct (R, t)
    transforms = np.round(np.concatenate([ghost_R.reshape(len(ghost_R), 9), ghost_t * 1e9], axis=1), 6)
    _, transform = np.unique(transforms, axis=0, return_inverse=True)
    transform = transform.ravel()
    n_transforms = int(transform.max()) + 1
    ghost_key = ghost_source * n_transforms + transform  # (source, transform) -> the ghost
    by_key = np.argsort(ghost_key, kind="stable")
    rows = np.repeat(np.arange(n), np.diff(offsets))
    g = neighbours[to_ghost].astype(np.int64) - n
    i, j = rows[to_ghost], ghost_source[g]
    wanted = i * n_transforms + transform[g]
    at = np.searchsorted(ghost_key[by_key], wanted)
    found = (at < len(by_key)) & (ghost_key[by_key[np.minimum(at, len(by_key) - 1)]] == wanted)
    image_of_i = n + by_key[np.minimum(at, len(by_key) - 1)]
    # rows are sorted, so (row, neighbour) is increasing over the whole bond list
    n_total = n + len(ghost_source)
    bond_key = rows.astype(np.int64) * n_total + neighbours
    query = j.astype(np.int64) * n_total + image_of_i
    k = np.searchsorted(bond_key, query)
    found &= (k < len(bond_key)) & (bond_key[np.minimum(k, len(bond_key) - 1)] == query)
    partner[to_ghost] = np.where(found, k, -1)
    return partner


def reverse_bonds(offsets: np.ndarray, neighbours: np.ndarray, n: int) -> np.ndarray:
    """For bond ij the index of bond ji, -1 where j is a ghost."""
    reverse = np.empty(len(neighbours), np.int32)
    (_reverse_rows.serial if len(neighbours) < SERIAL_BELOW_BONDS else _reverse_rows.threaded)(offsets, neighbours, n,
                                                                                                 reverse)
    return reverse


@jit
def _pair_slabs(offsets, neighbours, n, upper):
    span = 0
    for i in range(n):
        upper[i] = first_bond_at_least(offsets, neighbours, i, i + 1)
        for k in range(upper[i], offsets[i + 1]):
            j = neighbours[k]
            if j < n and j - i > span:
                span = j - i
    return span + 1


def pair_slabs(offsets: np.ndarray, neighbours: np.ndarray, n: int) -> tuple[np.ndarray, int]:
    """(upper, width): for each real particle i the first bond of its row to a j > i,
    from which on it computes its pairs for both ends (core.forces), and 1 + the
    largest j - i of a bond between real particles, so that rows `width` apart share
    no pair. On a lattice in layer order the width is a few layers; particles in
    random order would give one slab, which is correct and serial."""
    upper = np.empty(n, np.int64)
    width = _pair_slabs(offsets, neighbours, n, upper)
    return upper, int(width)
