"""The damage stage (docs/architecture.md §4): bond quantities and the passes every set of laws
shares. The drivers that call a body's law kernels (initiation and growth,
visibility) are in `damage_template.py`, compiled per set of laws by `drivers`.

Each particle loop writes only the bonds of its own row (the damage driver also
the reverse copies of its pairs, for laws that grow both alike); a bond and its
reverse are made equal afterwards (the larger damage wins), so the bond forces stay
pairwise antisymmetric.
"""

import numpy as np
from numba import prange

from .._jit import jit
from ..hookspecs import Q
from ..voigt import VOIGT_COLUMN, VOIGT_ROW
from .kernel import dw_dr
from .linalg import symmetric_eigen_extremes

Q_SIZE = int(Q.SIZE)

# the bond quantities a law can ask for (docs/architecture.md §4.2), and the bit of each in the masks
# the drivers take: a driver picks one of two masks per bond, and picking between flag
# arrays instead costs a reference count each time (3.5 ns a bond)
NEEDS = ("traction", "von_mises", "max_principal", "material_stress", "material_direction",
         "volume_increment", "area", "stretch", "mode")
(NEED_TRACTION, NEED_VON_MISES, NEED_MAX_PRINCIPAL, NEED_MATERIAL_STRESS, NEED_MATERIAL_DIRECTION,
 NEED_VOLUME_INCREMENT, NEED_AREA, NEED_STRETCH, NEED_MODE) = (1 << b for b in range(len(NEEDS)))


# Quantities with a bound at each particle i over all its bonds, from particle values:
# T_ij and the mean largest principal stress are at most 1/2 (t_i + max_j t_j), with t
# a bound of the largest principal stress (tension_bounds); the mean von Mises stress
# at most 1/2 (vm_i + max_j vm_j). A monotone criterion below 1 there cannot initiate
# any bond of i, and the driver skips the row unless a bond of it is still growing.
SCREENABLE = frozenset({"traction", "max_principal", "von_mises"})
# Their masks: a row the bound at the scene's largest values lets through is bounded
# again at the largest of its own neighbours'.
NEIGHBOUR_BOUNDED = NEED_TRACTION | NEED_MAX_PRINCIPAL | NEED_VON_MISES

# A row is skipped when its bound is below this, not 1: a law's row bound
# (hookspecs.Law.row_bound) is another function than its criterion, and fused
# multiply-adds may round the two differently in the last bits.
SCREEN_BELOW = 1.0 - 1e-9

# Quantities seen from one end of a bond (in i's material axes): the only ones with
# which the two copies of a bond can grow different damage. Every other quantity is
# the same number in both copies (Q.AREA to the bit by construction, the means by
# summing the same two values), so both copies of a law's damage stay equal. Q.MODE is
# among the others: the copies of a bond differ in mode only where a one-sided quantity
# started them differently, and otherwise the copy that starts gives its reverse its mode.
ONE_SIDED = frozenset({"material_stress", "material_direction"})

# The row's stress-valued slots, the first ones (TRACTION, VON_MISES, MAX_PRINCIPAL,
# STRESS_I, STRESS_J): a criterion without a strength exponent sees them divided by
# the bond's strength factor (hookspecs.Law.strength_exponent).
STRESS_SLOTS = int(Q.DIRECTION)
assert all(int(slot) < STRESS_SLOTS for slot in (Q.TRACTION, Q.VON_MISES, Q.MAX_PRINCIPAL, Q.STRESS_J + 5))


@jit
def single_mode(q, params):
    """The mode of a criterion that declares none: its one mode."""
    return 1


@jit(inline=True)
def own_mode(mode_codes, code):
    """The criterion's own 1-based mode of a bond whose `bond_mode` is `code` (the run's
    numbering, `mode_codes[m]` for mode m); 0 for a bond not damaging."""
    for m in range(1, len(mode_codes)):
        if mode_codes[m] == code:
            return m
    return 0


