"""The ASTM D3039 tensile coupon (paper §5.2; examples/tensile_d3039.json) against what a
test machine would show: the stress–strain slope of the load cell is E1, the fracture
starts at the weak particle, crosses the whole section at the weak spot's strength, and
an unloading front runs from it toward the grips at the bar wave speed sqrt(E1 / rho).

CI runs the coupon (0.5 mm spacing) with the grip ten times faster (18 m/s, still
quasi-static: the linear initial velocity starts the gauge section at its steady strain
rate, and failure comes after some seven wave transits of the gauge length); the slow
lane runs the shipped deck as it is.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import deck_from, example
from sphdmg.analysis.elastic_impact import crossing_time
from sphdmg.analysis.fragments import fragment_labels
from sphdmg.io.recorder import Recorder
from sphdmg.solver import Simulation
from sphdmg.solver.energy import KEYS as ENERGY_KEYS

pytestmark = pytest.mark.validation

E1, RHO, XT = 171.42e9, 1580.0, 2326.2e6
AREA, GAUGE_LENGTH = 5e-6, 0.05
WEAK = example("tensile_d3039.json")["bodies"]["coupon"]["damage"]["weak_spots"][0]["region"]


def coarse(factor: float = 0.95, speed: float = 10.0, spacing: float = 5e-4) -> dict:
    """The example deck at `spacing`, its grip `speed` times faster, the weak spot at `factor`."""
    data = example("tensile_d3039.json")
    coupon = data["bodies"]["coupon"]
    coupon["spacing"] = spacing
    coupon["velocity"].update({"from": -0.18 * speed, "to": 1.98 * speed})
    coupon["damage"]["weak_spots"][0]["factor"] = factor
    data["boundaries"][3]["velocity"][0] = 1.8 * speed
    # the deck ends 17 us after the fracture; at CI speed the crack still needs some 5 us to part the coupon
    data["time"]["end"] = 360e-6 / speed + 6e-6
    return data


class Pull:
    """One coupon run, stepped here so that the first failure can be looked at as it
    happens: the bonds that met the criterion in that step (not those the visibility
    rule broke with them), then the load cell and gauges to the end."""

    def __init__(self, data: dict):
        deck = deck_from(data)
        self.sim = sim = Simulation(deck)
        recorder = Recorder(sim.scene, ENERGY_KEYS, None, "{}", 3, damage=True)
        self.first_broken = None
        recorder.sample_gauges(sim.state)
        self.energy_start = sim.measure_energy().total
        while sim.time < deck.time.end:
            sim.step(min(sim.stable_dt(), deck.time.end - sim.time))
            recorder.sample_gauges(sim.state)
            if self.first_broken is None and sim.first_failure is not None:
                self.first_broken = np.flatnonzero(sim.state.damaging)
        self.ledger = sim.measure_energy()
        self.gauges = recorder.gauge_arrays()
        cell = self.gauges["load_cell"]
        self.time = cell["time"]
        self.stress = cell["force_x"] / AREA
        self.strain = cell["displacement_x"] / GAUGE_LENGTH


@pytest.fixture(scope="module")
def pulled() -> Pull:
    return Pull(coarse())


def _ends(scene, bonds):
    rows = np.repeat(np.arange(scene.n), np.diff(scene.offsets))
    return rows[bonds], scene.neighbours[bonds]


def _si(vector) -> np.ndarray:
    from sphdmg.deck.units import to_si

    return np.array([to_si(v, "length") for v in vector])


def _in_weak_spot(scene, particles) -> np.ndarray:
    """Which particles (a ghost by its image) lie in the weak spot's region."""
    particles = particles.astype(np.int64)  # neighbours are uint32
    real = np.where(particles < scene.n, particles, scene.ghost_source[np.maximum(particles - scene.n, 0)])
    X = scene.X[real]
    return np.all((X >= _si(WEAK["min"])) & (X <= _si(WEAK["max"])), axis=1)


def test_the_load_cell_reads_e1_before_failure(pulled):
    """Slope of stress against strain between 20 % and 80 % of the peak: E1 within 3 %."""
    peak = pulled.stress.max()
    rising = np.arange(len(pulled.stress)) < np.argmax(pulled.stress)
    pick = rising & (pulled.stress > 0.2 * peak) & (pulled.stress < 0.8 * peak)
    slope = np.polyfit(pulled.strain[pick], pulled.stress[pick], 1)[0]
    assert slope == pytest.approx(E1, rel=0.03)


