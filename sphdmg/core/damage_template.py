"""The damage drivers, written against one set of laws (see core/drivers.py).

This file is a template: `core.drivers` copies it with the line marked LAWS
replaced by imports of a body's kernels, so that `criterion`, `growth`, `rule`
and `mode` are module globals numba compiles in (and caches), not arguments that
make every process compile again. The criterion and the growth law are inlined
into the bond loop (`inlined`): called, they cost 4 ns a bond for passing the
quantity row and the bond's state view. Each particle loop writes only its own row,
and with `pairs_once` the reverse copies of its bonds to higher rows, which no other
row writes.

The line marked SWITCHES is replaced by the body's compile-time switches, so that a
body without weak spots or scatter runs a driver whose bond loop has no trace of them:
WEAKENED (the body has strength factors) and SCALE_STRESS (its criterion has no
strength exponent, so it reads the stress quantities divided by the factor).
"""

import numpy as np
from numba import prange

from sphdmg._jit import jit
from sphdmg.core.damage import (NEED_AREA, NEED_MATERIAL_DIRECTION, NEED_MATERIAL_STRESS, NEED_MAX_PRINCIPAL,
                                NEED_MODE, NEED_STRETCH, NEED_TRACTION, NEED_VOLUME_INCREMENT, NEED_VON_MISES,
                                NEIGHBOUR_BOUNDED, Q_SIZE, SCREEN_BELOW, STRESS_SLOTS, material_direction,
                                material_stress, own_material_stress, own_mode, single_mode, stretch, traction)
from sphdmg.hookspecs import Q


def inlined(kernel):
    """The kernel's Python function, compiled into its caller."""
    return jit(inline=True)(getattr(kernel, "py_func", kernel))


criterion = growth = rule = row_bound = None  # LAWS
mode = single_mode
WEAKENED = SCALE_STRESS = GROW_WHILE_LOADED = False  # SWITCHES


