"""Surface points: where a contact between bodies presses, and how it loads the layers.

TLSPH's internal force of a uniform stress P is not zero near a free surface: it is
f_i = P s_i with s_i = sum_j V_i V_j (L_i^-1 + L_j^-1) grad W_ij, a vector field that
lives on the outermost three layers (at a flat face of h = 1.3 spacings, 1.368,
-0.245, -0.115 and -0.009 of the face area from the outside in). A body in contact
carries P across its face only if the contact pushes each of those particles with
-P s_i; a penalty that pushes the outermost particle alone leaves the others to find
another stress, which is how an interface read 6-25 % low on its first three
particles (docs/decisions.md, Shock physics).

So a contact of `surface: "layers"` presses a *surface point* of each outermost
particle p, x~_p = sum_j w_jp x_j - (X~_p - X_p), a fixed combination of the
positions of p and its bonded neighbours with sum_j w_jp = 1, and the penalty's force
on x~_p reaches each j as w_jp times it. That is the exact gradient of the contact
potential, so energy is conserved as before, and the weights are chosen so that a
uniform traction on a face loads every layer as the internal force of the matching
uniform stress does:

    w_jp = a_jp k_jp / (K_j D_p),

with a_jp = s_j . s_p / |s_p| (j's share along p's normal), k_jp the kernel W(|X_jp| / h)
(k_pp = W(0)), K_j = the sum of k_jp over the outermost particles p bonded to j (j
included when outermost) and D_p = sum_j a_jp k_jp / K_j, which makes each row sum
to 1. On a lattice face every outermost particle then carries the same traction t, and
particle j receives sum_p w_jp t A = a_j t, which is -P s_j. Outermost: a particle
whose |s| is not below any bonded neighbour's. Everything is taken on the reference
configuration, with every reference bond (a restart rebuilds the same operator), and
ghosts take part as their sources' mirror images, so a face beside a symmetry plane
is loaded as the full body's would be.

The shift X~_p - X_p is not rotated with the body: a surface point drifts from its
particle by that shift times the rotation angle (half a spacing times the angle),
which is why the option is meant for bodies that turn little, as plates and flyers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.kernel import shape_and_slope


@dataclass
class SurfaceOperator:
    """CSR rows over the contact candidates of layered bodies: row r belongs to
    particle `particle[r]` (real), its members `members` (real or ghost) with weights
    `weights`, and the row's shift X~_p - X_p. A particle that is not outermost has the
    one member itself with weight 1 and shift 0, so its surface point is the particle."""

    particle: np.ndarray  # (rows,) int64
    offsets: np.ndarray  # (rows + 1,) int64
    members: np.ndarray  # int64
    weights: np.ndarray  # float64
    shift: np.ndarray  # (rows, 3)
    ghosts: np.ndarray  # ghosts (indices from n) whose source is outermost: their surface point is its mirror
    gain: float  # the largest sum_j w_jp^2: how much stiffer a penalty on x~ is than on x

    @classmethod
    def empty(cls) -> "SurfaceOperator":
        return cls(np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)),
                   np.zeros(0, np.int64), 1.0)

    @property
    def active(self) -> bool:
        return len(self.particle) > 0


def reference_inverse_corrections(X, volume, offsets, neighbours, gradient_weight, dim, n, ghost_source, ghost_R):
    """L^-1 of every particle on its full reference bond set (ghosts: their sources'
    mirrored), as core.kinematics.correction builds it."""
    rows = np.repeat(np.arange(n), np.diff(offsets))
    nb = neighbours.astype(np.int64)
    d = X[nb] - X[rows]
    g = (volume[nb] * gradient_weight)[:, None] * d
    L = np.zeros((n, 3, 3))
    np.add.at(L, rows, g[:, :, None] * d[:, None, :])
    for a in range(dim, 3):
        L[:, a, a] = 1.0
    Linv = np.linalg.inv(L)
    if len(ghost_source):
        Linv = np.concatenate([Linv, np.einsum("gab,gbc,gdc->gad", ghost_R, Linv[ghost_source], ghost_R)])
    return Linv


def surface_operator(X, volume, h, offsets, neighbours, gradient_weight, dim, n, ghost_source, ghost_R,
                     layered: np.ndarray) -> SurfaceOperator:
    """The operator for the real particles flagged in `layered` (the candidates of
    bodies in a `surface: "layers"` contact)."""
    if not layered.any():
        return SurfaceOperator.empty()
    source = np.concatenate([np.arange(n), ghost_source]).astype(np.int64)
    R = np.concatenate([np.broadcast_to(np.eye(3), (n, 3, 3)), ghost_R]) if len(ghost_source) else np.broadcast_to(
        np.eye(3), (n, 3, 3))
    Linv = reference_inverse_corrections(X, volume, offsets, neighbours, gradient_weight, dim, n, ghost_source, ghost_R)
    rows = np.repeat(np.arange(n), np.diff(offsets))
    nb = neighbours.astype(np.int64)
    d = X[nb] - X[rows]
    g = (volume[rows] * volume[nb] * gradient_weight)[:, None] * d
    s_real = np.zeros((n, 3))
    np.add.at(s_real, rows, np.einsum("kab,kb->ka", Linv[rows] + Linv[nb], g))
    s = np.einsum("gab,gb->ga", R, s_real[source])  # ghosts: the mirror of their source's
    size = np.linalg.norm(s, axis=1)
    # relative to the face a particle fills: what counts as zero (a body's interior)
    tiny = 1e-9 * volume ** ((dim - 1) / dim)
    largest_bonded = np.zeros(n)
    np.maximum.at(largest_bonded, rows, size[nb])
    outer_real = layered & (size[:n] > tiny[:n]) & (size[:n] >= largest_bonded * (1.0 - 1e-9))
    outer = outer_real[source]
    kernel = np.array([shape_and_slope(q)[0] for q in np.linalg.norm(d, axis=1) / h[rows]])
    at_zero = shape_and_slope(0.0)[0]
    K_real = np.where(outer_real, at_zero, 0.0)
    np.add.at(K_real, rows, np.where(outer[nb], kernel, 0.0))
    K = K_real[source]
    normal = s / np.where(size > tiny, size, 1.0)[:, None]
    # row p (real, outermost): members p and its bonded j; a_jp = s_j . n_p
    share = np.einsum("ka,ka->k", s[nb], normal[rows])
    counted = outer_real[rows] & (K[nb] > 0)
    D = np.where(outer_real, size[:n] * at_zero / np.where(K_real > 0, K_real, 1.0), 0.0)
    np.add.at(D, rows, np.where(counted, share * kernel / np.where(K[nb] > 0, K[nb], 1.0), 0.0))

    particles = np.flatnonzero(layered)
    offsets_out = [0]
    members, weights, shift = [], [], []
    gain = 1.0
    for p in particles:
        if not outer_real[p]:
            members.append(np.array([p]))
            weights.append(np.array([1.0]))
            shift.append(np.zeros(3))
        else:
            ks = np.arange(offsets[p], offsets[p + 1])
            keep = counted[ks]
            js = np.concatenate([[p], nb[ks][keep]])
            w = np.concatenate([[size[p] * at_zero / K_real[p]], share[ks][keep] * kernel[ks][keep] / K[nb[ks][keep]]])
            w /= D[p]
            members.append(js)
            weights.append(w)
            shift.append(w @ X[js] - X[p])
            gain = max(gain, float(w @ w))
        offsets_out.append(offsets_out[-1] + len(members[-1]))
    return SurfaceOperator(particle=particles.astype(np.int64), offsets=np.array(offsets_out, np.int64),
                           members=np.concatenate(members).astype(np.int64), weights=np.concatenate(weights),
                           shift=np.array(shift), ghosts=np.flatnonzero(outer[n:]).astype(np.int64), gain=gain)
