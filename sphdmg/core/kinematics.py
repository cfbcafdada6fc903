"""Reference correction L, deformation gradient F and the stress at each particle.

Bonds at damage 1 have left the particle: they count neither in L nor in F, so a
crack face becomes a free surface of the corrected gradient.
"""

import numpy as np
from numba import prange

from .._jit import jit
from ..materials.elastic import svk_stress
from ..materials.plastic_hydro import update as plastic_hydro_update
from .linalg import det3, inv3, matmul3, matmul3_bt, symmetric_eigen_extremes

# A particle whose correction matrix is this close to singular has lost the
# support that defines F (too few intact bonds, or all on one line/plane) ...
SINGULAR_DET = 1e-6
# ... and so has one left with less than this fraction of its reference bonds:
# its F would rest on a few neighbours across a crack and can invert ...
MIN_INTACT_FRACTION = 0.1
# ... and one whose L has an eigenvalue below this (1 with full support, 0.5 at a
# face, 0.175 at the corner of a cube): L^-1 would amplify any motion along that
# direction, and in a spall zone such particles reached 30 GPa (eigenvalues 0.01-0.05).
MIN_EIGENVALUE = 0.1


@jit(parallel=True)
def correction(X, volume, offsets, neighbours, damage, gradient_weight, dim, n, Linv, supported, rows):
    """Linv_i = (sum_j V_j grad W_ij (x) X_ji)^-1 over intact bonds, for the real
    particles flagged in `rows` (those whose bond set changed)."""
    for i in prange(n):
        if not rows[i]:
            continue
        L = np.zeros((3, 3))
        intact = 0
        for k in range(offsets[i], offsets[i + 1]):
            if damage[k] >= 1.0:
                continue
            intact += 1
            j = neighbours[k]
            d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
            s = volume[j] * gradient_weight[k]
            g = (s * d0, s * d1, s * d2)
            for a in range(3):
                L[a, 0] += g[a] * d0
                L[a, 1] += g[a] * d1
                L[a, 2] += g[a] * d2
        for a in range(dim, 3):
            L[a, a] = 1.0
        det = inv3(L, Linv[i])
        enough = intact >= max(dim, MIN_INTACT_FRACTION * (offsets[i + 1] - offsets[i]))
        supported[i] = det > SINGULAR_DET and enough and symmetric_eigen_extremes(L)[0] > MIN_EIGENVALUE
        if not supported[i]:
            Linv[i, :, :] = 0.0


MODEL_ELASTIC, MODEL_PLASTIC_HYDRO = 0, 1


ZERO_3X3 = (0.0,) * 9


@jit(inline=True)
def _add_outer(A, u0, u1, u2, g0, g1, g2):
    """A + u (x) g, a 3x3 held as a 9-tuple (row-major) so that it stays in registers."""
    return (A[0] + u0 * g0, A[1] + u0 * g1, A[2] + u0 * g2,
            A[3] + u1 * g0, A[4] + u1 * g1, A[5] + u1 * g2,
            A[6] + u2 * g0, A[7] + u2 * g1, A[8] + u2 * g2)


@jit(inline=True)
def _bond_sums(x, v, X, volume, offsets, neighbours, damage, gradient_weight, i, with_rate):
    """sum_j (x_j - x_i) (x) V_j grad W_ij over the intact bonds of row i, and the
    same with v when `with_rate` (zero otherwise)."""
    Fx = Fv = ZERO_3X3
    for k in range(offsets[i], offsets[i + 1]):
        if damage[k] >= 1.0:
            continue
        j = neighbours[k]
        s = volume[j] * gradient_weight[k]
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
def deformation_and_stress(x, v, X, volume, offsets, neighbours, damage, gradient_weight, dim, n, dt, Linv, supported,
                           material, model, stiffness, params, axes, rate_from_velocities,
                           F, J, M, sigma, deviator, state, stored_energy, sound_speed, need_rate):
    """F_i (and its rate when a rate-form material needs it), J_i, Cauchy sigma_i,
    M_i = P_i Linv_i (what the force pass needs) and the energy stored per
    reference volume (elastic strain energy, or internal energy), for every real
    particle. Writes row i only.

    The rate is the change of F over the step, (F - F_last) / dt: the drift moved
    every particle, ghosts included, by dt times the velocity the rate would sum,
    so on the same bonds and L^-1 the two are one sum, and the difference skips a
    second pass over the bonds. A row in `rate_from_velocities` (its bond set or
    L^-1 changed since F_last, or it has none) sums the velocities instead; the
    pass clears the flag."""
    for chunk in prange((n + CHUNK - 1) // CHUNK):
        work = np.empty((10, 3, 3))
        Fr, Fdot, P, Fnew, material_work = work[0], work[1], work[2], work[3], work[4:]
        for i in range(chunk * CHUNK, min(n, (chunk + 1) * CHUNK)):
            # at dt 0 (setup, restore) the material update reads no rate
            sum_velocities = need_rate and dt > 0.0 and rate_from_velocities[i]
            # two inlined copies of one loop, each with `with_rate` fixed: one loop that
            # tests it inside ran the plain sum 6 % slower
            if sum_velocities:
                Fx, Fv = _bond_sums(x, v, X, volume, offsets, neighbours, damage, gradient_weight, i, True)
                _store(Fv, Fr)
                matmul3_bt(Fr, Linv[i], Fdot)
            else:
                Fx, Fv = _bond_sums(x, v, X, volume, offsets, neighbours, damage, gradient_weight, i, False)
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
            if model[mat] == MODEL_PLASTIC_HYDRO:
                stored_energy[i] = plastic_hydro_update(Fi, Fdot, dt, params[mat], deviator[i], state[i], sigma[i], P,
                                                        material_work)
                sound_speed[i] = state[i, 4]
            else:
                stored_energy[i] = svk_stress(Fi, axes[i], stiffness[mat], P, sigma[i], material_work)
            matmul3(P, Linv[i], M[i])
