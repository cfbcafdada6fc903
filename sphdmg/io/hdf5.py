"""HDF5 result file: snapshots, gauges, energy history, checkpoint, summary.

The layout is an external contract (post-processing tools read it), so names
and shapes here must not drift:

    /                      attrs: deck (JSON str), body_names (JSON list str), dimension
    /snapshots/<000000>    attrs: time, step; datasets position (N,3), velocity (N,3),
                           stress (N,6) Voigt xx,yy,zz,yz,xz,xy, damage (N,), body (N,) int32,
                           plus caller-supplied extras (the recorder's: displacement (N,3),
                           broken_bonds (N,) int32, and in scenes with a laminate ply (N,)
                           int32, the ply of each particle, 0 the lowest, -1 outside laminates)
    /gauges/<name>/<q>     1D series, "time" among them; a load cell's force_<a> and
                           displacement_<a> are signed positive away from the body
    /energy/<key>          1D series
    /broken_bonds          (m, 2) particle pairs of the bonds broken at the last snapshot
    /fragments/<000000>    per fragment of that snapshot (its extra `fragment` numbers them): mass,
                           centre_of_mass, velocity, particles; scenes with damage laws
    /summary               attrs only (written when the run ends, however it ends)

What a restart needs is not here but in the checkpoint file beside it (io.checkpoint),
which is replaced whole and so survives a kill that this file, written in place,
may not.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from .xdmf import XdmfSeries


class OutputWriter:
    """Writes one run's result file; every write is flushed so a crash keeps it."""

    def __init__(self, path, deck_json: str, body_names: list[str], dimension: int, keep_snapshots: int | None = None,
                 warn=print):
        """A new file; or, with `keep_snapshots`, the file of a run restarted from the
        checkpoint of its snapshot number keep_snapshots - 1, rebuilt with its snapshots
        up to that one (`warn` says what could not be kept), and numbering goes on."""
        self.path = Path(path)
        if keep_snapshots is not None:
            self._rebuild(keep_snapshots, warn)
        self._file = h5py.File(self.path, "w" if keep_snapshots is None else "a")
        self._file.attrs["deck"] = deck_json
        self._file.attrs["body_names"] = json.dumps(list(body_names))
        self._file.attrs["dimension"] = int(dimension)
        self._snapshots = self._file.require_group("snapshots")
        self.count = keep_snapshots or 0
        self._xdmf = XdmfSeries(self._file)

    def _rebuild(self, keep: int, warn) -> None:
        """The result file anew, with the first `keep` snapshots of the old one. Not
        appended to in place: a run killed while HDF5 wrote can leave a file that reads
        but cannot be written (its free-space records torn), and the checkpoint holds
        the histories, so only the snapshots need to come across."""
        fresh = self.path.with_name(self.path.name + ".rebuilding")
        kept, trouble = 0, None
        with h5py.File(fresh, "w") as new:
            snapshots = new.create_group("snapshots")
            try:
                with h5py.File(self.path, "r") as old:
                    for name in sorted(old.get("snapshots", {})):
                        if int(name) < keep:
                            old.copy(old["snapshots"][name], snapshots, name=name)
                            kept += 1
                    # each snapshot's fragment table goes with it
                    for name in sorted(old.get("fragments", {})):
                        if int(name) < keep:
                            old.copy(old["fragments"][name], new.require_group("fragments"), name=name)
                    if "broken_bonds" in old:
                        old.copy(old["broken_bonds"], new, name="broken_bonds")
            except (OSError, KeyError, ValueError, RuntimeError) as exc:
                trouble = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        if trouble is not None or kept < keep:
            if self.path.exists():
                self.path.replace(self.path.with_name(self.path.name + ".damaged"))
            warn(f"warning: {self.path.name} could not give back all of its {keep} snapshots up to the checkpoint "
                 f"({trouble or f'{kept} found'}); {kept} kept, the old file moved to {self.path.name}.damaged")
        os.replace(fresh, self.path)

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

        name = f"{self.count:06d}"
        group = self._snapshots.create_group(name)
        group.attrs["time"] = float(time)
        group.attrs["step"] = int(step)
        for key, arr in data.items():
            group.create_dataset(key, data=arr)
        self.count += 1

        self._file.flush()
        # in step with the snapshots, so a run can be opened in ParaView while it goes
        # and an interrupted one has its picture
        self._xdmf.add(name, group)
        self._xdmf.write()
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

    # -- cracks and summary ------------------------------------------------

    def write_broken_bonds(self, pairs: np.ndarray, time: float) -> None:
        """(Re)write /broken_bonds: the particle pairs (i, j) of the bonds broken at `time`
        (the last snapshot), so a crack can be drawn."""
        if "broken_bonds" in self._file:
            del self._file["broken_bonds"]
        dset = self._file.create_dataset("broken_bonds", data=np.asarray(pairs, np.int64).reshape(-1, 2))
        dset.attrs["time"] = float(time)
        self._file.flush()

    def write_fragments(self, snapshot: str, table: dict[str, np.ndarray], time: float) -> None:
        """(Re)write /fragments/<snapshot>: one row per fragment of that snapshot
        (analysis.fragments.fragments), in the order of its per-particle `fragment`."""
        root = self._file.require_group("fragments")
        if snapshot in root:  # a restart that writes the snapshot again
            del root[snapshot]
        group = root.create_group(snapshot)
        group.attrs["time"] = float(time)
        for key, arr in table.items():
            group.create_dataset(key, data=arr)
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
        self._file.close()

    def __enter__(self) -> OutputWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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

