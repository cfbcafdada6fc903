"""Cubic spline kernel, eq. (4) of the paper, normalised for 1, 2 and 3 D.

The terms of a reference bond are computed once, at setup
(`reference_bond_weights`). A term at the current bond length (the viscous one)
calls `norms` once per particle and `shape_and_slope` once per bond, which keeps
the normalisation's power of h and its division out of the bond loop.
"""

import math

import numpy as np

from .._jit import jit


@jit
def sigma(dim):
    if dim == 1:
        return 2.0 / 3.0
    if dim == 2:
        return 10.0 / (7.0 * math.pi)
    return 1.0 / math.pi


@jit(inline=True)
def norms(h, dim):
    """(sigma_d / h^d, sigma_d / h^(d+1)): W = first * shape, dW/dr = second * slope."""
    hd = h if dim == 1 else (h * h if dim == 2 else h * h * h)
    c = sigma(dim) / hd
    return c, c / h


@jit(inline=True)
def shape_and_slope(q):
    """The spline's shape f(q) and its slope f'(q) at q = r / h."""
    if q >= 2.0:
        return 0.0, 0.0
    if q < 1.0:
        return 1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q
    t = 2.0 - q
    return 0.25 * t * t * t, -0.75 * t * t


@jit
def dw_dr(r, h, dim):
    return norms(h, dim)[1] * shape_and_slope(r / h)[1]


@jit  # once, at setup: a parallel loop would cost more to compile than it saves
def reference_bond_weights(X, offsets, neighbours, h, dim, n, gradient, value):
    """The kernel terms of each bond that depend on its reference length alone, with
    row i's h: gradient[k] = -dW/dr / r0, so that grad_i W_ij = gradient[k] X_ij
    (X_ij = X_j - X_i), and, when `value` has room, value[k] = W / r0^2 (the
    hourglass spring's weight). Stored (float32) because every step's bond passes
    would otherwise spend a third of their time on a square root, a division and
    this spline; the correction matrix is built from the same rounded weights, so
    F stays exactly consistent."""
    with_value = len(value) > 0
    for i in range(n):
        w_norm, dw_norm = norms(h[i], dim)
        inv_h = 1.0 / h[i]
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
            r0sq = d0 * d0 + d1 * d1 + d2 * d2
            r0 = np.sqrt(r0sq)
            shape, slope = shape_and_slope(r0 * inv_h)
            gradient[k] = -dw_norm * slope / r0
            if with_value:
                value[k] = w_norm * shape / r0sq
