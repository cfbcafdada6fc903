"""What a projectile did to a laminate (the paper's §5.4): the contact pulse, the
damaged area of each face, the shape of the matrix damage in a ply, and the
delamination at each interface between plies.

Every function takes plain arrays (reference positions, ply numbers, the particles'
mean damage and failure modes, the broken pairs), so it reads a result file's
snapshot (`/snapshots/<k>/`, `/broken_bonds`) as well as a simulation in memory.
"""

from __future__ import annotations

import numpy as np


def contact_pulse(time: np.ndarray, force: np.ndarray, fraction: float = 0.02) -> dict[str, float]:
    """The pulse of a contact force history (a body gauge's force along the impact
    axis, positive pushing the projectile back): its peak, and the time from the first
    to the last sample above `fraction` of the peak, which ignores the rattle of single
    particles touching before and after the pulse. `ended` is False while the force
    is still above the fraction at the last sample: the duration is then a lower bound."""
    force = np.asarray(force, float)
    peak = float(force.max())
    above = np.flatnonzero(force > fraction * peak)
    if peak <= 0.0 or not len(above):
        return {"peak": peak, "duration": 0.0, "start": float("nan"), "end": float("nan"), "ended": True}
    start, end = float(time[above[0]]), float(time[above[-1]])
    return {"peak": peak, "duration": end - start, "start": start, "end": end,
            "ended": bool(above[-1] < len(force) - 1)}


def face_damage_area(X: np.ndarray, damaged: np.ndarray, spacing: float, face: float, axis: int = 2) -> float:
    """The area of a face that damage reached: the particles of the layer at `face`
    (reference coordinate along `axis`, within half a spacing) that are `damaged`,
    each standing for a spacing squared of the face."""
    layer = np.abs(X[:, axis] - face) < 0.5 * spacing
    return float(np.count_nonzero(layer & damaged)) * spacing**2


def principal_direction(points: np.ndarray) -> tuple[float, float]:
    """The in-plane direction (degrees in [-90, 90), from the first axis towards the
    second) of the largest second moment of a set of 2D points about their centroid,
    and how elongated the set is: the ratio of the larger to the smaller moment
    (1 for a disc; inf for points on a line)."""
    p = np.asarray(points, float)[:, :2]
    d = p - p.mean(axis=0)
    moment = d.T @ d / len(d)
    values, vectors = np.linalg.eigh(moment)
    major = vectors[:, 1]
    angle = float(np.degrees(np.arctan2(major[1], major[0])))
    angle = (angle + 90.0) % 180.0 - 90.0
    ratio = float(values[1] / values[0]) if values[0] > 0 else float("inf")
    return angle, ratio


def angle_between_directions(a: float, b: float) -> float:
    """The angle between two undirected in-plane directions (degrees), in [0, 90]."""
    d = abs((a - b + 90.0) % 180.0 - 90.0)
    return float(d)


def interface_delamination(ply: np.ndarray, broken_pairs: np.ndarray, spacing: float) -> np.ndarray:
    """The area delaminated at each interface, [m] between ply m and m + 1: the
    particles of ply m with a broken bond to a particle of ply m + 1, each a spacing
    squared of the interface. Ply numbers count from the lowest ply up
    (setup.geometry.ply_index); -1 is a particle of no laminate."""
    ply = np.asarray(ply)
    top = int(ply.max())
    if top < 1 or not len(broken_pairs):
        return np.zeros(max(top, 0))
    i, j = broken_pairs[:, 0], broken_pairs[:, 1]
    lower = np.where(ply[i] < ply[j], i, j)
    upper = np.where(ply[i] < ply[j], j, i)
    across = (ply[lower] >= 0) & (ply[upper] == ply[lower] + 1)
    area = np.zeros(top)
    for m in range(top):
        area[m] = len(np.unique(lower[across & (ply[lower] == m)])) * spacing**2
    return area


def passed_through(X: np.ndarray, x: np.ndarray, panel: np.ndarray, projectile: np.ndarray, fragment: np.ndarray,
                   spacing: float, radius: float) -> bool:
    """Whether the projectile has passed the panel's back face: no particle of the back
    layer within `radius` of the impact axis (z through the projectile's reference
    centre) is still in the panel's largest piece (fragment 0), or the projectile's
    lowest particle is below the lowest of those that are. `X`, `x`: reference and
    current positions; `panel`, `projectile`: masks of their particles."""
    axis = X[projectile, :2].mean(axis=0)
    bottom = X[panel, 2].min()
    back = panel & (np.abs(X[:, 2] - bottom) < 0.5 * spacing) & (np.hypot(*(X[:, :2] - axis).T) < radius)
    intact = back & (fragment == 0)
    if not intact.any():
        return True
    return bool(x[projectile, 2].min() < x[intact, 2].min())
