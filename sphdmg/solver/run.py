"""A deck run to its end time: the loop around the step, with its output, progress,
interruption and restart (docs/architecture.md §2.4)."""

from __future__ import annotations

import contextlib
import json
import shutil
import signal
import sys
import threading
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
from .guards import GuardError, Guards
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


def _resolved_today(deck_json: str) -> str:
    """The checkpoint's deck as this version resolves it, so that a field added since,
    which the checkpoint's deck lacks and this version fills with its default, is not
    taken for a change. The text as stored where this version no longer reads it."""
    from ..deck.load import DeckError, parse_deck

    try:
        return parse_deck(json.loads(deck_json), max_particles=2**62).model_dump_json(by_alias=True)
    except (DeckError, ValueError):
        return deck_json


def _resume(sim: Simulation, source: Path, path: Path, deck_json: str, with_changes: bool, stream):
    """Continue from the checkpoint that `--restart source` means: its persistent fields
    into the state, the derived ones rebuilt. Returns the checkpoint; the result file
    goes on in `path` (a copy of the source's when `path` is another file)."""
    from ..deck.diff import changed_fields
    from ..io.checkpoint import find_checkpoint, load_checkpoint, read_checkpoint, solver_digest

    try:
        checkpoint = read_checkpoint(find_checkpoint(source))
        changed = changed_fields(_resolved_today(checkpoint.deck_json), deck_json)
        if changed and not with_changes:
            shown = ", ".join(changed[:8]) + (f" and {len(changed) - 8} more" if len(changed) > 8 else "")
            raise CheckpointError(f"the deck differs from the one the checkpoint ran, in {shown}; "
                                  f"give --restart-with-changes to go on with the new values")
        sim.restore(checkpoint.attrs, load_checkpoint(checkpoint, sim.state))
    except CheckpointError as exc:
        raise RestartError(f"--restart {source}: {exc}") from None
    result_file = checkpoint.result_file
    if result_file.is_file() and result_file.resolve() != path.resolve():
        shutil.copyfile(result_file, path)
    print(f"resuming {result_file.name} from step {checkpoint.step}, t = {checkpoint.time:.6g} s "
          f"(snapshot {checkpoint.snapshots - 1})" + (f"; changed: {', '.join(changed)}" if changed else ""),
          file=stream)
    written_with = checkpoint.attrs.get("solver_sha256")
    if written_with != solver_digest():
        print(f"note: {checkpoint.attrs.get('written_by', 'sphdmg')} wrote the checkpoint with "
              + ("another build of the solver (its physics' source differs)" if written_with else
                 "a solver that did not record its build")
              + "; the run goes on, but where the physics changed its results can jump at the restart",
              file=stream)
    return checkpoint


def run(deck: Deck, output: str | Path | None = None, progress: bool = True, stream=sys.stderr,
        write: bool = True, restart: str | Path | None = None, profile: bool = False,
        threads: int | None = None, restart_with_changes: bool = False) -> Result:
    """Run a deck to its end time; writes HDF5 + XDMF, and a checkpoint with each
    snapshot, unless `write` is False.

    With `restart`, the run goes on from the checkpoint of that result file (the
    last snapshot it wrote) and appends to it, or to a copy at `output`; a deck
    whose physics differs from the checkpoint's is refused unless
    `restart_with_changes`. `threads` None means numba's setting. A scene below
    SERIAL_BELOW_BONDS runs the serial builds on one thread whatever `threads`
    says: it is faster so, and the builds agree to round-off only (sphdmg._jit,
    `superword`), so the numbers of a scene depend on the deck alone, never on
    the thread count."""
    from ..io.recorder import Recorder

    started = wallclock.perf_counter()
    scene = build_scene(deck)
    params = RunParameters.from_deck(deck)
    backend = backend_for(scene, threads)
    with backend.threads_set() as threads_used:
        compiled = _compiling_notice(stream if progress else None)
        sim = Simulation(scene=scene, params=params, damage_laws=compile_damage(deck, scene), backend=backend,
                         profile=profile)
        _touch(compiled)
        path = Path(output or params.output_file)
        resume = None
        if restart:
            resume = _resume(sim, Path(restart), path, params.deck_json, restart_with_changes, stream)
        recorder = Recorder(scene, ENERGY_KEYS, path if write else None, params.deck_json, scene.dim,
                            damage=bool(sim.damage_laws), resume=resume, warn=lambda text: print(text, file=stream))
        summary = _loop(sim, recorder, params, resume, progress, stream, started, threads_used)
    return Result(summary=summary, gauges=recorder.gauge_arrays(), energy=recorder.energy_arrays(),
                  output=path if write else None, simulation=sim)


def _compiling_notice(stream) -> Path | None:
    """The first run of these sources on this machine compiles the kernels, for a minute
    or two of silence: say so, once. Returns the mark to set when it is done."""
    from .._jit import source_digest
    from ..core.drivers import cache_dir

    mark = cache_dir() / f"compiled-{source_digest()[:16]}"
    if mark.exists():
        return None
    if stream is not None:
        print("compiling the solver's kernels for this machine: once, about 1-2 minutes; "
              "later runs load them from the cache", file=stream)
    return mark