@jit(parallel=True)
def tension_bounds(sigma, n_total, out):
    """Gershgorin's bound of the largest principal stress of every particle (ghosts
    too), of sigma's symmetric part: 20 flops, where its eigenvalues cost ten times that."""
    for i in prange(n_total):
        s = sigma[i]
        s01, s02, s12 = 0.5 * abs(s[0, 1] + s[1, 0]), 0.5 * abs(s[0, 2] + s[2, 0]), 0.5 * abs(s[1, 2] + s[2, 1])
        out[i] = max(s[0, 0] + s01 + s02, s[1, 1] + s01 + s12, s[2, 2] + s02 + s12)


def lattice_area_scale(dim: int, h_factor: float) -> float:
    """R_d: how many times more bonds share a unit of cross-section in `dim`
    dimensions than in 1D, for the same kernel and h / spacing.

    On a cubic lattice V_i / |A_ij| of the bond to the first neighbour along an
    axis is proportional to S_d = sum_m |f'(|m| / h)| m_x^2 / |m| (f the kernel's
    shape; its normalisation cancels), so R_d = S_d / S_1. Dividing dV by
    |A_ij| R_d makes the void opening of Cochran-Banner the same length in 1, 2
    and 3 D (the 3D flyer-plate column spalls where the 1D model does).
    """

    def moment(d):
        reach = int(np.ceil(2.0 * h_factor))
        axes = np.meshgrid(*[np.arange(-reach, reach + 1)] * d, indexing="ij")
        m = np.stack([a.ravel() for a in axes], axis=1).astype(float)
        r = np.sqrt((m * m).sum(axis=1))
        keep = (r > 0) & (r < 2.0 * h_factor)
        # the 1D kernel's slope for every dimension: the normalisation cancels in the ratio
        slope = np.array([-dw_dr(x, h_factor, 1) for x in r[keep]])
        return float(np.sum(slope * m[keep, 0] ** 2 / r[keep]))

    return moment(dim) / moment(1)


@jit(parallel=True)
def particle_measures(sigma, n_total, von_mises, max_principal):
    """Von Mises stress and largest principal stress of every particle (ghosts too)."""
    for i in prange(n_total):
        s = sigma[i]
        p = (s[0, 0] + s[1, 1] + s[2, 2]) / 3.0
        d00, d11, d22 = s[0, 0] - p, s[1, 1] - p, s[2, 2] - p
        j2 = 0.5 * (d00 * d00 + d11 * d11 + d22 * d22) + s[0, 1] ** 2 + s[0, 2] ** 2 + s[1, 2] ** 2
        von_mises[i] = np.sqrt(3.0 * j2)
        max_principal[i] = symmetric_eigen_extremes(s)[1]


@jit(inline=True)
def _rotated(R, s, a, b):
    """(R s R^T)_ab"""
    acc = 0.0
    for c in range(3):
        acc += R[a, c] * (s[c, 0] * R[b, 0] + s[c, 1] * R[b, 1] + s[c, 2] * R[b, 2])
    return acc


@jit
def _rotate_voigt(R, s, out, at):
    """out[at:at+6] = R s R^T in Voigt order (sphdmg.voigt: 11 22 33 23 13 12)."""
    for a in range(6):
        out[at + a] = _rotated(R, s, VOIGT_ROW[a], VOIGT_COLUMN[a])


@jit(inline=True)
def _corrected_length(Linv, p, g0, g1, g2):
    """|Linv_p g|"""
    a0 = Linv[p, 0, 0] * g0 + Linv[p, 0, 1] * g1 + Linv[p, 0, 2] * g2
    a1 = Linv[p, 1, 0] * g0 + Linv[p, 1, 1] * g1 + Linv[p, 1, 2] * g2
    a2 = Linv[p, 2, 0] * g0 + Linv[p, 2, 1] * g1 + Linv[p, 2, 2] * g2
    return np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)


