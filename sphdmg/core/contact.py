"""Penalty contact on the current configuration.

Particles of two bodies that may touch repel each other when their distance
falls below the contact distance r_c of the pair: f = K (r_c - r) along the
line between them, frictionless, with the potential 1/2 K (r_c - r)^2 so that
contact energy is accounted for. Within a body that can break, two particles
touch the same way once they share no intact bond: fragments, and particles
left without support, still collide. Two particles whose bond has failed touch at
the distance they had when it failed, if that is closer than r_c, so their contact
starts unloaded: a bond that fails compressed would otherwise hand its ends a
spring already pressed, energy that nothing supplied (docs/decisions.md, Damage).
Bodies of a contact entry with `surface: "layers"` press surface points instead of
particles, and hand the force on to the surface layers (setup/surface.py).

The pairs that may touch are searched in a uniform grid and kept in a list
(Verlet's, with a skin) until a particle has moved far enough to meet one not on
it, or a bond has failed.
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
def _bond_to(i, j, offsets, neighbours):
    """The row index of i's bond to j, -1 without one (rows are sorted by neighbour)."""
    k = first_bond_at_least(offsets, neighbours, i, j)
    return k if k < offsets[i + 1] and neighbours[k] == j else -1


@jit(parallel=True)
def record_rest_lengths(rows, offsets, neighbours, x, failed, rest_length):
    """rest_length[k] = the distance of the ends of bond k, for the bonds that have just
    failed (`failed`, in `rows`); both copies of a pair fail together, so both get it."""
    for r in prange(len(rows)):
        i = rows[r]
        for k in range(offsets[i], offsets[i + 1]):
            if failed[k]:
                j = neighbours[k]
                d0, d1, d2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
                rest_length[k] = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


# The pair list keeps every pair within the contact distance plus this fraction of the
# largest one, and serves until a candidate has moved half of it (failed bonds are merged in):
# at 300 m/s and CFL 0.3 a particle crosses 0.017 spacings a step, so the search,
# which cost more than the forces themselves, runs every ~15 steps instead of every
# step (3 searches in the first 60 steps of the bench scene).
SKIN = 0.5


@jit(parallel=True)
def scan_pairs(x, body, candidates, n_real, dim, allowed, reach, distance, lo, cell, dims, start, order, offsets,
               neighbours, damage, rest_length, fill, pair_offsets, pairs, pair_distance, counts):
    """For each real candidate (row q), the candidates j that may touch it within `reach`
    of their bodies: counted into `counts`, or (fill=True) written into its row of `pairs`,
    with the distance below which they press in `pair_distance`: their bodies' contact
    distance, or a failed bond's rest length when shorter."""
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
                    touch_at = distance[bi, bj]
                    if bi == bj:
                        k = _bond_to(i, j, offsets, neighbours)
                        if k >= 0:
                            if damage[k] < 1.0:
                                continue
                            touch_at = min(touch_at, np.float64(rest_length[k]))
                    if fill:
                        pairs[at] = j
                        pair_distance[at] = touch_at
                    at += 1
        if fill:
            _sort_row(pairs, pair_distance, pair_offsets[q], at)
        else:
            counts[q] = at


@jit(parallel=True)
def count_failed_pairs(rows, x, body, candidate_row, allowed, reach, offsets, neighbours, failed, pair_offsets,
                       pairs, counts):
    """counts[q] = how many of the bonds of real candidate i (row q) marked in `failed`
    join its pair row: the other end a candidate its body may touch, within `reach`, and
    not in the row already. Only `rows`, the particles with a failed bond, are looked at."""
    for r in prange(len(rows)):
        i = rows[r]
        q = candidate_row[i]
        if q < 0:
            continue
        bi = body[i]
        found = 0
        for k in range(offsets[i], offsets[i + 1]):
            if failed[k] and _joins(x, body, candidate_row, allowed, reach, pair_offsets, pairs, i, bi, q,
                                    neighbours[k]):
                found += 1
        counts[q] = found


