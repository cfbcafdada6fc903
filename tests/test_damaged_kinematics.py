"""`kinematics: damaged`: F and L weight a bond by 1 - w as its force does, so that the
forces are the gradient of the stored energy, and gradual growth cannot pump energy
into a scene (docs/decisions.md, Damage: *Gradual growth that cannot pump*)."""

import numpy as np
import pytest

from conftest import EXAMPLES, deck_from
from impact_watch import watch_impact
from sphdmg.solver import Simulation
from sphdmg.tools.bench.speed import impact_deck


def _block(kinematics: str) -> Simulation:
    """A free elastic block, 5 particles a side, whose bonds are partly damaged at
    random (each pair alike, none failed), deformed at random; no hourglass control, no
    viscosity, at rest."""
    deck = deck_from({
        "title": "damaged kinematics", "dimension": 3, "kernel": {"h_factor": 1.3}, "time": {"end": 1e-6},
        "hourglass": {"coefficient": 0}, "viscosity": {"linear": 0, "quadratic": 0},
        "materials": {"al": {"model": "linear_elastic", "density": 2700, "youngs_modulus": "70 GPa",
                             "poisson_ratio": 0.33}},
        "bodies": {"block": {"material": "al", "spacing": "1 mm",
                             "geometry": {"type": "box", "min": [0, 0, 0], "max": ["5 mm", "5 mm", "5 mm"]},
                             "damage": {"initiation": {"law": "max_stress", "strength": "1e5 MPa"},
                                        "growth": {"law": "gradual", "duration": "1 us"},
                                        "kinematics": kinematics}}}})
    sim = Simulation(deck)
    s, st = sim.scene, sim.state
    rng = np.random.default_rng(7)
    damage = 0.8 * rng.random(s.n_bonds)
    paired = s.reverse >= 0
    damage[paired] = np.maximum(damage[paired], damage[s.reverse[paired]])
    st.damage[:] = damage
    st.x[: s.n] += 0.01 * 1e-3 * rng.standard_normal((s.n, 3))
    sim.correction.run()
    return sim


def _energy_and_force(sim, x):
    sim.state.x[: sim.scene.n] = x
    sim.compute_forces()  # dt 0: no damage update, no material state advances
    return float(sim.scene.volume[: sim.scene.n] @ sim.state.stored_energy), sim.state.force[: sim.scene.n].copy()


@pytest.mark.parametrize("kinematics, gradient", [("damaged", True), ("intact", False)])
def test_the_forces_are_the_gradient_of_the_stored_energy_only_with_damaged_kinematics(kinematics, gradient):
    """The work of the forces over a small random displacement against the change of the
    stored energy (central differences): equal to 1e-6 with `damaged` (measured 5e-10);
    with `intact` (the paper's eq. 18: the force scaled by 1 - w, F and L not) the part
    a damaged bond withholds is not a gradient, and they differ by far more (measured
    29 %)."""
    sim = _block(kinematics)
    x0 = sim.state.x[: sim.scene.n].copy()
    direction = np.random.default_rng(11).standard_normal(x0.shape)
    step = 1e-9
    up, _ = _energy_and_force(sim, x0 + step * direction)
    down, _ = _energy_and_force(sim, x0 - step * direction)
    _, force = _energy_and_force(sim, x0)
    work = float(np.sum(force * direction))
    change = -(up - down) / (2 * step)
    mismatch = abs(work - change) / abs(change)
    if gradient:
        assert mismatch < 1e-6, (work, change)
    else:
        assert mismatch > 1e-2, (work, change)


@pytest.mark.validation  # a whole run (the lanes: tests/conftest.py)
def test_gradual_growth_on_the_cross_ply_plate_keeps_energy_and_momentum():
    """The ball on the cross-ply plate (coarse, 12 us) with gradual growth over 2 us,
    the scene that immediate growth keeps within 0.04 %: with `damaged` kinematics the
    worst energy imbalance stays below 0.1 % and momentum along the axis is kept to
    round-off, nothing being booked as withheld work. Measured 0.079 % and 0; with
    `intact` 0.15 %, a withheld work of -0.067 J (energy the damaged bonds put in) and
    momentum off by 0.09 % (docs/decisions.md)."""
    d = impact_deck(EXAMPLES, "ball_cross_ply_impact.json", 4)
    d["bodies"]["plate"]["damage"]["growth"] = {"law": "gradual", "duration": "2 us"}
    d["bodies"]["plate"]["damage"]["kinematics"] = "damaged"
    watched = watch_impact(deck_from(d), 100.0, "ball")
    ledger = watched.sim.measure_energy()
    assert watched.sim.time == pytest.approx(12e-6, rel=1e-9)
    assert watched.worst["energy"] < 1e-3, watched.worst
    assert watched.worst["momentum"] < 1e-12, watched.worst
    assert ledger.damage == 0.0 and ledger.fracture > 0.0
    assert int((watched.sim.state.damage >= 1).sum()) > 0


@pytest.mark.validation  # whole runs (the lanes: tests/conftest.py)
@pytest.mark.parametrize("example, body, projectile, end", [
    pytest.param("ball_cross_ply_impact.json", "plate", "ball", 6e-6, id="Chang-Chang, one-sided"),
    pytest.param("cube_plate_impact.json", "plate", "cube", 5e-6, id="max stress, each pair once")])
def test_every_step_leaves_each_weighted_row_as_a_rebuild_would(example, body, projectile, end):
    """After every step of a quarter model (two symmetry planes) with gradual growth: the
    L^-1 of every row is what rebuilding all of them from the damage gives, to the bit
    (so no row whose damage grew was missed, and a restart, which rebuilds them, goes on
    the same); the two bonds of each pair, mirror images included, have one damage; and
    the first failure is the first step that leaves a bond at 1."""
    d = impact_deck(EXAMPLES, example, 3 if projectile == "cube" else 4)
    d["bodies"][body]["damage"]["growth"] = {"law": "gradual", "duration": "0.5 us"}
    d["bodies"][body]["damage"]["kinematics"] = "damaged"
    sim = Simulation(deck_from(d))
    s, st = sim.scene, sim.state
    rebuilt, support = np.empty_like(st.Linv[: s.n]), np.empty(s.n, np.bool_)
    every_row = np.ones(s.n, np.bool_)
    paired = s.damage_partner >= 0
    first_at_one = None
    grown = 0
    while sim.time < end:
        sim.step(sim.stable_dt())
        grown += int(st.row_damaging.any())
        sim.correction._correction(s.X, s.volume, s.offsets, s.neighbours, st.damage, s.weighs_damage,
                                   s.gradient_weight, s.dim, s.n, rebuilt, support, every_row)
        assert rebuilt.tobytes() == st.Linv[: s.n].tobytes(), f"L^-1 not rebuilt at {sim.time:.3e} s"
        assert np.array_equal(support, st.supported[: s.n])
        assert np.array_equal(st.damage[paired], st.damage[s.damage_partner[paired]]), sim.time
        if first_at_one is None and (st.damage >= 1.0).any():
            first_at_one = sim.time
    assert grown > 10 and first_at_one is not None  # the check saw growth and failure
    assert sim.first_failure == pytest.approx(first_at_one, rel=1e-12)
