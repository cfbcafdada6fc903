"""Shock physics of the elastic-plastic-hydrodynamic material: shock speed and
elastic precursor in a long target, a 3D column against the 1D trace, and
symmetric impacts from 50 to 2000 m/s on the Hugoniot."""

import numpy as np
import pytest

from conftest import deck_from, example, flyer_plate_pair
from sphdmg.analysis.elastic_impact import crossing_time
from oracles.hugoniot import from_deck, impedance_match
from sphdmg.solver import run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

ONE_D = example("flyer_plate_1d.json")
del ONE_D["bodies"]["target"]["damage"]  # the undamaged shock physics
AL = ONE_D["materials"]["al6061"]


def _symmetric_impact(dim, velocity, spacing="50 um", target="40 mm", gauges=(), end=None, width_cells=4):
    """Al 6061-T6 5 mm flyer on an Al target; in 3D a column with four symmetry planes."""
    s = deck_from(ONE_D).bodies["target"].spacing if spacing == "50 um" else float(spacing)
    L = float(target.split()[0]) * 1e-3
    d = {"title": f"Al on Al at {velocity} m/s", "dimension": dim, "time": {"end": end or 0.8 * L / 5240},
         "viscosity": ONE_D["viscosity"], "materials": {"al6061": AL},
         "bodies": {"flyer": {"material": "al6061", "spacing": s, "velocity": [velocity],
                              "geometry": {"type": "box", "min": [-0.005], "max": [0.0]}},
                    "target": {"material": "al6061", "spacing": s,
                               "geometry": {"type": "box", "min": [0.0], "max": [L]}}},
         "contact": [{"bodies": ["flyer", "target"]}],
         "gauges": {f"g{k}": {"body": "target", "at": [x], "record": ["stress_xx", "velocity_x"]}
                    for k, x in enumerate(gauges)}}
    if dim == 3:
        w = width_cells * s
        for b in d["bodies"].values():
            g = b["geometry"]
            g["min"], g["max"] = [0, 0, g["min"][0]], [w, w, g["max"][0]]
            if "velocity" in b:
                b["velocity"] = [0, 0, velocity]
        d["boundaries"] = [{"type": "symmetry", "point": p, "normal": n}
                           for p, n in (([0, 0, 0], [1, 0, 0]), ([w, 0, 0], [-1, 0, 0]),
                                        ([0, 0, 0], [0, 1, 0]), ([0, w, 0], [0, -1, 0]))]
        for g in d["gauges"].values():
            g["at"] = [1.5 * s, 1.5 * s, g["at"][0]]
            g["record"] = ["stress_zz", "velocity_z"]
    return deck_from(d)


def test_shock_speed_and_elastic_precursor_in_a_long_target():
    deck = _symmetric_impact(1, 304.0, gauges=(0.010, 0.030))
    r = run(deck, write=False, progress=False)
    sc = r.simulation.scene
    x = [sc.X[g.particle, 0] for g in sc.gauges]
    up = 152.0
    hel = -(2703 * 5240**2 + 4 / 3 * 27.6e9) * 0.29e9 / (2 * 27.6e9)
    level = 0.5 * (hel + -2.35e9)  # between the precursor and the plastic state
    t = [crossing_time(r.gauges[f"g{k}"]["time"], r.gauges[f"g{k}"]["stress_xx"], level) for k in range(2)]
    us = (x[1] - x[0]) / (t[1] - t[0])
    assert us / (5240 + 1.4 * up) - 1 == pytest.approx(0, abs=0.02)
    # the precursor plateau at the far gauge, between its arrival and the plastic shock
    g = r.gauges["g1"]
    t_elastic = crossing_time(g["time"], g["stress_xx"], 0.5 * hel)
    between = (g["time"] > t_elastic + 0.3 * (t[1] - t_elastic)) & (g["time"] < t[1] - 0.3 * (t[1] - t_elastic))
    precursor = np.median(g["stress_xx"][between])
    assert precursor / hel - 1 == pytest.approx(0, abs=0.10)


def _plateau_error(r, velocity, dim):
    hug = from_deck(deck_from(ONE_D).materials["al6061"])
    exact = impedance_match(hug, hug, velocity).target.state.sigma
    q = "stress_xx" if dim == 1 else "stress_zz"
    g = r.gauges["g0"]
    t_arrive = crossing_time(g["time"], g[q], 0.5 * exact)
    late = g["time"] > t_arrive + 0.3 * (g["time"][-1] - t_arrive)
    return np.mean(g[q][late]) / exact - 1


@pytest.mark.parametrize("velocity", [50.0, 500.0, 1000.0, 2000.0])
def test_symmetric_impacts_stay_on_the_hugoniot_1d(velocity):
    deck = _symmetric_impact(1, velocity, target="10 mm", gauges=(0.004,), end=1.5e-6)
    r = run(deck, write=False, progress=False)
    assert r.summary["status"] == "completed"
    assert np.isfinite(r.simulation.state.v).all()
    assert _plateau_error(r, velocity, 1) == pytest.approx(0, abs=0.03)


@pytest.mark.parametrize("velocity", [50.0, 2000.0])
def test_symmetric_impacts_stay_on_the_hugoniot_3d(velocity):
    deck = _symmetric_impact(3, velocity, spacing="1e-4", target="10 mm", gauges=(0.004,), end=1.5e-6)
    r = run(deck, write=False, progress=False)
    assert np.isfinite(r.simulation.state.v).all()
    assert _plateau_error(r, velocity, 3) == pytest.approx(0, abs=0.03)


@pytest.mark.parametrize("spacing", [pytest.param(1e-4, id="coarse"), pytest.param(5e-5, id="full", marks=pytest.mark.slow)])
def test_3d_column_reproduces_the_1d_gauge(spacing):
    one, three = flyer_plate_pair(spacing)
    for deck in (one, three):
        del deck["bodies"]["target"]["damage"]
    four_in = f"{10 + 3.5 * spacing * 1e3} mm"
    one["gauges"]["pmma"]["at"] = [four_in]
    three["gauges"]["pmma"]["at"][2] = four_in
    r1 = run(deck_from(one), write=False, progress=False)
    r3 = run(deck_from(three), write=False, progress=False)
    t = r1.gauges["pmma"]["time"]
    s3 = np.interp(t, r3.gauges["pmma"]["time"], r3.gauges["pmma"]["stress_zz"])
    l1 = np.trapezoid(np.abs(s3 - r1.gauges["pmma"]["stress_xx"]), t) / (0.768e9 * t[-1])
    assert l1 < 0.03, f"L1 {100 * l1:.2f} %"
