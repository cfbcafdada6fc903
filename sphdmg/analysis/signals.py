"""Periods and frequencies from sampled histories (gauges).

Used by the verification tests (the oscillating plate) to measure the period of
a tip velocity or displacement history. Pure numpy, no solver imports.
"""

from __future__ import annotations

import numpy as np


def zero_crossings(t, y, direction: int = 0) -> np.ndarray:
    """Times at which the sampled signal y(t) crosses zero, linearly interpolated.

    `direction` > 0 keeps upward crossings only, < 0 downward only, 0 both. A
    sample that is exactly zero counts once (as the crossing of the sign change
    around it); a signal that touches zero without changing sign does not cross.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError("t and y must be 1-D arrays of the same length")
    keep = y != 0.0
    tt, yy = t[keep], y[keep]
    if len(yy) < 2:
        return np.zeros(0)
    s = np.sign(yy)
    k = np.nonzero(s[:-1] != s[1:])[0]
    if direction > 0:
        k = k[s[k] < 0]
    elif direction < 0:
        k = k[s[k] > 0]
    t0, t1, y0, y1 = tt[k], tt[k + 1], yy[k], yy[k + 1]
    return t0 - y0 * (t1 - t0) / (y1 - y0)


def period_from_crossings(t, y, direction: int = 0) -> float:
    """Mean period of an oscillating signal from its zero crossings.

    With both directions (the default) the period is measured between every
    crossing and the next-but-one of the same direction, t[k+2] - t[k], so a
    constant offset of the signal (which shifts up and down crossings in
    opposite senses) cancels; at least three crossings, i.e. one full period,
    are needed. With one direction, consecutive crossings are a period apart
    and at least two are needed. Raises ValueError when there are too few.
    """
    tc = zero_crossings(t, y, direction)
    step = 2 if direction == 0 else 1
    if len(tc) < step + 1:
        raise ValueError(f"{len(tc)} zero crossing(s): need {step + 1} to measure a full period")
    return float(np.mean(tc[step:] - tc[:-step]))


def fit_sine(t, y, omega0: float) -> tuple[float, float, float, float]:
    """Least-squares fit y = a cos(w t) + b sin(w t) + c, starting from `omega0`.

    Returns (omega, amplitude, phase, offset) with y = A cos(w t - phase) + c.
    The frequency is refined by Gauss-Newton iterations on the linear
    least-squares residual (variable projection); a window of at least about
    one period is needed for a meaningful frequency.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    w = float(omega0)
    coef = np.zeros(3)

    def solve(w):
        A = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
        c, *_ = np.linalg.lstsq(A, y, rcond=None)
        return c, y - A @ c

    for _ in range(50):
        coef, r = solve(w)
        a, b, _c = coef
        # d(model)/dw at fixed linear coefficients
        J = t * (-a * np.sin(w * t) + b * np.cos(w * t))
        jj = float(J @ J)
        if jj == 0.0:
            break
        dw = float(J @ r) / jj
        w += dw
        if abs(dw) <= 1e-12 * abs(w):
            break
    coef, _ = solve(w)
    a, b, c = coef
    return float(w), float(np.hypot(a, b)), float(np.arctan2(b, a)), float(c)
