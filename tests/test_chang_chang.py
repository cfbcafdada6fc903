"""Chang-Chang on one unidirectional IM7/8552 ply in 3D: the crack each mode
opens lies where the law's one-sided bond selection (paper Fig. 2) puts it.

Set-up. A block of one ply (a `laminate` with stacking [0]: fibres a = x,
b = y, c = z), docs/architecture.md §8.3 elastic constants and strengths (no scaling), with
Chang-Chang initiation (alpha = 2.9e-8 MPa^-3) and `immediate` growth. It is
pulled along a, b or c by a linear initial velocity from -v0 at one end to +v0
at the other, with free ends.

Why free ends and not grips. With grips that keep pulling, the stress grows
uniformly and every particle of the gauge length reaches the strength in the
same step. With free ends the release waves from both ends run inward and leave
a triangular stress profile, sigma(x, t) = E eps_dot min(t, (L/2 - |x - L/2|)/c),
whose apex, rho c v0, is reached only at the centre at t = L / 2c. With v0 a few
per cent above the value whose apex is the strength, the first failure is the
centre plane(s) of particles alone (the stress drops by 2 s / L per particle
plane away from the centre), and the crack releases the rest. No weakened
particle is needed (the deck has no per-particle strength).

The overdrive (v0 over the value whose continuum apex is the strength) is 1.055
along a and 1.2 along b and c. The SPH apex is rounded (3 - 6 % below
rho c v0), so the central layers fail a little before the apex time; much more
overdrive and the flat top of the profile, several layers wide, fails at once
(measured: 4 to 6 layers at 1.1 along a), much less and nothing fails. The
window that gives one crack through the bar (owners in the two central layers)
was 1.055 - 1.07 along a and 1.2 - 1.3 along b with the artificial viscosity of the deck
(Monaghan 1 / 2): without it the layers next to a fresh crack face ring and
overshoot by ~1.5 %, enough to break a second layer two spacings behind the
first (owner layers [21, 23, 24] of 48 along b at 1.1).

Why a slender bar for the fibre direction. In uniaxial strain along a (a wave
front, before the sides have contracted) sigma_bb = C12 eps_aa, and C12 / C11 =
0.035 exceeds Yt / Xt = 0.027: the matrix would fail before the fibres. The bar
is 60 x 6 x 6 particles (15 x 1.5 x 1.5 mm) so that the sides relax
(W / 2 c_b = 0.27 us) within the loading time L / 2 c_a = 0.72 us. Along b or c
the matrix / delamination index dominates in any case (C23 / C22 = 0.53); those
bars are 48 x 6 x 6 (12 x 1.5 x 1.5 mm). A wider section (9 x 9) cracks from
its centre outwards, slowly, and the layers around the partial crack ring and
fail in every direction before it is through; 6 x 6 cracks through in a few steps.

When to look. Each run stops at the first step after which the bar is cut in
two: some gap between particle layers is crossed by no intact bond. With owner
layers k and k+1 (see below) that is the gap above k+1: the bonds across it
are k->k+2, k+1->k+2 and k+1->k+3 (and their oblique neighbours; 3 spacings is
beyond the support 2h = 2.6 s), all on the +n side of k or k+1, so both layers
must have failed across the whole section.
The crack is then through, and it is what the assertions measure. (Left to run
on, layer k+1, now held only by the 2-spacing bonds from k-1, rings; its stress
grows without bound and bonds fail in every direction: that is after the crack,
is not what is tested here, and is reported separately.)

Which particle owns a broken bond. The criterion is evaluated in the row of
particle i with i's stress and selects bond ij when e_ij . n > 0 (n = a, b, c
for fibre, matrix, delamination). The damage stage then makes ji equal
(`core.damage.symmetrise`): both rows are broken, but only the owner's row is
`damaging`. So every damaging row must have e . n > 0, and every broken pair
must have exactly one owner, the particle on the -n side of the pair.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from conftest import deck_from
from sphdmg.analysis.spall import crossing_bonds
from sphdmg.io.recorder import broken_pairs
from sphdmg.solver import Simulation
from sphdmg.hookspecs import Q
from sphdmg_plugins.chang_chang import (DELAMINATION, FIBRE_COMPRESSION, FIBRE_TENSION, MATRIX_COMPRESSION,
                                        MATRIX_TENSION, MODES, ChangChang, _compile, chang_chang_row_bound)

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

PLY = {"model": "orthotropic_elastic", "density": 1580, "e1": "171.42 GPa", "e2": "9.08 GPa", "e3": "9.08 GPa",
       "g12": "5.29 GPa", "g13": "5.29 GPa", "g23": "2.99 GPa", "nu12": 0.32, "nu13": 0.32, "nu23": 0.52,
       "notes": "IM7/8552, docs/architecture.md §8.3 (NASA CompDam_DGD)"}
CHANG_CHANG = {"law": "chang_chang", "fibre_tension": "2326.2 MPa", "matrix_tension": "62.3 MPa",
               "shear": "92.3 MPa", "normal_tension": "62 MPa", "shear_bc": "92 MPa", "shear_ca": "92 MPa",
               "shear_modulus": "5.29 GPa", "alpha": "2.9e-8 MPa^-3"}
RHO = 1580.0
E1, E2 = 171.42e9, 9.08e9
XT, YT, SN = 2326.2e6, 62.3e6, 62e6

NAMES = {0: "a (fibre)", 1: "b (matrix)", 2: "c (delamination)"}
MODE_OF = {0: FIBRE_TENSION, 1: MATRIX_TENSION, 2: DELAMINATION}  # of a pull along a, b, c

# pull axis -> (particles along it, across it, strength, bar modulus, overdrive of v0)
CASES = {
    0: (60, 6, XT, E1, 1.055),
    1: (48, 6, YT, E2, 1.20),
    2: (48, 6, SN, E2, 1.20),
}
SPACING = 0.25e-3


def ply_deck(axis: int, along: int, across: int, v0: float, end: float, spacing: float = SPACING, law=None):
    hi = [across * spacing] * 3
    hi[axis] = along * spacing
    geometry = {"type": "laminate", "min": [0.0, 0.0, 0.0], "max": hi, "stacking": [0], "ply_thickness": hi[2],
                "normal_axis": 2, "reference_axis": 0}
    return deck_from({
        "title": f"one IM7/8552 ply pulled along {NAMES[axis]}, Chang-Chang + immediate (docs/architecture.md §8.3)",
        "dimension": 3, "time": {"end": end}, "materials": {"ply": PLY},
        "viscosity": {"linear": 1.0, "quadratic": 2.0},
        "bodies": {"ply": {"material": "ply", "spacing": spacing, "geometry": geometry,
                           "velocity": {"type": "linear", "axis": axis, "from": -v0, "to": v0},
                           "damage": {"initiation": law or CHANG_CHANG, "growth": {"law": "immediate"}}}},
    })


LIGAMENT = 0.0  # the crack is through when a gap between layers keeps this fraction of its bonds


@functools.lru_cache(maxsize=None)  # the fine runs take minutes and two tests read each
def pull_until_cut(axis, spacing=SPACING, scale=1, ligament=LIGAMENT):
    along, across, strength, modulus, overdrive = CASES[axis]
    along, across = along * scale, across * scale
    c = math.sqrt(modulus / RHO)  # bar speed along the pull
    v0 = overdrive * strength / (RHO * c)  # apex rho c v0 = overdrive x strength
    t_apex = 0.5 * along * spacing / c
    deck = ply_deck(axis, along, across, v0, 2.0 * t_apex, spacing)
    sim = Simulation(deck)
    # gap k, between particle layers k and k+1, lies at (k + 1) spacings
    crossing = crossing_bonds(sim.scene, "ply", axis, np.arange(1, along) * spacing)
    reference = np.array([len(bonds) for bonds in crossing])
    cut = None
    while sim.time < deck.time.end:
        sim.step(sim.stable_dt())
        if (sim.state.damage >= 1.0).any():
            left = np.array([np.sum(sim.state.damage[bonds] < 1.0) for bonds in crossing]) / reference
            if left.min() <= ligament:
                cut = int(np.argmin(left))
                break
    return sim, cut, t_apex, v0


def crack_normal(points):
    """Unit normal of the least-squares plane through `points` (SVD)."""
    centred = points - points.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    return vt[-1], sv


def crack_plane(sim, n):
    """The broken pairs, their midpoints, the plane fitted through them (normal and
    singular values) and its angle to `n` in degrees."""
    s = sim.scene
    pairs = broken_pairs(sim.state, sim.scene)
    mid = 0.5 * (s.X[pairs[:, 0]] + s.X[pairs[:, 1]])
    normal, sv = crack_normal(mid)
    return pairs, mid, normal, sv, math.degrees(math.acos(min(1.0, abs(normal @ n))))


def check_crack(axis, scale=1, spacing=SPACING, ligament=LIGAMENT):
    """Pull along `axis` until the crack has formed; assert where and how it lies.
    Returns the measured angle between the crack normal and the mode's normal."""
    spacing = spacing / scale
    sim, cut, t_apex, v0 = pull_until_cut(axis, spacing, scale, ligament)
    s = sim.scene
    along, across = CASES[axis][0] * scale, CASES[axis][1] * scale
    assert cut is not None, f"pulled along {NAMES[axis]} at v0 = {v0:.2f} m/s: no crack by {sim.time:.3g} s"
    n = s.axes[0, axis]  # the mode's crack normal: a, b or c of the ply
    assert n == pytest.approx(np.eye(3)[axis])

    rows = np.repeat(np.arange(s.n), np.diff(s.offsets))
    e = s.X[s.neighbours] - s.X[rows]
    e /= np.linalg.norm(e, axis=1)[:, None]
    owners = sim.state.damaging
    pairs, mid, normal, sv, angle = crack_plane(sim, n)
    layers = np.unique(np.rint(s.X[rows[owners], axis] / spacing - 0.5).astype(int))
    report = (f"pulled along {NAMES[axis]}: v0 {v0:.2f} m/s, crack at {sim.time * 1e6:.3f} us (apex {t_apex * 1e6:.3f} us) "
              f"above layer {cut} of {along}; {len(pairs)} broken pairs, {int(owners.sum())} owner rows in layers "
              f"{layers.tolist()}; crack normal {np.round(normal, 4).tolist()}, {angle:.2f} deg from {NAMES[axis]}; "
              f"singular values {np.round(sv / sv.max(), 3).tolist()}")
    print(report)

    # one-sided selection: every damaging (owner) row is a bond with e . n > 0 ...
    assert owners.any(), report
    assert np.all(e[owners] @ n > 0.0), report
    # ... and each bond the law broke has exactly one owner, the particle on the -n
    # side; its reverse is broken by the symmetrisation only
    broken = (sim.state.damage >= 1.0) & (s.neighbours < s.n)
    assert np.all(sim.state.damage[s.reverse[broken]] >= 1.0), report
    own_here, own_there = sim.state.damaging[broken], sim.state.damaging[s.reverse[broken]]
    by_law = own_here | own_there
    # the rest were left by a particle that lost its support between two cracked layers
    left_by_debris = ~sim.state.supported[rows[broken]] | ~sim.state.supported[s.neighbours[broken]]
    assert np.all(left_by_debris[~by_law]), report
    assert np.all(own_here[by_law] ^ own_there[by_law]), report
    ahead = (s.X[s.neighbours[broken]] - s.X[rows[broken]]) @ n > 0  # this row's particle is on the -n side
    assert np.all(own_here[by_law] == ahead[by_law]), report

    # the mode that started each owner's damage is the pulled one
    modes = np.bincount(sim.state.failure_mode[np.unique(rows[owners])], minlength=len(MODES) + 1)
    print(f"owners' failure modes: {dict(zip(('none',) + MODES, modes.tolist()))}")
    assert modes[MODE_OF[axis]] >= 0.9 * modes.sum(), report
    # the crack plane: normal within 10 degrees of the mode's normal
    assert angle < 10.0, report
    # it lies at the apex of the stress profile, the middle of the bar (within two layers) ...
    assert abs(cut + 1 - along / 2) <= 2, report
    assert abs(np.median(mid[:, axis]) / spacing - along / 2) <= 2, report
    # ... forms before the apex time, when the central layers reach the strength, but not long before ...
    assert 0.7 * t_apex < sim.time < 1.1 * t_apex, report
    # ... spans the whole cross-section, and is one crack: its owners fill two adjacent
    # layers (at half the spacing, the same 0.5 mm: four)
    for k in range(3):
        if k != axis:
            assert np.ptp(mid[:, k]) >= (across - 1.5) * spacing, report
    assert len(layers) <= 2 * scale and np.ptp(layers) <= 2 * scale - 1, report
    return angle


