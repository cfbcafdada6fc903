"""The deformation pass, written against one table of material kernels (see
core/kinematics.py, `deformation_pass`).

This file is a template, as core/damage_template.py is: `core.kinematics` copies
it with the line marked MATERIALS replaced by imports of the table's stress
kernels (stress_0, stress_1, ...: sphdmg.materials.kernels) and the line marked
DISPATCH by one branch per kernel on the material's model id, so that the kernels
are module globals numba inlines into the particle loop (and caches), not
arguments that make every process compile again.
"""

import numpy as np
from numba import prange

from sphdmg._jit import jit
from sphdmg.core.linalg import det3, matmul3, matmul3_bt

stress_0 = None  # MATERIALS


ZERO_3X3 = (0.0,) * 9


@jit(inline=True)
def _add_outer(A, u0, u1, u2, g0, g1, g2):
    """A + u (x) g, a 3x3 held as a 9-tuple (row-major) so that it stays in registers."""
    return (A[0] + u0 * g0, A[1] + u0 * g1, A[2] + u0 * g2,
            A[3] + u1 * g0, A[4] + u1 * g1, A[5] + u1 * g2,
            A[6] + u2 * g0, A[7] + u2 * g1, A[8] + u2 * g2)


@jit(inline=True)
def _bond_sums(x, v, X, volume, offsets, neighbours, damage, weighted, gradient_weight, i, with_rate):
    """sum_j (x_j - x_i) (x) (1 - weighted w_ij) V_j grad W_ij over the intact bonds of
    row i, and the same with v when `with_rate` (zero otherwise)."""
    Fx = Fv = ZERO_3X3
    for k in range(offsets[i], offsets[i + 1]):
        if damage[k] >= 1.0:
            continue
        j = neighbours[k]
        s = volume[j] * gradient_weight[k] * (1.0 - weighted * damage[k])
        g0, g1, g2 = s * (X[j, 0] - X[i, 0]), s * (X[j, 1] - X[i, 1]), s * (X[j, 2] - X[i, 2])
        Fx = _add_outer(Fx, x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2], g0, g1, g2)
        if with_rate:
            Fv = _add_outer(Fv, v[j, 0] - v[i, 0], v[j, 1] - v[i, 1], v[j, 2] - v[i, 2], g0, g1, g2)
    return Fx, Fv


@jit(inline=True)
def _store(A, out):
    for a in range(3):
        for b in range(3):
            out[a, b] = A[3 * a + b]


# Particles per task of the parallel particle loops: each task allocates its 3x3
# scratch once. numba puts every small array on the heap, and the 7-8 a material
# update used per particle cost about as much as the particle's bond loop.
CHUNK = 64


@jit(parallel=True)
def deformation_and_stress(x, v, X, volume, offsets, neighbours, damage, weighs_damage, gradient_weight, dim, n, dt,
                           Linv, supported,
                           material, model, stiffness, params, axes, rate_from_velocities,
                           F, J, M, sigma, deviator, state, stored_energy, sound_speed, need_rate, rows):
    """F_i (and its rate when a rate-form material needs it), J_i, Cauchy sigma_i,
    M_i = P_i Linv_i (what the force pass needs) and the energy stored per
    reference volume (elastic strain energy, or internal energy), for every real
    particle, or for the particles listed in `rows` where it is not empty. Writes
    row i only, and reads of the arrays it writes row i only.

    The rate is the change of F over the step, (F - F_last) / dt: the drift moved
    every particle, ghosts included, by dt times the velocity the rate would sum,
    so on the same bonds and L^-1 the two are one sum, and the difference skips a
    second pass over the bonds. A row in `rate_from_velocities` (its bond set or
    L^-1 changed since F_last, or it has none) sums the velocities instead; the
    pass clears the flag.

    The stress is the material's: `model[mat]` picks one of the table's kernels
    (materials.base.MaterialModel.kernel), compiled in by the DISPATCH line."""
    every = len(rows) == 0
    count = n if every else len(rows)
    for chunk in prange((count + CHUNK - 1) // CHUNK):
        work = np.empty((10, 3, 3))
        Fr, Fdot, P, Fnew, material_work = work[0], work[1], work[2], work[3], work[4:]
        for r in range(chunk * CHUNK, min(count, (chunk + 1) * CHUNK)):
            i = r if every else rows[r]
            # at dt 0 (setup, restore) the material update reads no rate
            sum_velocities = need_rate and dt > 0.0 and rate_from_velocities[i]
            # two inlined copies of one loop, each with `with_rate` fixed: one loop that
            # tests it inside ran the plain sum 6 % slower
            if sum_velocities:
                Fx, Fv = _bond_sums(x, v, X, volume, offsets, neighbours, damage, weighs_damage[i], gradient_weight,
                                    i, True)
                _store(Fv, Fr)
                matmul3_bt(Fr, Linv[i], Fdot)
            else:
                Fx, Fv = _bond_sums(x, v, X, volume, offsets, neighbours, damage, weighs_damage[i], gradient_weight,
                                    i, False)
            rate_from_velocities[i] = False
            _store(Fx, Fr)
            matmul3_bt(Fr, Linv[i], Fnew)
            for a in range(dim, 3):
                Fnew[a, a] = 1.0
            Fi = F[i]
            if need_rate and dt > 0.0 and not sum_velocities:
                inv_dt = 1.0 / dt
                for a in range(3):
                    for b in range(3):
                        Fdot[a, b] = (Fnew[a, b] - Fi[a, b]) * inv_dt
            for a in range(3):
                for b in range(3):
                    Fi[a, b] = Fnew[a, b]
            J[i] = det3(Fi)
            if not supported[i] or J[i] <= 0.0:
                # no support (or a mapping turned inside out across a crack), no stress:
                # the particle still moves and still touches. Element by element: a
                # slice is an array view, whose reference count the serial build keeps
                for a in range(3):
                    for b in range(3):
                        M[i, a, b] = 0.0
                        sigma[i, a, b] = 0.0
                stored_energy[i] = 0.0
                continue
            mat = material[i]
            stress_0(i, mat, Fi, Fdot, dt, axes, stiffness, params, deviator, state, sigma, sound_speed, stored_energy, P, material_work)  # DISPATCH
            matmul3(P, Linv[i], M[i])
