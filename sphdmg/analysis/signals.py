"""Periods and frequencies from sampled histories (gauges).

Used by the verification tests (the oscillating plate) to measure the period of
a tip velocity or displacement history. Pure numpy, no solver imports.
"""

from __future__ import annotations

import numpy as np


def zero_crossings(t, y, direction: int = 0, band: float = 0.0) -> np.ndarray:
    """Times at which the sampled signal y(t) crosses zero.

    `direction` > 0 keeps upward crossings only, < 0 downward only, 0 both.

    With `band` = 0 every sign change is a crossing, its time linearly
    interpolated between the two samples around it (samples exactly at zero are
    skipped, so a signal that touches zero without changing sign does not cross).

    With `band` > 0 the signal is read with hysteresis, for histories carrying
    small high-frequency noise (an SPH gauge does: higher modes and the lattice's
    own ringing) that would otherwise cross zero several times at each crossing:
    a crossing is counted only when the signal travels from below
    ``-band * max|y|`` to above ``+band * max|y|`` (or back), and its time is
    the zero of a least-squares straight line through the samples of that
    passage that lie inside the band. Start and end of the history inside the
    band (no complete passage) give no crossing.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError("t and y must be 1-D arrays of the same length")
    if band < 0 or band >= 1:
        raise ValueError(f"band is a fraction of max|y| in [0, 1), got {band}")
    if band == 0.0:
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

    thr = band * float(np.max(np.abs(y))) if len(y) else 0.0
    if thr == 0.0:
        return np.zeros(0)
    # state of each sample: +1 above the band, -1 below, 0 inside
    state = np.where(y >= thr, 1, np.where(y <= -thr, -1, 0))
    outside = np.nonzero(state)[0]
    out = []
    for a, b in zip(outside[:-1], outside[1:]):
        if state[a] == state[b]:
            continue  # left the band on the side it entered (or never entered it)
        up = state[b] > 0
        if (direction > 0 and not up) or (direction < 0 and up):
            continue
        inside = np.arange(a + 1, b)
        if len(inside) >= 2:
            slope, icept = np.polyfit(t[inside], y[inside], 1)
            tc = -icept / slope if slope != 0.0 else 0.5 * (t[a] + t[b])
            tc = min(max(tc, t[a]), t[b])
        else:  # jumped across the band in one or two samples
            tc = t[a] - y[a] * (t[b] - t[a]) / (y[b] - y[a])
        out.append(tc)
    return np.array(out)


def period_from_crossings(t, y, direction: int = 0, band: float = 0.0) -> float:
    """Mean period of an oscillating signal from its zero crossings.

    With both directions (the default) the period is measured between every
    crossing and the next-but-one of the same direction, t[k+2] - t[k], so a
    constant offset of the signal (which shifts up and down crossings in
    opposite senses) cancels; at least three crossings, i.e. one full period,
    are needed. With one direction, consecutive crossings are a period apart
    and at least two are needed. `band`: see `zero_crossings`. Raises
    ValueError when there are too few crossings.
    """
    tc = zero_crossings(t, y, direction, band)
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
