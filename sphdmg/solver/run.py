"""A deck run to its end time: the loop around the step, with its output, progress,
interruption and restart (docs/architecture.md §2.4)."""

from __future__ import annotations

import json
import shutil
import sys
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..deck.models import Deck
from ..setup.laws import compile_damage
from ..setup.parameters import RunParameters
from ..setup.scene import build_scene
from ..state import CheckpointError
from .backend import backend_for
from .energy import KEYS as ENERGY_KEYS
from .simulation import RunError, Simulation


class RestartError(ValueError):
    """A checkpoint that does not fit the deck (exit 2: invalid input)."""


@dataclass
class Result:
    summary: dict
    gauges: dict[str, dict[str, np.ndarray]]
    energy: dict[str, np.ndarray]
    output: Path | None = None
    simulation: Simulation | None = field(default=None, repr=False)


def _resume(sim: Simulation, source: Path, path: Path, gauges: dict) -> tuple[dict, dict, float]:
    """Continue from the checkpoint in `source`: its persistent fields into the state,
    the derived ones rebuilt. Returns the histories up to it and the initial total
    energy of the original run; the result file goes on in `path`."""
    from ..io.hdf5 import load_checkpoint, read_histories

    try:
        attrs, loaded = load_checkpoint(source, sim.state)
        sim.restore(attrs, loaded)
        gauge_hist, energy_hist, e0 = read_histories(source, sim.state.time, gauges, ENERGY_KEYS)
    except (OSError, KeyError, CheckpointError, ValueError) as exc:
        raise RestartError(f"--restart {source}: {exc}") from None
    if source.resolve() != path.resolve():
        shutil.copyfile(source, path)
    return gauge_hist, energy_hist, e0


def run(deck: Deck, output: str | Path | None = None, progress: bool = True, stream=sys.stderr,
        write: bool = True, restart: str | Path | None = None, profile: bool = False,
        threads: int | None = None) -> Result:
    """Run a deck to its end time; writes HDF5 + XDMF unless `write` is False.

    With `restart`, the run goes on from the checkpoint of that result file (the
    last snapshot it wrote) and appends to it, or to a copy at `output`. `threads`
    None means numba's setting. A scene below SERIAL_BELOW_BONDS runs the serial
    builds on one thread whatever `threads` says: it is faster so, and the builds
    agree to round-off only (sphdmg._jit, `superword`), so the numbers of a scene
    depend on the deck alone, never on the thread count."""
    from ..io.recorder import Recorder

    started = wallclock.perf_counter()
    scene = build_scene(deck)
    params = RunParameters.from_deck(deck)
    backend = backend_for(scene, threads)
    with backend.threads_set() as threads_used:
        sim = Simulation(scene=scene, params=params, damage_laws=compile_damage(deck, scene), backend=backend,
                         profile=profile)
        path = Path(output or params.output_file)
        resume, e0 = None, None
        if restart:
            gauges = {g.name: ["time"] + g.record for g in scene.gauges}
            *resume, e0 = _resume(sim, Path(restart), path, gauges)
        recorder = Recorder(scene, ENERGY_KEYS, path if write else None, params.deck_json, scene.dim,
                            damage=bool(sim.damage_laws), resume=resume,
                            resume_after=sim.time if restart else None)
        summary = _loop(sim, recorder, params, e0, bool(restart), progress, stream, started, threads_used)
    return Result(summary=summary, gauges=recorder.gauge_arrays(), energy=recorder.energy_arrays(),
                  output=path if write else None, simulation=sim)


def _loop(sim: Simulation, recorder, params: RunParameters, e0: float | None, restarted: bool, progress: bool,
          stream, started: float, threads_used: int) -> dict:
    from ..io.progress import Progress

    end, every = params.end_time, params.output_every
    state, clock = sim.state, sim.clock

    def sample_energy():
        recorder.sample_energy(state.time, sim.measure_energy())

    if restarted:
        next_snapshot = (np.floor(state.time / every * (1 + 1e-9)) + 1) * every
    else:
        recorder.sample_gauges(state)
        sample_energy()
        e0 = sim.ledger.total
        recorder.snapshot(state, sim.checkpoint)
        next_snapshot = every
    bar = Progress(end, stream=stream, min_seconds=2.0 if progress else float("inf"))
    status = "completed"
    try:
        while state.time < end * (1 - 1e-12):
            dt = min(sim.stable_dt(), end - state.time)
            sim.step(dt)
            recorder.sample_gauges(state)
            if state.step % 10 == 0 or state.time >= end * (1 - 1e-12):
                sample_energy()
                sim.check_finite()
            clock("other")
            if state.time >= next_snapshot * (1 - 1e-9):
                recorder.snapshot(state, sim.checkpoint)
                next_snapshot += every
                clock("output")
            bar.update(state.time, state.step)
    except KeyboardInterrupt:
        status = "interrupted"
    except RunError:
        status = "failed"
        raise
    finally:
        bar.close()
        if status != "completed":
            sample_energy()
            recorder.snapshot(state, sim.checkpoint)  # keep the state the run reached
        summary = _summary(sim, status, e0, wallclock.perf_counter() - started, threads_used)
        recorder.close(summary)
    return summary


def _summary(sim: Simulation, status: str, e0: float, wall: float, threads_used: int) -> dict:
    e, s = sim.ledger, sim.scene
    scale = max(abs(e0), e.kinetic + e.strain, 1e-300)
    summary = {
        "status": status,
        "steps": sim.state.step,
        "simulated_time": sim.state.time,
        "wall_time": wall,
        "particles": s.n,
        "bonds": s.n_bonds,
        "energy_initial": e0,
        "energy_final": e.total,
        "boundary_work": e.boundary_work,
        "energy_drift": (e.total - e.boundary_work - e0) / scale,
        "threads": threads_used,
        "kernel_builds": sim.backend.name,
    }
    if sim.profile is not None:
        summary["profile"] = json.dumps(sim.profile)
    if sim.damage_laws:
        from ..io.recorder import broken_pairs

        summary["broken_bonds"] = int(len(broken_pairs(sim.state, s)))
        summary["first_bond_failure"] = sim.first_failure if sim.first_failure is not None else -1.0
    return summary


def format_summary(summary: dict) -> str:
    return (f"{summary['status']}: {summary['steps']} steps, {summary['simulated_time'] * 1e6:.4g} us simulated "
            f"in {summary['wall_time']:.2f} s wall; {summary['particles']} particles, {summary['bonds']} bonds; "
            f"energy {summary['energy_initial']:.6g} -> {summary['energy_final']:.6g} J"
            + (f" (boundary work {summary['boundary_work']:.4g} J)" if summary["boundary_work"] else "")
            + f", drift {100 * summary['energy_drift']:+.3f} %")


def format_profile(profile: dict[str, float], summary: dict | None = None) -> str:
    total = sum(profile.values()) or 1.0
    rows = [f"  {stage:<28} {seconds:8.3f} s  {100 * seconds / total:5.1f} %"
            for stage, seconds in sorted(profile.items(), key=lambda kv: -kv[1])]
    ran = ""
    if summary is not None and "kernel_builds" in summary:
        threads = summary["threads"]
        ran = f"; {summary['kernel_builds']} kernel builds on {threads} thread{'s' if threads > 1 else ''}"
    return "\n".join([f"stages of the step loop (compilation excluded{ran}):"] + rows)
