"""The paper's flyer plate with Cochran-Banner spall (examples/flyer_plate_1d.json):
the reload exists only with damage, the visibility modes behave as the paper's
Figs. 4 and 6 report, and the result does not hang on the time step."""

import copy
import functools

import numpy as np
import pytest

from conftest import deck_from, example, flyer_plate_pair
from sphdmg.analysis.spall import first_cut, first_layers_reaching
from sphdmg.io.recorder import broken_bonds, broken_pairs
from sphdmg.solver import Simulation, run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

DECK = example("flyer_plate_1d.json")


def _run(mode="as deck", **changes):
    d = copy.deepcopy(DECK)
    if mode is None:
        d["bodies"]["target"]["damage"].pop("visibility")
    elif mode != "as deck":
        d["bodies"]["target"]["damage"]["visibility"]["mode"] = mode
    return run(deck_from(d, **changes), write=False, progress=False)


@pytest.fixture(scope="module")
def modes():
    return {m: _run(m) for m in (None, 1, 2, 3)}


def _gauge(r, t):
    g = r.gauges["pmma"]
    return np.interp(t, g["time"], g["stress_xx"])


def _l1(a, b, t):
    return np.trapezoid(np.abs(a - b), t) / (0.768e9 * (t[-1] - t[0]))


def test_reload_only_with_damage(modes):
    t = np.linspace(4.0e-6, 4.8e-6, 81)  # after the release, before anything else arrives
    intact = copy.deepcopy(DECK)
    del intact["bodies"]["target"]["damage"]
    without = _gauge(run(deck_from(intact), write=False, progress=False), t)
    with_spall = _gauge(modes[3], t)
    assert np.mean(without) > -0.1e9  # released to about -0.05 GPa (the reference)
    assert np.mean(with_spall) < -0.3e9  # the spall plane sends the reload
    assert modes[3].summary["broken_bonds"] > 0


def test_visibility_modes_as_in_the_paper(modes):
    """Modes 2 and 3 agree; single-bond failure (none) and mode 1 differ from them.
    With h = 1.3 spacings the second-neighbour bond has the smaller area |A_ij| and
    fails first, so mode 1 (first fails -> second fails) adds nothing to none."""
    t = np.linspace(0, 8e-6, 1601)
    g = {m: _gauge(r, t) for m, r in modes.items()}
    assert _l1(g[2], g[3], t) < 0.05
    assert _l1(g[1], g[3], t) > 0.05
    assert _l1(g[None], g[3], t) > 0.05


def test_failure_does_not_hang_on_the_time_step(modes):
    half = _run(3, **{"time.cfl": 0.15})
    base = modes[3].summary
    assert half.summary["first_bond_failure"] / base["first_bond_failure"] - 1 == pytest.approx(0, abs=0.02)
    assert half.summary["broken_bonds"] / base["broken_bonds"] - 1 == pytest.approx(0, abs=0.05)


def test_bonds_break_in_the_target_only_around_the_spall_plane(modes):
    sim = modes[3].simulation
    pairs = broken_pairs(sim.state, sim.scene)
    x = 0.5 * (sim.scene.X[pairs[:, 0], 0] + sim.scene.X[pairs[:, 1], 0])
    target = sim.scene.body_names.index("target")
    assert np.all(sim.scene.body[pairs[:, 0]] == target)
    # the converged hydrocode's first failure (1.2 GPa cutoff) is at 4.75 mm
    assert np.all(np.abs(x - 4.75e-3) <= 0.5e-3 + 1e-9), f"broken bonds between {x.min()} and {x.max()} m"


@functools.cache
def _first_failure_and_cut(spacing: float) -> dict:
    """{"1D" | "3D": (first bond failure, mean plane of the first cut)} of the flyer-plate
    pair at `spacing`, to 4 us."""
    one, three = flyer_plate_pair(spacing)
    found = {}
    for name, deck in (("1D", one), ("3D", three)):
        sim = Simulation(deck_from(deck))
        cut = first_cut(sim, "target", until=4e-6)
        assert cut is not None, f"the {name} target is not cut through by 4 us"
        found[name] = (sim.first_failure, cut[1].mean())
    return found


COLUMN_SPACINGS = [pytest.param(1e-4, id="coarse"), pytest.param(5e-5, id="full", marks=pytest.mark.slow)]


@pytest.mark.parametrize("spacing", COLUMN_SPACINGS)
def test_3d_column_spalls_when_the_1d_model_does(spacing):
    """One w_crit means the same opening in 1D and 3D (the lattice factor in Q.AREA):
    the 4 x 4 column's first bond fails within 3 % of the 1D time (measured -1.0 % at
    100 um, -0.5 % at 50 um; without the factor a 2 x 2 column failed 4 % early)."""
    found = _first_failure_and_cut(spacing)
    assert found["3D"][0] / found["1D"][0] - 1 == pytest.approx(0, abs=0.03)


