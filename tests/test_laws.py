"""Unit tests of every built-in damage kernel against values worked by hand.

Each law is compiled through the registry exactly as the damage stage compiles
it (`Law.compile(config)`), and its numba kernel is called directly with a bond
row ``q`` filled by hand (hookspecs.Q). The expected values are written as plain
arithmetic from the law's formula, never by calling a kernel a second time.
"""

import math

import numpy as np
import pytest

from sphdmg.core.damage import needs_mask, particle_measures, symmetrise
from sphdmg.core.drivers import drivers
from sphdmg.hookspecs import Q
from sphdmg.registry import get_registry

MPa, GPa = 1e6, 1e9


def compile_law(kind, name, **fields):
    """(kernel, params) of a registered law from its config fields."""
    law = get_registry().laws(kind)[name].law
    tag = "rule" if kind == "visibility" else "law"
    kernel, params = law.compile(law.config(**{tag: name}, **fields))
    return kernel, np.asarray(params, float)


def row(**slots):
    """A bond row with the named slots set: row(TRACTION=1.0, STRESS_I=[...])."""
    q = np.zeros(Q.SIZE)
    for name, value in slots.items():
        at = int(Q[name])
        value = np.atleast_1d(np.asarray(value, float))
        q[at:at + len(value)] = value
    return q


def test_every_builtin_law_is_tested_here():
    reg = get_registry()
    assert set(reg.laws("initiation")) >= {"cochran_banner", "max_stress", "von_mises", "chang_chang"}
    assert set(reg.laws("growth")) >= {"cochran_banner", "immediate", "gradual"}
    assert set(reg.laws("visibility")) >= {"none", "neighbour_shadow"}


# ---------------------------------------------------------------- Cochran-Banner


@pytest.mark.parametrize("traction, index", [
    (0.6 * GPa, 0.5),  # 0.6 / 1.2
    (1.2 * GPa, 1.0),  # at the strength: initiates (index >= 1)
    (1.5 * GPa, 1.25),  # 1.5 / 1.2
    (-2.4 * GPa, -2.0),  # compression: -2.4 / 1.2, never initiates
])
def test_cochran_banner_initiation_is_traction_over_spall_strength(traction, index):
    kernel, params = compile_law("initiation", "cochran_banner", spall_strength="1.2 GPa")
    assert params[0] == pytest.approx(1.2e9)
    # the law reads T_ij only: other slots filled with noise must not matter
    q = row(TRACTION=traction, VON_MISES=5 * GPa, MAX_PRINCIPAL=7 * GPa)
    assert kernel(q, params) == pytest.approx(index, rel=1e-12)


def _cb_growth():
    # w_crit = 7 mm (a length: sum dV / |A| is a void opening)
    return compile_law("growth", "cochran_banner", critical_damage="7 mm")


AREA = 2e-6  # |A_ij|, m^2; |A| w_crit = 2e-6 * 7e-3 = 1.4e-8 m^3


def test_cochran_banner_growth_closed_form():
    kernel, params = _cb_growth()
    assert params[0] == pytest.approx(7e-3)
    state = np.zeros(1)
    # sum dV = 1.75e-9 m^3 = 0.125 |A| w_crit  ->  w = 0.125^(2/3) = 0.25
    w = kernel(row(VOLUME_INCREMENT=1.75e-9, AREA=AREA), params, state, 0.0)
    assert state[0] == pytest.approx(1.75e-9, rel=1e-14)
    assert w == pytest.approx(0.25, rel=1e-12)
    # another 1.75e-9: sum = 3.5e-9 = 0.25 |A| w_crit -> w = 0.25^(2/3) = 0.396850...
    w = kernel(row(VOLUME_INCREMENT=1.75e-9, AREA=AREA), params, state, w)
    assert w == pytest.approx(0.25 ** (2.0 / 3.0), rel=1e-12)
    assert w == pytest.approx(0.3968502629920499, rel=1e-12)


def test_cochran_banner_growth_ignores_negative_increments():
    kernel, params = _cb_growth()
    state = np.zeros(1)
    w0 = kernel(row(VOLUME_INCREMENT=1.75e-9, AREA=AREA), params, state, 0.0)  # 0.25, as above
    for dv in (-1e-9, -5e-8, 0.0):
        w = kernel(row(VOLUME_INCREMENT=dv, AREA=AREA), params, state, w0)
        assert state[0] == pytest.approx(1.75e-9, rel=1e-14)  # state unchanged
        assert w == pytest.approx(0.25, rel=1e-12)  # damage unchanged


def test_cochran_banner_growth_is_clipped_at_one():
    kernel, params = _cb_growth()
    state = np.zeros(1)
    # sum dV = |A| w_crit exactly -> 1; twice that -> 2^(2/3) = 1.587 unclipped -> 1
    assert kernel(row(VOLUME_INCREMENT=1.4e-8, AREA=AREA), params, state, 0.0) == pytest.approx(1.0, rel=1e-12)
    assert kernel(row(VOLUME_INCREMENT=1.4e-8, AREA=AREA), params, state, 1.0) == 1.0
    assert state[0] == pytest.approx(2.8e-8, rel=1e-14)


@pytest.mark.parametrize("steps", [1, 10, 1000])
def test_cochran_banner_growth_is_independent_of_the_time_step(steps):
    """The same total dV = 1.75e-9 m^3 in 1, 10 or 1000 increments gives w = 0.25
    (eq. 25 read as a sum of per-step powers would give steps^(1/3) x 0.25)."""
    kernel, params = _cb_growth()
    state = np.zeros(1)
    w = 0.0
    for _ in range(steps):
        w = max(w, kernel(row(VOLUME_INCREMENT=1.75e-9 / steps, AREA=AREA), params, state, w))
    assert w == pytest.approx(0.25, rel=1e-10)


