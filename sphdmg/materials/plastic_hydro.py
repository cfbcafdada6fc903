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

import numpy as np

from .._jit import jit
from ..core.linalg import inv3, matmul3, matmul3_bt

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


@jit
def eos_terms(J, prm):
    """(A, B) of p = A + B E at volume ratio J."""
    mu = 1.0 / J - 1.0
    if prm[EOS] == EOS_LINEAR:
        return prm[BULK] * mu, 0.0
    rho_c2 = prm[RHO0] * prm[C0] * prm[C0]
    g0, b = prm[GAMMA0], prm[B]
    if mu > 0.0:
        den = 1.0 - (prm[S1] - 1.0) * mu - prm[S2] * mu * mu / (mu + 1.0) - prm[S3] * mu**3 / (mu + 1.0) ** 2
        A = rho_c2 * mu * (1.0 + (1.0 - 0.5 * g0) * mu - 0.5 * b * mu * mu) / (den * den)
    else:
        A = rho_c2 * mu
    return A, g0 + b * mu


@jit
def update(F, Fdot, dt, prm, s, state, sigma_out, P_out, work):
    """Advance particle stress over dt. `s` (3x3 deviator) is updated in place;
    state = [plastic strain, internal energy E per ref volume, pressure, J of the
    last update, sound speed]. Writes Cauchy sigma and first Piola-Kirchhoff P.
    `work` is caller-owned (>= 4, 3, 3) scratch, so that a particle loop allocates nothing."""
    Finv, l, s_old, ds = work[0], work[1], work[2], work[3]
    J = inv3(F, Finv)
    matmul3(Fdot, Finv, l)
    G = prm[SHEAR]
    trD = l[0, 0] + l[1, 1] + l[2, 2]
    for a in range(3):
        for b in range(3):
            s_old[a, b] = s[a, b]
    for a in range(3):
        for b in range(3):
            D = 0.5 * (l[a, b] + l[b, a])
            dev = D - (trD / 3.0 if a == b else 0.0)
            acc = 2.0 * G * dev
            # Jaumann: + W s - s W with W = skew(l)
            for c in range(3):
                acc += 0.5 * (l[a, c] - l[c, a]) * s_old[c, b] - s_old[a, c] * 0.5 * (l[c, b] - l[b, c])
            ds[a, b] = acc
    for a in range(3):
        for b in range(3):
            s[a, b] = s_old[a, b] + dt * ds[a, b]
    # radial return to sqrt(3/2 s:s) = Y0 + H eps_p
    ss = 0.0
    for a in range(3):
        for b in range(3):
            ss += s[a, b] * s[a, b]
    equivalent = np.sqrt(1.5 * ss)
    Y = prm[YIELD] + prm[HARDENING] * state[0]
    if equivalent > Y:
        dep = (equivalent - Y) / (3.0 * G + prm[HARDENING])
        scale = (Y + prm[HARDENING] * dep) / equivalent
        for a in range(3):
            for b in range(3):
                s[a, b] *= scale
        state[0] += dep
    # energy per reference volume: deviatoric work with the mid-step deviator,
    # pressure work -1/2 (p_old + p_new) dJ solved for p_new = A + B E_new
    dev_work = 0.0
    for a in range(3):
        for b in range(3):
            dev_work += 0.5 * (s_old[a, b] + s[a, b]) * 0.5 * (l[a, b] + l[b, a])
    dev_work *= J * dt
    A, B = eos_terms(J, prm)
    dJ = J - state[3]
    E = (state[1] + dev_work - 0.5 * (state[2] + A) * dJ) / (1.0 + 0.5 * B * dJ)
    p = A + B * E
    state[1], state[2], state[3] = E, p, J
    # sound speed for the time step and the viscosity: (K + 4/3 G) / rho, K = -J dp/dJ
    h = 1e-6
    A2, B2 = eos_terms(J * (1.0 + h), prm)
    K = -((A2 + B2 * E) - p) / h
    state[4] = np.sqrt((max(K, 0.0) + 4.0 / 3.0 * G) * J / prm[RHO0])
    for a in range(3):
        for b in range(3):
            sigma_out[a, b] = s[a, b] - (p if a == b else 0.0)
    # P = J sigma F^-T
    matmul3_bt(sigma_out, Finv, P_out)
    for a in range(3):
        for b in range(3):
            P_out[a, b] *= J
    return E