def test_fibre_tension_crack_is_normal_to_the_fibres():
    check_crack(0)


def test_matrix_tension_crack_is_parallel_to_the_fibres():
    check_crack(1)


def test_delamination_crack_is_normal_to_c():
    check_crack(2)


# ---------------------------------------------------------------- compression modes

XC, YC = 1200.1e6, 199.8e6
WITH_COMPRESSION = {**CHANG_CHANG, "fibre_compression": "1200.1 MPa", "matrix_compression": "199.8 MPa"}
# squeezed axis -> (strength, mode, overdrive of v0). The viscosity acts on approaching
# pairs only and with the fastest wave speed, c_a: the compressive apex reaches 0.90 of
# rho c v0 along a and 0.79 along b (measured without the compression modes), so these
# overdrives put it 5 - 10 % above the strength, as the tension tests' do
SQUEEZED = {0: (XC, FIBRE_COMPRESSION, 1.17), 1: (YC, MATRIX_COMPRESSION, 1.39)}


@functools.lru_cache(maxsize=None)
def squeeze_until_it_fails(axis):
    """The bars of the tension tests with the initial velocity reversed, from +v0 to -v0:
    the release waves from the free ends leave the same triangular profile, in
    compression, whose apex -rho c v0 at the centre is the overdrive times the strength.
    Runs to the first step in which a bond starts to damage."""
    along, across, _, modulus, _ = CASES[axis]
    strength, _, overdrive = SQUEEZED[axis]
    c = math.sqrt(modulus / RHO)
    v0 = overdrive * strength / (RHO * c)
    t_apex = 0.5 * along * SPACING / c
    sim = Simulation(ply_deck(axis, along, across, -v0, 2.0 * t_apex, law=WITH_COMPRESSION))
    while sim.time < 2.0 * t_apex and not sim.state.damaging.any():
        sim.step(sim.stable_dt())
    return sim, t_apex


