"""The elastic-plastic-hydrodynamic particle update (sphdmg.materials.plastic_hydro)
against the formulas it integrates, written out again in numpy."""

import numpy as np
import pytest

from oracles.hugoniot import AL6061_T6, PMMA, MieGruneisen
from sphdmg.materials import plastic_hydro as ph

# a made-up EOS with both curvature terms, which the Al and PMMA rows lack in part
CURVED = MieGruneisen(8930.0, 3940.0, 1.489, 0.6, 0.3, 2.02, 0.47)


def _params(eos: MieGruneisen, shear=27.6e9, yield_stress=0.29e9, hardening=1e9):
    p = np.zeros(ph.N_PARAMS)
    p[ph.RHO0], p[ph.SHEAR], p[ph.YIELD], p[ph.HARDENING] = eos.rho0, shear, yield_stress, hardening
    p[ph.EOS] = ph.EOS_MIE_GRUNEISEN
    p[ph.C0], p[ph.S1], p[ph.S2], p[ph.S3], p[ph.GAMMA0], p[ph.B] = eos.c0, eos.s1, eos.s2, eos.s3, eos.gamma0, eos.b
    p[ph.BULK] = eos.bulk_modulus
    return p


def _update(F, Fdot, dt, prm, deviator, state):
    s, st = deviator.copy(), state.copy()
    sigma, P = np.zeros((3, 3)), np.zeros((3, 3))
    energy = ph.update(F, Fdot, dt, prm, s, st, sigma, P, np.zeros((2, 3, 3)))
    return s, st, sigma, P, energy


@pytest.mark.parametrize("eos", [AL6061_T6.eos, PMMA.eos, CURVED], ids=["Al", "PMMA", "curved"])
@pytest.mark.parametrize("J", [0.8, 0.97, 1.0, 1.03])
def test_pressure_and_sound_speed_follow_the_eos(eos, J):
    """p = A + B E from the EOS, to round-off, and the sound speed from K = -J dp/dJ
    at constant E: the analytic derivative of tests/oracles/hugoniot.py, which the
    update takes as a forward difference over 1e-6 of J (errors up to 1.4e-6)."""
    prm = _params(eos)
    E = 3e7
    F = np.diag([J, 1.0, 1.0])
    state = np.array([0.0, E, eos.pressure(J, E), J, 0.0])  # no volume change in this update
    s, st, sigma, P, energy = _update(F, np.zeros((3, 3)), 1e-9, prm, np.zeros((3, 3)), state)
    assert st[2] == pytest.approx(eos.pressure(J, E), rel=1e-12, abs=1e-3)
    assert energy == st[1] == pytest.approx(E, rel=1e-14)
    K = -J * eos.dp_dJ(J, E)
    assert st[4] == pytest.approx(np.sqrt((K + 4.0 / 3.0 * prm[ph.SHEAR]) * J / eos.rho0), rel=2e-6)
    assert np.allclose(sigma, -st[2] * np.eye(3), rtol=0, atol=1e-6)
    assert np.allclose(P, J * sigma @ np.linalg.inv(F).T, rtol=1e-14, atol=0)


def _jaumann_step(s, l, G, dt):
    D, W = 0.5 * (l + l.T), 0.5 * (l - l.T)
    return s + dt * (2 * G * (D - np.trace(D) / 3 * np.eye(3)) + W @ s - s @ W)


def test_the_deviator_follows_the_jaumann_rate_below_yield():
    rng = np.random.default_rng(3)
    prm = _params(AL6061_T6.eos, yield_stress=1e12)
    F = np.eye(3) + 0.02 * rng.standard_normal((3, 3))
    Fdot = 1e4 * rng.standard_normal((3, 3))
    s0 = 1e8 * rng.standard_normal((3, 3))
    s0 = 0.5 * (s0 + s0.T)
    s0 -= np.trace(s0) / 3 * np.eye(3)
    dt = 1e-8
    state = np.array([0.0, 0.0, 0.0, 1.0, 0.0])
    s, *_ = _update(F, Fdot, dt, prm, s0, state)
    expected = _jaumann_step(s0, Fdot @ np.linalg.inv(F), prm[ph.SHEAR], dt)
    assert np.abs(s - expected).max() < 1e-12 * np.abs(expected).max()
    assert (s == s.T).all()


def test_a_pure_spin_rotates_the_deviator_without_changing_its_norm():
    """l = W, skew: the Jaumann rate only rotates s, so s:s is kept to first order in dt."""
    prm = _params(AL6061_T6.eos, yield_stress=1e12)
    s0 = np.diag([2e8, -1e8, -1e8])
    spin = 1e5  # rad/s about z
    Fdot = np.array([[0.0, -spin, 0.0], [spin, 0.0, 0.0], [0.0, 0.0, 0.0]])
    dt = 1e-9
    s, *_ = _update(np.eye(3), Fdot, dt, prm, s0, np.array([0.0, 0.0, 0.0, 1.0, 0.0]))
    assert s[0, 1] == pytest.approx(spin * dt * (-1e8 - 2e8) * -1, rel=1e-12)
    assert np.sum(s * s) == pytest.approx(np.sum(s0 * s0), rel=(spin * dt) ** 2 * 10)


def test_radial_return_lands_on_the_hardened_yield_surface():
    prm = _params(AL6061_T6.eos, yield_stress=0.29e9, hardening=1e9)
    G, H, Y = prm[ph.SHEAR], prm[ph.HARDENING], prm[ph.YIELD]
    Fdot = np.diag([1e5, -0.5e5, -0.5e5])  # isochoric stretch, a trial stress far above yield
    dt = 1e-7
    s, st, *_ = _update(np.eye(3), Fdot, dt, prm, np.zeros((3, 3)), np.array([0.0, 0.0, 0.0, 1.0, 0.0]))
    trial = np.sqrt(1.5) * 2 * G * dt * np.linalg.norm(np.diag([1e5, -0.5e5, -0.5e5]))
    assert st[0] == pytest.approx((trial - Y) / (3 * G + H), rel=1e-12)
    assert np.sqrt(1.5 * np.sum(s * s)) == pytest.approx(Y + H * st[0], rel=1e-12)
