"""Weak spots and strength scatter (a body's damage.weak_spots and damage.scatter,
docs/architecture.md §5.7): per-particle strength factors f, a bond failing at the
smaller f of its two ends times the criterion's strengths, and the failure mode
each bond and particle records.

The driver tests call a generated damage driver on two particles, as
tests/test_laws.py does; the bar tests run a 1D bar in uniform tension (a linear
velocity field that grips at both ends keep), where every bond sees the same
stress, so the first bond to fail is the one of the weakest factor and fails at
that factor times the strength."""

from __future__ import annotations

import contextlib
import io
import json
import math

import h5py
import numpy as np
import pytest

from conftest import deck_from
from sphdmg.core.damage import first_modes, needs_mask
from sphdmg.core.drivers import drivers
from sphdmg.registry import get_registry
from sphdmg.setup.laws import weibull_scale
from sphdmg.setup.scene import build_scene

MPa = 1e6
STEEL = {"model": "linear_elastic", "density": 7850, "youngs_modulus": "200 GPa", "poisson_ratio": 0.3}
STRENGTH = 500 * MPa


def bar(particles=100, spacing=1e-4, damage=None, dimension=1, **extra):
    """A 1D bar of `particles`, max-stress + immediate unless `damage` says otherwise."""
    damage = {"initiation": {"law": "max_stress", "strength": STRENGTH}, "growth": {"law": "immediate"},
              **(damage or {})}
    length = particles * spacing
    body = {"material": "steel", "spacing": spacing, "damage": damage,
            "geometry": {"type": "box", "min": [0.0] * dimension, "max": [length] + [4 * spacing] * (dimension - 1)}}
    return {"title": "bar", "dimension": dimension, "time": {"end": 1e-6}, "materials": {"steel": STEEL},
            "bodies": {"bar": body}, **extra}


# ---------------------------------------------------------------- the factors


def weibull_fit(x: np.ndarray) -> tuple[float, float]:
    """Maximum-likelihood Weibull (modulus, scale) of a sample: the modulus k solves
    sum(x^k ln x) / sum(x^k) - 1/k = mean(ln x), which rises with k (bisection)."""
    ln = np.log(x)

    def excess(k):
        w = x**k
        return (w @ ln) / w.sum() - 1.0 / k - ln.mean()

    lo, hi = 0.1, 200.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) < 0 else (lo, mid)
    k = 0.5 * (lo + hi)
    return k, float(np.mean(x**k)) ** (1.0 / k)


def test_the_weibull_factors_have_the_decks_mean_and_modulus():
    """20 000 particles of modulus 10: the sample mean and the fitted distribution's mean
    are 1, and the maximum-likelihood modulus 10, within 5 % (measured: 1.0011, 1.0010
    and 10.02; the modulus's standard error at this size is 0.6 %)."""
    modulus = 10.0
    scene = build_scene(deck_from(bar(20_000, 1e-5, {"scatter": {"distribution": "weibull", "modulus": modulus,
                                                                  "seed": 7}})))
    f = scene.strength[: scene.n]
    assert len(f) == 20_000
    k, scale = weibull_fit(f)
    print(f"Weibull sample of {len(f)}: mean {f.mean():.5f}, fitted modulus {k:.4f} (deck {modulus}), "
          f"fitted mean {scale * math.gamma(1 + 1 / k):.5f}")
    assert f.mean() == pytest.approx(1.0, rel=0.05)
    assert scale * math.gamma(1 + 1 / k) == pytest.approx(1.0, rel=0.05)
    assert k == pytest.approx(modulus, rel=0.05)
    assert weibull_scale(modulus) == pytest.approx(1 / math.gamma(1.1), rel=1e-15)


def test_one_seed_gives_the_same_factors_to_the_bit_and_another_seed_others():
    def factors(seed):
        deck = bar(500, damage={"scatter": {"distribution": "weibull", "modulus": 8, "seed": seed}})
        return build_scene(deck_from(deck)).strength

    first, again, other = factors(3), factors(3), factors(4)
    assert first.tobytes() == again.tobytes()
    assert not np.any(first == other)