def test_cochran_banner_growth_time_step_independence_with_unloading():
    """10 vs 1000 increments of a signal that also unloads: only the positive
    part counts, so both give the same w. Positive part: 0.5 + 0.25 = 0.75 of
    0.125 |A| w_crit -> w = (0.09375)^(2/3)."""
    kernel, params = _cb_growth()
    results = []
    for steps in (10, 1000):
        state = np.zeros(1)
        w = 0.0
        # 40 % of the steps: +0.5 x 1.75e-9 in total; 20 %: -0.3 x 1.75e-9; 40 %: +0.25 x 1.75e-9
        for k in range(steps):
            if k < 0.4 * steps:
                dv = 0.5 * 1.75e-9 / (0.4 * steps)
            elif k < 0.6 * steps:
                dv = -0.3 * 1.75e-9 / (0.2 * steps)
            else:
                dv = 0.25 * 1.75e-9 / (0.4 * steps)
            w = max(w, kernel(row(VOLUME_INCREMENT=dv, AREA=AREA), params, state, w))
        results.append(w)
    assert results[0] == pytest.approx(0.09375 ** (2.0 / 3.0), rel=1e-10)
    assert results[1] == pytest.approx(0.09375 ** (2.0 / 3.0), rel=1e-10)


def test_cochran_banner_growth_by_mode_takes_the_opening_of_the_bond_s_mode():
    """With one w_crit per mode, a bond's damage grows against the w_crit of the mode
    that started it (q[Q.MODE], 1-based into the body's criterion's modes): the same
    sum dV = 0.125 |A| x 7 mm gives 0.25 under the 7 mm mode and (0.125 x 7/56)^(2/3)
    = 1/16 under the 56 mm one. The characteristic length scales every mode alike."""
    from sphdmg.hookspecs import BodyLattice

    law = get_registry().laws("growth")["cochran_banner"].law
    modes = ("fibre_tension", "matrix_tension")
    config = law.config(law="cochran_banner", critical_damage_by_mode={"matrix_tension": "7 mm", "fibre_tension": "56 mm"})
    assert law.needs_of(config) == {"volume_increment", "area", "mode"}
    kernel, params = law.compile_for(config, BodyLattice(spacing=1e-3, dimension=3, modes=modes))
    assert params.tolist() == pytest.approx([56e-3, 7e-3])  # in the criterion's order, not the deck's
    for mode, expected in ((2, 0.25), (1, 0.125 ** (2.0 / 3.0) / 4.0)):
        state = np.zeros(1)
        assert kernel(row(VOLUME_INCREMENT=1.75e-9, AREA=AREA, MODE=mode), params, state, 0.0) == pytest.approx(
            expected, rel=1e-12)
    scaled = law.config(law="cochran_banner", critical_damage_by_mode={"matrix_tension": "7 mm", "fibre_tension": "56 mm"},
                        characteristic_length="2 mm")
    _, params = law.compile_for(scaled, BodyLattice(spacing=1e-3, dimension=3, modes=modes))
    assert params.tolist() == pytest.approx([28e-3, 3.5e-3])
    # one opening for every mode: the same kernel and parameters as before modes existed
    assert law.needs_of(law.config(law="cochran_banner", critical_damage="7 mm")) == {"volume_increment", "area"}


def test_cochran_banner_growth_needs_one_opening_or_one_per_mode():
    law = get_registry().laws("growth")["cochran_banner"].law
    for fields in ({}, {"critical_damage": "7 mm", "critical_damage_by_mode": {"chang_chang": "7 mm"}}):
        with pytest.raises(ValueError, match="expected one of critical_damage and critical_damage_by_mode"):
            law.config(law="cochran_banner", **fields)


# ---------------------------------------------------------------- max stress, von Mises


def test_max_stress_traction_measure():
    kernel, params = compile_law("initiation", "max_stress", strength="600 MPa")  # default measure: traction
    q = row(TRACTION=300 * MPa, MAX_PRINCIPAL=900 * MPa)
    assert kernel(q, params) == pytest.approx(300 / 600, rel=1e-12)  # reads T_ij, not the principal stress
    assert kernel(row(TRACTION=660 * MPa), params) == pytest.approx(1.1, rel=1e-12)
    assert kernel(row(TRACTION=-900 * MPa), params) == pytest.approx(-1.5, rel=1e-12)


def test_max_stress_principal_measure():
    kernel, params = compile_law("initiation", "max_stress", strength="600 MPa", measure="principal")
    q = row(TRACTION=300 * MPa, MAX_PRINCIPAL=900 * MPa)
    assert kernel(q, params) == pytest.approx(900 / 600, rel=1e-12)  # reads the principal stress, not T_ij
    assert kernel(row(TRACTION=900 * MPa, MAX_PRINCIPAL=540 * MPa), params) == pytest.approx(0.9, rel=1e-12)


def test_max_stress_needs_only_the_slot_its_measure_reads():
    """The principal stress costs an eigen-solve per particle and step: a traction
    criterion must not ask for it."""
    entry = get_registry().laws("initiation")["max_stress"]
    law, config = entry.law, entry.law.config
    assert law.needs_of(config(law="max_stress", strength="1 MPa")) == {"traction"}
    assert law.needs_of(config(law="max_stress", strength="1 MPa", measure="principal")) == {"max_principal"}


def test_von_mises_index():
    kernel, params = compile_law("initiation", "von_mises", limit="400 MPa")
    assert params[0] == pytest.approx(4e8)
    q = row(VON_MISES=500 * MPa, TRACTION=1 * MPa, MAX_PRINCIPAL=1 * MPa)
    assert kernel(q, params) == pytest.approx(500 / 400, rel=1e-12)
    assert kernel(row(VON_MISES=100 * MPa), params) == pytest.approx(0.25, rel=1e-12)


# ---------------------------------------------------------------- growth: immediate, gradual


def test_immediate_growth_is_one_at_once():
    kernel, params = compile_law("growth", "immediate")
    state = np.zeros(1)
    assert kernel(row(DT=1e-9), params, state, 0.0) == 1.0
    assert kernel(np.zeros(Q.SIZE), params, state, 0.3) == 1.0


