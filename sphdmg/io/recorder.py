"""What a run records: gauge histories every step, the energy history, and snapshots
with the checkpoint that goes with them. The run loop hands the recorder its state;
the recorder reads declared fields of it (sphdmg.state) and of the scene, and knows
nothing of the stages.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.fragments import fragments
from ..setup.scene import BODY_GAUGE, LOAD_CELL
from ..voigt import STRESS_INDEX, VOIGT

_AXIS = {"x": 0, "y": 1, "z": 2}


def gauge_value(state, scene, particle: int, quantity: str) -> float:
    """A gauge's quantity at its particle: stress_<ab>, velocity_<a> or displacement_<a>."""
    if quantity in STRESS_INDEX:
        a, b = STRESS_INDEX[quantity]
        return float(state.sigma[particle, a, b])
    kind, axis = quantity.split("_")
    a = _AXIS[axis]
    if kind == "velocity":
        return float(state.v[particle, a])
    return float(state.x[particle, a] - scene.X[particle, a])


def load_cell_value(state, gauge, k: int) -> float:
    """Quantity k of a load cell (setup.scene.Gauge): force_<a>, the force its grip
    applies to the body, m a - f summed over the grip's particles with a = 0 for a
    velocity held constant; displacement_<a>, their mean displacement; both signed
    positive away from the body. `state.force` is the step's last force pass, internal
    and contact forces together."""
    particles, a = gauge.grip[k], gauge.axis[k]
    if gauge.record[k].startswith("force"):
        return -gauge.outward[k] * float(state.force[particles, a].sum())
    return gauge.outward[k] * float((state.x[particles, a] - gauge.reference[k]).mean())


def body_gauge_value(state, scene, gauge, k: int) -> float:
    """Quantity k of a body gauge (setup.scene.Gauge): force_<a>, the force on the
    body summed over its particles (internal forces cancel, so contact and boundaries);
    velocity_<a> and position_<a>, the mass-weighted mean over them."""
    particles, a = gauge.grip[k], gauge.axis[k]
    if gauge.record[k].startswith("force"):
        return float(state.force[particles, a].sum())
    values = state.v if gauge.record[k].startswith("velocity") else state.x
    mass = scene.mass[particles]
    return float(mass @ values[particles, a] / mass.sum())


def failure_modes(state, scene) -> np.ndarray:
    """Each particle's failure mode as an HDF5 enumeration (int8), so that the file
    names the numbers itself: 0 "none", k the run's mode k (Scene.failure_modes)."""
    import h5py

    names = {"none": 0, **{name: k + 1 for k, name in enumerate(scene.failure_modes)}}
    return state.failure_mode[: scene.n].astype(h5py.enum_dtype(names, basetype="i1"))


def stress_voigt(state, n: int) -> np.ndarray:
    return np.stack([state.sigma[:n, a, b] for a, b in VOIGT], axis=1)


def broken_bonds(state, scene) -> np.ndarray:
    """Broken bonds per particle."""
    if not scene.n_bonds:
        return np.zeros(scene.n, np.int32)
    offsets = scene.offsets
    return np.add.reduceat((state.damage >= 1.0).astype(np.int32), offsets[:-1]) * (np.diff(offsets) > 0)


def broken_pairs(state, scene) -> np.ndarray:
    """(m, 2) particle pairs i < j of the broken bonds between real particles."""
    rows = np.repeat(np.arange(scene.n), np.diff(scene.offsets))
    pick = (state.damage >= 1.0) & (scene.neighbours > rows) & (scene.neighbours < scene.n)
    return np.stack([rows[pick], scene.neighbours[pick]], axis=1)


def mean_damage(state, scene) -> np.ndarray:
    counts = np.diff(scene.offsets)
    sums = np.add.reduceat(state.damage, scene.offsets[:-1]) if scene.n_bonds else np.zeros(scene.n)
    return np.where(counts > 0, sums / np.maximum(counts, 1), 0.0)


