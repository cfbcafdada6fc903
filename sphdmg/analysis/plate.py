"""The oscillating plate (Gray, Monaghan & Swift 2001): a cantilever in its first mode."""

from __future__ import annotations

import numpy as np

KL = 1.875104068711961  # first root of cos(kL) cosh(kL) = -1


def _shape(s):
    kL = KL
    M = np.sin(kL) + np.sinh(kL)
    N = np.cos(kL) + np.cosh(kL)
    return M * (np.cos(kL * s) - np.cosh(kL * s)) - N * (np.sin(kL * s) - np.sinh(kL * s))


def cantilever_mode(s):
    """Mode shape along s = x / L, 0 at the clamp (and behind it), 1 at the tip."""
    s = np.asarray(s, float)
    return np.where(s > 0, _shape(np.clip(s, 0, None)) / _shape(1.0), 0.0)


def first_mode_frequency(length, thickness, youngs_modulus, poisson_ratio, density, plane_strain=True):
    """Angular frequency of the first bending mode of a thin plate, Euler-Bernoulli:
    omega^2 = E H^2 k^4 / (12 rho (1 - nu^2)) with k = 1.875 / L (plane strain)."""
    k = KL / length
    E = youngs_modulus / (1 - poisson_ratio**2) if plane_strain else youngs_modulus
    return float(np.sqrt(E * thickness**2 * k**4 / (12.0 * density)))