@jit(parallel=True)
def damage_bonds(first, last, p_init, needs_initiation, p_grow, needs_growth, screened, tension, tension_max,
                 von_mises_max, pairs_once, upper, reverse, x, X, offsets, neighbours, sigma, axes, von_mises,
                 max_principal, volume_change, area, dt, damage, damaging, row_damaging, state, failed, row_failed,
                 weakness, row_weakness, mode_codes, bond_mode, row_grew):
    """Initiation and growth for the bonds of particles first..last-1; marks in
    `failed` the bonds that reach damage 1 in this step; returns how many, and how
    many bonds started to damage; `row_failed[i]` says whether a bond row i grows failed
    (with `pairs_once`, its reverse copy too, in a row not marked), `row_grew[i]` whether
    one grew at all (failing or not), and `row_damaging[i]` whether one is still growing,
    for every row the loop visits.
    A bond not yet damaging pays only for what the criterion reads; a damaging
    one only for what the growth law reads (the needs are core.damage.NEED_ bits).
    `screened`: a row without a bond still growing (`row_damaging`) is skipped when the
    criterion stays below 1 at the bounds of core.damage.SCREENABLE, from `tension`
    (core.damage.tension_bounds) and the particles' von Mises stress (their largest in
    the scene, `tension_max` and `von_mises_max`, and where that lets the row through,
    their largest over the row's neighbours), or, for a
    law with a `row_bound` (hookspecs.Law), when that stays below 1 at the
    particle's own material stress.
    `volume_change` is V0_i dJ_i of this step, per particle, so that the two copies
    of a bond sum the same two numbers (a fused V0_i * dJ_i + V0_j * dJ_j would
    round the two copies differently).
    `pairs_once`: the laws read no quantity seen from one end (core.damage.ONE_SIDED),
    so both copies of a bond would grow alike; row i then takes only its bonds to
    j > i (from `upper[i]`) and copies damage, flag and failure into the bond's
    `reverse`, which lies in row j below upper[j], where no other row writes. The
    law's state stays in the lower copy, the only one this driver then reads
    (Simulation.checkpoint writes it to both): copied every step it cost a quarter
    of the driver's time with every bond growing.
    With WEAKENED, `weakness` is f^-p per particle (ghosts too), f its strength
    factor and p the criterion's strength exponent (1 without one), and a bond takes
    the larger weakness of its two ends, its weaker end's; `row_weakness[i]`, the
    largest over row i and its neighbours, keeps the screen exact.
    A bond that starts to damage gets in `bond_mode` its mode, `mode_codes` of what
    the law's `mode` kernel returns (the run's numbering of every body's modes), and
    so does its reverse with `pairs_once`.
    With GROW_WHILE_LOADED a damaging bond reads what the criterion reads too, and grows
    only in a step in which its index is at least 1; the screen then skips any row
    below its bound, damaging or not."""
    growth_only = needs_growth & ~needs_initiation
    count = 0
    started = 0
    top_mode = len(mode_codes) - 1
    for i in prange(first, last):
        row_failed[i] = False
        row_grew[i] = False
        q = np.zeros(Q_SIZE)
        q[Q.DT] = dt
        # the row the criterion and the mode see: q itself, or its copy with the stress
        # divided by the bond's factor
        seen = np.zeros(Q_SIZE) if SCALE_STRESS else q
        start = upper[i] if pairs_once else offsets[i]
        # a row below the bound cannot start a bond, nor grow one that grows only while loaded
        if screened and (GROW_WHILE_LOADED or not row_damaging[i]):
            tension_near, von_mises_near = tension_max, von_mises_max
            for attempt in range(2):
                q[Q.TRACTION] = q[Q.MAX_PRINCIPAL] = 0.5 * (tension[i] + tension_near)
                if needs_initiation & NEED_VON_MISES:
                    q[Q.VON_MISES] = 0.5 * (von_mises[i] + von_mises_near)
                if needs_initiation & NEED_MATERIAL_STRESS:
                    own_material_stress(axes, sigma, i, q)
                bound = row_bound(q, p_init)
                if WEAKENED:  # laws.compile_damage screens no SCALE_STRESS body
                    bound *= row_weakness[i]
                if bound < SCREEN_BELOW or attempt == 1 or not needs_initiation & NEIGHBOUR_BOUNDED:
                    break
                # the scene's largest values let the row through, which one peak near an
                # impact does for every row: try the largest among the row's own neighbours
                tension_near = von_mises_near = -np.inf
                for k in range(start, offsets[i + 1]):
                    j = neighbours[k]
                    tension_near = max(tension_near, tension[j])
                    if needs_initiation & NEED_VON_MISES:
                        von_mises_near = max(von_mises_near, von_mises[j])
            if bound < SCREEN_BELOW:
                continue
        growing = False
        for k in range(start, offsets[i + 1]):
            if damage[k] >= 1.0:
                continue
            j = neighbours[k]
            if damaging[k]:
                needs = (needs_growth | needs_initiation) if GROW_WHILE_LOADED else needs_growth
            else:
                needs = needs_initiation
            began = False
            loaded = True
            # the quantities `needs` asks for, here and not in a helper: a helper that
            # branches on them would cost reference counts in the serial build
            # (core.damage); the loop runs a second time for a bond that initiates
            while True:
                if needs & NEED_TRACTION:
                    q[Q.TRACTION] = traction(x, sigma, i, j)
                if needs & NEED_STRETCH:
                    q[Q.STRETCH] = stretch(x, X, i, j)
                if needs & NEED_VON_MISES:
                    q[Q.VON_MISES] = 0.5 * (von_mises[i] + von_mises[j])
                if needs & NEED_MAX_PRINCIPAL:
                    q[Q.MAX_PRINCIPAL] = 0.5 * (max_principal[i] + max_principal[j])
                if needs & NEED_MATERIAL_STRESS:
                    material_stress(axes, sigma, i, j, q)
                if needs & NEED_MATERIAL_DIRECTION:
                    q[Q.DIRECTION], q[Q.DIRECTION + 1], q[Q.DIRECTION + 2] = material_direction(X, axes, i, j)
                if needs & NEED_VOLUME_INCREMENT:
                    q[Q.VOLUME_INCREMENT] = 0.5 * (volume_change[i] + volume_change[j])
                if needs & NEED_AREA:
                    q[Q.AREA] = area[k]
                if needs & NEED_MODE:
                    q[Q.MODE] = own_mode(mode_codes, bond_mode[k])
                if damaging[k] and not GROW_WHILE_LOADED:
                    break
                if WEAKENED:
                    weaker = max(weakness[i], weakness[j])
                    if SCALE_STRESS:
                        for slot in range(STRESS_SLOTS):
                            seen[slot] = q[slot] * weaker
                        for slot in range(STRESS_SLOTS, Q_SIZE):
                            seen[slot] = q[slot]
                        index = criterion(seen, p_init)
                    else:
                        index = criterion(q, p_init) * weaker
                else:
                    index = criterion(q, p_init)
                if damaging[k]:
                    loaded = index >= 1.0
                    break
                if index < 1.0:
                    break
                damaging[k] = True
                code = mode_codes[min(max(mode(seen, p_init), 1), top_mode)]
                bond_mode[k] = code
                began = True
                if pairs_once and reverse[k] >= 0:
                    damaging[reverse[k]] = True
                    bond_mode[reverse[k]] = code
                needs = growth_only
            if began:  # counted here, not in the loop above: numba's threaded build drops a reduction made there
                started += 1
            if not damaging[k]:
                continue
            if loaded:
                w = growth(q, p_grow, state[k], damage[k])
                r = reverse[k] if pairs_once else -1
                if w > damage[k]:
                    damage[k] = min(w, 1.0)
                    row_grew[i] = True
                    if r >= 0:
                        damage[r] = damage[k]
                    if damage[k] >= 1.0:
                        failed[k] = True
                        count += 1
                        row_failed[i] = True
                        if r >= 0:
                            failed[r] = True
            growing = growing or damage[k] < 1.0
        row_damaging[i] = growing
    return count, started


@jit(parallel=True)
def visibility_bonds(rows, params, X, offsets, neighbours, damage, failed):
    """Lets the rule break more bonds of each particle of `rows` that has a newly failed
    bond (a row writes only its own bonds, so their order does not matter)."""
    for q in prange(len(rows)):
        i = rows[q]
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