class Recorder:
    """Histories in memory; snapshots to the result file and, with each, the checkpoint
    file beside it (none of either when `path` is None). With `resume`, the checkpoint
    of the run that is being continued: its histories, and the snapshots of the result
    file that it belongs to."""

    def __init__(self, scene, energy_keys, path: Path | None, deck_json: str, dimension: int,
                 damage: bool, resume=None, warn=None):
        from .checkpoint import checkpoint_path
        from .hdf5 import OutputWriter

        self.scene, self.energy_keys, self.damage = scene, tuple(energy_keys), damage
        self.deck_json = deck_json
        self.gauges = {g.name: {q: [] for q in ["time"] + g.record} for g in scene.gauges}
        self.energy = {k: [] for k in self.energy_keys}
        if resume is not None:
            for name, series in self.gauges.items():
                for q, values in series.items():
                    values.extend(resume.gauges.get(name, {}).get(q, np.zeros(0)).tolist())
            for k, values in self.energy.items():
                values.extend(resume.energy[k].tolist())
        self.writer = self.checkpoint_file = None
        if path is not None:
            self.checkpoint_file = checkpoint_path(path)
            self.writer = OutputWriter(path, deck_json, scene.body_names, dimension,
                                       keep_snapshots=resume.snapshots if resume is not None else None,
                                       warn=warn or (lambda text: None))
            if resume is not None:  # the rebuilt file has its histories even if no snapshot follows
                self.writer.write_gauges(self.gauge_arrays())
                self.writer.write_energy(self.energy_arrays())

    def sample_gauges(self, state):
        for g in self.scene.gauges:
            h = self.gauges[g.name]
            h["time"].append(state.time)
            if g.particle == LOAD_CELL:
                for k, q in enumerate(g.record):
                    h[q].append(load_cell_value(state, g, k))
                continue
            if g.particle == BODY_GAUGE:
                for k, q in enumerate(g.record):
                    h[q].append(body_gauge_value(state, self.scene, g, k))
                continue
            for q in g.record:
                h[q].append(gauge_value(state, self.scene, g.particle, q))

    def sample_energy(self, time: float, ledger):
        for k in self.energy_keys:
            self.energy[k].append(time if k == "time" else getattr(ledger, k))

    def snapshot(self, state, checkpoint=None):
        """A snapshot of the state with the histories up to it; then, with `checkpoint`,
        the checkpoint that belongs to it (see `checkpoint`). Without it, a snapshot
        to look at that a restart does not go on from (the state a run stopped in)."""
        if self.writer is None:
            return
        s, w = self.scene, self.writer
        x = state.x[: s.n]
        extra = {"displacement": x - s.X[: s.n], "broken_bonds": broken_bonds(state, s)}
        if len(s.ply):  # scenes with a laminate
            extra["ply"] = s.ply[: s.n]
        if len(s.strength):  # scenes with weak spots or strength scatter
            extra["strength"] = s.strength[: s.n]
        if state.has("failure_mode"):  # scenes with damage laws
            extra["failure_mode"] = failure_modes(state, s)
        table = None
        if self.damage:
            extra["fragment"], table = fragments(s, state.damage, x, state.v)
        name = w.write_snapshot(state.step, state.time, x, state.v[: s.n], stress_voigt(state, s.n),
                                mean_damage(state, s), s.body[: s.n], extra=extra)
        if self.damage:
            w.write_fragments(name, table, state.time)
            w.write_broken_bonds(broken_pairs(state, s), state.time)
        w.write_gauges(self.gauge_arrays())
        w.write_energy(self.energy_arrays())
        if checkpoint is not None:
            self.checkpoint(state, checkpoint)

    def checkpoint(self, state, checkpoint):
        """The checkpoint file of the state and the histories as they are, for the result
        file's snapshots so far. `checkpoint()` makes the state's persistent fields what
        a restart needs and returns the checkpoint's attributes; without a file it is
        not called."""
        if self.writer is None:
            return
        from .checkpoint import write_checkpoint

        write_checkpoint(self.checkpoint_file, state, checkpoint(), snapshots=self.writer.count,
                         result_file=self.writer.path.name, deck_json=self.deck_json, gauges=self.gauge_arrays(),
                         energy=self.energy_arrays())

    def gauge_arrays(self) -> dict[str, dict[str, np.ndarray]]:
        return {k: {q: np.asarray(v) for q, v in h.items()} for k, h in self.gauges.items()}

    def energy_arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.energy.items()}

    def close(self, summary: dict):
        if self.writer is not None:
            self.writer.write_summary(summary)
            self.writer.close()
