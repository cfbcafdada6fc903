"""Exact answer of a symmetric elastic impact in uniaxial strain (linear elasticity).

A flyer of length L_f at speed v hits a target of the same material: a
compressive pulse of stress -rho c v / 2 and duration 2 L_f / c travels into
the target, with c^2 = (lambda + 2 mu) / rho.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def longitudinal_speed(youngs_modulus: float, poisson_ratio: float, density: float) -> float:
    E, nu = youngs_modulus, poisson_ratio
    return float(np.sqrt(E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)) / density))


@dataclass
class ElasticImpact:
    density: float
    wave_speed: float
    velocity: float
    flyer_length: float

    @property
    def stress(self) -> float:
        """Plateau stress, tension positive (so negative)."""
        return -0.5 * self.density * self.wave_speed * self.velocity

    def arrival(self, depth: float) -> float:
        return depth / self.wave_speed

    def end(self, depth: float) -> float:
        return (depth + 2.0 * self.flyer_length) / self.wave_speed

    def stress_history(self, t: np.ndarray, depth: float) -> np.ndarray:
        """Stress at `depth` into the target until the reflection from its far face arrives."""
        t = np.asarray(t, float)
        return np.where((t >= self.arrival(depth)) & (t < self.end(depth)), self.stress, 0.0)


def relative_l1(t: np.ndarray, value: np.ndarray, exact: np.ndarray, scale: float, window: tuple[float, float]) -> float:
    """∫|value - exact| dt over the window, divided by |scale| times the window length."""
    t, value, exact = (np.asarray(a, float) for a in (t, value, exact))
    inside = (t >= window[0]) & (t <= window[1])
    err = np.abs(value - exact)[inside]
    return float(np.trapezoid(err, t[inside]) / (abs(scale) * (window[1] - window[0])))


def plateau(t: np.ndarray, value: np.ndarray, start: float, stop: float) -> float:
    """Mean of a history over [start, stop] (the middle of a plateau)."""
    t = np.asarray(t)
    inside = (t >= start) & (t <= stop)
    return float(np.mean(np.asarray(value)[inside]))


def crossing_time(t: np.ndarray, value: np.ndarray, level: float, after: float = 0.0) -> float:
    """First time after `after` at which the history crosses `level` (linear interpolation)."""
    t, value = np.asarray(t, float), np.asarray(value, float)
    sign = np.sign(value - level)
    for k in range(1, len(t)):
        if t[k] <= after:
            continue
        if sign[k] != sign[k - 1] and sign[k - 1] != 0:
            f = (level - value[k - 1]) / (value[k] - value[k - 1])
            return float(t[k - 1] + f * (t[k] - t[k - 1]))
    return float("nan")
