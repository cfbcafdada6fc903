"""HDF5 result file: snapshots, gauges, energy history, checkpoint, summary.

The layout is an external contract (post-processing tools read it), so names
and shapes here must not drift:

    /                      attrs: deck (JSON str), body_names (JSON list str), dimension
    /snapshots/<000000>    attrs: time, step; datasets position (N,3), velocity (N,3),
                           stress (N,6) Voigt xx,yy,zz,yz,xz,xy, damage (N,), body (N,) int32,
                           plus caller-supplied extras
    /gauges/<name>/<q>     1D series, "time" among them
    /energy/<key>          1D series
    /checkpoint            what a restart needs: the persistent fields of the state
                           (sphdmg.state), attrs format_version, time, step and the
                           energy ledger's accumulated terms
    /broken_bonds          (m, 2) particle pairs of the bonds broken at the last snapshot
    /summary               attrs only (written when the run ends)

This module is the one that writes and reads the layout: restore reads through
`load_checkpoint` and `read_histories`.
"""

from __future__ import annotations

import json
import time as time_module
from pathlib import Path

import h5py
import numpy as np

from ..state import FORMAT_VERSION, CheckpointError
from .xdmf import write_xdmf_from_file

_STANDARD = ("position", "velocity", "stress", "damage", "body")
XDMF_EVERY_SECONDS = 3.0


class OutputWriter:
    """Writes one run's result file; every write is flushed so a crash keeps it."""

    def __init__(self, path, deck_json: str, body_names: list[str], dimension: int, resume_after: float | None = None):
        """A new file; or, with `resume_after`, the file of a run restarted from its
        checkpoint at that time: snapshots after it are dropped and numbering goes on."""
        self.path = Path(path)
        self._file = h5py.File(self.path, "w" if resume_after is None else "a")
        self._file.attrs["deck"] = deck_json
        self._file.attrs["body_names"] = json.dumps(list(body_names))
        self._file.attrs["dimension"] = int(dimension)
        self._snapshots = self._file.require_group("snapshots")
        if resume_after is not None:
            for name in list(self._snapshots):
                if self._snapshots[name].attrs["time"] > resume_after:
                    del self._snapshots[name]
        self._count = len(self._snapshots)
        self._xdmf_written = -float("inf")

    # -- snapshots ---------------------------------------------------------

    def write_snapshot(self, step: int, time: float, position, velocity, stress_voigt,
                       damage, body, extra: dict[str, np.ndarray] | None = None) -> str:
        """Append snapshot number k (returns its name, e.g. "000003")."""
        position = _as(position, np.float64, "position", ncols=3)
        n = position.shape[0]
        data = {
            "position": position,
            "velocity": _as(velocity, np.float64, "velocity", ncols=3, n=n),
            "stress": _as(stress_voigt, np.float64, "stress", ncols=6, n=n),
            "damage": _as(damage, np.float64, "damage", n=n),
            "body": _as(body, np.int32, "body", n=n),
        }
        for name, arr in (extra or {}).items():
            if name in data:
                raise ValueError(f"extra array {name!r} clashes with a standard snapshot dataset")
            data[name] = np.asarray(arr)

        name = f"{self._count:06d}"
        group = self._snapshots.create_group(name)
        group.attrs["time"] = float(time)
        group.attrs["step"] = int(step)
        for key, arr in data.items():
            group.create_dataset(key, data=arr)
        self._count += 1

        self._file.flush()
        # Keep the XDMF nearly in step so a run can be opened in ParaView while it
        # goes; rewriting it costs O(snapshots), so at most every few seconds.
        if time_module.monotonic() - self._xdmf_written > XDMF_EVERY_SECONDS:
            write_xdmf_from_file(self._file)
            self._xdmf_written = time_module.monotonic()
        return name

    # -- time series ---------------------------------------------------------

    def write_gauges(self, gauges: dict[str, dict[str, np.ndarray]]) -> None:
        """(Re)write /gauges/<name>/<quantity> with the full series so far."""
        root = self._file.require_group("gauges")
        for gauge, series in gauges.items():
            _replace_datasets(root.require_group(gauge), series)
        self._file.flush()

    def write_energy(self, history: dict[str, np.ndarray]) -> None:
        """(Re)write /energy/<key> with the full history so far."""
        _replace_datasets(self._file.require_group("energy"), history)
        self._file.flush()

    # -- restart and summary ----------------------------------------------

    def write_checkpoint(self, arrays: dict[str, np.ndarray], attrs: dict) -> None:
        """Replace /checkpoint entirely, so a restart never mixes two states.

        Attribute values must be HDF5-storable (numbers, strings, numeric
        arrays); encode anything nested as JSON first.
        """
        if "checkpoint" in self._file:
            # HDF5 reuses the freed space while the file stays open, so
            # repeated checkpoints do not grow the file without bound.
            del self._file["checkpoint"]
        group = self._file.create_group("checkpoint")
        for key, arr in arrays.items():
            group.create_dataset(key, data=np.asarray(arr))
        for key, value in attrs.items():
            group.attrs[key] = value
        self._file.flush()

    def write_state_checkpoint(self, state, attrs: dict) -> None:
        """The state's persistent fields as /checkpoint, with the clock, `attrs` and the
        format version."""
        self.write_checkpoint(state.persistent(),
                              {"format_version": FORMAT_VERSION, "time": state.time, "step": state.step, **attrs})

    def write_broken_bonds(self, pairs: np.ndarray, time: float) -> None:
        """(Re)write /broken_bonds: the particle pairs (i, j) of the bonds broken at `time`
        (the last snapshot), so a crack can be drawn."""
        if "broken_bonds" in self._file:
            del self._file["broken_bonds"]
        dset = self._file.create_dataset("broken_bonds", data=np.asarray(pairs, np.int64).reshape(-1, 2))
        dset.attrs["time"] = float(time)
        self._file.flush()

    def write_summary(self, attrs: dict) -> None:
        """Set attributes on /summary (added to or overwriting earlier ones)."""
        group = self._file.require_group("summary")
        for key, value in attrs.items():
            group.attrs[key] = value
        self._file.flush()

    # -- lifetime ------------------------------------------------------------

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.id.valid:
            return
        if self._count:
            write_xdmf_from_file(self._file)
        self._file.close()

    def __enter__(self) -> OutputWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_checkpoint(path) -> tuple[dict[str, np.ndarray], dict]:
    """Return (arrays, attrs) of /checkpoint in the result file at ``path``."""
    with h5py.File(path, "r") as f:
        if "checkpoint" not in f:
            raise ValueError(f"{path} holds no /checkpoint group; the run did not "
                             "write one (checkpointing off, or it stopped earlier)")
        group = f["checkpoint"]
        arrays: dict[str, np.ndarray] = {}

        def collect(name, obj):
            if isinstance(obj, h5py.Dataset):
                arrays[name] = obj[()]

        # visititems so that keys containing "/" (nested groups) round-trip too.
        group.visititems(collect)
        attrs = {k: _plain(v) for k, v in group.attrs.items()}
    return arrays, attrs