@pytest.mark.parametrize("axis", [0, 1], ids=["along the fibres", "across them"])
def test_a_squeezed_ply_fails_at_its_compressive_strength_on_the_plane_normal_to_the_load(axis):
    """Along a the fibre compression mode fires at X_c, across (along b) Chang & Chang's
    matrix compression at Y_c (no shear: the index is 1 at s_bb = -Y_c); within 3 %, read
    as the squeezed stress of the particles whose bonds started, in the step they did
    (the index crosses 1 between two steps, 0.4 - 1.3 % of the strength apart here).
    Their bonds all point to the +n side (the mode's one-sided selection) and the plane
    through the bonds' midpoints is normal to n, the fibre axis along a: the crack the
    mode cuts. The mode each of those particles records is that mode."""
    strength, mode, _ = SQUEEZED[axis]
    sim, t_apex = squeeze_until_it_fails(axis)
    s = sim.scene
    assert sim.state.damaging.any(), f"squeezed along {NAMES[axis]}: nothing failed by {sim.time:.3g} s"
    n = np.eye(3)[axis]
    rows = np.repeat(np.arange(s.n), np.diff(s.offsets))
    started = sim.state.damaging
    owners = np.unique(rows[started])
    squeezed = -sim.state.sigma[owners, axis, axis]  # the ply's axes are x, y, z ([0])
    e = s.X[s.neighbours[started]] - s.X[rows[started]]
    mid = 0.5 * (s.X[s.neighbours[started]] + s.X[rows[started]])
    normal, _ = crack_normal(mid)
    angle = math.degrees(math.acos(min(1.0, abs(normal @ n))))
    modes = np.bincount(sim.state.failure_mode[owners], minlength=len(MODES) + 1)
    print(f"squeezed along {NAMES[axis]}: {len(owners)} particles started {int(started.sum())} bonds at "
          f"{sim.time * 1e6:.3f} us (apex {t_apex * 1e6:.3f} us) under {squeezed.min() / 1e6:.1f} - "
          f"{squeezed.max() / 1e6:.1f} MPa, {squeezed.mean() / strength:.4f} of the strength; plane normal "
          f"{np.round(normal, 4).tolist()}, {angle:.2f} deg from {NAMES[axis]}; modes "
          f"{dict(zip(('none',) + MODES, modes.tolist()))}")
    assert np.all(squeezed >= strength * (1 - 1e-12))  # the criterion's own threshold: nothing fails early
    assert squeezed.mean() == pytest.approx(strength, rel=0.03)
    assert np.all(e @ n > 0.0)
    assert np.all(sim.state.failure_mode[owners] == mode)
    assert angle < 10.0
    # one plane normal to n: the owners lie in one or two adjacent particle layers along n
    layers = np.unique(np.rint(s.X[owners, axis] / SPACING - 0.5).astype(int))
    print(f"owner layers {layers.tolist()} of {CASES[axis][0]}; owners across the section: "
          f"{np.ptp(s.X[owners, (axis + 1) % 3]) / SPACING + 1:.0f} x {np.ptp(s.X[owners, (axis + 2) % 3]) / SPACING + 1:.0f}")
    assert np.ptp(layers) <= 1