@jit(parallel=True)
def bond_areas(X, volume, offsets, neighbours, gradient_weight, area_scale, Linv, changed, area):
    """Q.AREA of the bonds with an end flagged in `changed` (ghosts included): R_d times
    the larger of |A_ij| and |A_ji|, with the current L^-1 of both ends (it changes only
    where the bond set does). Both rows of a pair get the same area to the bit, so a law
    that grows damage from it grows w_ij and w_ji alike and the pair forces keep
    cancelling; with |A_ij| alone the two directions of a bond at the 3D flyer plate's
    spall plane differed by up to 0.6 in damage. Of the symmetric choices, the larger
    area keeps the 1D flyer plate's broken-bond count independent of the time step (19
    at CFL 0.3 and 0.15; the mean gave 19 and 21) and the 3D column's energy within
    2.1 % (the smaller area: 7.8 %), measured with viscosity 0.5/1. docs/decisions.md"""
    for i in prange(len(offsets) - 1):
        for k in range(offsets[i], offsets[i + 1]):
            j = neighbours[k]
            if not (changed[i] or changed[j]):
                continue
            s = volume[i] * volume[j] * gradient_weight[k]
            g0, g1, g2 = s * (X[j, 0] - X[i, 0]), s * (X[j, 1] - X[i, 1]), s * (X[j, 2] - X[i, 2])
            area[k] = area_scale * max(_corrected_length(Linv, i, g0, g1, g2),
                                       _corrected_length(Linv, j, g0, g1, g2))


def needs_mask(quantities) -> int:
    """The NEED_ bits of these quantity names."""
    return sum(1 << NEEDS.index(q) for q in set(quantities))


# Bond quantities for the drivers' bond loop (docs/architecture.md §4.2). Each is branch-free: numba's
# serial builds keep reference counts on every array an inlined helper takes once the
# helper branches, 50-100 ns a bond (sphdmg._jit.ThreadedKernel), so the drivers hold
# the branches on `needs` themselves.

@jit(inline=True)
def traction(x, sigma, i, j):
    """Mean of n . sigma . n at the two ends, n = x_ij / r, over one division; the
    off-diagonal pairs are summed, so sigma need not be exactly symmetric."""
    x0, x1, x2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
    si, sj = sigma[i], sigma[j]
    return 0.5 * ((si[0, 0] + sj[0, 0]) * x0 * x0 + (si[1, 1] + sj[1, 1]) * x1 * x1
                  + (si[2, 2] + sj[2, 2]) * x2 * x2
                  + (si[0, 1] + si[1, 0] + sj[0, 1] + sj[1, 0]) * x0 * x1
                  + (si[0, 2] + si[2, 0] + sj[0, 2] + sj[2, 0]) * x0 * x2
                  + (si[1, 2] + si[2, 1] + sj[1, 2] + sj[2, 1]) * x1 * x2) / (x0 * x0 + x1 * x1 + x2 * x2)


@jit(inline=True)
def stretch(x, X, i, j):
    """r / r0 - 1"""
    x0, x1, x2 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
    d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
    return np.sqrt((x0 * x0 + x1 * x1 + x2 * x2) / (d0 * d0 + d1 * d1 + d2 * d2)) - 1.0


@jit(inline=True)
def material_direction(X, axes, i, j):
    """The reference bond direction in i's material axes, a component within
    IN_PLANE of 0 made 0."""
    d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
    r0 = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    R = axes[i]
    return (_in_plane_is_zero((R[0, 0] * d0 + R[0, 1] * d1 + R[0, 2] * d2) / r0),
            _in_plane_is_zero((R[1, 0] * d0 + R[1, 1] * d1 + R[1, 2] * d2) / r0),
            _in_plane_is_zero((R[2, 0] * d0 + R[2, 1] * d1 + R[2, 2] * d2) / r0))