def load_checkpoint(path, state) -> tuple[dict, set[str]]:
    """Reads the checkpoint of the result file at `path` into the persistent fields of
    `state`, and sets its clock; returns the checkpoint's attributes and the names of
    the fields loaded. Raises CheckpointError for a checkpoint that this version cannot
    read or that does not fit the state."""
    arrays, attrs = read_checkpoint(path)
    version = int(attrs.get("format_version", 0))  # written before versions were
    if version > FORMAT_VERSION:
        raise CheckpointError(f"its checkpoint has format version {version}, and this sphdmg reads "
                              f"versions up to {FORMAT_VERSION}: restart it with the sphdmg that wrote it, "
                              f"or a newer one")
    for key in ("time", "step"):
        if key not in attrs:
            raise CheckpointError(f"its checkpoint has no attribute '{key}'")
    loaded = state.load_persistent(arrays, version)
    state.time, state.step = float(attrs["time"]), int(attrs["step"])
    return attrs, loaded


def read_histories(path, until: float, gauges: dict[str, list[str]], energy_keys) -> tuple[dict, dict, float]:
    """The gauge and energy histories of the result file at `path` up to time `until`
    (inclusive), for the gauges and quantities asked for ({name: [quantity, ...]}, time
    included), and the run's initial total energy: from /summary, or the first energy
    row of a run that never wrote one."""
    with h5py.File(path, "r") as f:
        gauge_hist = {}
        for name, quantities in gauges.items():
            hist = gauge_hist[name] = {q: [] for q in quantities}
            if f"gauges/{name}" in f:
                group = f[f"gauges/{name}"]
                keep = group["time"][()] <= until
                for q in quantities:
                    if q in group:
                        hist[q].extend(group[q][()][keep].tolist())
        energy_hist = {k: [] for k in energy_keys}
        keep = f["energy/time"][()] <= until
        for k in energy_keys:
            energy_hist[k].extend(f[f"energy/{k}"][()][keep].tolist())
        summary = f["summary"].attrs if "summary" in f else {}
        e0 = float(summary.get("energy_initial", energy_hist["total"][0]))
    return gauge_hist, energy_hist, e0


def _as(values, dtype, name: str, ncols: int | None = None, n: int | None = None) -> np.ndarray:
    arr = np.asarray(values, dtype=dtype)
    want = "(N,)" if ncols is None else f"(N, {ncols})"
    ok = arr.ndim == 1 if ncols is None else (arr.ndim == 2 and arr.shape[1] == ncols)
    if not ok or (n is not None and arr.shape[0] != n):
        got_n = f" with N={n}" if n is not None else ""
        raise ValueError(f"snapshot {name!r} must have shape {want}{got_n}, got {arr.shape}")
    return arr


def _replace_datasets(group: h5py.Group, series: dict[str, np.ndarray]) -> None:
    for key, values in series.items():
        if key in group:
            del group[key]
        group.create_dataset(key, data=np.asarray(values))


def _plain(value):
    # numpy scalars -> Python scalars, so attrs compare and JSON-encode naturally.
    return value.item() if isinstance(value, np.generic) else value