def _touch(mark: Path | None) -> None:
    if mark is None:
        return
    try:
        mark.parent.mkdir(parents=True, exist_ok=True)
        mark.touch()
    except OSError:  # a cache that cannot be written: numba's cannot either, and every run compiles
        pass


class _StopSignals:
    """SIGINT and SIGTERM ask the loop to stop at the end of the step under way, so what
    it saves is a whole step; a second SIGINT stops at once, and saves nothing new."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.requested = False

    def _handle(self, signum, frame):
        if self.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.requested = True

    @contextlib.contextmanager
    def installed(self):
        if threading.current_thread() is not threading.main_thread():
            yield self  # signals reach the main thread only
            return
        before = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}
        try:
            yield self
        finally:
            for sig, handler in before.items():
                signal.signal(sig, handler)


def _loop(sim: Simulation, recorder, params: RunParameters, resume, progress: bool, stream, started: float,
          threads_used: int) -> dict:
    from ..io.progress import Progress

    end, every = params.end_time, params.output_every
    state, clock = sim.state, sim.clock

    def sample_energy():
        if recorder.energy["time"] and recorder.energy["time"][-1] == state.time:
            return  # sampled at this step already (a run stopped right after its energy check)
        recorder.sample_energy(state.time, sim.measure_energy())

    if resume is not None:
        e0, first_dt = float(resume.attrs["energy_initial"]), float(resume.attrs["first_dt"])
        next_snapshot = _next_snapshot(state.time, every)
    else:
        recorder.sample_gauges(state)
        sample_energy()
        e0, first_dt = sim.ledger.total, sim.stable_dt()
        next_snapshot = every
    guards = Guards(params, sim.timestep, first_dt, e0)

    def checkpoint():
        return {**sim.checkpoint(), "energy_initial": e0, "first_dt": first_dt}

    if resume is None:
        recorder.snapshot(state, checkpoint)
    bar = Progress(end, stream=stream, min_seconds=2.0 if progress else float("inf"))
    status, message = "completed", ""
    # what is kept of the state a run stops in: "checkpoint" (a whole step, finite), "snapshot"
    # (finite or not, to look at), or nothing (stopped inside a step)
    keep = "checkpoint"
    stop = _StopSignals()
    try:
        with stop.installed():
            guards.before_run(state)
            while state.time < end * (1 - 1e-12):
                if stop.requested:
                    status = "interrupted"
                    break
                dt = sim.stable_dt()
                guards.before_step(state, dt)
                sim.step(min(dt, end - state.time))
                sim.check_finite()
                clock("finite check")
                recorder.sample_gauges(state)
                if state.step % 10 == 0 or state.time >= end * (1 - 1e-12):
                    sample_energy()
                    guards.energy(sim.scene, state, sim.ledger)
                clock("other")
                if state.time >= next_snapshot * (1 - 1e-9):
                    recorder.snapshot(state, checkpoint)
                    next_snapshot = _next_snapshot(state.time, every)
                    clock("output")
                bar.update(state.time, state.step)
    except KeyboardInterrupt:
        status, message, keep = "interrupted", "stopped inside a step", None
    except GuardError as exc:
        status, message = "failed", str(exc)
        raise
    except RunError as exc:
        status, message, keep = "failed", str(exc), "snapshot"
        raise
    except BaseException as exc:
        status, message, keep = "failed", f"{type(exc).__name__}: {exc}", None
        raise
    finally:
        bar.close()
        if status != "completed" and keep is not None:
            if keep == "checkpoint":
                recorder.checkpoint(state, checkpoint)
            sample_energy()
            recorder.snapshot(state)  # the state the run reached, for a look; a restart drops it
        summary = _summary(sim, status, e0, wallclock.perf_counter() - started, threads_used)
        if message:
            summary["message"] = message
        recorder.close(summary)
    return summary


def _next_snapshot(time: float, every: float) -> float:
    """The first multiple of `every` after `time`: one formula for a run and its restart,
    so both take their snapshots at the same steps."""
    return float((np.floor(time / every * (1 + 1e-9)) + 1) * every)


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
        from ..analysis.fragments import fragments
        from ..io.recorder import broken_pairs

        pairs = broken_pairs(sim.state, s)
        summary["broken_bonds"] = int(len(pairs))
        _, table = fragments(s, sim.state.damage, sim.state.x, sim.state.v)
        summary["fragments"] = int(len(table["mass"]))
        summary["largest_fragments"] = [float(m) for m in table["mass"][:3]]  # kg, of the part modelled
        summary["first_bond_failure"] = sim.first_failure if sim.first_failure is not None else -1.0
        if len(pairs):  # along the scene's last axis, as the cuts (solver.cuts)
            middle = 0.5 * (s.X[pairs[:, 0], s.dim - 1] + s.X[pairs[:, 1], s.dim - 1])
            summary["broken_zone_min"], summary["broken_zone_max"] = float(middle.min()), float(middle.max())
        if sim.first_cuts:  # the earliest body cut through, and the mean of the planes it was cut on first
            body, (time, planes) = min(sim.first_cuts.items(), key=lambda item: item[1][0])
            summary["first_cut_body"], summary["first_cut_time"] = body, time
            summary["first_cut_at"] = float(np.mean(planes))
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
