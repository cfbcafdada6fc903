"""The state of a run: every array the step reads or writes, declared once.

A `Field` says how many rows an array has (real particles, particles with their
symmetry ghosts, or bonds), its trailing shape and dtype, its initial value, the
feature of a scene it serves (an array a scene does not need has no rows: the
kernels read a zero-length array as "off"), and whether it is *persistent* or
*derived*:

- persistent: what a checkpoint holds; a restart reads it back;
- derived: rebuilt from the persistent fields after a restore, by the run
  (solver.simulation.Simulation.restore), not by whoever reads the file.

A checkpoint is the persistent fields of the features a scene has, the clock
(time, step) and FORMAT_VERSION; `io.hdf5` writes it and reads it back through
this same declaration. This module imports nothing of sphdmg: it sits below both
the stages that fill the state and the output that records it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

# The layout of a checkpoint (io.checkpoint): the persistent fields under their
# checkpoint names, the clock and the run's attributes. Raise it when a persistent
# field is added, renamed or changes meaning; a reader refuses a checkpoint of a
# later version (docs/architecture.md §6.5).
FORMAT_VERSION = 4  # 3: the failure modes of bonds and particles; 4: failed bonds' contact rest lengths

PARTICLES, WITH_GHOSTS, BONDS = "particles", "particles and ghosts", "bonds"


@dataclass(frozen=True)
class Field:
    name: str
    rows: str  # PARTICLES, WITH_GHOSTS or BONDS; a checkpoint holds the real particles' rows only
    shape: tuple = ()  # trailing dimensions: ints, or names of Sizes attributes
    dtype: Any = np.float64
    persistent: bool = False
    feature: str | None = None  # no rows unless the scene has this feature (Sizes.features)
    # a number fills the array; a callable (state, scene) -> array-like fills it from the scene
    initial: float | Callable | None = 0.0
    checkpoint_name: str | None = None  # the dataset's name in /checkpoint (default: `name`)
    since_version: int = 0  # checkpoints of older versions may lack it; restore then leaves it as built
    doc: str = ""

    @property
    def key(self) -> str:
        return self.checkpoint_name or self.name


@dataclass(frozen=True)
class Sizes:
    """What the declarations are sized from: the scene's counts and the features it uses."""

    n: int  # real particles
    n_total: int  # with symmetry ghosts
    n_bonds: int
    features: frozenset
    widths: dict  # named trailing dimensions, e.g. {"bond_state": 3}

    def rows(self, field: Field) -> int:
        if field.feature is not None and field.feature not in self.features:
            return 0
        return {PARTICLES: self.n, WITH_GHOSTS: self.n_total, BONDS: self.n_bonds}[field.rows]

    def shape(self, field: Field) -> tuple:
        return (self.rows(field),) + tuple(self.widths[d] if isinstance(d, str) else d for d in field.shape)


class CheckpointError(ValueError):
    """A checkpoint that does not fit the state this run builds."""


class State:
    """The run's arrays as attributes, one per declared field (state.x, state.damage, ...),
    plus the clock: `time` and `step`."""

    def __init__(self, fields: tuple[Field, ...], sizes: Sizes, scene=None):
        names = [f.name for f in fields]
        if len(set(names)) != len(names):
            raise ValueError(f"fields declared twice: {sorted({x for x in names if names.count(x) > 1})}")
        self.fields = tuple(fields)
        self.sizes = sizes
        self.time = 0.0
        self.step = 0
        for f in fields:
            array = np.zeros(sizes.shape(f), f.dtype)
            setattr(self, f.name, array)
        for f in fields:  # after all are allocated: an initial value may read another field
            array = getattr(self, f.name)
            if callable(f.initial):
                if len(array):
                    array[...] = f.initial(self, scene)
            elif f.initial:
                array[...] = f.initial

    def has(self, name: str) -> bool:
        """Whether the scene uses this field (it has rows)."""
        return len(getattr(self, name)) > 0

    def _in_checkpoint(self, f: Field) -> bool:
        return f.persistent and (f.feature is None or f.feature in self.sizes.features)

    def persistent(self) -> dict[str, np.ndarray]:
        """The persistent fields under their checkpoint names: the real particles' rows."""
        return {f.key: getattr(self, f.name)[: self.sizes.n if f.rows != BONDS else None]
                for f in self.fields if self._in_checkpoint(f)}

    def load_persistent(self, arrays: dict[str, np.ndarray], version: int) -> set[str]:
        """Copy a checkpoint's arrays into the persistent fields (the derived ones are the
        run's to rebuild); returns the names of the fields loaded. Raises CheckpointError
        on a missing or misshapen array."""
        loaded = set()
        for f in self.fields:
            if not self._in_checkpoint(f):
                continue
            target = getattr(self, f.name)[: self.sizes.n if f.rows != BONDS else None]
            if f.key not in arrays:
                if version < f.since_version:
                    continue
                raise CheckpointError(f"the checkpoint holds no '{f.key}'")
            source = np.asarray(arrays[f.key])
            if source.shape != target.shape:
                raise CheckpointError(f"the checkpoint's '{f.key}' has shape {source.shape}, this deck builds "
                                      f"{target.shape} ({self.sizes.n} particles, {self.sizes.n_bonds} bonds)")
            target[...] = source
            loaded.add(f.name)
        return loaded
