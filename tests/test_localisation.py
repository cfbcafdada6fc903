"""Spall that converges: a 3 mm Al flyer on a free-backed 6 mm Al target at 304 m/s,
with the flyer-plate example's damage block. With the paper's law the damage spreads
as the spacing shrinks (eq. 24's opening is the strain times a length proportional to
the spacing); with `characteristic_length` and `growth_while: loaded` it stays on one
plane at every spacing and does not move with the time step or the viscosity
(docs/decisions.md, Damage: *Spall that converges*). The plane is where the target is
first cut through; an independent hydrocode first fails at 3.03 mm."""

import copy

import numpy as np
import pytest

from conftest import EXAMPLES, deck_from, example
from sphdmg.analysis.spall import crossing_bonds, cut_planes, first_cut
from sphdmg.io.recorder import mean_damage
from sphdmg.solver import Simulation

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

END = 5e-6


def free_backed(spacing: float, converging: bool = True, **numerics) -> dict:
    d = copy.deepcopy(example("flyer_plate_1d.json"))
    d["bodies"]["flyer"].update(spacing=spacing, geometry={"type": "box", "min": ["-3 mm"], "max": [0.0]})
    d["bodies"]["target"].update(spacing=spacing, geometry={"type": "box", "min": [0.0], "max": ["6 mm"]})
    del d["bodies"]["window"]
    d["contact"] = [{"bodies": ["flyer", "target"]}]
    d["gauges"] = {}
    d["time"]["end"] = END
    damage = d["bodies"]["target"]["damage"]
    if converging:
        damage["growth_while"] = "loaded"
        damage["growth"]["characteristic_length"] = "50 um"
    changes = {"time.cfl": numerics["cfl"]} if "cfl" in numerics else {}
    if "linear" in numerics:
        changes["viscosity.linear"] = numerics["linear"]
    return deck_from(d, **changes)


def spall(spacing: float, converging: bool = True, **numerics) -> tuple[float, float]:
    """The first-cut plane (m) and the largest distance from it of a target particle
    with mean damage >= 0.5 at 5 us."""
    sim = Simulation(free_backed(spacing, converging, **numerics))
    cut = first_cut(sim, "target", until=END)
    assert cut is not None, f"the target is not cut through by {END} s at {spacing} m"
    while sim.time < END * (1 - 1e-9):
        sim.step(min(sim.stable_dt(), END - sim.time))
    n = sim.scene.n
    x = sim.scene.X[:n, 0]
    damaged = (x > 0) & (mean_damage(sim.state, sim.scene)[:n] >= 0.5)
    plane = float(cut[1].mean())
    return plane, float(np.abs(x[damaged] - plane).max())


def test_the_run_keeps_the_cut_its_bonds_show():
    """The run's count of intact bonds across each plane (solver.cuts) against every
    plane's bonds looked at after each step: the same step, the same planes."""
    sim = Simulation(free_backed(60e-6))
    planes = np.arange(1, 100) * 60e-6
    crossing = crossing_bonds(sim.scene, "target", 0, planes)
    while not len(cut := cut_planes(sim.state.damage, crossing)):
        assert "target" not in sim.first_cuts
        sim.step(sim.stable_dt())
    time, kept = sim.first_cuts["target"]
    assert time == sim.time
    assert kept == pytest.approx(planes[cut].tolist(), abs=1e-12)


@pytest.fixture(scope="module")
def coarse():
    return {dx: spall(dx) for dx in (60e-6, 30e-6)}


def test_the_damage_stays_on_one_plane(coarse):
    """Measured: within 0.18 mm (60 um) and 0.195 mm (30 um) of the cut; with the
    paper's law 0.51 and 0.57 mm, and 2.3 mm at 15 um."""
    for dx, (plane, spread) in coarse.items():
        assert spread <= 0.5e-3, f"damage {spread * 1e3:.3f} mm from the cut at {dx * 1e6:.0f} um"
        assert plane == pytest.approx(3.03e-3, abs=0.1e-3)


def test_the_plane_does_not_move_between_resolutions(coarse):
    """Measured: 2.97 and 3.00 mm."""
    assert abs(coarse[60e-6][0] - coarse[30e-6][0]) < 0.1e-3


def test_the_papers_law_spreads_at_fifteen_microns():
    """The case the options are for: without them the 15 um target first fails at 3.8 us
    and damages particles 2.3 mm from its cut (docs/decisions.md)."""
    plane, spread = spall(15e-6, converging=False)
    assert spread > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("dx", [60e-6, 30e-6, 15e-6])
def test_the_plane_stays_put_under_the_time_step_and_the_viscosity(dx):
    """Halving the CFL number or moving the linear viscosity 20 % either way moves the
    cut by less than 2 spacings, and the damage stays within 0.5 mm of it. Measured: at
    most 0.03 mm at 60 um, 0.015 mm at 30 and 15 um."""
    plane, spread = spall(dx)
    assert spread <= 0.5e-3
    for numerics in ({"cfl": 0.15}, {"linear": 0.2}, {"linear": 0.3}):
        other, other_spread = spall(dx, **numerics)
        assert abs(other - plane) < 2 * dx, (numerics, other, plane)
        assert other_spread <= 0.5e-3, (numerics, other_spread)


@pytest.mark.slow
def test_the_plane_converges():
    """Measured: 3.0000, 2.9925 and 2.9963 mm at 30, 15 and 7.5 um."""
    fine, finer = spall(15e-6), spall(7.5e-6)
    assert abs(fine[0] - finer[0]) < 0.1e-3
    assert fine[1] <= 0.5e-3 and finer[1] <= 0.5e-3


def _reload_example():
    import importlib.util

    spec = importlib.util.spec_from_file_location("flyer_plate_reload", EXAMPLES / "flyer_plate_reload.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_reload_example_tabulates_both_laws(capsys):
    """examples/flyer_plate_reload.py at 200 and 100 um: a row per law and spacing and
    the distance between them; both break bonds and reload past the -0.05 GPa the gauge
    releases to without damage (measured: -0.148 GPa at 200 um with both settings, whose
    w_crit is four times the paper's there)."""
    table = _reload_example().main([200.0, 100.0])
    assert list(table) == ["paper's law", "both settings"]
    for rows in table.values():
        assert [r["spacing_um"] for r in rows[:2]] == [200.0, 100.0] and rows[2]["between_um"] == [200.0, 100.0]
        assert all(r["broken_bonds"] > 0 and r["reload_gpa"] < -0.1 for r in rows[:2])
    assert "L1 between 200 and 100 um" in capsys.readouterr().out


@pytest.mark.slow
def test_the_flyer_plates_reload_converges_with_both_settings():
    """The example at 100, 50 and 25 um: with both settings the PMMA gauge's whole
    history moves less with each halving of the spacing and its reload stays
    (docs/benchmarks.md, *The reload under refinement*: L1 8.23 % then 2.22 %; with the
    paper's law 6.09 % then 11.20 %, its reload gone at 25 um)."""
    rows = _reload_example().main([100.0, 50.0, 25.0])["both settings"]
    first, second = rows[3]["l1"], rows[4]["l1"]
    assert second < 0.5 * first, (first, second)
    assert rows[1]["reload_gpa"] < -0.3 and rows[2]["reload_gpa"] < -0.3
