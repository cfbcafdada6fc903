"""The paper's flyer plate without damage (examples/flyer_plate_1d.json): the PMMA
gauge against the impedance match of the deck's own EOS, the converged reference
history, the tension at the target mid-plane, and energy conservation."""

import numpy as np
import pytest

from conftest import deck_from, example
from sphdmg.analysis.elastic_impact import crossing_time, plateau
from oracles.hugoniot import flyer_plate_facts, from_deck
from sphdmg.analysis.reference import reference_history
from sphdmg.solver import run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

DECK = example("flyer_plate_1d.json")
del DECK["bodies"]["target"]["damage"]  # the undamaged shock physics (the damage tests add it)
REFERENCE = reference_history("no_spall")


@pytest.fixture(scope="module")
def flyer_plate():
    d = deck_from(DECK, **{"gauges.mid": {"body": "target", "at": ["5.025 mm"], "record": ["stress_xx"]}})
    r = run(d, write=False, progress=False)
    sc = r.simulation.scene
    depth = sc.X[sc.gauges[0].particle, 0] - 0.01
    facts = flyer_plate_facts(gauge_depth=depth, metal=from_deck(d.materials["al6061"]),
                              window=from_deck(d.materials["pmma"]))
    return r, facts


def test_pmma_plateau_matches_the_impedance_match(flyer_plate):
    r, facts = flyer_plate
    g = r.gauges["pmma"]
    level = plateau(g["time"], g["stress_xx"], 2.3e-6, 3.0e-6)
    assert level / facts.window_plateau - 1 == pytest.approx(0, abs=0.03)


def test_shock_and_precursor_arrive_on_time(flyer_plate):
    r, facts = flyer_plate
    g = r.gauges["pmma"]
    t_plastic = crossing_time(g["time"], g["stress_xx"], 0.5 * (facts.window_reload + facts.window_first_level))
    t_precursor = crossing_time(g["time"], g["stress_xx"], 0.5 * facts.window_precursor)
    assert t_plastic / facts.t_plastic - 1 == pytest.approx(0, abs=0.02)
    assert t_precursor / facts.t_precursor - 1 == pytest.approx(0, abs=0.02)


def test_whole_history_close_to_the_converged_reference(flyer_plate):
    """L1 over 0-8 us / (plateau x window); the reference gauge sits 0.15 mm into the PMMA,
    ours 0.175 mm (docs/decisions.md), which alone accounts for about 0.3 %."""
    r, facts = flyer_plate
    t_ref, s_ref = REFERENCE
    g = r.gauges["pmma"]
    s = np.interp(t_ref, g["time"], g["stress_xx"])
    error = np.trapezoid(np.abs(s - s_ref), t_ref) / (0.768e9 * t_ref[-1])
    assert error < 0.03, f"L1 {100 * error:.2f} %"


def test_mid_plane_tension_exceeds_spall_strength(flyer_plate):
    r, facts = flyer_plate
    peak = r.gauges["mid"]["stress_xx"].max()
    assert peak > 1.2e9
    assert peak / facts.tension - 1 == pytest.approx(0, abs=0.10)


def test_total_energy_conserved_through_the_impact(flyer_plate):
    r, _ = flyer_plate
    e = r.energy
    drift = np.abs(e["total"] - e["total"][0]).max() / e["total"][0]
    assert e["internal"].max() > 0.3 * e["total"][0]
    assert drift < 0.01, f"{100 * drift:.3f} %"
