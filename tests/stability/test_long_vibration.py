"""Long elastic vibrations, where nothing dissipates, so the energy must stay:

- the oscillating plate (examples/oscillating_plate_2d.json at H / spacing = 6, 378
  particles, hourglass 10, clamped by a fixed region that does no work);
- a free 3D steel bar of 12 x 3 x 3 particles ringing in its longitudinal modes, with
  hourglass control (10) and without (0).

Figures: the energy drift, max over t of |E(t) - E(0)| / E(0) (the ledger's total less
the boundary work), tolerance <= 1 %; and the net work the hourglass springs did on the
motion, -min hourglass(t) / E(0) (springs that start unstrained can only give back what
they took), tolerance <= 1 %. The run must complete: a guard that stops it fails the test.

Steps: the default lane 5000 for each scene, the slow lane 10^5.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from sphdmg.deck.load import load_deck
from sphdmg.solver import Simulation, run
from sphdmg.solver.guards import GuardError

from .scenes import energy_figures, free_bar, hourglass_on_and_off

pytestmark = pytest.mark.validation  # whole runs (the lanes: tests/conftest.py)

PLATE = Path(__file__).resolve().parents[2] / "examples" / "oscillating_plate_2d.json"
COARSE = f"bodies.plate.spacing={0.02 / 6!r}"
MOST_DRIFT = 0.01
MOST_GIVEN = 0.01
CI_STEPS, SLOW_STEPS = 5000, 100_000


def _plate(steps: int):
    dt = Simulation(load_deck(PLATE, overrides=[COARSE], output="unused.h5")).stable_dt()
    # the step varies a little with the speed: 0.5 % more time keeps the count at `steps` or more
    end = 1.005 * steps * dt
    return load_deck(PLATE, overrides=[COARSE, f"time.end={end!r}", f"output.every={end!r}"], output="unused.h5")


def _bar(hourglass: float, steps: int):
    dt = Simulation(free_bar(hourglass, 1.0)).stable_dt()
    return free_bar(hourglass, 1.005 * steps * dt)


def _ring(deck, steps: int, name: str) -> dict:
    try:
        result = run(deck, write=False, progress=False)
    except GuardError as exc:
        pytest.fail(f"{name}: stopped by a guard: {exc}")
    figures = {**energy_figures(result.energy), "steps": result.summary["steps"], "time": result.summary["simulated_time"]}
    print(f"{name}: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in figures.items()))
    assert figures["steps"] >= steps
    assert figures["finite"]
    assert figures["drift"] <= MOST_DRIFT, f"{name}: energy drift {100 * figures['drift']:.4f} %"
    assert figures["hourglass_given"] <= MOST_GIVEN, \
        f"{name}: the hourglass springs gave {100 * figures['hourglass_given']:.3f} % of E(0)"
    return figures


def test_oscillating_plate_keeps_its_energy():
    """The plate, 5000 steps: energy drift <= 1 %, hourglass springs give <= 1 % of E(0)."""
    _ring(_plate(CI_STEPS), CI_STEPS, "plate")


@pytest.mark.parametrize("hourglass", [10.0, 0.0])
def test_free_bar_keeps_its_energy(hourglass):
    """The 3D bar, 5000 steps: energy drift <= 1 %, hourglass springs give <= 1 % of E(0)."""
    _ring(_bar(hourglass, CI_STEPS), CI_STEPS, f"bar, hourglass {hourglass:g}")


@pytest.mark.slow
def test_oscillating_plate_keeps_its_energy_for_10_5_steps():
    """The plate, 10^5 steps (about 8 periods): energy drift <= 1 %, hourglass springs
    give <= 1 % of E(0)."""
    _ring(_plate(SLOW_STEPS), SLOW_STEPS, "plate")


@pytest.mark.slow
@pytest.mark.parametrize("hourglass", hourglass_on_and_off(
    "3D hourglass springs (coefficient 10) feed energy into the motion: the net work they do "
    "on it passes 1 % of E(0) at step 19650 (t = 1.13 ms) and grows exponentially, until the "
    "energy guard stops the run on the hourglass term (the guard before it, measured against "
    "the energy in motion, waited until step 30950 and 1.6e8 E(0)); at CFL 0.1 the same "
    "happens at the same simulated time (1 % at 1.17 ms), so it is not the time step"))
def test_free_bar_keeps_its_energy_for_10_5_steps(hourglass):
    """The 3D bar, 10^5 steps: energy drift <= 1 %, hourglass springs give <= 1 % of E(0)."""
    _ring(_bar(hourglass, SLOW_STEPS), SLOW_STEPS, f"bar, hourglass {hourglass:g}")
