"""3x3 helpers written out, so the hot loops allocate nothing. The products and the
determinant are inlined: called once per particle, their calls cost 13-17 % of the
deformation pass in a 1D bar (138 against 166 us a step, threaded build)."""

import numpy as np

from .._jit import jit


@jit(inline=True)
def det3(A):
    return (
        A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
        - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
        + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0])
    )


@jit
def inv3(A, out):
    """out = A^-1; returns det A (out untouched when det is 0)."""
    d = det3(A)
    if d == 0.0:
        return d
    s = 1.0 / d
    out[0, 0] = (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]) * s
    out[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * s
    out[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * s
    out[1, 0] = (A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]) * s
    out[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * s
    out[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * s
    out[2, 0] = (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]) * s
    out[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * s
    out[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * s
    return d


@jit(inline=True)
def matmul3(A, B, out):
    for a in range(3):
        for b in range(3):
            out[a, b] = A[a, 0] * B[0, b] + A[a, 1] * B[1, b] + A[a, 2] * B[2, b]


@jit(inline=True)
def matmul3_bt(A, B, out):
    """out = A B^T"""
    for a in range(3):
        for b in range(3):
            out[a, b] = A[a, 0] * B[b, 0] + A[a, 1] * B[b, 1] + A[a, 2] * B[b, 2]


@jit(inline=True)
def matmul3_at(A, B, out):
    """out = A^T B"""
    for a in range(3):
        for b in range(3):
            out[a, b] = A[0, a] * B[0, b] + A[1, a] * B[1, b] + A[2, a] * B[2, b]


@jit
def symmetric_eigen_extremes(s):
    """(smallest, largest) eigenvalue of a symmetric 3x3, by the trigonometric form of
    Cardano's formula on its deviator."""
    p = (s[0, 0] + s[1, 1] + s[2, 2]) / 3.0
    d00, d11, d22 = s[0, 0] - p, s[1, 1] - p, s[2, 2] - p
    j2 = 0.5 * (d00 * d00 + d11 * d11 + d22 * d22) + s[0, 1] ** 2 + s[0, 2] ** 2 + s[1, 2] ** 2
    if j2 <= 1e-30 * (p * p + 1e-300):
        return p, p
    j3 = (d00 * (d11 * d22 - s[1, 2] ** 2) - s[0, 1] * (s[0, 1] * d22 - s[1, 2] * s[0, 2])
          + s[0, 2] * (s[0, 1] * s[1, 2] - d11 * s[0, 2]))
    arg = min(1.0, max(-1.0, 0.5 * j3 * (3.0 / j2) ** 1.5))
    theta = np.arccos(arg) / 3.0
    radius = 2.0 * np.sqrt(j2 / 3.0)
    return p + radius * np.cos(theta + 2.0 * np.pi / 3.0), p + radius * np.cos(theta)
