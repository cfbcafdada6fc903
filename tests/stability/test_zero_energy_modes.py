"""Zero-energy modes: one particle near the centre of an unstressed steel cube of 8^3
particles is moved by 5 % of the spacing and let go, with hourglass control
(coefficient 10) and without (0), at the default CFL.

Figures, sampled every 10 steps:

- the largest displacement of any particle from its reference position, over the
  whole run, relative to the initial perturbation. A zero-energy mode that the
  perturbation excites and nothing restores grows without bound; tolerance <= 1 (no
  particle ever strays further than the perturbed one started);
- the growth of the energy in motion, kinetic plus strain: its largest value in the
  last quarter of the run over its largest value in the first quarter. Tolerance
  <= 1.5: a conservative scheme keeps it level;
- without hourglass control, the energy drift |E(t) - E(0)| / E(0) of the ledger's
  total; tolerance <= 2 %. (With hourglass control E(0) lacks the strain of the
  hourglass springs the perturbation makes, which the ledger does not measure, so only
  the growth is asserted there.)

The default lane runs 2000 steps, the slow lane 10^4.
"""

from __future__ import annotations

import numpy as np
import pytest

from sphdmg.solver import Simulation

from .scenes import hourglass_on_and_off, unstressed_block

pytestmark = pytest.mark.validation  # thousands of steps of a 3D scene (the lanes: tests/conftest.py)

CELLS, SPACING, PERTURBATION = 8, 1e-3, 0.05
MOST_DISPLACEMENT, MOST_GROWTH, MOST_DRIFT = 1.0, 1.5, 0.02


def _release(hourglass: float, steps: int, every: int = 10) -> dict:
    sim = Simulation(unstressed_block(CELLS, hourglass, spacing=SPACING))
    n = sim.scene.n
    X = sim.scene.X[:n].copy()
    centre = X.mean(axis=0)
    k = int(np.argmin(np.linalg.norm(X - centre, axis=1)))
    sim.state.x[k, 0] += PERTURBATION * SPACING
    sim.compute_forces()
    e0 = sim.measure_energy().total
    moved, total, motion = [], [], []
    for step in range(1, steps + 1):
        sim.step(sim.stable_dt())
        if step % every == 0:
            sim.check_finite()
            e = sim.measure_energy()
            total.append(e.total)
            motion.append(e.kinetic + e.strain)
            moved.append(np.linalg.norm(sim.state.x[:n] - X, axis=1).max())
    quarter = len(motion) // 4
    figures = {
        "displacement": float(np.max(moved) / (PERTURBATION * SPACING)),
        "growth": float(np.max(motion[-quarter:]) / np.max(motion[:quarter])),
        "drift": float(np.max(np.abs(np.array(total) - e0)) / e0),
        "motion_over_e0": float(np.max(motion) / e0),
        "time": sim.time,
    }
    print(f"hourglass {hourglass:g}, {steps} steps: " + ", ".join(f"{k} {v:.4g}" for k, v in figures.items()))
    return figures


def _check(f: dict, hourglass: float):
    assert f["displacement"] <= MOST_DISPLACEMENT, f"largest displacement {f['displacement']:.3f} x the perturbation"
    assert f["growth"] <= MOST_GROWTH, f"energy in motion grew {f['growth']:.3g}-fold"
    if hourglass == 0.0:
        assert f["drift"] <= MOST_DRIFT, f"energy drift {100 * f['drift']:.3f} %"


@pytest.mark.parametrize("hourglass", [10.0, 0.0])
def test_a_perturbed_particle_stays_bounded(hourglass):
    """2000 steps: largest displacement <= 1 x the perturbation, energy in motion grows
    <= 1.5-fold, and without hourglass control energy drift <= 2 %."""
    _check(_release(hourglass, 2000), hourglass)


@pytest.mark.slow
@pytest.mark.parametrize("hourglass", hourglass_on_and_off(
    "3D hourglass springs (coefficient 10) feed energy into the motion: over 10^4 steps "
    "the kinetic plus strain energy grows 16-fold, to 350 times the strain energy of the "
    "perturbation, while the displacement stays below the perturbation (the ledger books it "
    "as negative hourglass work)"))
def test_a_perturbed_particle_stays_bounded_for_10_4_steps(hourglass):
    """10^4 steps: largest displacement <= 1 x the perturbation, energy in motion grows
    <= 1.5-fold, and without hourglass control energy drift <= 2 %."""
    _check(_release(hourglass, 10_000), hourglass)
