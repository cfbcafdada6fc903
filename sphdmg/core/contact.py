"""Penalty contact on the current configuration.

Particles of two bodies that may touch repel each other when their distance
falls below the contact distance r_c of the pair: f = K (r_c - r) along the
line between them, frictionless, with the potential 1/2 K (r_c - r)^2 so that
contact energy is accounted for. Within a body that can break, two particles
touch the same way once they share no intact bond: fragments, and particles
left without support, still collide. The pairs that may touch are searched in a
uniform grid and kept in a list (Verlet's, with a skin) until a particle has moved
far enough to meet one not on it, or a bond has failed.
"""

import numpy as np
from numba import prange

from .._jit import jit
from .rows import first_bond_at_least


@jit
def build_grid(x, candidates, cell, dim):
    """Bin candidate particles; returns (lo, cell, dims, start, order)."""
    nc = len(candidates)
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for q in range(nc):
        i = candidates[q]
        for a in range(dim):
            lo[a] = min(lo[a], x[i, a])
            hi[a] = max(hi[a], x[i, a])
    dims = np.ones(3, np.int64)
    # bodies flying apart must not make the grid huge: coarser cells are still correct
    while True:
        total = 1
        for a in range(dim):
            dims[a] = int((hi[a] - lo[a]) / cell) + 1
            total *= dims[a]
        if total <= 8 * nc + 64:
            break
        cell *= 2.0
    for a in range(dim, 3):
        lo[a] = 0.0
    ncell = dims[0] * dims[1] * dims[2]
    cell_of = np.empty(nc, np.int64)
    start = np.zeros(ncell + 1, np.int64)
    for q in range(nc):
        i = candidates[q]
        c = 0
        for a in range(dim):
            c = c * dims[a] + min(int((x[i, a] - lo[a]) / cell), dims[a] - 1)
        cell_of[q] = c
        start[c + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(nc, np.int64)
    for q in range(nc):
        order[fill[cell_of[q]]] = candidates[q]
        fill[cell_of[q]] += 1
    return lo, cell, dims, start, order


@jit
def _bonded(i, j, offsets, neighbours, damage):
    """Whether i holds an intact bond to j (rows are sorted by neighbour)."""
    k = first_bond_at_least(offsets, neighbours, i, j)
    return k < offsets[i + 1] and neighbours[k] == j and damage[k] < 1.0


# The pair list keeps every pair within the contact distance plus this fraction of the
# largest one, and serves until a candidate has moved half of it or a bond has failed:
# at 300 m/s and CFL 0.3 a particle crosses 0.017 spacings a step, so the search,
# which cost more than the forces themselves, runs every ~15 steps instead of every
# step (3 searches in the first 60 steps of the bench scene).
SKIN = 0.5


@jit(parallel=True)
def scan_pairs(x, body, candidates, n_real, dim, allowed, reach, lo, cell, dims, start, order, offsets, neighbours,
                damage, fill, pair_offsets, pairs, counts):
    """For each real candidate (row q), the candidates j that may touch it within `reach`
    of their bodies: counted into `counts`, or (fill=True) written into its row of `pairs`."""
    r0 = 1 if dim > 0 else 0
    r1 = 1 if dim > 1 else 0
    r2 = 1 if dim > 2 else 0
    for q in prange(len(candidates)):
        i = candidates[q]
        if i >= n_real:
            counts[q] = 0
            continue
        bi = body[i]
        ci0 = min(int((x[i, 0] - lo[0]) / cell), dims[0] - 1)
        ci1 = min(int((x[i, 1] - lo[1]) / cell), dims[1] - 1) if dim > 1 else 0
        ci2 = min(int((x[i, 2] - lo[2]) / cell), dims[2] - 1) if dim > 2 else 0
        at = pair_offsets[q] if fill else 0
        for c0 in range(max(ci0 - r0, 0), min(ci0 + r0 + 1, dims[0])):
            for c1 in range(max(ci1 - r1, 0), min(ci1 + r1 + 1, dims[1])):
                # the cells along the last axis are contiguous in `order`
                base = (c0 * dims[1] + c1) * dims[2]
                for p in range(start[base + max(ci2 - r2, 0)], start[base + min(ci2 + r2 + 1, dims[2])]):
                    j = order[p]
                    bj = body[j]
                    if j == i or not allowed[bi, bj]:
                        continue
                    d0, d1, d2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
                    if d0 * d0 + d1 * d1 + d2 * d2 >= reach[bi, bj] * reach[bi, bj]:
                        continue
                    if bi == bj and _bonded(i, j, offsets, neighbours, damage):
                        continue
                    if fill:
                        pairs[at] = j
                    at += 1
        if fill:
            _sort_row(pairs, pair_offsets[q], at)
        else:
            counts[q] = at


@jit
def _sort_row(pairs, begin, end):
    """Insertion sort of one short row. The grid's origin and cells depend on where the
    particles were at the search, so unsorted, the order in which a particle's contact
    forces are summed, and the round-off of the sum, would depend on when the list was
    last searched: a restart, which searches anew, would then depart from the run it
    continues (docs/architecture.md §2.4)."""
    for p in range(begin + 1, end):
        j = pairs[p]
        k = p - 1
        while k >= begin and pairs[k] > j:
            pairs[k + 1] = pairs[k]
            k -= 1
        pairs[k + 1] = j


def contact_pairs(scan_pairs, x, body, candidates, n_real, dim, allowed, distance, skin, offsets, neighbours, damage):
    """(pair_offsets, pairs): CSR rows over the candidates of the particles each real
    candidate may touch before any candidate moves skin / 2: within the contact
    distance plus `skin`, and, in one body, not joined by an intact bond.
    `scan_pairs` is the run's build of the kernel of that name."""
    reach = np.where(allowed, distance + skin, 0.0)
    lo, cell, dims, start, order = build_grid(x, candidates, float(reach.max()), dim)
    counts = np.zeros(len(candidates), np.int64)
    pair_offsets = np.zeros(len(candidates) + 1, np.int64)
    args = (x, body, candidates, n_real, dim, allowed, reach, lo, cell, dims, start, order, offsets, neighbours, damage)
    scan_pairs(*args, False, pair_offsets, np.empty(0, np.uint32), counts)
    np.cumsum(counts, out=pair_offsets[1:])
    pairs = np.empty(pair_offsets[-1], np.uint32)
    scan_pairs(*args, True, pair_offsets, pairs, counts)
    return pair_offsets, pairs


@jit
def largest_move(x, anchor, candidates):
    """The largest distance a candidate has moved from `anchor` (its row per candidate)."""
    most = 0.0
    for q in range(len(candidates)):
        i = candidates[q]
        d0, d1, d2 = x[i, 0] - anchor[q, 0], x[i, 1] - anchor[q, 1], x[i, 2] - anchor[q, 2]
        most = max(most, d0 * d0 + d1 * d1 + d2 * d2)
    return np.sqrt(most)


@jit(parallel=True)
def contact_forces(x, body, candidates, n_real, distance, stiffness, pair_offsets, pairs, force, energy, touching):
    """Adds contact forces to `force` of real candidates; energy[i] gets half of each pair's
    potential and touching[i] the number of particles i presses on."""
    for q in prange(len(candidates)):
        i = candidates[q]
        if i >= n_real:
            continue
        bi = body[i]
        f0 = f1 = f2 = 0.0
        e = 0.0
        count = 0
        for p in range(pair_offsets[q], pair_offsets[q + 1]):
            j = pairs[p]
            bj = body[j]
            d0, d1, d2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
            r2_ = d0 * d0 + d1 * d1 + d2 * d2
            rc = distance[bi, bj]
            if r2_ >= rc * rc:
                continue
            r = np.sqrt(r2_)
            overlap = rc - r
            fm = stiffness[bi, bj] * overlap / r
            f0 -= fm * d0
            f1 -= fm * d1
            f2 -= fm * d2
            e += 0.25 * stiffness[bi, bj] * overlap * overlap
            count += 1
        force[i, 0] += f0
        force[i, 1] += f1
        force[i, 2] += f2
        energy[i] = e
        touching[i] = count