def test_gradual_growth_is_linear_in_time():
    kernel, params = compile_law("growth", "gradual", duration="1 us")
    assert params[0] == pytest.approx(1e-6)
    state = np.zeros(1)
    w = 0.0
    history = []
    for _ in range(12):  # dt = 0.1 us: w = 0.1, 0.2, ... 1.0, then clipped at 1
        w = kernel(row(DT=1e-7), params, state, w)
        history.append(w)
    assert history[:10] == pytest.approx([0.1 * (k + 1) for k in range(10)], rel=1e-12)
    assert history[10:] == [1.0, 1.0]
    assert state[0] == pytest.approx(1.2e-6, rel=1e-12)  # the time since initiation


def test_gradual_growth_does_not_depend_on_the_step():
    """0.4 us as 4 steps of 0.1 us or 40 steps of 10 ns, or mixed: w = 0.4."""
    kernel, params = compile_law("growth", "gradual", duration="1 us")
    for steps in ([1e-7] * 4, [1e-8] * 40, [2.5e-7, 1e-8, 1.4e-7]):
        state, w = np.zeros(1), 0.0
        for dt in steps:
            w = kernel(row(DT=dt), params, state, w)
        assert w == pytest.approx(0.4, rel=1e-12)


# ---------------------------------------------------------------- Chang-Chang

# IM7/8552 (docs/architecture.md §8.3)
XT, YT, SC, SN, SBC, SCA, G12 = 2326.2 * MPa, 62.3 * MPa, 92.3 * MPa, 62 * MPa, 92 * MPa, 92 * MPa, 5.29 * GPa
ALPHA = 2.9e-8 / MPa**3  # 2.9e-8 MPa^-3 in Pa^-3


def chang_chang(alpha=0.0):
    return compile_law("initiation", "chang_chang", fibre_tension="2326.2 MPa", matrix_tension="62.3 MPa",
                       shear="92.3 MPa", normal_tension="62 MPa", shear_bc="92 MPa", shear_ca="92 MPa",
                       shear_modulus="5.29 GPa", alpha=alpha)


def cc_row(direction, aa=0.0, bb=0.0, cc=0.0, bc=0.0, ca=0.0, ab=0.0):
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    # STRESS_J is what the core fills with j's stress: the law reads i's only (Fig. 2: one particle's modes)
    return row(STRESS_I=[aa, bb, cc, bc, ca, ab], STRESS_J=[9 * XT, 9 * YT, 9 * SN, 0, 0, 0], DIRECTION=d)


def test_chang_chang_params_with_units():
    _, p = chang_chang("2.9e-8 MPa^-3")
    # no X_c, Y_c: 0; the fibre mode's shear weight beta: 1 unless the deck sets it
    assert p == pytest.approx([XT, YT, SC, SN, SBC, SCA, G12, 2.9e-26, 0.0, 0.0, 1.0], rel=1e-12)


def test_chang_chang_fibre_tension_without_its_shear_term():
    """beta = 0 (fibre_shear_weight, MAT_054's BETA): fibre tension is (s_aa / X_t)^2
    alone, while matrix tension keeps its shear term."""
    for compile_ in (chang_chang, chang_chang_compression):
        kernel, p = compile_()
        p = p.copy()
        p[-1] = 0.0
        assert kernel(cc_row([1, 0, 0], aa=0.9 * XT, ab=0.9 * SC), p) == pytest.approx(0.81, rel=1e-12)
        assert kernel(cc_row([0, 1, 0], bb=0.5 * YT, ab=0.5 * SC), p) == pytest.approx(0.5, rel=1e-12)


@pytest.mark.parametrize("angle", [45.0, 90.0])
def test_a_bond_along_the_fibres_is_on_neither_side_of_a_matrix_crack(angle):
    """A ply's axes from cos and sin of its angle: a bond along the fibres reads 6e-17
    (90) or 9e-17 (45) across them when rotated into them, and a matrix crack, whose
    plane holds the fibres, must not cut it either way round. The core's
    material_direction makes that crumb 0 (core.damage.IN_PLANE)."""
    from sphdmg.core.damage import material_direction

    kernel, p = chang_chang_compression()
    t = np.radians(angle)
    axes = np.array([[[np.cos(t), np.sin(t), 0.0], [-np.sin(t), np.cos(t), 0.0], [0.0, 0.0, 1.0]]])
    axes = np.concatenate([axes, axes])
    # the lattice neighbour along the fibres: (0, 1, 0) at 90, (1, 1, 0) at 45
    X = np.array([[0.0, 0.0, 0.0], [1.0 if angle == 45.0 else 0.0, 1.0, 0.0]])
    d = (X[1] - X[0]) / np.linalg.norm(X[1] - X[0])
    assert 0.0 < abs((axes[0] @ d)[1]) < 1e-15  # the crumb the rotation leaves
    q = cc_row([1.0, 0.0, 0.0], bb=2 * YT)
    for i, j in ((0, 1), (1, 0)):  # the bond and its reverse: one of them read a positive crumb across
        along = material_direction(X, axes, i, j)
        assert along[1] == 0.0 and abs(along[0]) == pytest.approx(1.0)
        q[Q.DIRECTION:Q.DIRECTION + 3] = along
        assert kernel(q, p) == 0.0
    q[Q.DIRECTION:Q.DIRECTION + 3] = [1.0, 1e-3, 0.0]  # a bond that does cross it
    assert kernel(q, p) == pytest.approx(4.0, rel=1e-12)


