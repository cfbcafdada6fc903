"""The Hugoniot oracle (tests/oracles/hugoniot.py): the EOS, Hugoniots, impedance match
and the flyer-plate facts of docs/architecture.md §8.2, and the converged reference gauge
histories in sphdmg/analysis/reference/."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sphdmg.analysis.reference import reference_history
from oracles.hugoniot import (
    AL6061_T6, PMMA, Material, MaterialState, MieGruneisen, State, acoustic_spall_tension,
    compression, flyer_plate_facts, impedance_match, release, riemann, shock, transmission,
)

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

GPA = 1e9
US = 1e-6
COPPER = Material("Cu OFHC", MieGruneisen(8930.0, 3940.0, 1.489, 0.0, 0.0, 2.02, 0.47), 47.7e9, 0.12e9)


def rel(a, b):
    return abs(a - b) / abs(b)


@pytest.fixture(scope="module")
def facts():
    return flyer_plate_facts()


def _gauge(name):
    return reference_history(name.removeprefix("flyer_plate_gauge_").removesuffix(".csv"))


def _mean(t, s, a, b):
    m = (t >= a) & (t <= b)
    return float(np.mean(s[m]))


def _first_below(t, s, level, after=0.0):
    """First time after `after` at which s falls below `level` (linear interpolation)."""
    k = np.nonzero((t > after) & (s < level))[0][0]
    f = (level - s[k - 1]) / (s[k] - s[k - 1])
    return float(t[k - 1] + f * (t[k] - t[k - 1]))


# ------------------------------------------------------------------ EOS and Hugoniot


@pytest.mark.parametrize("eos", [AL6061_T6.eos, PMMA.eos], ids=["Al", "PMMA"])
def test_eos_is_linear_for_small_strain(eos):
    K = eos.rho0 * eos.c0**2
    for mu in (1e-7, -1e-7, 1e-6):
        J = 1.0 / (1.0 + mu)
        assert eos.pressure(J, 0.0) == pytest.approx(K * mu, rel=1e-5)
    # the Grüneisen term: dp/dE = gamma0 + b mu
    assert eos.pressure(0.9, 1e6) - eos.pressure(0.9, 0.0) == pytest.approx((eos.gamma0 + eos.b / 9) * 1e6)


def test_dp_dJ_matches_finite_difference():
    for eos in (AL6061_T6.eos, PMMA.eos):
        for J, E in ((0.95, 2e7), (0.99, 1e6), (1.02, 1e5)):
            h = 1e-7
            fd = (eos.pressure(J + h, E) - eos.pressure(J - h, E)) / (2 * h)
            assert eos.dp_dJ(J, E) == pytest.approx(fd, rel=1e-6)


@pytest.mark.parametrize("gamma0,b", [(0.0, 0.0), (1.97, 0.48)])
def test_hugoniot_from_eos_is_the_linear_fit_when_s2_s3_vanish(gamma0, b):
    """Steinberg's cold term is Hugoniot-referenced: with S2 = S3 = 0 the EOS-derived
    principal Hugoniot is Us = C0 + S1 up exactly, with or without Gamma."""
    eos = MieGruneisen(2703.0, 5240.0, 1.40, 0.0, 0.0, gamma0, b)
    for up in (1.0, 152.0, 500.0, 1500.0):
        p, us, J = eos.hugoniot_at_up(up)
        assert rel(us, eos.c0 + eos.s1 * up) < 1e-9
        assert p == pytest.approx(eos.rho0 * us * up, rel=1e-12)
        assert J == pytest.approx(1 - up / us, rel=1e-12)


def test_pmma_hugoniot_is_steinbergs_implicit_fit_not_the_linear_one():
    eos = PMMA.eos
    for up in (50.0, 300.0, 800.0):
        _, us, _ = eos.hugoniot_at_up(up)
        assert rel(us, eos.steinberg_us(up)) < 1e-9  # Us = C0 + S1 up + S2 up^2/Us
    _, us, _ = eos.hugoniot_at_up(300.0)
    assert rel(us, eos.c0 + eos.s1 * 300.0) > 0.01  # the S2 term matters


def test_shock_jump_satisfies_rankine_hugoniot_and_eos():
    m = AL6061_T6
    hel, Ue = shock(m, State(0.0, 0.0), 0.995, +1)
    st, U = shock(m, hel, 0.97, +1)
    assert st.E - hel.E == pytest.approx(0.5 * (hel.sigma + st.sigma) * (st.J - hel.J), rel=1e-12)
    assert st.sigma == pytest.approx(-m.eos.pressure(st.J, st.E) + st.s, rel=1e-12)
    assert hel.sigma - st.sigma == pytest.approx(m.rho0 * U**2 * (hel.J - st.J), rel=1e-12)
    assert st.u - hel.u == pytest.approx(U * (hel.J - st.J), rel=1e-12)
    assert st.s == pytest.approx(-2 / 3 * m.yield_stress)


def test_two_wave_structure_and_hel():
    m = AL6061_T6
    waves = compression(m, State(0.0, 0.0), 0.98, +1)
    assert [w.kind for w in waves] == ["elastic shock", "plastic shock"]
    hel = waves[0].behind
    assert math.log(hel.J) == pytest.approx(-m.yield_stress / (2 * m.shear_modulus))
    assert hel.s == pytest.approx(-2 / 3 * m.yield_stress)
    assert rel(hel.sigma, m.hel_stress_linear) < 0.015  # nonlinear EOS: ~1 % above the linear formula
    assert rel(waves[0].speed, m.longitudinal_speed) < 0.01
    assert waves[1].speed < waves[0].speed
    # strong enough, the plastic shock overtakes the precursor: one shock
    assert [w.kind for w in compression(m, State(0.0, 0.0), 0.7, +1)] == ["plastic shock"]


def test_hydrodynamic_release_gives_twice_the_particle_velocity():
    """Free-surface approximation: releasing a weak shock to zero doubles up (to < 0.5 %)."""
    al = AL6061_T6.hydrodynamic()
    up = 152.0
    p, us, J = al.eos.hugoniot_at_up(up)
    behind = State(-p, up, J, 0.5 * p * (1 - J))
    free, waves = release(al, behind, +1, sigma=0.0)  # a right-going release from a back face...
    assert free.sigma == pytest.approx(0.0, abs=1.0)
    assert rel(up + (up - free.u), 2 * up) < 5e-3  # ...speeds the material by about up
    assert free.E > 0 and free.J > 1  # heated, hence expanded at zero stress


def test_elastic_plastic_release_reverses_the_deviator_first():
    m = AL6061_T6
    imp = impedance_match(m, m, 304.0)
    end, waves = release(m, imp.right, -1, sigma=-0.5 * GPA)
    assert [w.kind for w in waves] == ["elastic release", "plastic release"]
    # elastic over a strain range ln J = Y/G (the deviator from -2/3 Y to +2/3 Y); at 2.3 GPa
    # the modulus is higher than at the HEL, so the stress range is a little over 2 |sigma_HEL|
    assert math.log(waves[0].behind.J / imp.right.J) == pytest.approx(m.yield_stress / m.shear_modulus)
    elastic = waves[0].behind.sigma - imp.right.sigma
    assert 1.0 < elastic / (2 * abs(imp.right_waves[0].behind.sigma)) < 1.1
    assert end.s == pytest.approx(2 / 3 * m.yield_stress)
    assert waves[0].speed > waves[1].speed


# ------------------------------------------------------------------ impedance match


@pytest.mark.parametrize("material", [AL6061_T6.hydrodynamic(), AL6061_T6, COPPER], ids=["hydro", "Al", "Cu"])
def test_symmetric_impact_gives_half_the_velocity(material):
    imp = impedance_match(material, material, 304.0)
    assert abs(imp.u - 152.0) < 1e-9
    assert imp.left.sigma == pytest.approx(imp.right.sigma, rel=1e-12)


def test_symmetric_hydrodynamic_stress_is_rho0_us_up():
    al = AL6061_T6.hydrodynamic()
    imp = impedance_match(al, al, 304.0)
    assert -imp.sigma == pytest.approx(al.rho0 * (al.eos.c0 + al.eos.s1 * 152.0) * 152.0, rel=1e-10)


def test_asymmetric_hydrodynamic_impact_matches_both_hugoniots():
    cu, al = COPPER.hydrodynamic(), AL6061_T6.hydrodynamic()
    v = 500.0
    imp = impedance_match(cu, al, v)
    assert 0.5 * v < imp.u < v  # the denser flyer keeps more of its speed
    p_target = al.eos.hugoniot_at_up(imp.u)[0]
    p_flyer = cu.eos.hugoniot_at_up(v - imp.u)[0]
    assert -imp.sigma == pytest.approx(p_target, rel=1e-9)
    assert -imp.sigma == pytest.approx(p_flyer, rel=1e-9)


@pytest.mark.parametrize("strength", [False, True])
def test_asymmetric_impact_mirror_identity(strength):
    """A on B at v and B on A at v are one problem seen from two frames: u_AB = v - u_BA."""
    a, b = (COPPER, AL6061_T6) if strength else (COPPER.hydrodynamic(), AL6061_T6.hydrodynamic())
    v = 400.0
    ab, ba = impedance_match(a, b, v), impedance_match(b, a, v)
    assert ab.u == pytest.approx(v - ba.u, rel=1e-9)
    assert ab.sigma == pytest.approx(ba.sigma, rel=1e-9)


def test_strength_lowers_the_interface_velocity_of_an_asymmetric_impact():
    hydro = impedance_match(COPPER.hydrodynamic(), AL6061_T6.hydrodynamic(), 400.0)
    ep = impedance_match(COPPER, AL6061_T6, 400.0)
    assert [w.kind for w in ep.right_waves] == ["elastic shock", "plastic shock"]
    assert ep.sigma < hydro.sigma  # more compressive with the deviator


def test_transmission_into_stiffer_window_reshocks_the_target():
    pmma_hit = impedance_match(PMMA, PMMA, 600.0)
    into_al = transmission(pmma_hit.target, AL6061_T6)
    assert into_al.sigma < pmma_hit.sigma  # higher-impedance window: more compressive
    assert into_al.left_waves[0].kind == "shock"
    # the shocked state lies on the Hugoniot of the same material at rest: nothing reflects
    into_self = transmission(pmma_hit.target, PMMA)
    assert into_self.left_waves == ()
    assert into_self.sigma == pytest.approx(pmma_hit.sigma, rel=1e-9)


def test_transmission_into_softer_window_releases_the_target():
    al = impedance_match(AL6061_T6, AL6061_T6, 304.0)
    into_pmma = transmission(al.target, PMMA)
    assert al.sigma < into_pmma.sigma < 0
    assert [w.kind for w in into_pmma.left_waves] == ["elastic release", "plastic release"]
    assert into_pmma.left.u > al.u  # the release speeds the interface up


def test_acoustic_tension_without_strength_is_superposition():
    assert acoustic_spall_tension(-2.0e9, -0.7e9) == pytest.approx(1.3e9)


def test_riemann_of_equal_states_is_trivial():
    s, _ = shock(AL6061_T6, State(0.0, 0.0), 0.985, +1)
    r = riemann(MaterialState(AL6061_T6, s), MaterialState(AL6061_T6, s))
    assert r.u == pytest.approx(s.u, abs=1e-9)
    assert r.sigma == pytest.approx(s.sigma, rel=1e-9)


# ------------------------------------------------------------ the paper's flyer plate (docs/architecture.md §8.2)


def test_flyer_plate_window_stress_hydrodynamic(facts):
    assert rel(facts.window_hydro, -0.788 * GPA) < 5e-3


def test_flyer_plate_window_stress_elastic_plastic(facts):
    assert rel(facts.window, -0.768 * GPA) < 5e-3
    assert rel(facts.window_plateau, -0.768 * GPA) < 5e-3
    assert abs(facts.window) < abs(facts.window_hydro)  # strength lowers it, by ~2.5 %
    assert 0.015 < 1 - facts.window / facts.window_hydro < 0.035


def test_flyer_plate_precursor_and_arrivals(facts):
    assert rel(facts.window_precursor, -0.159 * GPA) < 0.03
    assert rel(facts.t_precursor, 1.62 * US) < 0.03
    assert rel(facts.t_plastic, 1.87 * US) < 0.03
    assert rel(facts.window_first_level, -0.757 * GPA) < 0.01
    assert facts.t_precursor < facts.t_reload < facts.t_plastic


def test_flyer_plate_mid_plane_tension(facts):
    assert facts.tension > 1.2 * GPA  # the marginal spall experiment: just above the strength
    assert rel(facts.tension_acoustic, 1.4 * GPA) < 0.05
    assert facts.tension < facts.tension_acoustic  # the bulk speed falls in tension


def test_flyer_plate_spall_plane(facts):
    sp = facts.spall
    assert rel(sp.heads_x, 5.4e-3) < 0.03  # acoustic: elastic release heads at c_L
    assert rel(sp.x, 4.75e-3) < 0.03  # characteristics + exact Riemann states
    assert rel(sp.t, 2.78 * US) < 0.01
    assert sp.x < sp.heads_x


# ------------------------------------------------------------------ the converged reference histories


def test_reference_plateau_matches_the_elastic_plastic_match(facts):
    t, s = _gauge("flyer_plate_gauge_no_spall.csv")
    plateau = _mean(t, s, 2.3 * US, 3.1 * US)
    assert rel(plateau, facts.window) < 5e-3
    assert rel(plateau, facts.window_plateau) < 2e-3
    assert rel(plateau, -0.768 * GPA) < 5e-3


def test_reference_precursor_and_arrival_times(facts):
    t, s = _gauge("flyer_plate_gauge_no_spall.csv")
    assert rel(_mean(t, s, 1.7 * US, 1.8 * US), facts.window_precursor) < 0.01
    assert rel(_mean(t, s, 1.90 * US, 2.05 * US), facts.window_first_level) < 0.01
    t_pre = _first_below(t, s, 0.5 * facts.window_precursor)
    t_pla = _first_below(t, s, 0.5 * (facts.window_reload + facts.window_first_level), after=t_pre)
    assert rel(t_pre, facts.t_precursor) < 0.01
    assert rel(t_pla, facts.t_plastic) < 0.01


def test_reference_spall_signal_arrival(facts):
    t, a = _gauge("flyer_plate_gauge_no_spall.csv")
    _, b = _gauge("flyer_plate_gauge_spall_cutoff.csv")
    k = np.nonzero(np.abs(a - b) > 0.01 * GPA)[0][0]
    assert rel(t[k], facts.t_spall_signal) < 0.02


def test_separating_blocks_pull_elastically_or_open():
    m = AL6061_T6
    left, right = MaterialState(m, State(0.0, -1.0)), MaterialState(m, State(0.0, 1.0))
    pulled = riemann(left, right, tension=True)
    assert pulled.sigma == pytest.approx(m.rho0 * m.longitudinal_speed * 1.0, rel=1e-3)  # acoustic, elastic
    assert pulled.u == pytest.approx(0.0, abs=1e-9)
    opened = riemann(left, right, tension=False)
    assert opened.opened and opened.left.sigma == pytest.approx(0.0, abs=1e-3)