def test_the_first_bonds_to_fail_touch_the_weak_spot(pulled):
    scene = pulled.sim.scene
    assert pulled.first_broken is not None and len(pulled.first_broken)
    i, j = _ends(scene, pulled.first_broken)
    assert np.all(_in_weak_spot(scene, i) | _in_weak_spot(scene, j))


def test_the_crack_crosses_the_whole_section(pulled):
    """The coupon ends in two pieces, one on each grip, parted within 5 mm of mid-length:
    no chain of intact bonds joins the grips (the crack need not follow one lattice plane)."""
    scene = pulled.sim.scene
    label = fragment_labels(scene, pulled.sim.state.damage)
    x = scene.X[: scene.n, 0]
    fixed, moving = label[x < 0.005], label[x > 0.055]
    assert len(np.unique(fixed)) == 1 and len(np.unique(moving)) == 1
    assert fixed[0] != moving[0]
    # where the two pieces meet: the fixed grip's piece ends near mid-length
    end_of_fixed = x[label == fixed[0]].max()
    assert abs(end_of_fixed - 0.03) < 0.005


def far_field_peak(pull: Pull) -> float:
    """The largest stress at the `near` gauge, 5 mm from the fracture plane: the grips'
    load cell keeps rising until the unloading front has run the 25 mm to it (an
    overshoot of 6 % of X_t at CI's grip speed, 0.6 % at the deck's), the gauge for the
    5 mm only."""
    return pull.gauges["near"]["stress_xx"].max()


def test_the_peak_stress_is_the_weak_spots_strength(pulled):
    assert far_field_peak(pulled) == pytest.approx(0.95 * XT, rel=0.05)


def test_an_unloading_front_runs_to_the_grips_at_the_bar_wave_speed(pulled):
    scene = pulled.sim.scene
    near, far = (pulled.gauges[k] for k in ("near", "far"))
    x = {g.name: scene.X[g.particle, 0] for g in scene.gauges if g.particle >= 0}
    broke = pulled.sim.first_failure
    # the front: where each gauge's stress has fallen to half of its peak, after the fracture
    times = []
    for g in (near, far):
        s = g["stress_xx"]
        top = s[g["time"] <= broke].max()
        times.append(crossing_time(g["time"], -s, -0.5 * top, after=broke))
    speed = (x["far"] - x["near"]) / (times[1] - times[0])
    assert speed == pytest.approx(np.sqrt(E1 / RHO), rel=0.05)


def test_the_weak_spot_factor_scales_the_peak_stress():
    weaker = Pull(coarse(factor=0.9))
    assert far_field_peak(weaker) == pytest.approx(0.9 * XT, rel=0.05)


def _energy_balance(pull: Pull) -> float:
    """The run's energy, less the grips' work and the initial energy, over the grips' work."""
    ledger = pull.ledger
    return (ledger.total - ledger.boundary_work - pull.energy_start) / ledger.boundary_work


def test_the_energy_balance_holds_through_the_fracture(pulled):
    """The grips' work ends as kinetic, strain, hourglass and fracture energy (the strain
    energy the failed bonds took), within 3 %. Measured: -0.59 %, with a fracture term of
    7.6 % of the grips' work; unbooked, the balance was -8.2 % off."""
    assert _energy_balance(pulled) == pytest.approx(0, abs=0.03)
    assert pulled.ledger.fracture > 0.05 * pulled.ledger.boundary_work


@pytest.mark.slow
def test_the_shipped_coupon():
    """Measured: the energy balance -2.13 % of the grips' work (the summary's drift -3.21 %;
    -27 % before the fracture was booked)."""
    shipped = Pull(example("tensile_d3039.json"))
    assert far_field_peak(shipped) == pytest.approx(0.95 * XT, rel=0.05)
    assert shipped.stress.max() == pytest.approx(0.95 * XT, rel=0.05)
    assert _energy_balance(shipped) == pytest.approx(0, abs=0.03)