@pytest.mark.slow
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_crack_orientation_finer(axis):
    """The same at half the spacing (8 x the particles, 1 - 3 min each on 2 cores).
    The crack is taken as formed when a gap keeps 10 % of its bonds. Along b and c it
    failed while a failed bond's ends touched at one spacing: the compressed pairs'
    springs shed debris and fired the law's other modes beside the crack
    (docs/decisions.md, Damage: *A failed bond's contact starts unloaded*)."""
    check_crack(axis, scale=2, ligament=0.10)


@pytest.mark.slow
@pytest.mark.parametrize("axis", [1, 2])
def test_fine_transverse_cracks_lie_as_the_mode_says_though_more_layers_fail(axis):
    """At half the spacing, by a looser measure than the check above (written when that
    one failed, and kept for its last assertion): the cut is through in the middle of the
    bar, about the apex time, the broken bonds' plane is normal to b (matrix) or c
    (delamination), and along c every damaging bond lies on the mode's side, e . c > 0."""
    scale = 2
    spacing = SPACING / scale
    sim, cut, t_apex, v0 = pull_until_cut(axis, spacing, scale, 0.10)
    along = CASES[axis][0] * scale
    n = np.eye(3)[axis]
    assert cut is not None
    *_, angle = crack_plane(sim, n)
    assert angle < 10.0
    assert abs(cut + 1 - along / 2) <= 2
    assert 0.7 * t_apex < sim.time < 1.1 * t_apex
    if axis == 2:
        s = sim.scene
        rows = np.repeat(np.arange(s.n), np.diff(s.offsets))
        e = s.X[s.neighbours] - s.X[rows]
        assert np.all(e[sim.state.damaging] @ n > 0.0)


