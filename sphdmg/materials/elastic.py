"""St Venant-Kirchhoff elasticity, isotropic and orthotropic, in one kernel.

Both models are the same law, S = C : E with E the Green-Lagrange strain, written
in the material axes of the particle: isotropic bodies simply have C isotropic
(and any axes). The 6x6 stiffness uses Voigt order 11, 22, 33, 23, 13, 12 with
engineering shear strains.
"""

import numpy as np

from .._jit import jit
from ..core.linalg import det3, matmul3, matmul3_at, matmul3_bt


# Voigt index -> tensor (row, column), order 11 22 33 23 13 12
VOIGT_ROW, VOIGT_COLUMN = (0, 1, 2, 1, 0, 0), (0, 1, 2, 2, 2, 1)


def isotropic_stiffness(youngs_modulus: float, poisson_ratio: float) -> np.ndarray:
    E, nu = youngs_modulus, poisson_ratio
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    C = np.zeros((6, 6))
    C[:3, :3] = lam
    C[[0, 1, 2], [0, 1, 2]] = lam + 2 * mu
    C[[3, 4, 5], [3, 4, 5]] = mu
    return C


def orthotropic_stiffness(m) -> np.ndarray:
    """C from engineering constants (E1..3, G12, G13, G23, nu12, nu13, nu23)."""
    S = np.zeros((6, 6))
    S[0, 0], S[1, 1], S[2, 2] = 1 / m.e1, 1 / m.e2, 1 / m.e3
    S[0, 1] = S[1, 0] = -m.nu12 / m.e1
    S[0, 2] = S[2, 0] = -m.nu13 / m.e1
    S[1, 2] = S[2, 1] = -m.nu23 / m.e2
    S[3, 3], S[4, 4], S[5, 5] = 1 / m.g23, 1 / m.g13, 1 / m.g12
    return np.linalg.inv(S)


@jit
def svk_stress(F, R, C, P_out, sigma_out, work):
    """First Piola-Kirchhoff P and Cauchy sigma for deformation gradient F.

    R holds the material axes a, b, c as rows (global -> material), C the 6x6
    stiffness in those axes. Returns the strain energy per reference volume,
    1/2 S : E. `work` is caller-owned (>= 4, 3, 3) scratch, so that a particle
    loop allocates nothing.
    """
    E, RE, Em = work[0], work[1], work[2]
    matmul3_at(F, F, E)
    for a in range(3):
        E[a, a] -= 1.0
    for a in range(3):
        for b in range(3):
            E[a, b] *= 0.5
    # strain in material axes, E' = R E R^T
    matmul3(R, E, RE)
    matmul3_bt(RE, R, Em)
    eps = (Em[0, 0], Em[1, 1], Em[2, 2], 2.0 * Em[1, 2], 2.0 * Em[0, 2], 2.0 * Em[0, 1])
    Sm = work[3]  # second Piola-Kirchhoff in material axes
    energy = 0.0
    for a in range(6):
        acc = 0.0
        for b in range(6):
            acc += C[a, b] * eps[b]
        energy += 0.5 * acc * eps[a]
        Sm[VOIGT_ROW[a], VOIGT_COLUMN[a]] = Sm[VOIGT_COLUMN[a], VOIGT_ROW[a]] = acc
    S = E  # reuse: S = R^T S' R
    matmul3_at(R, Sm, RE)
    matmul3(RE, R, S)
    matmul3(F, S, P_out)
    J = det3(F)
    matmul3_bt(P_out, F, sigma_out)
    for a in range(3):
        for b in range(3):
            sigma_out[a, b] /= J
    return energy
