"""Conservation: linear momentum to round-off in an impact (pairwise antisymmetric
bond and contact forces), total energy within 0.5 % over an elastic run
without artificial viscosity."""

import numpy as np
import pytest

from conftest import deck_from, example
from sphdmg.solver import Simulation, run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py


def _impact_3d(spacing=1e-3, hourglass=10.0):
    return deck_from({
        "title": "3D elastic cube on a plate, momentum and energy", "dimension": 3,
        "time": {"end": "4 us"}, "hourglass": {"coefficient": hourglass},
        "materials": {"steel": {"model": "linear_elastic", "density": 7850, "youngs_modulus": "200 GPa", "poisson_ratio": 0.3},
                      "al": {"model": "linear_elastic", "density": 2700, "youngs_modulus": "70 GPa", "poisson_ratio": 0.33}},
        "bodies": {
            "cube": {"material": "steel", "spacing": spacing, "velocity": [20.0, -5.0, 200.0],
                     "geometry": {"type": "box", "min": [-0.003, -0.003, -0.006], "max": [0.003, 0.003, 0.0]}},
            "plate": {"material": "al", "spacing": spacing,
                      "geometry": {"type": "box", "min": [-0.006, -0.006, 0.0], "max": [0.006, 0.006, 0.004]}},
        },
        "contact": [{"bodies": ["cube", "plate"]}],
    })


def _momentum(sim):
    n = sim.scene.n
    return sim.scene.mass @ sim.state.v[:n]


@pytest.mark.parametrize("deck", ["1d", "3d"])
def test_linear_momentum_is_conserved_to_round_off(deck):
    d = deck_from(example("elastic_bar_impact_1d.json")) if deck == "1d" else _impact_3d()
    sim = Simulation(d)
    p0 = _momentum(sim)
    scale = sim.scene.mass @ np.linalg.norm(sim.state.v[: sim.scene.n], axis=1)
    touched = 0.0
    while sim.time < d.time.end:
        sim.step(sim.stable_dt())
        touched = max(touched, sim.state.contact_energy.sum())
    assert touched > 0, "the bodies must be in contact for the test to mean anything"
    drift = np.abs(_momentum(sim) - p0).max() / scale
    assert drift < 1e-12, f"momentum drift {drift:.2e} of the total |p|"


@pytest.mark.parametrize("deck", ["1d", "3d"])
def test_total_energy_drift_below_half_a_percent(deck):
    d = deck_from(example("elastic_bar_impact_1d.json")) if deck == "1d" else _impact_3d()
    r = run(d, write=False, progress=False)
    e = r.energy
    total = e["total"] - e["boundary_work"]
    drift = np.abs(total - total[0]).max() / total[0]
    assert e["contact"].max() > 0 and e["strain"].max() > 0.1 * total[0], "the run must exchange energy"
    assert drift <= 5e-3, f"largest energy excursion {100 * drift:.3f} %"


def test_grips_that_overwrite_the_initial_velocity_book_no_work_for_it():
    """A bar pulled from a linear initial velocity field whose grips hold 0 and 1 m/s over
    several particles: the grips overwrite part of the field before the first energy is
    measured, so the balance total - boundary work must start, and stay, at the initial
    energy. It was off by the energy the grips took at setup: the energy guard stopped
    this run at step 10 for a rise of 55 % that never happened."""
    length, grip = 0.01, 0.002
    d = deck_from({
        "title": "grips over a linear field", "dimension": 1, "time": {"end": "2 us"},
        "materials": {"steel": {"model": "linear_elastic", "density": 7850, "youngs_modulus": "200 GPa",
                                "poisson_ratio": 0.0}},
        "bodies": {"bar": {"material": "steel", "spacing": 1e-4, "geometry": {"type": "box", "min": [0], "max": [length]},
                           "velocity": {"type": "linear", "axis": 0, "from": -1.0, "to": 2.0}}},
        "boundaries": [{"type": "velocity", "region": {"min": [0], "max": [grip]}, "velocity": [0.0]},
                       {"type": "velocity", "region": {"min": [length - grip], "max": [length]}, "velocity": [1.0]}],
    })
    r = run(d, write=False, progress=False)
    e = r.energy
    balance = e["total"] - e["boundary_work"]
    assert e["boundary_work"][0] == 0.0
    assert np.abs(balance - e["total"][0]).max() <= 5e-3 * e["total"][0]
    assert abs(r.summary["energy_drift"]) <= 5e-3