def test_weak_spots_multiply_and_ghosts_take_their_images_factor():
    """Two overlapping regions and a symmetry plane at x = 0: a particle in both gets the
    product, a ghost its image's factor. The bar's particles sit at (k + 1/2) s."""
    s = 1e-4
    spots = [{"region": {"min": [0.0], "max": [3 * s]}, "factor": 0.9},
             {"region": {"min": [2 * s], "max": [5 * s]}, "factor": 0.8}]
    scene = build_scene(deck_from(bar(20, s, {"weak_spots": spots},
                                      boundaries=[{"type": "symmetry", "point": [0.0], "normal": [1.0]}])))
    f = scene.strength
    assert f[:6].tolist() == pytest.approx([0.9, 0.9, 0.9 * 0.8, 0.8, 0.8, 1.0], rel=1e-15)
    assert np.all(f[6: scene.n] == 1.0)
    assert len(f) == scene.n_total > scene.n
    assert np.array_equal(f[scene.n:], f[scene.ghost_source])


def test_a_body_without_weak_spots_or_scatter_has_no_factors():
    deck = deck_from(bar(20))
    scene = build_scene(deck)
    assert len(scene.strength) == 0
    from sphdmg.setup.laws import compile_damage

    (law,) = compile_damage(deck, scene)
    assert len(law.weakness) == len(law.row_weakness) == 0
    assert law.driver.WEAKENED is False and law.driver.SCALE_STRESS is False


# ---------------------------------------------------------------- the driver


def _pair(kernel, params, sigma_i, sigma_j, factors, law_axes=None, screened=False, pairs_once=False,
          scale_stress=False, exponent=1, mode=None, needs=("traction", "max_principal")):
    """Initiation on two particles 1 mm apart along x with stresses sigma_i and sigma_j:
    (damaging, bond_mode) of bonds 0->1 and 1->0, with strength factors `factors`."""
    grow = get_registry().laws("growth")["immediate"].law
    growth, p_grow = grow.compile(grow.config(law="immediate"))
    driver = drivers(kernel, growth, None, mode, weakened=factors is not None, scale_stress=scale_stress)
    X = np.array([[0.0, 0, 0], [1e-3, 0, 0]])
    sigma = np.array([sigma_i, sigma_j], float)
    axes = np.ascontiguousarray(np.broadcast_to(np.eye(3) if law_axes is None else law_axes, (2, 3, 3)))
    offsets, neighbours, reverse = np.array([0, 1, 2]), np.array([1, 0], np.uint32), np.array([1, 0])
    weakness = row_weakness = np.zeros(0)
    if factors is not None:
        weakness = np.asarray(factors, float) ** -float(exponent)
        row_weakness = np.full(2, weakness.max())
    damage, damaging, failed = np.zeros(2), np.zeros(2, np.bool_), np.zeros(2, np.bool_)
    bond_mode = np.zeros(2, np.int8)
    # tension bounds of the screen: the largest principal stress is sigma_xx here
    tension = np.array([sigma_i[0][0], sigma_j[0][0]], float)
    driver.damage_bonds(0, 2, params, needs_mask(needs), p_grow, needs_mask([]), screened, tension,
                        float(tension.max()), 0.0, pairs_once, np.array([0, 2]), reverse, X.copy(), X, offsets,
                        neighbours, sigma, axes, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(0), 1e-9, damage,
                        damaging, np.zeros(2, np.bool_), np.zeros((2, 1)), failed, np.zeros(2, np.bool_), weakness,
                        row_weakness, np.array([0, 3], np.int8) if mode is None else np.arange(6, dtype=np.int8), bond_mode,
                        np.zeros(2, np.bool_))
    return damaging.tolist(), bond_mode.tolist()


def _uniaxial(value, a=0, b=0):
    s = np.zeros((3, 3))
    s[a, b] = s[b, a] = value
    return s


def _max_stress():
    law = get_registry().laws("initiation")["max_stress"].law
    kernel, params = law.compile(law.config(law="max_stress", strength=STRENGTH))
    assert law.strength_exponent == 1
    return kernel, np.asarray(params, float)


