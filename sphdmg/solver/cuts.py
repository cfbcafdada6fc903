"""Where and when each damaged body is first cut through.

A cut is a plane between two particle layers, normal to the scene's last axis (x in
1D, z in 3D), that no intact bond of the body crosses: a new free surface, the spall
plane of a flyer plate. The first bond to fail says little in 3D, where the first
bonds to fail are long ones whose neighbours may never follow (docs/decisions.md), so
`sphdmg sweep` and the spall tests compare cuts.

The count of intact bonds across each plane is kept as bonds fail, so a step pays only
for its failed bonds, and only until the body is cut; nothing is stored per bond.
"""

from __future__ import annotations

import numpy as np


class Cuts:
    """The intact bonds across each plane of every body in `bodies`, (index, first
    particle, last + 1) of each (a body's particles, and so its bonds, are contiguous),
    and the first cut of each: `first[name] = (time, plane positions)`."""

    def __init__(self, scene, bodies):
        self.scene = scene
        self.axis = scene.dim - 1
        self.first: dict[str, tuple[float, list[float]]] = {}
        self._bonds, self._layers, self._planes, self._intact, self._crossed = {}, {}, {}, {}, {}
        for b, first, last in bodies:
            layers = np.unique(scene.X[first:last, self.axis])
            if len(layers) < 2:
                continue
            start, stop = int(scene.offsets[first]), int(scene.offsets[last])
            self._bonds[b] = (start, stop)
            self._layers[b] = layers
            self._planes[b] = 0.5 * (layers[1:] + layers[:-1])
            self._crossed[b] = self._count(b, np.arange(start, stop)) > 0  # a plane no bond crosses is no cut
        if self._bonds:
            self.rebuild(np.zeros(scene.n_bonds))

    def _crossings(self, b: int, bonds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The planes bond k of body b crosses, first[k] <= plane < stop[k], each pair once
        (the copy whose row lies lower; ghost neighbours count, as mirrored bonds)."""
        s = self.scene
        rows = np.searchsorted(s.offsets, bonds, side="right") - 1
        lo, hi = s.X[rows, self.axis], s.X[s.neighbours[bonds], self.axis]
        once = lo < hi
        layers = self._layers[b]
        return np.searchsorted(layers, lo[once]), np.searchsorted(layers, hi[once])

    def _count(self, b: int, bonds: np.ndarray) -> np.ndarray:
        first, stop = self._crossings(b, bonds)
        steps = np.bincount(first, minlength=len(self._layers[b]) + 1)
        steps -= np.bincount(stop, minlength=len(self._layers[b]) + 1)
        return np.cumsum(steps)[: len(self._planes[b])]

    def rebuild(self, damage: np.ndarray, time: float = 0.0):
        """The counts from the bonds' damage (at the start, and after a restore). A body
        found cut without a first cut on record (a checkpoint from before cuts were
        kept) is taken as cut at `time`, the latest it can have been."""
        for b, (start, stop) in self._bonds.items():
            self._intact[b] = self._count(b, start + np.flatnonzero(damage[start:stop] < 1.0))
            if self.scene.body_names[b] not in self.first:
                self._note_cut(b, time)

    def _note_cut(self, b: int, time: float):
        cut = np.flatnonzero((self._intact[b] == 0) & self._crossed[b])
        if len(cut):
            self.first[self.scene.body_names[b]] = (time, self._planes[b][cut].tolist())

    def record(self, failed: np.ndarray, time: float):
        """Take the bonds `failed` (indices, ascending, failed in this step, once each) off
        the counts of the bodies not cut yet; a plane whose count reaches 0 is a cut."""
        names = self.scene.body_names
        waiting = [b for b in self._planes if names[b] not in self.first]
        if not waiting:
            return
        for b in waiting:
            start, stop = self._bonds[b]
            mine = failed[np.searchsorted(failed, start):np.searchsorted(failed, stop)]
            if len(mine) == 0:
                continue
            self._intact[b] -= self._count(b, mine)
            self._note_cut(b, time)
