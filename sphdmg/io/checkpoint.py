"""The checkpoint file: everything a restart needs, in a file of its own beside the
result file (`run.h5` -> `run.checkpoint.h5`), replaced whole at every snapshot.

It is written to a temporary name, synced to disk and renamed over the previous
one, so that a run killed at any instant leaves either the previous complete
checkpoint or the new one, never a mix (docs/architecture.md §6.5). It describes
itself: the clock, the number of snapshots of the result file it belongs to, the
resolved deck it ran, the ledger's accumulated work, and the gauge and energy
histories up to it, so a restart needs nothing else of the result file, and a
result file damaged by the kill can be rebuilt from it.

    /              attrs: kind = "sphdmg checkpoint", format_version, time, step,
                   snapshots, result_file, deck (JSON), deck_sha256, written_by,
                   solver_sha256 (solver_digest: whether the physics' code changed),
                   and the run's own attributes (solver.simulation.Simulation.checkpoint)
    /fields/<key>  the state's persistent fields (sphdmg.state), real particles' rows
    /gauges/<name>/<quantity>, /energy/<key>   the histories up to the checkpoint
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..state import FORMAT_VERSION, CheckpointError

KIND = "sphdmg checkpoint"
SUFFIX = ".checkpoint.h5"


def checkpoint_path(result_path) -> Path:
    """Where the checkpoint of the result file `result_path` lives: `run.h5` -> `run.checkpoint.h5`."""
    result_path = Path(result_path)
    return result_path.with_name(result_path.stem + SUFFIX)


def result_path(path) -> Path:
    """The result file a `--restart PATH` goes on writing: PATH, or for a checkpoint
    file the result file beside it (`run.checkpoint.h5` -> `run.h5`)."""
    path = Path(path)
    if path.name.endswith(SUFFIX):
        return path.with_name(path.name[: -len(SUFFIX)] + ".h5")
    return path


def deck_digest(deck_json: str) -> str:
    return hashlib.sha256(deck_json.encode("utf-8", "surrogatepass")).hexdigest()


@dataclass
class Checkpoint:
    path: Path
    attrs: dict
    arrays: dict[str, np.ndarray]
    gauges: dict[str, dict[str, np.ndarray]]
    energy: dict[str, np.ndarray]

    @property
    def time(self) -> float:
        return float(self.attrs["time"])

    @property
    def step(self) -> int:
        return int(self.attrs["step"])

    @property
    def snapshots(self) -> int:
        return int(self.attrs["snapshots"])

    @property
    def deck_json(self) -> str:
        return self.attrs["deck"]

    @property
    def result_file(self) -> Path:
        return self.path.with_name(self.attrs["result_file"])


# the packages whose code is the physics a checkpoint's state was computed with
_PHYSICS = ("core", "solver", "materials", "setup")
_solver_digest: str | None = None


def solver_digest() -> str:
    """SHA-256 of the source of the solver's physics (sphdmg's core, solver, materials
    and setup, and the built-in laws' plugins): the version string stays the same while
    a development checkout's physics changes, and a restart across such a change goes
    on from a state the new code would not have reached."""
    global _solver_digest
    if _solver_digest is None:
        package = Path(__file__).resolve().parents[1]
        files = [f for folder in _PHYSICS for f in sorted((package / folder).rglob("*.py"))]
        files += sorted((package.parent / "plugins").glob("*.py"))
        digest = hashlib.sha256()
        for f in files:
            digest.update(f.relative_to(package.parent).as_posix().encode() + b"\0" + f.read_bytes())
        _solver_digest = digest.hexdigest()
    return _solver_digest


def write_checkpoint(path, state, attrs: dict, *, snapshots: int, result_file: str, deck_json: str,
                     gauges: dict[str, dict[str, np.ndarray]], energy: dict[str, np.ndarray]) -> None:
    """Replace the checkpoint at `path` with the state's persistent fields, its clock,
    `attrs` (numbers and strings) and the histories, atomically."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs.update({"kind": KIND, "format_version": FORMAT_VERSION, "time": state.time, "step": state.step,
                        "snapshots": int(snapshots), "result_file": result_file, "deck": deck_json,
                        "deck_sha256": deck_digest(deck_json), "written_by": f"sphdmg {__version__}",
                        "solver_sha256": solver_digest(), **attrs})
        fields = f.create_group("fields")
        for key, array in state.persistent().items():
            fields.create_dataset(key, data=array)
        for name, series in gauges.items():
            group = f.require_group(f"gauges/{name}")
            for quantity, values in series.items():
                group.create_dataset(quantity, data=np.asarray(values))
        group = f.create_group("energy")
        for key, values in energy.items():
            group.create_dataset(key, data=np.asarray(values))
    with open(tmp, "rb+") as handle:
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    _sync_directory(path.parent)