@pytest.mark.parametrize("screened", [False, True])
def test_a_bond_fails_at_its_weaker_ends_factor_times_the_strength(screened):
    """Max-stress along the bond; particle 1 at f = 0.9, particle 0 at 1: the pair's bonds
    take 0.9 (the weaker end decides), so 0.89 of the strength holds and 0.91 breaks both
    copies; with the screen on, the row's bound counts the weak neighbour too."""
    kernel, params = _max_stress()
    for load, expected in ((0.89, [False, False]), (0.91, [True, True])):
        s = _uniaxial(load * STRENGTH)
        damaging, mode = _pair(kernel, params, s, s, [1.0, 0.9], screened=screened)
        assert damaging == expected, load
        assert mode == [3 * d for d in expected]  # mode_codes[1] = 3: the run's number of max_stress's one mode
    # unweakened, the same driver source without the switch: 0.91 holds
    s = _uniaxial(0.91 * STRENGTH)
    assert _pair(kernel, params, s, s, None, screened=screened)[0] == [False, False]


def test_pairs_once_copies_the_mode_into_the_reverse_bond():
    kernel, params = _max_stress()
    s = _uniaxial(1.1 * STRENGTH)
    assert _pair(kernel, params, s, s, None, pairs_once=True) == ([True, True], [3, 3])


def test_a_quadratic_index_divided_by_f_squared_fails_at_f_times_the_strength():
    """A criterion of (traction / X)^2 declares strength exponent 2: the driver divides it
    by f^2, so f = 0.8 fails at 0.8 X (by f alone it would fail at sqrt(0.8) X = 0.894 X)."""
    from sphdmg.hookspecs import Q, jit

    @jit
    def squared(q, params):
        return (q[Q.TRACTION] / params[0]) ** 2

    params = np.array([STRENGTH])
    for load, expected in ((0.79, False), (0.81, True), (0.88, True)):
        s = _uniaxial(load * STRENGTH)
        assert _pair(squared, params, s, s, [0.8, 0.8], exponent=2)[0] == [expected] * 2, load


def test_chang_chang_without_an_exponent_fails_at_f_times_y_c_in_matrix_compression():
    """Chang-Chang's matrix compression mixes a quadratic and a linear term; the driver
    gives it the stress divided by f (strength_exponent None), so with f = 0.8 the mode
    fires at 0.8 Y_c to the round-off: 0.999 of that holds, 1.001 breaks. Dividing the
    index by f^2 would move it to 0.816 Y_c for IM7/8552 (Y_c / 2 S_c = 1.082), 2 % late."""
    from sphdmg_plugins.chang_chang import MATRIX_COMPRESSION

    law = get_registry().laws("initiation")["chang_chang"].law
    config = law.config(law="chang_chang", fibre_tension=2326.2e6, matrix_tension=62.3e6, shear=92.3e6,
                        normal_tension=62e6, shear_bc=92e6, shear_ca=92e6, shear_modulus=5.29e9, alpha=2.9e-26,
                        matrix_compression=199.8e6)
    kernel, params = law.compile(config)
    needs = ("material_stress", "material_direction")
    axes = np.array([[0.0, 1, 0], [1.0, 0, 0], [0, 0, -1.0]])  # b = x, along the bond
    for load, expected in ((0.999, False), (1.001, True)):
        s = _uniaxial(-load * 0.8 * 199.8e6)
        damaging, mode = _pair(kernel, np.asarray(params, float), s, s, [0.8, 1.0], law_axes=axes, needs=needs,
                               scale_stress=True, mode=law.mode)
        # only the owner on the +b side: 0->1 (direction +x = +b)
        assert damaging == [expected, False], load
        assert mode == [MATRIX_COMPRESSION if expected else 0, 0]
    A = (199.8 / (2 * 92.3)) ** 2
    f = 0.8  # index / f^2 = 1 at x = |s_bb| / Y_c solving A x^2 - (A - 1) x = f^2
    x = ((A - 1) + math.sqrt((A - 1) ** 2 + 4 * A * f * f)) / (2 * A)
    assert x == pytest.approx(0.816, abs=5e-4)


def test_the_first_damaging_bond_names_the_particles_mode():
    """Row order breaks a tie within one stage; a particle keeps the mode it has."""
    offsets = np.array([0, 3, 5, 7])
    bond_mode = np.array([0, 2, 1, 0, 0, 4, 4], np.int8)
    particle = np.array([0, 0, 5], np.int8)
    first_modes(0, 3, offsets, bond_mode, particle)
    assert particle.tolist() == [2, 0, 5]
    threaded = np.array([0, 0, 5], np.int8)
    first_modes.threaded(0, 3, offsets, bond_mode, threaded)
    assert threaded.tolist() == [2, 0, 5]


