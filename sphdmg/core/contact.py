"""Penalty contact on the current configuration.

Particles of two bodies that may touch repel each other when their distance
falls below the contact distance r_c of the pair: f = K (r_c - r) along the
line between them, frictionless, with the potential 1/2 K (r_c - r)^2 so that
contact energy is accounted for. Within a body that can break, two particles
touch the same way once they share no intact bond: fragments, and particles
left without support, still collide. Candidates are binned in a uniform grid of
cell size >= r_c rebuilt every step (bodies move, bonds do not reach across).
"""

import numpy as np
from numba import prange

from .._jit import jit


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
    lo, hi = offsets[i], offsets[i + 1]
    while lo < hi:
        mid = (lo + hi) // 2
        if neighbours[mid] < j:
            lo = mid + 1
        else:
            hi = mid
    return lo < offsets[i + 1] and neighbours[lo] == j and damage[lo] < 1.0


@jit(parallel=True)
def contact_forces(x, body, candidates, n_real, dim, allowed, distance, stiffness, cell, offsets, neighbours, damage,
                   force, energy, touching):
    """Adds contact forces to `force` of real candidates; energy[i] gets half of each pair's
    potential and touching[i] the number of particles i presses on."""
    lo, cell, dims, start, order = build_grid(x, candidates, cell, dim)
    nc = len(candidates)
    for q in prange(nc):
        i = candidates[q]
        if i >= n_real:
            continue
        bi = body[i]
        ci = np.zeros(3, np.int64)
        for a in range(dim):
            ci[a] = min(int((x[i, a] - lo[a]) / cell), dims[a] - 1)
        f0 = f1 = f2 = 0.0
        e = 0.0
        count = 0
        r0 = -1 if dim > 0 else 0
        r1 = -1 if dim > 1 else 0
        r2 = -1 if dim > 2 else 0
        for o0 in range(r0, -r0 + 1):
            c0 = ci[0] + o0
            if c0 < 0 or c0 >= dims[0]:
                continue
            for o1 in range(r1, -r1 + 1):
                c1 = ci[1] + o1
                if c1 < 0 or c1 >= dims[1]:
                    continue
                for o2 in range(r2, -r2 + 1):
                    c2 = ci[2] + o2
                    if c2 < 0 or c2 >= dims[2]:
                        continue
                    c = c0
                    if dim > 1:
                        c = c * dims[1] + c1
                    if dim > 2:
                        c = c * dims[2] + c2
                    for p in range(start[c], start[c + 1]):
                        j = order[p]
                        bj = body[j]
                        if not allowed[bi, bj]:
                            continue
                        d0, d1, d2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
                        r2_ = d0 * d0 + d1 * d1 + d2 * d2
                        rc = distance[bi, bj]
                        if r2_ >= rc * rc or j == i:
                            continue
                        if bi == bj and _bonded(i, j, offsets, neighbours, damage):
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