def test_chang_chang_fibre_tension_with_shear():
    kernel, p = chang_chang()
    # (0.5 Xt / Xt)^2 + (0.5 Sc / Sc)^2 = 0.25 + 0.25 (alpha = 0: the shear term is (s_ab / S_c)^2)
    assert kernel(cc_row([1, 0, 0], aa=0.5 * XT, ab=0.5 * SC), p) == pytest.approx(0.5, rel=1e-12)
    # 0.9^2 = 0.81 alone does not initiate; with 0.5^2 of shear: 1.06 does
    assert kernel(cc_row([1, 0, 0], aa=0.9 * XT), p) == pytest.approx(0.81, rel=1e-12)
    assert kernel(cc_row([1, 0, 0], aa=0.9 * XT, ab=0.5 * SC), p) == pytest.approx(1.06, rel=1e-12)
    # shear of either sign counts alike
    assert kernel(cc_row([1, 0, 0], aa=0.9 * XT, ab=-0.5 * SC), p) == pytest.approx(1.06, rel=1e-12)


def test_chang_chang_matrix_tension():
    kernel, p = chang_chang()
    # (0.8)^2 + (0.3)^2 = 0.64 + 0.09
    assert kernel(cc_row([0, 1, 0], bb=0.8 * YT, ab=0.3 * SC), p) == pytest.approx(0.73, rel=1e-12)
    # 1.1^2 = 1.21: initiates on a bond along b
    assert kernel(cc_row([0, 1, 0], bb=1.1 * YT), p) == pytest.approx(1.21, rel=1e-12)
    # the same stress on a bond along a: only the fibre mode may select it, and s_aa = 0
    assert kernel(cc_row([1, 0, 0], bb=1.1 * YT), p) == 0.0


def test_chang_chang_delamination():
    kernel, p = chang_chang()
    # (0.6)^2 + (0.5)^2 + (0.4)^2 = 0.36 + 0.25 + 0.16; in-plane shear s_ab does not enter
    q = cc_row([0, 0, 1], cc=0.6 * SN, bc=0.5 * SBC, ca=0.4 * SCA, ab=0.9 * SC)
    assert kernel(q, p) == pytest.approx(0.77, rel=1e-12)
    assert kernel(cc_row([0, 0, 1], cc=1.05 * SN), p) == pytest.approx(1.1025, rel=1e-12)
    # transverse shear alone, s_cc = 0: the mode is off (it needs s_cc > 0)
    assert kernel(cc_row([0, 0, 1], bc=2 * SBC, ca=2 * SCA), p) == 0.0


def test_chang_chang_nonlinear_shear_term():
    lin, p0 = chang_chang(0.0)
    nonlin, p1 = chang_chang("2.9e-8 MPa^-3")
    s = 0.5 * SC
    # alpha = 0: (s/Sc)^2 = 0.25
    assert lin(cc_row([1, 0, 0], aa=1e-3, ab=s), p0) == pytest.approx((1e-3 / XT) ** 2 + 0.25, rel=1e-12)
    # alpha > 0: (s^2/(2G) + 3/4 alpha s^4) / (Sc^2/(2G) + 3/4 alpha Sc^4)
    #   = (2.01306e5 + 0.98661e5) / (8.05226e5 + 1.578578e6) = 0.125836  (Pa^2 / Pa units cancel)
    t = (s**2 / (2 * G12) + 0.75 * ALPHA * s**4) / (SC**2 / (2 * G12) + 0.75 * ALPHA * SC**4)
    assert t == pytest.approx(0.125836, rel=1e-5)
    assert nonlin(cc_row([1, 0, 0], aa=1e-3, ab=s), p1) == pytest.approx(t, rel=1e-10)
    assert nonlin(cc_row([0, 1, 0], bb=0.5 * YT, ab=s), p1) == pytest.approx(0.25 + t, rel=1e-10)
    # at s_ab = S_c the term is 1 whatever alpha
    assert nonlin(cc_row([1, 0, 0], aa=1e-3, ab=SC), p1) == pytest.approx(1.0, rel=1e-10)
    assert lin(cc_row([1, 0, 0], aa=1e-3, ab=SC), p0) == pytest.approx(1.0, rel=1e-10)


def test_chang_chang_compression_gives_no_index():
    kernel, p = chang_chang("2.9e-8 MPa^-3")
    q = cc_row([1, 1, 1], aa=-1.5 * XT, bb=-2 * YT, cc=-2 * SN, bc=0.5 * SBC, ca=0.5 * SCA, ab=0.9 * SC)
    assert kernel(q, p) == 0.0
    # shear alone, no tensile normal stress: nothing either (tension modes only)
    assert kernel(cc_row([1, 1, 1], ab=2 * SC, bc=2 * SBC, ca=2 * SCA), p) == 0.0


XC, YC = 1200.1 * MPa, 199.8 * MPa


def chang_chang_compression(alpha=0.0, fibre=True, matrix=True):
    extra = {}
    if fibre:
        extra["fibre_compression"] = "1200.1 MPa"
    if matrix:
        extra["matrix_compression"] = "199.8 MPa"
    return compile_law("initiation", "chang_chang", fibre_tension="2326.2 MPa", matrix_tension="62.3 MPa",
                       shear="92.3 MPa", normal_tension="62 MPa", shear_bc="92 MPa", shear_ca="92 MPa",
                       shear_modulus="5.29 GPa", alpha=alpha, **extra)


def test_chang_chang_without_compression_strengths_is_the_tension_kernel():
    """Absent X_c and Y_c, the criterion is the kernel the law had before the compression
    modes, so such a deck computes what it did, to the bit."""
    from sphdmg_plugins.chang_chang import chang_chang_index

    assert chang_chang()[0] is chang_chang_index
    assert chang_chang_compression()[0] is not chang_chang_index
    _, p = chang_chang_compression()
    assert p[8:10] == pytest.approx([XC, YC], rel=1e-12)


def test_chang_chang_fibre_compression():
    kernel, p = chang_chang_compression()
    # (-0.5 Xc / Xc)^2 = 0.25; the in-plane shear does not enter this mode
    assert kernel(cc_row([1, 0, 0], aa=-0.5 * XC, ab=0.5 * SC), p) == pytest.approx(0.25, rel=1e-12)
    assert kernel(cc_row([1, 0, 0], aa=-1.1 * XC), p) == pytest.approx(1.21, rel=1e-12)
    # at -Xc exactly: 1, initiates
    assert kernel(cc_row([1, 0, 0], aa=-XC), p) == pytest.approx(1.0, rel=1e-12)
    # the mode acts on the bonds on the +a side only, as the tension mode does
    assert kernel(cc_row([-1, 0, 0], aa=-1.1 * XC), p) == 0.0
    assert kernel(cc_row([0, 1, 0], aa=-1.1 * XC), p) == 0.0
    # without X_c the same stress gives nothing
    only_matrix, pm = chang_chang_compression(fibre=False)
    assert only_matrix(cc_row([1, 0, 0], aa=-1.1 * XC), pm) == 0.0


