"""Impacts across speeds, smoothing lengths and time steps, and the largest stable CFL.

**Impacts.** An Al 6061-T6 cube onto a plate that carries a damage law of the examples
(Cochran-Banner spall on Al 6061-T6, or brittle maximum stress on an elastic glass),
at 10 m/s, 100 m/s, 1 km/s and 3 km/s, h_factor 1.1, 1.3 and 2.0, CFL 0.05 to 1.0
(scenes.impact_deck). Figure: the outcome of each case. It must be "completed" with
every position, velocity, stress, damage and energy finite, or "aborted" by a RunError
whose message names its cause (a quantity that is not finite, or the guard that
tripped), or refused by the deck's validation before it starts. Never a hang (no case
may take longer than DEADLINE seconds), never a silent NaN, never another exception.
The cases run in a subprocess (impact_runner.py), so that a hung one can be stopped
and named. The default lane runs ten cases of 364 particles to 2 us; the slow lane the
whole matrix, at that size and (CFL 0.3) at 1000 particles to 3 us.

**The largest stable CFL.** A steel bar at 100 m/s onto a rigid wall (scenes.wall_impact:
a symmetry plane, so no contact springs cap the step), 40 wave transits. Figures: the
energy drift max |E(t) - E(0)| / E(0), and the net work the hourglass springs did on the
motion, -min hourglass(t) / E(0); a CFL is stable when both are <= 1 % and the run
completes. Without hourglass control only the CFL limit sets the step, so a bisection
on the CFL finds where it stops being stable; the slow lane bisects at h_factor 1.1,
1.3, 2.0 and 3.0 (and at 1.3 with hourglass control, whose springs cap the step) and
asserts that the default CFL (0.3) lies below each limit. A CFL the deck refuses counts
as not stable, so the bisection still works once validation bounds the CFL.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import pytest

from sphdmg.deck.load import DeckError
from sphdmg.solver import RunError, run
from sphdmg.solver.guards import GuardError

from .impact_runner import MARK
from .scenes import energy_figures, wall_impact

pytestmark = pytest.mark.validation  # whole runs and a subprocess (the lanes: tests/conftest.py)

TESTS = Path(__file__).resolve().parents[1]
# the longest a case may take, compilation on a cold numba cache included
DEADLINE = 300.0
# what an abort must name: a quantity that is not finite (Simulation.check_finite) or a guard (solver.guards)
CAUSES = ("is not finite", "guards.energy_growth", "guards.dt_floor", "guards.step_factor", "guards.max_steps")

SPEEDS = (10.0, 100.0, 1000.0, 3000.0)
H_FACTORS = (1.1, 1.3, 2.0)
CFLS = (0.05, 0.15, 0.3, 0.5, 1.0)
LAWS = ("cochran_banner", "max_stress")


def _case(law, speed, h_factor, cfl, size="ci"):
    return {"id": f"{law}-{speed:g}mps-h{h_factor:g}-cfl{cfl:g}-{size}", "law": law, "speed": speed,
            "h_factor": h_factor, "cfl": cfl, "size": size}


CI_CASES = [
    *(_case("cochran_banner", v, 1.3, 0.3) for v in SPEEDS),
    _case("cochran_banner", 3000.0, 1.1, 0.3), _case("cochran_banner", 3000.0, 2.0, 0.3),
    _case("cochran_banner", 1000.0, 1.3, 0.05), _case("cochran_banner", 1000.0, 1.3, 1.0),
    _case("max_stress", 100.0, 1.3, 0.3), _case("max_stress", 3000.0, 1.3, 0.3),
]
SLOW_CASES = [_case(law, v, h, c) for law in LAWS for v in SPEEDS for h in H_FACTORS for c in CFLS]
SLOW_CASES += [_case("cochran_banner", v, h, 0.3, "slow") for v in SPEEDS for h in H_FACTORS]


def _run_cases(cases: list[dict], deadline: float = DEADLINE) -> dict[str, dict]:
    """Each case's result (impact_runner.run_case), run in a child process; a case that
    gives no result within `deadline` seconds is "hang" and its child is killed, one
    whose child dies is "crash"; the rest go on in a new child."""
    results: dict[str, dict] = {}
    pending = list(cases)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(TESTS), os.environ.get("PYTHONPATH")]))}
    env.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # spinning OpenMP threads stall on shared cores
    while pending:
        with tempfile.TemporaryFile("w+") as errors:
            child = subprocess.Popen([sys.executable, "-m", "stability.impact_runner"], cwd=TESTS, env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=errors, text=True)
            lines: queue.Queue = queue.Queue()

            def read(stream=child.stdout):
                for line in stream:
                    lines.put(line)
                lines.put(None)

            threading.Thread(target=read, daemon=True).start()
            child.stdin.write(json.dumps(pending))
            child.stdin.close()
            current = None
            while True:
                try:
                    line = lines.get(timeout=deadline)
                except queue.Empty:
                    child.kill()
                    child.wait()
                    results[current or pending[0]["id"]] = {"outcome": "hang", "message": f"no result in {deadline:g} s"}
                    break
                if line is None:
                    child.wait()
                    errors.seek(0)
                    tail = errors.read()[-4000:]
                    for case in pending if current is None else [{"id": current}]:
                        if case["id"] not in results:
                            results[case["id"]] = {"outcome": "crash", "message": f"exit {child.returncode}: {tail}"}
                    break
                if line.startswith(MARK):
                    event = json.loads(line[len(MARK):])
                    if "start" in event:
                        current = event["start"]
                    else:
                        results[event["id"]], current = event, None
        pending = [c for c in pending if c["id"] not in results]
    return results


def _check_outcome(result: dict):
    outcome = result["outcome"]
    if outcome in ("completed", "refused"):
        return
    assert outcome == "aborted", f"{outcome}: {result.get('message')}"
    assert any(cause in result["message"] for cause in CAUSES), f"an abort that names no cause: {result['message']}"


def _table(results: dict[str, dict]) -> str:
    rows = []
    for key, r in results.items():
        what = (f"steps {r['steps']}, drift {100 * r['energy_drift']:+.2f} %, broken {r['broken_bonds']}"
                if r["outcome"] == "completed" else r.get("message", "")[:160])
        rows.append(f"{key}: {r['outcome']} ({r.get('wall', 0):.1f} s; first step set by {r.get('dt0_set_by', '?')}) {what}")
    return "\n".join(rows)


@pytest.fixture(scope="module")
def ci_impacts():
    results = _run_cases(CI_CASES)
    print("\n" + _table(results))
    return results


@pytest.fixture(scope="module")
def slow_impacts():
    results = _run_cases(SLOW_CASES)
    print("\n" + _table(results))
    return results


@pytest.mark.parametrize("case", CI_CASES, ids=[c["id"] for c in CI_CASES])
def test_impact_ends_cleanly(ci_impacts, case):
    """Outcome "completed" with everything finite, "aborted" naming its cause, or "refused"
    by the deck; no hang (DEADLINE), no silent NaN, no other exception."""
    _check_outcome(ci_impacts[case["id"]])


@pytest.mark.slow
@pytest.mark.parametrize("case", SLOW_CASES, ids=[c["id"] for c in SLOW_CASES])
def test_impact_matrix_ends_cleanly(slow_impacts, case):
    """Outcome "completed" with everything finite, "aborted" naming its cause, or "refused"
    by the deck; no hang (DEADLINE), no silent NaN, no other exception."""
    _check_outcome(slow_impacts[case["id"]])


def test_the_runner_names_a_hang():
    """A child that gives no result within the deadline is reported as "hang", not waited for."""
    results = _run_cases([{"id": "slow", "law": "cochran_banner", "speed": 100.0, "h_factor": 1.3, "cfl": 0.05,
                           "size": "slow"}], deadline=0.5)
    assert results["slow"]["outcome"] == "hang"


# ---------------------------------------------------------------- the time step


MOST_DRIFT = 0.01


def _elastic(cfl: float, hourglass: float, h_factor: float) -> dict:
    """The wall impact's figures, or {"aborted": message} when the deck refuses it or a
    RunError stops it."""
    try:
        result = run(wall_impact(cfl, hourglass, h_factor), write=False, progress=False)
    except (DeckError, RunError) as exc:
        return {"aborted": str(exc), "stable": False}
    f = energy_figures(result.energy)
    f["stable"] = f["finite"] and f["drift"] <= MOST_DRIFT and f["hourglass_given"] <= MOST_DRIFT
    return f


@pytest.mark.parametrize("hourglass", [10.0, 0.0])
def test_default_cfl_keeps_the_energy_of_an_elastic_impact(hourglass):
    """Wall impact at the defaults (CFL 0.3, h_factor 1.3): energy drift <= 1 % and
    hourglass springs give <= 1 % of E(0)."""
    f = _elastic(0.3, hourglass, 1.3)
    print(f)
    assert f["stable"], f


def test_a_step_past_the_stable_limit_aborts_cleanly():
    """Wall impact at CFL 1.0, h_factor 2.0, no hourglass control: the run must stop with
    a GuardError naming guards.energy_growth, not end in NaN; or the deck's validation
    refuse the CFL (then nothing runs)."""
    try:
        deck = wall_impact(1.0, 0.0, 2.0)
    except DeckError as exc:
        assert "cfl" in str(exc) or "h_factor" in str(exc), exc
        return
    with pytest.raises(GuardError, match=r"guards\.energy_growth"):
        run(deck, write=False, progress=False)


@pytest.mark.xfail(strict=True, reason=(
    "at h_factor 1.1 the 3D hourglass springs (coefficient 10) feed the motion: at CFL 0.3 they "
    "do net work of 64 E(0) on it over 40 wave transits and the ledger's total drifts by 300 %; "
    "the energy guard now stops the run when the hourglass term gives the motion 10 % of E(0), "
    "but the springs still feed it; CFL 0.05 still drifts 5 %, so it is not the time step"))
def test_hourglass_springs_do_not_feed_an_elastic_impact_at_h_1_1():
    """Wall impact at CFL 0.3, h_factor 1.1, hourglass 10: energy drift <= 1 % and
    hourglass springs give <= 1 % of E(0)."""
    f = _elastic(0.3, 10.0, 1.1)
    print(f)
    assert f["stable"], f


def _largest_stable(stable, low=0.05, high=1.0, resolution=0.01) -> float:
    if stable(high):
        return high
    assert stable(low), "not stable at the smallest CFL tried"
    while high - low > resolution:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if stable(mid) else (low, mid)
    return low


@pytest.mark.slow
@pytest.mark.parametrize("hourglass, h_factor", [(0.0, 1.1), (0.0, 1.3), (0.0, 2.0), (0.0, 3.0), (10.0, 1.3)])
def test_largest_stable_cfl(hourglass, h_factor):
    """Bisection to 0.01 on the CFL of the wall impact: the largest CFL in [0.05, 1] whose
    run completes with energy drift <= 1 % and hourglass springs giving <= 1 % of E(0).
    Tolerance: above the default CFL, 0.3."""
    seen: dict[float, dict] = {}

    def stable(cfl):
        seen[cfl] = _elastic(cfl, hourglass, h_factor)
        return seen[cfl]["stable"]

    limit = _largest_stable(stable)
    print(f"hourglass {hourglass:g}, h_factor {h_factor:g}: largest stable CFL {limit:.3f} "
          f"(CFL x h_factor {limit * h_factor:.2f}); " + "; ".join(
              f"{c:.3f}: " + (f"drift {100 * f['drift']:.3f} %, given {100 * f['hourglass_given']:.3f} %"
                              if "drift" in f else f["aborted"][:80]) for c, f in sorted(seen.items())))
    assert limit > 0.3