def _sync_directory(folder: Path) -> None:
    # the rename itself reaches the disk only with the directory's entry
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def find_checkpoint(path) -> Path:
    """The checkpoint a `--restart PATH` means: PATH itself when it is one, else the
    checkpoint beside the result file PATH. Raises CheckpointError when there is none."""
    path = Path(path)
    if path.name.endswith(SUFFIX) and path.is_file():
        return path
    beside = checkpoint_path(path)
    if beside.is_file():
        return beside
    if path.is_file() and _holds_old_checkpoint(path):
        raise CheckpointError("its checkpoint was written inside the result file by an older sphdmg "
                              "(format version 1 or less), which this version does not read: "
                              "restart it with the sphdmg that wrote it, or run the deck again")
    raise CheckpointError(f"no checkpoint beside it ('{beside.name}' is missing): the run wrote none "
                          f"(it stopped before its first snapshot, or without output)")


def _holds_old_checkpoint(path: Path) -> bool:
    try:
        with h5py.File(path, "r") as f:
            return "checkpoint" in f
    except (OSError, ValueError, RuntimeError):  # not HDF5, or torn
        return False


def read_checkpoint(path) -> Checkpoint:
    """The checkpoint file at `path`. Raises CheckpointError for a file that is not a
    readable sphdmg checkpoint, or one of a format this version cannot read."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            attrs = {k: _plain(v) for k, v in f.attrs.items()}
            if attrs.get("kind") != KIND:
                raise CheckpointError(f"'{path.name}' is an HDF5 file but not a sphdmg checkpoint")
            version = int(attrs.get("format_version", 0))
            if version > FORMAT_VERSION:
                raise CheckpointError(f"its checkpoint has format version {version}, and this sphdmg reads "
                                      f"versions up to {FORMAT_VERSION}: restart it with the sphdmg that wrote "
                                      f"it, or a newer one")
            for key, kind in (("time", float), ("step", int), ("snapshots", int), ("result_file", str),
                              ("deck", str), ("energy_initial", float), ("first_dt", float)):
                if key not in attrs:
                    raise CheckpointError(f"its checkpoint has no attribute '{key}'")
                if not isinstance(attrs[key], (int, float) if kind is float else kind) or isinstance(attrs[key], bool):
                    raise CheckpointError(f"its checkpoint's attribute '{key}' is {attrs[key]!r}, "
                                          f"expected {'a number' if kind is float else kind.__name__}")
            arrays = {k: d[()] for k, d in f["fields"].items()}
            gauges = {name: {q: d[()] for q, d in group.items()} for name, group in f.get("gauges", {}).items()}
            energy = {k: d[()] for k, d in f["energy"].items()}
    except CheckpointError:
        raise
    except (OSError, KeyError, ValueError, TypeError, RuntimeError, AttributeError) as exc:
        raise CheckpointError(f"'{path.name}' cannot be read as a checkpoint ({_reason(exc)})") from None
    if deck_digest(attrs["deck"]) != attrs.get("deck_sha256"):
        raise CheckpointError(f"'{path.name}' is damaged: its deck does not match its digest")
    return Checkpoint(path, attrs, arrays, gauges, energy)


def load_checkpoint(checkpoint: Checkpoint, state) -> set[str]:
    """The checkpoint's persistent fields and clock into `state`; returns the names of
    the fields loaded. Raises CheckpointError when they do not fit the state."""
    loaded = state.load_persistent(checkpoint.arrays, int(checkpoint.attrs["format_version"]))
    state.time, state.step = checkpoint.time, checkpoint.step
    return loaded


def _reason(exc: Exception) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0][:200]


def _plain(value):
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return value.item() if isinstance(value, np.generic) else value
