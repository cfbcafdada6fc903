"""The damage drivers, written against one set of laws (see core/drivers.py).

This file is a template: `core.drivers` copies it with the line marked LAWS
replaced by imports of a body's kernels, so that `criterion`, `growth` and
`rule` are module globals numba compiles in (and caches), not arguments that
make every process compile again. The criterion and the growth law are inlined
into the bond loop (`inlined`): called, they cost 4 ns a bond for passing the
quantity row and the bond's state view. Each particle loop writes only its own row.
"""

import numpy as np
from numba import prange

from sphdmg._jit import jit
from sphdmg.core.damage import Q_SIZE, _fill
from sphdmg.hookspecs import Q


def inlined(kernel):
    """The kernel's Python function, compiled into its caller."""
    return jit(inline=True)(getattr(kernel, "py_func", kernel))


criterion = growth = rule = None  # LAWS


@jit(parallel=True)
def damage_bonds(first, last, p_init, needs_initiation, p_grow, needs_growth,
                 x, X, volume, offsets, neighbours, sigma, axes, von_mises, max_principal, dJ, area, dt,
                 damage, damaging, state, failed):
    """Initiation and growth for the bonds of particles first..last-1; marks in
    `failed` the bonds that reach damage 1 in this step and returns how many.
    A bond not yet damaging pays only for what the criterion reads; a damaging
    one only for what the growth law reads (the needs are core.damage.NEED_ bits)."""
    growth_only = needs_growth & ~needs_initiation
    count = 0
    for i in prange(first, last):
        q = np.zeros(Q_SIZE)
        q[Q.DT] = dt
        for k in range(offsets[i], offsets[i + 1]):
            if damage[k] >= 1.0:
                continue
            j = neighbours[k]
            # two call sites of the inlined _fill, not three: each one is compiled anew
            needs = needs_growth if damaging[k] else needs_initiation
            _fill(q, needs, i, j, k, x, X, volume, sigma, axes, von_mises, max_principal, dJ, area)
            if not damaging[k]:
                if criterion(q, p_init) < 1.0:
                    continue
                damaging[k] = True
                _fill(q, growth_only, i, j, k, x, X, volume, sigma, axes, von_mises, max_principal, dJ, area)
            w = growth(q, p_grow, state[k], damage[k])
            if w > damage[k]:
                damage[k] = min(w, 1.0)
                if damage[k] >= 1.0:
                    failed[k] = True
                    count += 1
    return count


@jit(parallel=True)
def visibility_bonds(first, last, params, X, offsets, neighbours, damage, failed):
    """Lets the rule break more bonds of each particle that has a newly failed bond."""
    for i in prange(first, last):
        start, stop = offsets[i], offsets[i + 1]
        fresh = False
        for k in range(start, stop):
            fresh = fresh or failed[k]
        if not fresh:
            continue
        nb = stop - start
        directions = np.empty((nb, 3))
        lengths = np.empty(nb)
        broken = np.empty(nb, np.bool_)
        out = np.zeros(nb, np.bool_)
        for a in range(nb):
            j = neighbours[start + a]
            d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
            r0 = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            directions[a, 0], directions[a, 1], directions[a, 2] = d0 / r0, d1 / r0, d2 / r0
            lengths[a] = r0
            broken[a] = damage[start + a] >= 1.0
        rule(directions, lengths, broken, params, out)
        for a in range(nb):
            if out[a] and damage[start + a] < 1.0:
                damage[start + a] = 1.0
                failed[start + a] = True
