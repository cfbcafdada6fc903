"""Runs impact cases in a process of its own, so that a case that hangs can be
stopped from outside (a step stuck in a compiled kernel never returns to Python).

    python -m stability.impact_runner < cases.json     (from tests/)

reads a JSON list of cases, each the keyword arguments of scenes.impact_deck plus an
"id", and writes one line per event to stdout, each a JSON object after MARK:
{"start": id} before a case, then its result (`run_case`).
"""

from __future__ import annotations

import io
import json
import sys
import time
import traceback

import numpy as np

MARK = "@@stability "


def run_case(case: dict) -> dict:
    """outcome: "completed" (and every position, velocity, stress, damage and energy
    finite), "aborted" (a RunError, its message), "refused" (the deck's validation
    refused the case, its message), "silent-nan" (completed, but something is not
    finite), or "error" (any other exception, its traceback)."""
    from sphdmg.deck.load import DeckError
    from sphdmg.solver import RunError, Simulation, run

    from .scenes import impact_deck

    args = {k: v for k, v in case.items() if k != "id"}
    started = time.perf_counter()
    out = {"id": case["id"]}
    try:
        deck = impact_deck(**args)
    except DeckError as exc:
        out.update(outcome="refused", message=str(exc), wall=time.perf_counter() - started)
        return out
    try:
        probe = Simulation(deck)
        out["dt0_set_by"] = probe.timestep.limiting(probe.state).split(":")[0]
        out["particles"], out["bonds"] = probe.scene.n, probe.scene.n_bonds
        del probe
        result = run(deck, write=False, progress=False, stream=io.StringIO())
    except RunError as exc:
        out.update(outcome="aborted", kind=type(exc).__name__, message=str(exc))
    except Exception:
        out.update(outcome="error", message=traceback.format_exc())
    else:
        sim, summary = result.simulation, result.summary
        n = sim.scene.n
        arrays = [sim.state.x[:n], sim.state.v[:n], sim.state.sigma[:n], sim.state.damage,
                  *(np.asarray(v) for v in result.energy.values())]
        finite = all(np.isfinite(a).all() for a in arrays)
        out.update(outcome="completed" if finite else "silent-nan", steps=summary["steps"],
                   energy_drift=summary["energy_drift"], broken_bonds=summary.get("broken_bonds", 0),
                   fastest=float(np.linalg.norm(sim.state.v[:n], axis=1).max()) if finite else None)
    out["wall"] = time.perf_counter() - started
    return out


def main():
    cases = json.load(sys.stdin)
    for case in cases:
        print(MARK + json.dumps({"start": case["id"]}), flush=True)
        print(MARK + json.dumps(run_case(case)), flush=True)


if __name__ == "__main__":
    main()