@jit
def _joins(x, body, candidate_row, allowed, reach, pair_offsets, pairs, i, bi, q, j):
    """Whether j, the other end of a failed bond of i (row q), enters i's pair row."""
    bj = body[j]
    if candidate_row[j] < 0 or not allowed[bi, bj]:
        return False
    d0, d1, d2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
    if d0 * d0 + d1 * d1 + d2 * d2 >= reach[bi, bj] * reach[bi, bj]:
        return False
    lo, hi = pair_offsets[q], pair_offsets[q + 1]
    while lo < hi:  # the row is sorted
        mid = (lo + hi) // 2
        if pairs[mid] < j:
            lo = mid + 1
        else:
            hi = mid
    return not (lo < pair_offsets[q + 1] and pairs[lo] == j)


@jit(parallel=True)
def merge_failed_pairs(x, body, candidates, candidate_row, allowed, reach, distance, offsets, neighbours, failed,
                       rest_length, pair_offsets, pairs, pair_distance, counts, new_offsets, new_pairs, new_distance):
    """Writes each row of the pair list with the pairs `count_failed_pairs` counted merged
    in, in neighbour order as `scan_pairs` leaves a row; a failed bond presses from its
    rest length when that is shorter than its bodies' contact distance."""
    for q in prange(len(candidates)):
        old, old_end = pair_offsets[q], pair_offsets[q + 1]
        at = new_offsets[q]
        if counts[q] == 0:
            for p in range(old, old_end):
                new_pairs[at + p - old] = pairs[p]
                new_distance[at + p - old] = pair_distance[p]
            continue
        i = candidates[q]
        bi = body[i]
        for k in range(offsets[i], offsets[i + 1]):  # a bond row is sorted by neighbour too
            j = neighbours[k]
            if not (failed[k] and _joins(x, body, candidate_row, allowed, reach, pair_offsets, pairs, i, bi, q, j)):
                continue
            while old < old_end and pairs[old] < j:
                new_pairs[at] = pairs[old]
                new_distance[at] = pair_distance[old]
                old += 1
                at += 1
            new_pairs[at] = j
            bj = body[j]
            new_distance[at] = min(distance[bi, bj], np.float64(rest_length[k])) if bi == bj else distance[bi, bj]
            at += 1
        while old < old_end:
            new_pairs[at] = pairs[old]
            new_distance[at] = pair_distance[old]
            old += 1
            at += 1


@jit
def _sort_row(pairs, pair_distance, begin, end):
    """Insertion sort of one short row. The grid's origin and cells depend on where the
    particles were at the search, so unsorted, the order in which a particle's contact
    forces are summed, and the round-off of the sum, would depend on when the list was
    last searched: a restart, which searches anew, would then depart from the run it
    continues (docs/architecture.md §2.4)."""
    for p in range(begin + 1, end):
        j = pairs[p]
        d = pair_distance[p]
        k = p - 1
        while k >= begin and pairs[k] > j:
            pairs[k + 1] = pairs[k]
            pair_distance[k + 1] = pair_distance[k]
            k -= 1
        pairs[k + 1] = j
        pair_distance[k + 1] = d