def test_chang_chang_matrix_compression_in_chang_and_changs_form():
    kernel, p = chang_chang_compression()
    A = (199.8 / (2 * 92.3)) ** 2  # (Y_c / 2 S_c)^2 = 1.171460
    # no shear, s_bb = -Y_c: A - (A - 1) = 1
    assert kernel(cc_row([0, 1, 0], bb=-YC), p) == pytest.approx(1.0, rel=1e-12)
    # s_bb = -Y_c / 2: A / 4 - (A - 1) / 2 = 0.207135
    assert 0.25 * A - 0.5 * (A - 1) == pytest.approx(0.207135, rel=1e-5)
    assert kernel(cc_row([0, 1, 0], bb=-0.5 * YC), p) == pytest.approx(0.25 * A - 0.5 * (A - 1), rel=1e-12)
    # ... plus the shear term, (0.5 S_c / S_c)^2 = 0.25 with alpha = 0
    assert kernel(cc_row([0, 1, 0], bb=-0.5 * YC, ab=0.5 * SC), p) == pytest.approx(
        0.25 * A - 0.5 * (A - 1) + 0.25, rel=1e-12)
    # slight compression lowers the index below the shear term alone (A > 1): the linear term is
    # negative, -(A - 1) x 0.05 + A x 0.0025 = -0.005645, so 0.25 - 0.005645
    assert kernel(cc_row([0, 1, 0], bb=-0.05 * YC, ab=0.5 * SC), p) == pytest.approx(
        0.25 + 0.0025 * A - 0.05 * (A - 1), rel=1e-12)
    # the nonlinear shear term is the tension modes' one
    nonlinear, p1 = chang_chang_compression("2.9e-8 MPa^-3")
    s = 0.5 * SC
    t = (s**2 / (2 * G12) + 0.75 * ALPHA * s**4) / (SC**2 / (2 * G12) + 0.75 * ALPHA * SC**4)
    assert nonlinear(cc_row([0, 1, 0], bb=-YC, ab=s), p1) == pytest.approx(1.0 + t, rel=1e-12)
    # one-sided: bonds on the +b side only
    assert kernel(cc_row([0, -1, 0], bb=-1.1 * YC), p) == 0.0
    only_fibre, pf = chang_chang_compression(matrix=False)
    assert only_fibre(cc_row([0, 1, 0], bb=-1.1 * YC), pf) == 0.0


def test_chang_chang_modes_name_the_largest_index():
    from sphdmg_plugins.chang_chang import MODES, chang_chang_mode

    law = get_registry().laws("initiation")["chang_chang"].law
    assert law.modes == MODES == ("fibre_tension", "fibre_compression", "matrix_tension", "matrix_compression",
                                  "delamination")
    assert law.mode is chang_chang_mode and law.strength_exponent is None
    _, p = chang_chang_compression()
    code = {name: k + 1 for k, name in enumerate(MODES)}
    assert chang_chang_mode(cc_row([1, 0, 0], aa=1.1 * XT), p) == code["fibre_tension"]
    assert chang_chang_mode(cc_row([1, 0, 0], aa=-1.1 * XC), p) == code["fibre_compression"]
    assert chang_chang_mode(cc_row([0, 1, 0], bb=1.1 * YT), p) == code["matrix_tension"]
    assert chang_chang_mode(cc_row([0, 1, 0], bb=-1.1 * YC), p) == code["matrix_compression"]
    assert chang_chang_mode(cc_row([0, 0, 1], cc=1.1 * SN), p) == code["delamination"]
    # a bond both modes select: fibre 0.5^2 = 0.25 against matrix 1.1^2 = 1.21
    assert chang_chang_mode(cc_row([0.6, 0.8, 0], aa=0.5 * XT, bb=1.1 * YT), p) == code["matrix_tension"]
    # ... and fibre compression 1.2^2 = 1.44 against matrix compression 1 at -Y_c
    assert chang_chang_mode(cc_row([0.6, 0.8, 0], aa=-1.2 * XC, bb=-YC), p) == code["fibre_compression"]


@pytest.mark.parametrize("stress, inside, outside, in_plane", [
    (dict(aa=1.1 * 2326.2e6), [0.6, 0.8, 0.0], [-0.6, 0.8, 0.0], [0, 1, 0]),  # fibre: bonds with d_a > 0
    (dict(bb=1.1 * 62.3e6), [0.8, 0.6, 0.0], [0.8, -0.6, 0.0], [1, 0, 0]),  # matrix: d_b > 0
    (dict(cc=1.1 * 62e6), [0.0, 0.6, 0.8], [0.0, 0.6, -0.8], [0, 1, 0]),  # delamination: d_c > 0
])
def test_chang_chang_one_sided_bond_selection(stress, inside, outside, in_plane):
    """Same stress at i, two bonds: the one on the opening side of the crack
    plane (direction . n > 0) gets the index 1.1^2 = 1.21, the other none."""
    kernel, p = chang_chang()
    assert kernel(cc_row(inside, **stress), p) == pytest.approx(1.21, rel=1e-12)
    assert kernel(cc_row(outside, **stress), p) == 0.0
    # a bond in the crack plane (direction . n = 0) is not selected either
    assert kernel(cc_row(in_plane, **stress), p) == 0.0


