"""Cubic spline kernel, eq. (4) of the paper, normalised for 1, 2 and 3 D.

Bond loops call `norms` once per particle and `shape_and_slope` once per bond:
the normalisation's power of h and the division by it then stay out of the
loop, which is where `w` and `dw_dr` spent most of their time.
"""

import math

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
def w(r, h, dim):
    return norms(h, dim)[0] * shape_and_slope(r / h)[0]


@jit
def dw_dr(r, h, dim):
    return norms(h, dim)[1] * shape_and_slope(r / h)[1]
