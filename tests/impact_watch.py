"""Issue 18's checks on an impact scene, taken while it runs: the one loop that
tests/test_impact_stability.py and tests/test_sphere_impact.py share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sphdmg.io.recorder import body_gauge_value, load_cell_value
from sphdmg.solver import Simulation


@dataclass
class Watched:
    sim: Simulation
    # the projectile's body gauge every step (time, force, velocity along z) and its
    # lowest particle's z ("lowest"); empty unless the deck has a body and a gauge named
    # after the projectile, the gauge recording both
    history: dict
    # each check at its worst over the run
    worst: dict
    initial_energy: float  # the balance the energy check divides by


def watch_impact(deck, speed: float, projectile: str, every: int = 10) -> Watched:
    """Runs the deck to its end. Every `every` steps: the state is finite, the momentum
    along z balances the clamps' impulse (the load cells whose names start with "clamp";
    without any, the momentum itself is kept), and the mass faster than three times
    `speed`. Every 10 steps: the energy balance. The clamps' impulse is integrated from
    their load cells every step, as the recorder reads them."""
    sim = Simulation(deck)
    s, st, n = sim.scene, sim.state, sim.scene.n
    gauges = {g.name: g for g in s.gauges}
    clamps = [g for name, g in gauges.items() if name.startswith("clamp")]
    gauge = gauges.get(projectile)
    if gauge is not None and (not {"force_z", "velocity_z"} <= set(gauge.record) or projectile not in s.body_names):
        gauge = None
    mass = s.mass[:n]

    def balance():
        ledger = sim.measure_energy()
        return ledger.total - ledger.boundary_work

    def clamp_force():  # what the clamps apply to the body they hold, along z
        return sum(load_cell_value(st, g, g.record.index("force_z")) for g in clamps)

    e0, p0 = balance(), float(mass @ st.v[:n, 2])
    t_prev, clamp_prev, impulse = 0.0, clamp_force(), 0.0
    history = {}
    if gauge is not None:
        projectile_rows = np.flatnonzero(s.body[:n] == s.body_names.index(projectile))
        history = {"time": [0.0], "force": [0.0], "velocity": [-speed], "lowest": [float(st.x[projectile_rows, 2].min())]}
    worst = {"energy": 0.0, "momentum": 0.0, "fast_mass": 0.0}
    while sim.time < deck.time.end * (1 - 1e-9):
        sim.step(min(sim.stable_dt(), deck.time.end - sim.time))
        if clamps:
            clamp_now = clamp_force()
            impulse += 0.5 * (clamp_now + clamp_prev) * (sim.time - t_prev)
            t_prev, clamp_prev = sim.time, clamp_now
        if gauge is not None:
            history["time"].append(sim.time)
            history["force"].append(body_gauge_value(st, s, gauge, gauge.record.index("force_z")))
            history["velocity"].append(body_gauge_value(st, s, gauge, gauge.record.index("velocity_z")))
            history["lowest"].append(float(st.x[projectile_rows, 2].min()))
        if sim.step_count % 10 == 0:
            worst["energy"] = max(worst["energy"], abs(balance() / e0 - 1))
        if sim.step_count % every:
            continue
        v = st.v[:n]
        assert np.isfinite(v).all() and np.isfinite(st.x[:n]).all(), f"not finite at {sim.time:.3e} s"
        worst["momentum"] = max(worst["momentum"], abs(float(mass @ v[:, 2]) - p0 - impulse) / abs(p0))
        fast = np.linalg.norm(v, axis=1) > 3 * speed
        worst["fast_mass"] = max(worst["fast_mass"], float(mass[fast].sum() / mass.sum()))
    return Watched(sim, {k: np.array(h) for k, h in history.items()}, worst, e0)
