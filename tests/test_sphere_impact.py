"""The steel sphere on the [-45/0/45/90] IM7/8552 panel (the paper's §5.4,
examples/sphere_laminate_impact.json): issue 18's checks.

The panel's edges are clamped, so its momentum along the impact axis is not kept: the
clamps' reaction (a load cell on each) changes it, and the balance checked is the
sphere's and the panel's momentum against the clamps' impulse. CI runs the example
with its panel cut to 24 mm across for its first 20 us (contact, the first fractures);
the slow lane runs the example itself and checks what the paper reports.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from conftest import EXAMPLES, deck_from
from sphdmg.analysis.laminate_impact import contact_pulse
from sphdmg.deck.units import to_si
from sphdmg.solver import Simulation

pytestmark = pytest.mark.validation  # whole runs

SPEED = 138.0
EXAMPLE = json.loads((EXAMPLES / "sphere_laminate_impact.json").read_text())


def panel_cut_to(side: float, end: str) -> dict:
    """The example with a panel `side` across (clamped in a frame two particles wide, as
    the example's) and run to `end`."""
    d = copy.deepcopy(EXAMPLE)
    d.pop("$schema", None)
    panel = d["bodies"]["panel"]
    spacing, top = to_si(panel["spacing"], "length"), to_si(panel["geometry"]["max"][2], "length")
    half, clamp = side / 2, 2 * spacing
    panel["geometry"]["min"][:2], panel["geometry"]["max"][:2] = [-half, -half], [half, half]
    frames = [([-half, -half], [-half + clamp, half]), ([half - clamp, -half], [half, half]),
              ([-half + clamp, -half], [half - clamp, -half + clamp]), ([-half + clamp, half - clamp], [half - clamp, half])]
    for boundary, (lo, hi) in zip(d["boundaries"], frames):
        boundary["region"] = {"min": [*lo, 0.0], "max": [*hi, top]}
    d["time"]["end"] = end
    d["output"] = {"file": "unused.h5"}
    return d


def run_with_checks(deck):
    """Runs the deck; returns the simulation, the body gauges' histories and per step
    the worst energy imbalance, momentum imbalance, and mass fraction of particles
    faster than 3x the impact speed."""
    sim = Simulation(deck)
    s = sim.scene
    sphere = np.flatnonzero(s.body[: s.n] == s.body_names.index("sphere"))
    clamps = [g for g in s.gauges if g.name.startswith("clamp")]
    mass = s.mass[: s.n]

    def balance():
        ledger = sim.measure_energy()
        return ledger.total - ledger.boundary_work

    e0 = balance()
    p0 = mass @ sim.state.v[: s.n, 2]
    t_prev, clamp_prev, impulse = 0.0, sum(_clamp_force(sim, g) for g in clamps), 0.0
    history = {"time": [0.0], "force": [0.0], "velocity": [-SPEED]}
    worst = {"energy": 0.0, "momentum": 0.0, "fast_mass": 0.0}
    while sim.time < deck.time.end * (1 - 1e-9):
        sim.step(min(sim.stable_dt(), deck.time.end - sim.time))
        v = sim.state.v[: s.n]
        assert np.isfinite(v).all(), f"NaN at {sim.time:.3g} s"
        clamp_now = sum(_clamp_force(sim, g) for g in clamps)
        impulse += 0.5 * (clamp_now + clamp_prev) * (sim.time - t_prev)
        t_prev, clamp_prev = sim.time, clamp_now
        if sim.step_count % 10 == 0:
            worst["energy"] = max(worst["energy"], abs(balance() / e0 - 1))
        worst["momentum"] = max(worst["momentum"], abs(mass @ v[:, 2] - p0 - impulse) / abs(p0))
        fast = np.linalg.norm(v, axis=1) > 3 * SPEED
        worst["fast_mass"] = max(worst["fast_mass"], mass[fast].sum() / mass.sum())
        history["time"].append(sim.time)
        history["force"].append(sim.state.force[sphere, 2].sum())
        history["velocity"].append(mass[sphere] @ v[sphere, 2] / mass[sphere].sum())
    return sim, {k: np.array(v) for k, v in history.items()}, worst


def _clamp_force(sim, gauge) -> float:
    """What the clamp applies to the panel along z: minus the step's force on the particles it holds."""
    return -float(sim.state.force[gauge.grip[0], 2].sum())


def test_the_coarse_sphere_impact_keeps_energy_and_momentum_and_no_particle_runs_away():
    sim, history, worst = run_with_checks(deck_from(panel_cut_to(24e-3, "20 us")))
    assert history["force"].max() > 5e3, "the sphere must strike the panel"
    assert sim.first_failure is not None, "the panel must start to break"
    assert worst["energy"] < 0.03, worst
    assert worst["momentum"] < 0.005, worst
    assert worst["fast_mass"] < 1e-3, worst
    # its lowest particle starts half a spacing (0.39 mm) above the panel's top particles, at
    # 138 m/s 2.8 us away; the contact reaches across a spacing, so it is felt from 0 on
    pulse = contact_pulse(history["time"], history["force"])
    assert 0.0 < pulse["start"] < 2.83e-6, pulse
    print(worst, pulse)
