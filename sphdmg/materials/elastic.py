"""St Venant-Kirchhoff elasticity, isotropic and orthotropic, in one kernel.

Both models are the same law, S = C : E with E the Green-Lagrange strain, written
in the material axes of the particle: isotropic bodies simply have C isotropic
(and any axes). The 6x6 stiffness uses the Voigt order of sphdmg.voigt (11, 22,
33, 23, 13, 12) with engineering shear strains.
"""

from typing import Literal

import numpy as np
from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from .._jit import jit
from ..core.linalg import det3, matmul3, matmul3_at, matmul3_bt
from ..deck.models import Model, PositiveDensity, PositivePressure, Real
from ..voigt import VOIGT_COLUMN, VOIGT_ROW
from .base import MaterialModel


# ---------------------------------------------------------------- deck


class LinearElastic(Model):
    """Isotropic St Venant-Kirchhoff."""

    model: Literal["linear_elastic"]
    density: PositiveDensity
    youngs_modulus: PositivePressure
    poisson_ratio: Real = Field(gt=-1.0, lt=0.5)
    notes: str | None = None


class OrthotropicElastic(Model):
    """St Venant-Kirchhoff in the material axes a, b, c of a body or ply."""

    model: Literal["orthotropic_elastic"]
    density: PositiveDensity
    e1: PositivePressure
    e2: PositivePressure
    e3: PositivePressure
    g12: PositivePressure
    g13: PositivePressure
    g23: PositivePressure
    nu12: Real
    nu13: Real
    nu23: Real
    notes: str | None = None

    @model_validator(mode="after")
    def _positive_definite(self):
        eig = np.linalg.eigvalsh(orthotropic_stiffness(self))
        if not np.all(eig > 0):
            raise PydanticCustomError(
                "orthotropic", "the engineering constants give a stiffness that is not positive definite (check nu12, nu13, nu23)"
            )
        return self


# ---------------------------------------------------------------- stiffness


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


@jit(inline=True)
def stress(i, mat, F, Fdot, dt, axes, stiffness, params, deviator, state, sigma, sound_speed, stored_energy, P, work):
    """The deformation pass's call (materials.base.MaterialModel.kernel)."""
    stored_energy[i] = svk_stress(F, axes[i], stiffness[mat], P, sigma[i], work)


def _orthotropic_modulus(m) -> float:
    # one scalar per particle scales the hourglass springs of every direction
    return (m.e1 * m.e2 * m.e3) ** (1.0 / 3.0)


MODELS = (
    MaterialModel("linear_elastic", LinearElastic, stress,
                  stiffness=lambda m: isotropic_stiffness(m.youngs_modulus, m.poisson_ratio),
                  hourglass_modulus=lambda m: m.youngs_modulus),
    MaterialModel("orthotropic_elastic", OrthotropicElastic, stress, stiffness=orthotropic_stiffness,
                  hourglass_modulus=_orthotropic_modulus, needs_axes=True),
)