# ---------------------------------------------------------------- bad input


def _validate(tmp_path, deck) -> tuple[int, str]:
    from sphdmg.cli import main

    path = tmp_path / "deck.json"
    path.write_text(json.dumps({**deck, "output": {"file": "out.h5"}}))
    err = io.StringIO()
    with contextlib.chdir(tmp_path), contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(["validate", str(path)])
    return code, err.getvalue().replace(str(path), "deck.json")


@pytest.mark.parametrize("damage, line", [
    ({"weak_spots": [{"region": {"min": [0.02], "max": [0.03]}, "factor": 0.9}]},
     "bodies.bar.damage.weak_spots.0.region: holds no particle of body 'bar'; expected a region around at least one "
     "particle's centre (the particles of a box lie half a spacing inside its faces)"),
    ({"weak_spots": [{"region": {"min": [0.0], "max": [0.0]}, "factor": 0.9}]},  # on the face, not a centre
     "bodies.bar.damage.weak_spots.0.region: holds no particle of body 'bar'; expected a region around at least one "
     "particle's centre (the particles of a box lie half a spacing inside its faces)"),
    ({"weak_spots": [{"region": {"min": [0.0, 0.0], "max": [0.001]}, "factor": 0.9}]},
     "bodies.bar.damage.weak_spots.0.region.min: expected 1 component (dimension 1), got 2"),
    ({"weak_spots": [{"region": {"min": [0.0], "max": [0.001]}, "factor": 0}]},
     "bodies.bar.damage.weak_spots.0.factor: must be greater than 0.0, got 0"),
    ({"weak_spots": [{"region": {"min": [0.0], "max": [0.001]}}]},
     "bodies.bar.damage.weak_spots.0.factor: required field is missing"),
    ({"scatter": {"distribution": "weibull", "modulus": 0}},
     "bodies.bar.damage.scatter.modulus: must be greater than 0.0, got 0"),
    ({"scatter": {"distribution": "weibull", "modulus": -2.5, "seed": 1}},
     "bodies.bar.damage.scatter.modulus: must be greater than 0.0, got -2.5"),
    ({"scatter": {"distribution": "normal", "modulus": 10}},
     "bodies.bar.damage.scatter.distribution: expected 'weibull', got 'normal'"),
    ({"scatter": {"distribution": "weibull", "modulus": 10, "seed": -1}},
     "bodies.bar.damage.scatter.seed: must be at least 0, got -1"),
])  # fmt: skip
def test_bad_weak_spots_and_scatter_exit_2_naming_the_field(tmp_path, damage, line):
    code, err = _validate(tmp_path, bar(10, 1e-4, damage))
    assert (code, err) == (2, f"invalid deck deck.json:\n  {line}\n")


def test_a_strong_spot_is_allowed(tmp_path):
    """A factor above 1 strengthens (a coupon's tabs, so that it does not break in the grips)."""
    code, err = _validate(tmp_path, bar(10, 1e-4, {"weak_spots": [{"region": {"min": [0.0], "max": [3e-4]},
                                                                     "factor": 1.5}]}))
    assert (code, err) == (0, "")


# ---------------------------------------------------------------- end to end