def test_chang_chang_modes_combine_by_maximum_on_their_own_sides():
    kernel, p = chang_chang()
    # fibre 0.5^2 = 0.25, matrix 0.9^2 = 0.81
    both = dict(aa=0.5 * XT, bb=0.9 * YT)
    assert kernel(cc_row([0.6, 0.8, 0], **both), p) == pytest.approx(0.81, rel=1e-12)  # both sides: max
    assert kernel(cc_row([0.6, -0.8, 0], **both), p) == pytest.approx(0.25, rel=1e-12)  # fibre side only
    assert kernel(cc_row([-0.6, 0.8, 0], **both), p) == pytest.approx(0.81, rel=1e-12)  # matrix side only
    assert kernel(cc_row([-0.6, -0.8, 0], **both), p) == 0.0


def test_chang_chang_in_the_damage_stage_owner_and_symmetrisation():
    """The core fills q for Chang-Chang with i's stress rotated into i's axes and
    the reference bond direction in i's axes; only the bond of i on the fibre's
    + side initiates, and symmetrise gives its reverse the same damage.

    Two particles, fibres of both at 30 degrees in the x-y plane, uniaxial
    stress 1.1 Xt along the fibres: sigma = 1.1 Xt a (x) a. Bond 0->1 along +x
    has d_a = cos 30 > 0: index 1.21, damaging, fails (immediate). Bond 1->0 has
    d_a = -cos 30: not damaging, but damage 1 after symmetrisation."""
    crit, p_init = chang_chang()
    grow, p_grow = compile_law("growth", "immediate")
    t = math.radians(30.0)
    a, b, c = np.array([math.cos(t), math.sin(t), 0]), np.array([-math.sin(t), math.cos(t), 0]), np.array([0, 0, 1.0])
    R = np.stack([a, b, c])
    X = np.array([[0.0, 0, 0], [1e-3, 0, 0]])
    sigma = np.zeros((2, 3, 3))
    sigma[:] = 1.1 * XT * np.outer(a, a)
    axes = np.ascontiguousarray(np.broadcast_to(R, (2, 3, 3)))
    offsets, neighbours, reverse = np.array([0, 1, 2]), np.array([1, 0]), np.array([1, 0])
    needs = needs_mask(["material_stress", "material_direction"])
    damage, damaging, failed = np.zeros(2), np.zeros(2, np.bool_), np.zeros(2, np.bool_)
    state = np.zeros((2, 1))
    nothing = needs_mask([])
    driver = drivers(crit, grow)
    bond_mode = np.zeros(2, np.int8)
    count, started = driver.damage_bonds(
        0, 2, p_init, needs, p_grow, nothing, False, np.zeros(0), 0.0, 0.0, False, np.zeros(2, np.int64), np.full(2, -1),
        X.copy(), X, offsets, neighbours, sigma, axes, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(0), 1e-9, damage,
        damaging, np.zeros(2, np.bool_), state, failed, np.zeros(2, np.bool_), np.zeros(0), np.zeros(0),
        np.arange(6, dtype=np.int8), bond_mode, np.zeros(2, np.bool_))
    assert (count, started) == (1, 1)
    assert bond_mode.tolist() == [1, 0]  # fibre tension, on the owner's copy only
    assert damaging.tolist() == [True, False]
    assert damage.tolist() == [1.0, 0.0]
    assert failed.tolist() == [True, False]
    symmetrise(np.arange(2), offsets, reverse, damage, failed)  # both rows: one has failed
    assert damage.tolist() == [1.0, 1.0]
    assert failed.tolist() == [True, True]
    assert damaging.tolist() == [True, False]  # the owner stays recorded


def test_growth_by_mode_reads_the_mode_the_bond_started_in():
    """The stage fills q[Q.MODE] with the criterion's own number of the mode a bond
    started in, whatever the run numbers it (`mode_codes`: here the run's modes 3..7,
    as if another body's criterion came first). The two-particle fibre-tension bond
    above, now with Cochran-Banner growth per mode: it initiates in fibre tension and
    grows against fibre tension's w_crit, 7 mm, with sum dV = 0.125 |A| w_crit: 0.25;
    matrix tension's 56 mm would give 1/16."""
    from sphdmg.hookspecs import BodyLattice

    crit, p_init = chang_chang()
    law = get_registry().laws("growth")["cochran_banner"].law
    openings = {m: "56 mm" for m in law_modes()} | {"fibre_tension": "7 mm"}
    grow, p_grow = law.compile_for(law.config(law="cochran_banner", critical_damage_by_mode=openings),
                                   BodyLattice(spacing=1e-3, dimension=3, modes=law_modes()))
    t = math.radians(30.0)
    a, b = np.array([math.cos(t), math.sin(t), 0]), np.array([-math.sin(t), math.cos(t), 0])
    axes = np.ascontiguousarray(np.broadcast_to(np.stack([a, b, [0, 0, 1.0]]), (2, 3, 3)))
    X = np.array([[0.0, 0, 0], [1e-3, 0, 0]])
    sigma = np.zeros((2, 3, 3))
    sigma[:] = 1.1 * XT * np.outer(a, a)
    offsets, neighbours = np.array([0, 1, 2]), np.array([1, 0])
    damage, damaging, failed = np.zeros(2), np.zeros(2, np.bool_), np.zeros(2, np.bool_)
    state, bond_mode = np.zeros((2, 1)), np.zeros(2, np.int8)
    volume_change = np.full(2, 1.75e-9)  # the bond's mean: 0.125 |A| x 7 mm
    driver = drivers(crit, grow)
    driver.damage_bonds(
        0, 2, p_init, needs_mask(["material_stress", "material_direction"]), p_grow,
        needs_mask(["volume_increment", "area", "mode"]), False, np.zeros(0), 0.0, 0.0, False, np.zeros(2, np.int64),
        np.full(2, -1), X.copy(), X, offsets, neighbours, sigma, axes, np.zeros(2), np.zeros(2), volume_change,
        np.full(2, AREA), 1e-9, damage, damaging, np.zeros(2, np.bool_), state, failed, np.zeros(2, np.bool_),
        np.zeros(0), np.zeros(0), np.array([0, 3, 4, 5, 6, 7], np.int8), bond_mode, np.zeros(2, np.bool_))
    assert bond_mode.tolist() == [3, 0]  # the run's code of fibre tension
    assert damage[0] == pytest.approx(0.25, rel=1e-12)
    assert damage[1] == 0.0