# A bond's direction component along a material axis below this is 0: the bond lies in
# the plane normal to that axis. The axes come from cos and sin of a ply's angle, and
# cos 90 = 6e-17, so a bond along a 90 degree ply's fibres read 6e-17 across them (9e-17
# at 45), and a law that cuts the bonds on one side of a plane (Chang-Chang's modes)
# cut half the bonds lying in it.
IN_PLANE = 1e-9


@jit(inline=True)
def _in_plane_is_zero(component):
    return 0.0 if abs(component) < IN_PLANE else component


@jit(inline=True)
def material_stress(axes, sigma, i, j, q):
    """i's and j's stress in i's material axes, into q's STRESS_I and STRESS_J slots."""
    own_material_stress(axes, sigma, i, q)
    _rotate_voigt(axes[i], sigma[j], q, Q.STRESS_J)


@jit
def own_material_stress(axes, sigma, i, q):
    """i's stress in its material axes, into q's STRESS_I slots: what a row bound reads."""
    _rotate_voigt(axes[i], sigma[i], q, Q.STRESS_I)


@jit(parallel=True)
def symmetrise(rows, offsets, partner, damage, failed):
    """Bond ij and ji end with the larger damage of the two (and both count as failed),
    and so do the two mirror images of a pair across symmetry planes
    (setup.neighbours.damage_partners). Each bond of `rows` hands its damage and flag to
    its partner. That is every pair's larger damage once `rows` holds every row whose
    damage changed since the pairs were last equal: the rows in which a driver saw a bond
    fail or one still grows (solver.stages.DamageStage.run). The partners pair off
    (`partner[partner[k]] == k`), so no two bonds write one partner, and two threads
    that hand each other their damage both end at the larger."""
    for a in prange(len(rows)):
        i = rows[a]
        for k in range(offsets[i], offsets[i + 1]):
            r = partner[k]
            if r < 0:
                continue
            if damage[k] > damage[r]:
                damage[r] = damage[k]
            if failed[k]:
                failed[r] = True


@jit  # at checkpoints only: a threaded build would cost more to compile than it saves
def copy_upward(first, last, offsets, upper, reverse, values):
    """Each pair's lower copy (row i, a bond to j > i) of a per-bond row of `values`
    written into its other copy, for the rows first..last-1."""
    for i in range(first, last):
        for k in range(upper[i], offsets[i + 1]):
            r = reverse[k]
            if r >= 0:
                for c in range(values.shape[1]):
                    values[r, c] = values[k, c]


@jit(parallel=True)
def rows_with(rows, offsets, flags, out):
    """out[i] = any flag in row i, for the rows in `rows` (out elsewhere untouched)."""
    for a in prange(len(rows)):
        i = rows[a]
        hit = False
        for k in range(offsets[i], offsets[i + 1]):
            hit = hit or flags[k]
        out[i] = hit


@jit(parallel=True)
def detach(rows, offsets, neighbours, lost, damage, failed):
    """Breaks every intact bond of `rows` with an end in `lost` (particles, ghosts
    included, that have just lost their support); returns how many. Row i writes only
    its own bonds, and the two rows of a pair see the same ends, so the pair stays equal."""
    count = 0
    for a in prange(len(rows)):
        i = rows[a]
        for k in range(offsets[i], offsets[i + 1]):
            if damage[k] < 1.0 and (lost[i] or lost[neighbours[k]]):
                damage[k] = 1.0
                failed[k] = True
                count += 1
    return count


@jit(parallel=True)
def first_modes(first, last, offsets, bond_mode, failure_mode):
    """failure_mode[i] = the mode of particle i's first damaging bond, for particles
    that had none: run in every stage that started a bond, so that all of a row's
    bonds with a mode and no particle mode yet started in this stage, and the tie goes
    to the first in row order. Row i writes only its own entry, so the outcome does
    not depend on the threads."""
    for i in prange(first, last):
        if failure_mode[i] != 0:
            continue
        for k in range(offsets[i], offsets[i + 1]):
            if bond_mode[k] != 0:
                failure_mode[i] = bond_mode[k]
                break