@pytest.mark.parametrize("compression", [False, True])
def test_the_row_bound_is_at_least_every_bonds_index(compression):
    """The damage stage skips a particle whose row bound is below 1
    (hookspecs.Law.row_bound), so the bound must be at least the index of each of its
    bonds, whatever the bond's direction: random stresses about the strengths and
    directions in all eight octants, and the bound equal to the index of a bond
    that every mode selects."""
    config = ChangChang(**(CHANG_CHANG | ({"fibre_compression": "1200.1 MPa", "matrix_compression": "199.8 MPa"}
                                           if compression else {})))
    criterion, params = _compile(config)
    rng = np.random.default_rng(7)
    q = np.zeros(Q.SIZE)
    for _ in range(2000):
        q[Q.STRESS_I:Q.STRESS_I + 6] = rng.normal(0.0, 1.0, 6) * [2e9, 8e7, 8e7, 1e8, 1e8, 1e8]
        q[Q.DIRECTION:Q.DIRECTION + 3] = 0.0
        bound = chang_chang_row_bound(q, params)
        for octant in range(8):
            q[Q.DIRECTION:Q.DIRECTION + 3] = [1.0 if octant >> b & 1 else -1.0 for b in range(3)]
            assert criterion(q, params) <= bound * (1.0 + 1e-14)
        assert bound == pytest.approx(criterion(q, params), rel=1e-14)  # the last octant is (+, +, +)

