"""Cubic spline kernel, eq. (4) of the paper, normalised for 1, 2 and 3 D."""

import math

from .._jit import jit



@jit
def sigma(dim):
    if dim == 1:
        return 2.0 / 3.0
    if dim == 2:
        return 10.0 / (7.0 * math.pi)
    return 1.0 / math.pi


@jit
def w(r, h, dim):
    q = r / h
    if q >= 2.0:
        return 0.0
    if q < 1.0:
        f = 1.0 - 1.5 * q * q + 0.75 * q * q * q
    else:
        f = 0.25 * (2.0 - q) ** 3
    return sigma(dim) / h**dim * f


@jit
def dw_dr(r, h, dim):
    q = r / h
    if q >= 2.0:
        return 0.0
    if q < 1.0:
        f = -3.0 * q + 2.25 * q * q
    else:
        f = -0.75 * (2.0 - q) ** 2
    return sigma(dim) / h ** (dim + 1) * f