def law_modes():
    return get_registry().laws("initiation")["chang_chang"].law.modes


def test_visibility_runs_for_bonds_broken_by_their_reverse():
    """1D bar, Chang-Chang + immediate + neighbour_shadow mode 1. Only particle 5
    reaches the fibre criterion: it breaks its +a bonds 5->6 and 5->7, and the
    symmetrisation breaks 6->5 and 7->5. Bond 6->5 is particle 6's 1st neighbour
    on the -a side and has just reached damage 1, so mode 1 must break 6's 2nd
    neighbour bond on that side, 6->4 (hookspecs: the rule runs "for a particle
    when one of its bonds has just reached damage 1")."""
    from conftest import deck_from
    from sphdmg.solver import Simulation

    ply = {"model": "orthotropic_elastic", "density": 1580, "e1": "171.42 GPa", "e2": "9.08 GPa",
           "e3": "9.08 GPa", "g12": "5.29 GPa", "g13": "5.29 GPa", "g23": "2.99 GPa", "nu12": 0.32, "nu13": 0.32,
           "nu23": 0.52}
    law = {"law": "chang_chang", "fibre_tension": XT, "matrix_tension": YT, "shear": SC, "normal_tension": SN,
           "shear_bc": SBC, "shear_ca": SCA, "shear_modulus": G12}
    sim = Simulation(deck_from({
        "title": "visibility after symmetrisation", "dimension": 1, "time": {"end": 1e-6}, "materials": {"ply": ply},
        "bodies": {"bar": {"material": "ply", "spacing": 1e-3, "axes": {"a": [1, 0, 0], "b": [0, 1, 0]},
                           "geometry": {"type": "box", "min": [0.0], "max": [0.011]},
                           "damage": {"initiation": law, "growth": {"law": "immediate"},
                                      "visibility": {"rule": "neighbour_shadow", "mode": 1}}}}}))
    s = sim.scene
    rows = np.repeat(np.arange(s.n), np.diff(s.offsets))

    def bond(i, j):
        return int(np.nonzero((rows == i) & (s.neighbours == j))[0][0])

    sim.state.sigma[:] = 0.0
    sim.state.sigma[5, 0, 0] = 1.1 * XT
    sim.damage_stage.run(1e-9)
    assert [sim.state.damage[bond(5, 6)], sim.state.damage[bond(5, 7)], sim.state.damage[bond(6, 5)], sim.state.damage[bond(7, 5)]] == [1.0] * 4
    assert sim.state.damage[bond(6, 4)] == 1.0


# ---------------------------------------------------------------- visibility: neighbour shadow

S = 1e-3


def lattice_1d():
    """Bonds of a particle on a 1D line: 0: -2s, 1: -s, 2: +s, 3: +2s."""
    directions = np.array([[-1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]])
    lengths = np.array([2 * S, S, S, 2 * S])
    return directions, lengths


def apply_rule(kernel, params, directions, lengths, failed_bonds):
    failed = np.zeros(len(lengths), np.bool_)
    failed[list(failed_bonds)] = True
    out = np.zeros(len(lengths), np.bool_)
    kernel(directions, lengths, failed, params, out)
    return set(np.nonzero(out)[0].tolist())


@pytest.mark.parametrize("mode, failed_bond, breaks", [
    # the paper's criteria, +x side failed (bond 2 = 1st neighbour, 3 = 2nd neighbour)
    (1, 2, {3}),  # 1: 1st neighbour failed -> the 2nd fails
    (1, 3, set()),  # 1: the 2nd failing does nothing
    (2, 2, set()),  # 2: the 1st failing does nothing
    (2, 3, {2}),  # 2: 2nd neighbour failed -> the 1st fails
    (3, 2, {3}),  # 3: either way
    (3, 3, {2}),
    # and the -x side, mirrored (bond 1 = 1st, 0 = 2nd)
    (1, 1, {0}),
    (1, 0, set()),
    (2, 0, {1}),
    (2, 1, set()),
    (3, 1, {0}),
    (3, 0, {1}),
])
def test_neighbour_shadow_1d_modes(mode, failed_bond, breaks):
    kernel, params = compile_law("visibility", "neighbour_shadow", mode=mode)
    assert params == pytest.approx([mode, math.cos(math.radians(30.0))])
    directions, lengths = lattice_1d()
    got = apply_rule(kernel, params, directions, lengths, [failed_bond])
    assert got == breaks
    other_side = {0, 1} if failed_bond >= 2 else {2, 3}
    assert not (got & other_side)  # the bonds on the other side are never broken


@pytest.mark.parametrize("mode", [1, 2, 3])
def test_neighbour_shadow_1d_side_fully_failed_breaks_nothing_more(mode):
    kernel, params = compile_law("visibility", "neighbour_shadow", mode=mode)
    directions, lengths = lattice_1d()
    assert apply_rule(kernel, params, directions, lengths, [2, 3]) == set()
    assert apply_rule(kernel, params, directions, lengths, []) == set()


def test_no_visibility_rule_breaks_nothing():
    kernel, params = compile_law("visibility", "none")
    directions, lengths = lattice_1d()
    for failed in ([0], [1], [2], [3], [1, 2]):
        assert apply_rule(kernel, params, directions, lengths, failed) == set()


def _unit(deg_xy, deg_z=0.0):
    t, u = math.radians(deg_xy), math.radians(deg_z)
    return [math.cos(t) * math.cos(u), math.sin(t) * math.cos(u), math.sin(u)]


