"""1D elastic bar impact (examples/elastic_bar_impact_1d.json) against the exact
answer: plateau -rho c v / 2, arrival x / c, end x / c + 2 L_flyer / c, and the
L1 error of the whole history, which must fall as the spacing is halved."""

import numpy as np
import pytest

from conftest import deck_from, example
from sphdmg.analysis.elastic_impact import ElasticImpact, crossing_time, longitudinal_speed, plateau, relative_l1
from sphdmg.solver import run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

DECK = example("elastic_bar_impact_1d.json")


def _run(refine: int = 1, **changes):
    s = DECK["bodies"]["target"]["spacing"] / refine
    d = deck_from(DECK, **{"bodies.flyer.spacing": s, "bodies.target.spacing": s, "time.end": "2.8 us", **changes})
    r = run(d, write=False, progress=False)
    g = r.gauges["mid"]
    sc = r.simulation.scene
    depth = sc.X[sc.gauges[0].particle, 0]  # the gauge particle's own position
    m = d.materials["steel"]
    exact = ElasticImpact(m.density, longitudinal_speed(m.youngs_modulus, m.poisson_ratio, m.density),
                          d.bodies["flyer"].velocity[0], 0.005)
    return g["time"], g["stress_xx"], exact, depth


def l1_error(t, s, exact, depth):
    return relative_l1(t, s, exact.stress_history(t, depth), exact.stress, (0.0, exact.end(depth)))


def test_plateau_arrival_and_end_at_200_particles():
    t, s, exact, depth = _run()
    level = plateau(t, s, exact.arrival(depth) + 0.3e-6, exact.end(depth) - 0.3e-6)
    # SVK is geometrically nonlinear: at 100 m/s (strain 0.85 %) its plateau lies 0.65 % below the linear one
    assert level / exact.stress - 1 == pytest.approx(0, abs=0.01)
    arrival = crossing_time(t, s, exact.stress / 2)
    end = crossing_time(t, s, exact.stress / 2, after=arrival + 0.1e-6)
    assert arrival / exact.arrival(depth) - 1 == pytest.approx(0, abs=0.02)
    assert end / exact.end(depth) - 1 == pytest.approx(0, abs=0.02)


def test_l1_error_below_5_percent_at_200_particles():
    assert l1_error(*_run()) <= 0.05


@pytest.mark.parametrize("refinements", [pytest.param((1, 2), id="coarse"),
                                         pytest.param((1, 2, 4), id="full", marks=pytest.mark.slow)])
def test_l1_error_falls_with_spacing(refinements):
    errors = [l1_error(*_run(k)) for k in refinements]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("L1 errors", errors, "observed orders", orders)
    # a travelling discontinuity converges in L1 at order 1/2 or so with an inviscid scheme
    assert np.all(orders > 0.3), f"errors {errors}"


def test_flyer_stops_and_separates():
    """Equal impedances: the flyer hands all its momentum to the target and comes off it."""
    d = deck_from(DECK, **{"time.end": "3.5 us"})
    r = run(d, write=False, progress=False)
    sim = r.simulation
    flyer = sim.scene.body[: sim.scene.n] == 0
    m, v = sim.scene.mass, sim.state.v[: sim.scene.n, 0]
    p0 = m[flyer].sum() * 100.0
    assert abs((m[flyer] @ v[flyer]) / p0) < 0.02
    assert (m[~flyer] @ v[~flyer]) / p0 == pytest.approx(1.0, abs=0.02)
    assert sim.state.contact_energy.sum() == 0.0
    gap = sim.state.x[~flyer, 0].min() - sim.state.x[flyer, 0].max()
    assert gap > d.bodies["flyer"].spacing  # farther apart than the contact distance