def contact_pairs(scan_pairs, x, body, candidates, n_real, dim, allowed, distance, skin, offsets, neighbours, damage,
                  rest_length):
    """(pair_offsets, pairs, pair_distance): CSR rows over the candidates of the
    particles each real candidate may touch before any candidate moves skin / 2:
    within the contact distance plus `skin`, and, in one body, not joined by an intact
    bond; and the distance at which each pair starts to press (`scan_pairs`).
    `scan_pairs` is the run's build of the kernel of that name; `rest_length` the
    failed bonds' rest lengths (empty in a scene without damage laws, whose bodies do
    not touch themselves)."""
    reach = np.where(allowed, distance + skin, 0.0)
    lo, cell, dims, start, order = build_grid(x, candidates, float(reach.max()), dim)
    counts = np.zeros(len(candidates), np.int64)
    pair_offsets = np.zeros(len(candidates) + 1, np.int64)
    args = (x, body, candidates, n_real, dim, allowed, reach, distance, lo, cell, dims, start, order, offsets,
            neighbours, damage, rest_length)
    scan_pairs(*args, False, pair_offsets, np.empty(0, np.uint32), np.empty(0), counts)
    np.cumsum(counts, out=pair_offsets[1:])
    pairs = np.empty(pair_offsets[-1], np.uint32)
    pair_distance = np.empty(pair_offsets[-1])
    scan_pairs(*args, True, pair_offsets, pairs, pair_distance, counts)
    return pair_offsets, pairs, pair_distance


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
def contact_forces(x, surface_x, layered, body, candidates, n_real, stiffness, pair_offsets, pairs, pair_distance,
                   force, surface_force, energy, touching):
    """Adds contact forces to `force` of real candidates; energy[i] gets half of each pair's
    potential and touching[i] the number of particles i presses on. A pair of bodies
    that touch by their surface points (`layered`, setup.surface) presses `surface_x`
    instead of `x`, and its force goes to `surface_force[i]` (set, not added), which
    `spread_surface_forces` hands on to the layers; `surface_force` is empty when no
    pair is layered."""
    any_layered = len(surface_force) > 0
    for q in prange(len(candidates)):
        i = candidates[q]
        if i >= n_real:
            continue
        bi = body[i]
        f0 = f1 = f2 = 0.0
        s0 = s1 = s2 = 0.0
        e = 0.0
        count = 0
        for p in range(pair_offsets[q], pair_offsets[q + 1]):
            j = pairs[p]
            bj = body[j]
            on_surface = any_layered and layered[bi, bj]
            if on_surface:
                d0, d1, d2 = (surface_x[j, 0] - surface_x[i, 0], surface_x[j, 1] - surface_x[i, 1],
                              surface_x[j, 2] - surface_x[i, 2])
            else:
                d0, d1, d2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
            r2_ = d0 * d0 + d1 * d1 + d2 * d2
            rc = pair_distance[p]
            if r2_ >= rc * rc:
                continue
            r = np.sqrt(r2_)
            overlap = rc - r
            fm = stiffness[bi, bj] * overlap / r
            if on_surface:
                s0 -= fm * d0
                s1 -= fm * d1
                s2 -= fm * d2
            else:
                f0 -= fm * d0
                f1 -= fm * d1
                f2 -= fm * d2
            e += 0.25 * stiffness[bi, bj] * overlap * overlap
            count += 1
        force[i, 0] += f0
        force[i, 1] += f1
        force[i, 2] += f2
        if any_layered:
            surface_force[i, 0] = s0
            surface_force[i, 1] = s1
            surface_force[i, 2] = s2
        energy[i] = e
        touching[i] = count


@jit(parallel=True)
def surface_positions(x, particle, offsets, members, weights, shift, ghosts, ghost_source, ghost_R, ghost_t, n_real,
                      surface_x):
    """surface_x = x, but for the rows of a surface operator (setup.surface) the surface
    point sum_j w_jp x_j - shift_p, and for the ghosts of outermost particles the
    mirror image of their source's."""
    surface_x[:] = x
    for r in prange(len(particle)):
        p = particle[r]
        a0 = a1 = a2 = 0.0
        for m in range(offsets[r], offsets[r + 1]):
            j = members[m]
            w = weights[m]
            a0 += w * x[j, 0]
            a1 += w * x[j, 1]
            a2 += w * x[j, 2]
        surface_x[p, 0] = a0 - shift[r, 0]
        surface_x[p, 1] = a1 - shift[r, 1]
        surface_x[p, 2] = a2 - shift[r, 2]
    for q in prange(len(ghosts)):
        g = ghosts[q]
        s = ghost_source[g]
        for a in range(3):
            surface_x[n_real + g, a] = (ghost_R[g, a, 0] * surface_x[s, 0] + ghost_R[g, a, 1] * surface_x[s, 1]
                                        + ghost_R[g, a, 2] * surface_x[s, 2] + ghost_t[g, a])


@jit
def spread_surface_forces(particle, offsets, members, weights, ghost_source, ghost_R, n_real, surface_force, force):
    """Each surface point's force to its members, w_jp times it; a ghost member's share
    goes to its source, reflected back. Serial: rows share members."""
    for r in range(len(particle)):
        p = particle[r]
        f0, f1, f2 = surface_force[p, 0], surface_force[p, 1], surface_force[p, 2]
        if f0 == 0.0 and f1 == 0.0 and f2 == 0.0:
            continue
        for m in range(offsets[r], offsets[r + 1]):
            j = members[m]
            w = weights[m]
            if j < n_real:
                force[j, 0] += w * f0
                force[j, 1] += w * f1
                force[j, 2] += w * f2
            else:
                g = j - n_real
                s = ghost_source[g]
                # R^-1 = R^T for a product of reflections
                for a in range(3):
                    force[s, a] += w * (ghost_R[g, 0, a] * f0 + ghost_R[g, 1, a] * f1 + ghost_R[g, 2, a] * f2)