def _snapping_bar(cfl: float, dimension: int = 1) -> dict:
    """A glass bar pulled apart from rest by a linear velocity field (+-5 m/s at its
    ends): the tension peaks at its middle, which breaks there (maximum stress, a weak
    particle) and the pieces fly apart ringing. In 2D and 3D it is 4 particles across."""
    spacing, across = 2.5e-4, [1e-3] * (dimension - 1)
    return deck_from({
        "title": "a pulled bar snaps", "dimension": dimension, "time": {"end": "8 us", "cfl": cfl},
        "materials": {"glass": {"model": "linear_elastic", "density": 2500, "youngs_modulus": "70 GPa",
                                "poisson_ratio": 0.0}},
        "bodies": {"bar": {
            "material": "glass", "spacing": spacing,
            "geometry": {"type": "box", "min": [0.0] * dimension, "max": [0.01, *across]},
            "velocity": {"type": "linear", "axis": 0, "from": -5.0, "to": 5.0},
            "damage": {"initiation": {"law": "max_stress", "strength": "60 MPa", "measure": "principal"},
                       "growth": {"law": "immediate"}, "visibility": {"rule": "neighbour_shadow", "mode": 3},
                       "weak_spots": [{"region": {"min": [0.0048] + [-1.0] * (dimension - 1),
                                                  "max": [0.005] + [1.0] * (dimension - 1)}, "factor": 0.9}]}}},
    })


def test_the_strain_energy_failed_bonds_take_is_booked_as_fracture():
    """When bonds fail, F of their particles jumps and debris stores nothing: that
    strain energy is booked as `fracture`, and the balance holds through the fracture,
    the better the smaller the time step. Measured: largest excursion
    0.73 % at CFL 0.3 and 0.29 % at 0.15; the fracture term 8.5 % of the energy, so
    unbooked the balance was 9 % off (docs/decisions.md, Damage: *Fracture energy*)."""
    excursion = {}
    for cfl in (0.3, 0.15):
        r = run(_snapping_bar(cfl), write=False, progress=False)
        e = r.energy
        balance = e["total"] - e["boundary_work"]
        assert r.summary["broken_bonds"] > 0
        assert e["fracture"][-1] > 0.05 * balance[0]
        excursion[cfl] = np.abs(balance / balance[0] - 1).max()
    assert excursion[0.3] < 0.01, excursion
    assert excursion[0.15] < 0.6 * excursion[0.3], excursion


@pytest.mark.parametrize("dimension", [2, 3])
def test_the_fracture_of_a_cascade_is_booked_whole(dimension):
    """In 2D and 3D the bar breaks hundreds of bonds, and particles that lose their
    support leave their other bonds, which can take others' support in turn: the
    bond set changes in several passes within one step. Each pass's rows must be
    booked. Only the last pass's were, and the balance was 6.7 / 6.0 % off in 2D and
    5.4 / 9.6 % in 3D at CFL 0.3 / 0.15; measured now 0.53 / 0.52 % and 0.23 / 0.60 %,
    the fracture term 26-44 % of the energy (docs/decisions.md, Damage: *Fracture
    energy*)."""
    for cfl in (0.3, 0.15):
        r = run(_snapping_bar(cfl, dimension), write=False, progress=False)
        e = r.energy
        balance = e["total"] - e["boundary_work"]
        assert r.summary["broken_bonds"] > 100
        assert e["fracture"][-1] > 0.2 * balance[0]
        assert np.abs(balance / balance[0] - 1).max() < 0.01, (cfl, np.abs(balance / balance[0] - 1).max())