def pulled_bar(damage, particles=60, spacing=1e-4, rate=2e3):
    """The bar stretched at a uniform strain rate, both end particles held at the
    velocity of the linear field (the strain rate `rate`), so that no wave runs and
    every bond sees the same stress; run until a bond fails."""
    from sphdmg.solver import Simulation

    length = particles * spacing
    v_end = 0.5 * rate * (length - spacing)
    deck = bar(particles, spacing, damage)
    deck["bodies"]["bar"]["velocity"] = {"type": "linear", "axis": 0, "from": -0.5 * rate * length,
                                         "to": 0.5 * rate * length}
    deck["boundaries"] = [{"type": "velocity", "region": {"min": [0.0], "max": [spacing]}, "velocity": [-v_end]},
                          {"type": "velocity", "region": {"min": [length - spacing], "max": [length]},
                           "velocity": [v_end]}]
    modulus = 200e9 * 0.7 / (1.3 * 0.4)  # lambda + 2 mu: uniaxial strain
    deck["time"]["end"] = 2.0 * STRENGTH / (modulus * rate)
    sim = Simulation(deck_from(deck))
    s = sim.scene
    middle = slice(particles // 4, 3 * particles // 4)
    peak = 0.0
    while sim.time < deck["time"]["end"]:
        sim.step(sim.stable_dt())
        if (sim.state.damage >= 1.0).any():
            break
        peak = max(peak, float(sim.state.sigma[middle, 0, 0].mean()))
    broken = np.nonzero(sim.state.damage >= 1.0)[0]
    rows = np.repeat(np.arange(s.n), np.diff(s.offsets))
    return sim, peak, set(rows[broken].tolist()) | set(s.neighbours[broken].tolist())


pulled = pytest.mark.validation


@pulled
def test_a_weak_spot_moves_the_failure_stress_by_its_factor():
    """Max-stress 500 MPa, one particle at mid-length with factor 0.9: the bar's peak stress
    is 0.9 of the bar without it within 5 %, and every first broken bond has an end there."""
    _, whole, _ = pulled_bar({})
    # holds the particle at 2.95 mm alone (centres at (k + 1/2) s)
    spot = {"region": {"min": [2.9e-3], "max": [3.0e-3]}, "factor": 0.9}
    sim, weak, ends = pulled_bar({"weak_spots": [spot]})
    weak_particle = int(np.nonzero(sim.scene.strength[: sim.scene.n] < 1.0)[0][0])
    print(f"peak stress {whole / 1e6:.2f} MPa without the weak spot, {weak / 1e6:.2f} MPa with it: "
          f"ratio {weak / whole:.4f}; broken bonds' ends {sorted(ends)}")
    assert whole == pytest.approx(STRENGTH, rel=0.05)
    assert weak / whole == pytest.approx(0.9, rel=0.05)
    assert weak_particle in ends
    s = sim.scene
    rows = np.repeat(np.arange(s.n), np.diff(s.offsets))
    broken = sim.state.damage >= 1.0
    assert np.all((rows[broken] == weak_particle) | (s.neighbours[broken] == weak_particle))


@pulled
def test_scatter_breaks_the_bar_at_its_weakest_particle_first():
    """Weibull modulus 10: the first bonds to fail join the particle of the smallest factor,
    at that factor times the strength (within 5 %)."""
    sim, peak, ends = pulled_bar({"scatter": {"distribution": "weibull", "modulus": 10, "seed": 5}})
    f = sim.scene.strength[: sim.scene.n]
    weakest = int(np.argmin(f))
    print(f"weakest factor {f[weakest]:.4f} at particle {weakest}; peak {peak / 1e6:.2f} MPa = "
          f"{peak / STRENGTH:.4f} of the strength; broken bonds' ends {sorted(ends)}")
    assert weakest in ends
    assert peak / STRENGTH == pytest.approx(f[weakest], rel=0.05)


@pulled
def test_the_result_file_records_strengths_and_failure_modes(tmp_path):
    """/snapshots/<k>/strength is the factor per particle; /snapshots/<k>/failure_mode an
    enumeration whose names map the numbers; the checkpoint keeps both modes."""
    from sphdmg.solver import run

    deck = bar(40, 1e-4, {"scatter": {"distribution": "weibull", "modulus": 10, "seed": 5}})
    deck["bodies"]["bar"]["velocity"] = {"type": "linear", "axis": 0, "from": -30, "to": 30}
    deck["time"]["end"] = 1e-6
    deck["output"] = {"every": 5e-7}
    result = run(deck_from(deck), output=tmp_path / "bar.h5", progress=False)
    sim = result.simulation
    with h5py.File(tmp_path / "bar.h5") as f:
        last = f["snapshots"][sorted(f["snapshots"])[-1]]
        assert np.array_equal(last["strength"][...], sim.scene.strength[: sim.scene.n])
        mode = last["failure_mode"]
        assert h5py.check_enum_dtype(mode.dtype) == {"none": 0, "max_stress": 1}
        assert np.array_equal(mode[...], sim.state.failure_mode)
        assert (mode[...] == 1).any() and (mode[...] == 0).any()
    with h5py.File(tmp_path / "bar.checkpoint.h5") as f:
        assert np.array_equal(f["fields/bond_mode"][...], sim.state.bond_mode)
        assert np.array_equal(f["fields/failure_mode"][...], sim.state.failure_mode)