def cone_bonds():
    """Failed bond 0 along +x (length s); bonds behind it (length 2s) at 20 deg in
    the x-y plane, 20 deg out of it (x-z), 45 deg, and along -x; one in front of
    it (0.5 s) at 20 deg."""
    directions = np.array([_unit(0), _unit(20), _unit(0, 20), _unit(45), _unit(180), _unit(-20)])
    lengths = np.array([S, 2 * S, 2 * S, 2 * S, 2 * S, 0.5 * S])
    return directions, lengths


@pytest.mark.parametrize("mode, breaks", [
    (1, {1, 2}),  # beyond j, inside 30 deg: the two 20-degree bonds; not 45 deg, not -x
    (2, {5}),  # before j, inside the cone
    (3, {1, 2, 5}),
])
def test_neighbour_shadow_cone_3d(mode, breaks):
    kernel, params = compile_law("visibility", "neighbour_shadow", mode=mode, cone="30 deg")
    directions, lengths = cone_bonds()
    assert apply_rule(kernel, params, directions, lengths, [0]) == breaks


def test_neighbour_shadow_cone_angle_is_a_parameter():
    directions, lengths = cone_bonds()
    narrow, p = compile_law("visibility", "neighbour_shadow", mode=1, cone=10.0)
    assert apply_rule(narrow, p, directions, lengths, [0]) == set()  # 20 deg is outside 10 deg
    wide, p = compile_law("visibility", "neighbour_shadow", mode=1, cone=50.0)
    assert apply_rule(wide, p, directions, lengths, [0]) == {1, 2, 3}  # 45 deg inside 50 deg; -x never


def test_neighbour_shadow_cone_2d():
    """In 2D (z = 0) the cone is a wedge: +-20 deg inside 30 deg, 45 deg not."""
    kernel, params = compile_law("visibility", "neighbour_shadow", mode=3, cone=30.0)
    directions = np.array([_unit(0), _unit(20), _unit(-20), _unit(45), _unit(-45), _unit(160)])
    lengths = np.array([S, 2 * S, 2 * S, 2 * S, 2 * S, 2 * S])
    assert apply_rule(kernel, params, directions, lengths, [0]) == {1, 2}


# ---------------------------------------------------------------- particle measures


# relative accuracy of the largest principal stress when the two largest eigenvalues
# coincide: the Cardano/arccos form is only sqrt(machine epsilon) ~ 1.5e-8 accurate there
REPEATED = 5e-8


def _measures(sigma):
    n = len(sigma)
    vm, mp = np.zeros(n), np.zeros(n)
    particle_measures(np.ascontiguousarray(sigma), n, vm, mp)
    return vm, mp


def test_particle_measures_against_eigvalsh():
    rng = np.random.default_rng(20240611)
    A = rng.normal(size=(500, 3, 3)) * rng.uniform(1e6, 1e9, size=(500, 1, 1))
    sigma = 0.5 * (A + A.transpose(0, 2, 1))
    vm, mp = _measures(sigma)
    lam = np.linalg.eigvalsh(sigma)
    scale = np.abs(lam).max(axis=1)
    # von Mises from the principal stresses: sqrt(((l1-l2)^2 + (l2-l3)^2 + (l3-l1)^2) / 2)
    vm_ref = np.sqrt(0.5 * ((lam[:, 0] - lam[:, 1]) ** 2 + (lam[:, 1] - lam[:, 2]) ** 2 + (lam[:, 2] - lam[:, 0]) ** 2))
    assert np.all(np.abs(vm - vm_ref) <= 1e-12 * scale)
    assert np.all(np.abs(mp - lam[:, 2]) <= 1e-10 * scale)


def test_particle_measures_special_states():
    s = np.zeros((6, 3, 3))
    s[0] = 0.0  # unloaded
    s[1] = -3e8 * np.eye(3)  # hydrostatic: vm 0, max principal -3e8
    s[2, 0, 0] = 2e8  # uniaxial: vm = 2e8, max principal 2e8
    s[3, 0, 1] = s[3, 1, 0] = 1e8  # pure shear tau: vm = sqrt(3) tau, principal +tau
    s[4] = np.diag([1e8, 1e8, -5e7])  # two equal eigenvalues (arccos at its end): max 1e8, vm 1.5e8
    s[5] = np.diag([-1e8, -1e8, 5e7])  # the other end: max 5e7, vm 1.5e8
    vm, mp = _measures(s)
    assert vm == pytest.approx([0.0, 0.0, 2e8, math.sqrt(3) * 1e8, 1.5e8, 1.5e8], rel=1e-12, abs=1e-4)
    assert mp[:4] == pytest.approx([0.0, -3e8, 2e8, 1e8], rel=1e-12, abs=1e-4)
    # a repeated largest eigenvalue puts arccos at -1, where the trigonometric form
    # loses half the digits (error ~ sqrt(eps) x the deviator: 0.43 Pa of 1e8 here)
    assert mp[4:] == pytest.approx([1e8, 5e7], rel=REPEATED)


def test_particle_measures_rotated_tensors():
    """The measures are invariants: R diag(l) R^T gives max(l) and the von Mises of l."""
    rng = np.random.default_rng(7)
    n = 200
    lam = rng.uniform(-1e9, 1e9, size=(n, 3))
    lam[: n // 2, 1] = lam[: n // 2, 0]  # half of them with a repeated eigenvalue
    Qm, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    sigma = np.einsum("nab,nb,ncb->nac", Qm, lam, Qm)
    vm, mp = _measures(sigma)
    vm_ref = np.sqrt(0.5 * ((lam[:, 0] - lam[:, 1]) ** 2 + (lam[:, 1] - lam[:, 2]) ** 2 + (lam[:, 2] - lam[:, 0]) ** 2))
    scale = np.abs(lam).max(axis=1)
    assert np.all(np.abs(vm - vm_ref) <= 1e-12 * scale)
    err = np.abs(mp - lam.max(axis=1)) / scale
    assert np.all(err[n // 2:] <= 1e-10)  # distinct eigenvalues
    assert np.all(err[: n // 2] <= REPEATED)  # a repeated pair (the largest, for some): sqrt(eps) accuracy