def test_the_bar_is_cut_where_its_undamaged_tension_first_reaches_the_spall_strength():
    """Cochran-Banner starts a bond at the spall strength, and the bar's damage localises
    where it starts, so the 1D bar's first cut lies where the same bar without damage
    first reaches 1.2 GPa, to one spacing (the 3D column at 50 um does not: it fails
    0.275 mm from where it starts). Measured at 100 um: layers 4.55 and 4.65 mm at 2.946 us, cut 4.60 mm
    at 3.069 us (docs/decisions.md, Damage: *The bar and the column differ before any
    bond fails*)."""
    spacing = 1e-4
    one, _ = flyer_plate_pair(spacing)
    cut = first_cut(Simulation(deck_from(one)), "target", until=4e-6)
    del one["bodies"]["target"]["damage"]
    reached = first_layers_reaching(Simulation(deck_from(one)), "target", 1.2e9, until=4e-6)
    assert cut is not None and reached is not None
    assert reached[0] < cut[0]
    assert abs(cut[1].mean() - reached[1].mean()) <= spacing + 1e-9, (cut, reached)


@pytest.mark.xfail(strict=True, reason=(
    "issue 17: since the two mirror images of a pair across a symmetry plane share their damage, the column "
    "cuts 4.90 mm against the bar's 4.60 mm at 100 um (3 spacings) and 4.50 against 4.575 mm at 50 um (1.5)"))
@pytest.mark.parametrize("spacing, spacings_apart", [pytest.param(1e-4, 2, id="coarse"),
                                                     pytest.param(5e-5, 1, id="full", marks=pytest.mark.slow)])
def test_3d_column_cuts_where_the_1d_model_does(spacing, spacings_apart):
    """The spall plane, the first cross-section that no intact bond crosses, should lie
    where the 1D bar's does, to one spacing at the examples' 50 um and two at 100 um.
    It did (4.55-4.60 mm at 50 um, 1 spacing deeper at 100 um) while each image of a
    pair across a symmetry plane was damaged on its own: then 228 of the column's
    148 656 bonds to ghosts had failed where their mirror image had not, 0.05 us after
    the first failure. With the images sharing their damage (the model the planes
    stand for) the column cuts 1.5 and 3 spacings from the bar; the cut is touchy in
    3D where it is not in 1D (docs/decisions.md, Damage: *Mirror images share their
    damage*, and the load-share problem of issue 17). Without damage the two already
    differ: the column's tension first reaches 1.2 GPa 2 spacings (100 um) and 5 (50 um)
    deeper than the bar's (*The bar and the column differ before any bond fails*)."""
    found = _first_failure_and_cut(spacing)
    assert abs(found["3D"][1] - found["1D"][1]) <= spacings_apart * spacing + 1e-9, found


@pytest.mark.parametrize("spacing", [pytest.param(1e-4, id="coarse"), pytest.param(5e-5, id="full", marks=pytest.mark.slow)])
def test_3d_column_comes_apart_without_blowing_up(spacing):
    """The 3D column runs through its spall to the end of the experiment (8 us) with
    bounded stress and energy. Particles that lose their support leave their bonds
    (debris meets its neighbours through contact); while they stayed bonded, the
    50 um column's rubble gained energy from 4.5 us on and reached 100 GPa at 5.5 us.
    Measured at 100 um: energy +0.14 % over the run, largest stress at the end 0.57 GPa
    (+1.84 % and 0.48 GPa while the mirror images of a pair across a symmetry plane were
    damaged each on its own; see docs/decisions.md)."""
    _, three = flyer_plate_pair(spacing)
    r = run(deck_from(three), write=False, progress=False)
    sim = r.simulation
    assert sim.time == pytest.approx(8e-6, rel=1e-9)
    assert broken_bonds(sim.state, sim.scene).sum() > 0 and (~sim.state.supported[: sim.scene.n]).sum() > 0
    total = r.energy["total"]
    assert np.max(np.abs(total / total[0] - 1)) < 0.05
    assert np.abs(sim.state.sigma[: sim.scene.n]).max() < 2e9


def test_the_visibility_modes_example_overlays_the_five_traces(tmp_path):
    """examples/flyer_plate_visibility_modes.py (the paper's Figs. 4 and 6 in one PNG),
    here at 200 um: one result per variant, in order, and the plot over them; the
    variant without damage breaks no bond, the others do."""
    import importlib.util

    from conftest import EXAMPLES

    spec = importlib.util.spec_from_file_location("visibility_modes", EXAMPLES / "flyer_plate_visibility_modes.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    rows = script.main(["-o", str(tmp_path), "--spacing", "2e-4"])
    assert [r["variant"] for r in rows] == list(script.VARIANTS)
    assert all(r["status"] == "completed" for r in rows)
    without, *damaged = (r["broken_bonds"] for r in rows)
    assert without is None and all(b > 0 for b in damaged)
    assert (tmp_path / "flyer_plate_1d_compare.png").stat().st_size > 1000
