"""Reference correction L, deformation gradient F and the stress at each particle.

Bonds at damage 1 have left the particle: they count neither in L nor in F, so a
crack face becomes a free surface of the corrected gradient.
"""

import numpy as np
from numba import prange

from .._jit import jit
from ..materials.elastic import svk_stress
from .kernel import dw_dr
from .linalg import det3, inv3, matmul3, matmul3_bt

# A particle whose correction matrix is this close to singular has lost the
# support that defines F (too few intact bonds, or all on one line/plane).
SINGULAR_DET = 1e-6


@jit(parallel=True)
def correction(X, volume, offsets, neighbours, damage, h, dim, n, Linv, supported):
    """Linv_i = (sum_j V_j grad W_ij (x) X_ji)^-1 over intact bonds, for real particles."""
    for i in prange(n):
        L = np.zeros((3, 3))
        for k in range(offsets[i], offsets[i + 1]):
            if damage[k] >= 1.0:
                continue
            j = neighbours[k]
            d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
            r = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            s = -volume[j] * dw_dr(r, h[i], dim) / r
            g = (s * d0, s * d1, s * d2)
            for a in range(3):
                L[a, 0] += g[a] * d0
                L[a, 1] += g[a] * d1
                L[a, 2] += g[a] * d2
        for a in range(dim, 3):
            L[a, a] = 1.0
        det = inv3(L, Linv[i])
        supported[i] = det > SINGULAR_DET
        if not supported[i]:
            Linv[i, :, :] = 0.0


@jit(parallel=True)
def deformation_and_stress(x, X, volume, offsets, neighbours, damage, h, dim, n,
                           Linv, supported, material, stiffness, axes, F, J, M, sigma, strain_energy):
    """F_i, J_i = det F_i, Cauchy sigma_i, M_i = P_i Linv_i (what the force pass
    needs) and the strain energy density, for every real particle. Writes row i only."""
    for i in prange(n):
        Fr = np.zeros((3, 3))
        for k in range(offsets[i], offsets[i + 1]):
            if damage[k] >= 1.0:
                continue
            j = neighbours[k]
            d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
            r = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            s = -volume[j] * dw_dr(r, h[i], dim) / r
            g0, g1, g2 = s * d0, s * d1, s * d2
            for a in range(3):
                dxa = x[j, a] - x[i, a]
                Fr[a, 0] += dxa * g0
                Fr[a, 1] += dxa * g1
                Fr[a, 2] += dxa * g2
        Fi = F[i]
        matmul3_bt(Fr, Linv[i], Fi)
        for a in range(dim, 3):
            Fi[a, a] = 1.0
        J[i] = det3(Fi)
        if not supported[i]:
            # no support, no stress: the particle still moves and still touches
            M[i, :, :] = 0.0
            sigma[i, :, :] = 0.0
            strain_energy[i] = 0.0
            continue
        P = np.empty((3, 3))
        strain_energy[i] = svk_stress(Fi, axes[i], stiffness[material[i]], P, sigma[i])
        matmul3(P, Linv[i], M[i])
