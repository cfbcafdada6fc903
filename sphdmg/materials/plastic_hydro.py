"""Elastic-plastic-hydrodynamic material: J2 deviator + Mie-Grueneisen pressure.

The Cauchy stress is sigma = s - p I. The deviator s follows the Jaumann rate
s' = 2 G dev(D) + W s - s W and is returned radially to the yield surface
sqrt(3/2 s:s) = Y0 + H eps_p (linear hardening). The pressure comes from the
equation of state in the form p = A(J) + B(J) E, E the internal energy per unit
reference volume, so that the energy equation can be closed implicitly in E:

- ``mie_gruneisen`` (Steinberg's form, as LS-DYNA's *EOS_GRUNEISEN), mu = 1/J - 1:
  mu > 0:  A = rho0 C0^2 mu [1 + (1 - G0/2) mu - b/2 mu^2] / [1 - (S1-1) mu - S2 mu^2/(mu+1) - S3 mu^3/(mu+1)^2]^2
  mu <= 0: A = rho0 C0^2 mu;   B = G0 + b mu in both.
- ``linear``: A = K mu, B = 0 (for tests).

Parameters are packed in one float64 row per material (see PARAMS).
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field

from .._jit import jit
from ..core.linalg import inv3, matmul3, matmul3_bt
from ..deck.models import Model, PositiveDensity, PositivePressure, Real, quantity
from .base import INTERNAL_ENERGY, PLASTIC_STRAIN, PRESSURE, SOUND_SPEED, VOLUME_RATIO, MaterialModel
from .elastic import isotropic_stiffness

# ---------------------------------------------------------------- deck


class MieGruneisenEOS(Model):
    """Mie-Grueneisen in Steinberg's form: Us = C0 + S1 up + S2 up^2/Us + S3 up^3/Us^2,
    Grueneisen gamma0 with first-order volume correction b."""

    type: Literal["mie_gruneisen"]
    c0: quantity("velocity", gt=0)
    s1: Real = 0.0
    s2: Real = 0.0
    s3: Real = 0.0
    gamma0: Real = 0.0
    b: Real = 0.0


class LinearEOS(Model):
    """p = K (1/J - 1): a linear pressure for tests."""

    type: Literal["linear"]
    bulk_modulus: PositivePressure


EOSModel = Annotated[Union[MieGruneisenEOS, LinearEOS], Field(discriminator="type")]


class ElasticPlasticHydro(Model):
    """J2 plasticity with radial return and linear hardening (Jaumann rate for the
    deviator) over an equation of state for the pressure."""

    model: Literal["elastic_plastic_hydro"]
    density: PositiveDensity
    shear_modulus: PositivePressure
    yield_stress: quantity("pressure", ge=0) = Field(description="initial yield stress Y0 (0: no deviatoric strength)")
    hardening_modulus: quantity("pressure", ge=0) = 0.0
    eos: EOSModel
    notes: str | None = None


# ---------------------------------------------------------------- parameters

# column of each parameter in a material's row
RHO0, SHEAR, YIELD, HARDENING, EOS, C0, S1, S2, S3, GAMMA0, B, BULK = range(12)
N_PARAMS = 12
EOS_MIE_GRUNEISEN, EOS_LINEAR = 0, 1


def pack(material) -> np.ndarray:
    """A deck material (elastic_plastic_hydro) -> its parameter row."""
    p = np.zeros(N_PARAMS)
    p[RHO0], p[SHEAR] = material.density, material.shear_modulus
    p[YIELD], p[HARDENING] = material.yield_stress, material.hardening_modulus
    eos = material.eos
    if eos.type == "mie_gruneisen":
        p[EOS] = EOS_MIE_GRUNEISEN
        p[C0], p[S1], p[S2], p[S3], p[GAMMA0], p[B] = eos.c0, eos.s1, eos.s2, eos.s3, eos.gamma0, eos.b
        p[BULK] = material.density * eos.c0**2
    else:
        p[EOS] = EOS_LINEAR
        p[BULK] = eos.bulk_modulus
    return p


def bulk_modulus(material) -> float:
    return float(pack(material)[BULK])


@jit(inline=True)
def eos_terms(J, prm):
    """(A, B) of p = A + B E at volume ratio J."""
    mu = 1.0 / J - 1.0
    if prm[EOS] == EOS_LINEAR:
        return prm[BULK] * mu, 0.0
    rho_c2 = prm[RHO0] * prm[C0] * prm[C0]
    g0, b = prm[GAMMA0], prm[B]
    if mu <= 0.0:
        return rho_c2 * mu, g0 + b * mu
    mu_J = mu * J  # mu / (mu + 1), without another division
    den = 1.0 - mu * ((prm[S1] - 1.0) + prm[S2] * mu_J + prm[S3] * mu_J * mu_J)
    return rho_c2 * mu * (1.0 + (1.0 - 0.5 * g0) * mu - 0.5 * b * mu * mu) / (den * den), g0 + b * mu


@jit(inline=True)
def _advance(J, Finv, Fdot, dt, prm, s, state, l):
    """The deviator and the state over dt, J = det F."""
    matmul3(Fdot, Finv, l)
    G = prm[SHEAR]
    # D = sym l, W = skew l; s stays symmetric, and W s - s W = W s + (W s)^T
    third_trace = (l[0, 0] + l[1, 1] + l[2, 2]) / 3.0
    d00, d11, d22 = l[0, 0], l[1, 1], l[2, 2]
    d01, d02, d12 = 0.5 * (l[0, 1] + l[1, 0]), 0.5 * (l[0, 2] + l[2, 0]), 0.5 * (l[1, 2] + l[2, 1])
    w01, w02, w12 = 0.5 * (l[0, 1] - l[1, 0]), 0.5 * (l[0, 2] - l[2, 0]), 0.5 * (l[1, 2] - l[2, 1])
    o00, o11, o22, o01, o02, o12 = s[0, 0], s[1, 1], s[2, 2], s[0, 1], s[0, 2], s[1, 2]
    # Q = W s, W = [[0, w01, w02], [-w01, 0, w12], [-w02, -w12, 0]]
    q00 = w01 * o01 + w02 * o02
    q11 = -w01 * o01 + w12 * o12
    q22 = -w02 * o02 - w12 * o12
    q01 = w01 * o11 + w02 * o12
    q10 = -w01 * o00 + w12 * o02
    q02 = w01 * o12 + w02 * o22
    q20 = -w02 * o00 - w12 * o01
    q12 = -w01 * o02 + w12 * o22
    q21 = -w02 * o01 - w12 * o11
    two_G = 2.0 * G
    n00 = o00 + dt * (two_G * (d00 - third_trace) + 2.0 * q00)
    n11 = o11 + dt * (two_G * (d11 - third_trace) + 2.0 * q11)
    n22 = o22 + dt * (two_G * (d22 - third_trace) + 2.0 * q22)
    n01 = o01 + dt * (two_G * d01 + q01 + q10)
    n02 = o02 + dt * (two_G * d02 + q02 + q20)
    n12 = o12 + dt * (two_G * d12 + q12 + q21)
    # radial return to sqrt(3/2 s:s) = Y0 + H eps_p
    ss = n00 * n00 + n11 * n11 + n22 * n22 + 2.0 * (n01 * n01 + n02 * n02 + n12 * n12)
    equivalent = np.sqrt(1.5 * ss)
    Y = prm[YIELD] + prm[HARDENING] * state[PLASTIC_STRAIN]
    if equivalent > Y:
        dep = (equivalent - Y) / (3.0 * G + prm[HARDENING])
        scale = (Y + prm[HARDENING] * dep) / equivalent
        n00, n11, n22, n01, n02, n12 = n00 * scale, n11 * scale, n22 * scale, n01 * scale, n02 * scale, n12 * scale
        state[PLASTIC_STRAIN] += dep
    s[0, 0], s[1, 1], s[2, 2] = n00, n11, n22
    s[0, 1] = s[1, 0] = n01
    s[0, 2] = s[2, 0] = n02
    s[1, 2] = s[2, 1] = n12
    # energy per reference volume: deviatoric work with the mid-step deviator,
    # pressure work -1/2 (p_old + p_new) dJ solved for p_new = A + B E_new
    dev_work = 0.5 * ((o00 + n00) * d00 + (o11 + n11) * d11 + (o22 + n22) * d22
                      + 2.0 * ((o01 + n01) * d01 + (o02 + n02) * d02 + (o12 + n12) * d12))
    dev_work *= J * dt
    A, B = eos_terms(J, prm)
    dJ = J - state[VOLUME_RATIO]
    E = (state[INTERNAL_ENERGY] + dev_work - 0.5 * (state[PRESSURE] + A) * dJ) / (1.0 + 0.5 * B * dJ)
    p = A + B * E
    state[INTERNAL_ENERGY], state[PRESSURE], state[VOLUME_RATIO] = E, p, J
    # sound speed for the time step and the viscosity: (K + 4/3 G) / rho, K = -J dp/dJ.
    # A forward difference, off by about 1e-6: the analytic slope is no faster, and
    # the time step it changes by that much moves the 1D spall (docs/decisions.md)
    h = 1e-6
    A2, B2 = eos_terms(J * (1.0 + h), prm)
    K = -((A2 + B2 * E) - p) / h
    state[SOUND_SPEED] = np.sqrt((max(K, 0.0) + 4.0 / 3.0 * G) * J / prm[RHO0])


# Inlined into the deformation pass: called, the row views it takes cost as much as
# its arithmetic (on the bench scene 2.7 ns a bond called, 2.2 inlined)
@jit(inline=True)
def update(F, Fdot, dt, prm, s, state, sigma_out, P_out, work):
    """Advance particle stress over dt. `s` (3x3 deviator) is updated in place;
    state is the particle's row of material_state (materials.base: plastic strain,
    internal energy E per ref volume, pressure, J of the last update, sound speed). Writes Cauchy sigma and first Piola-Kirchhoff P.
    `work` is caller-owned (>= 2, 3, 3) scratch, so that a particle loop allocates nothing.

    dt = 0 (setup, restore) advances nothing and rebuilds sigma and P from the state
    as it is: the pressure is the one of the last update, before the step's viscous
    heat, so a restored run's first forces are those of the run that wrote it."""
    Finv = work[0]
    J = inv3(F, Finv)
    if dt > 0.0:
        _advance(J, Finv, Fdot, dt, prm, s, state, work[1])
    p = state[PRESSURE]
    for a in range(3):
        for b in range(3):
            sigma_out[a, b] = s[a, b] - (p if a == b else 0.0)
    # P = J sigma F^-T
    matmul3_bt(sigma_out, Finv, P_out)
    for a in range(3):
        for b in range(3):
            P_out[a, b] *= J
    return state[INTERNAL_ENERGY]


@jit(inline=True)
def stress(i, mat, F, Fdot, dt, axes, stiffness, params, deviator, state, sigma, sound_speed, stored_energy, P, work):
    """The deformation pass's call (materials.base.MaterialModel.kernel)."""
    stored_energy[i] = update(F, Fdot, dt, params[mat], deviator[i], state[i], sigma[i], P, work)
    sound_speed[i] = state[i, SOUND_SPEED]


def initial_stiffness(material) -> np.ndarray:
    """The isotropic stiffness of the initial elastic response, K from the EOS."""
    K, G = bulk_modulus(material), material.shear_modulus
    return isotropic_stiffness(9.0 * K * G / (3.0 * K + G), (3.0 * K - 2.0 * G) / (2.0 * (3.0 * K + G)))


def youngs_modulus(material) -> float:
    K, G = bulk_modulus(material), material.shear_modulus
    return 9.0 * K * G / (3.0 * K + G)


MODELS = (MaterialModel("elastic_plastic_hydro", ElasticPlasticHydro, stress, stiffness=initial_stiffness,
                        hourglass_modulus=youngs_modulus, parameters=pack, rate_form=True),)
