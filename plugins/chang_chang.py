"""Chang-Chang composite failure (paper eqs. 27-29; Chang & Chang 1987) with the
one-sided bond selection of the paper's Fig. 2.

From the stress of particle i in its material axes a (fibre), b, c:

    shear term  t = (s_ab^2 / (2 G_ab) + 3/4 alpha s_ab^4) / (S_c^2 / (2 G_ab) + 3/4 alpha S_c^4)
    fibre tension        (s_aa / X_t)^2 + beta t                  when s_aa > 0
    fibre compression    (s_aa / X_c)^2                           when s_aa < 0
    matrix tension       (s_bb / Y_t)^2 + t                       when s_bb > 0
    matrix compression   (s_bb / 2 S_c)^2 + [(Y_c / 2 S_c)^2 - 1] s_bb / Y_c + t   when s_bb < 0
    delamination (s_cc / S_n)^2 + (s_bc / S_bc)^2 + (s_ca / S_ca)^2   when s_cc > 0

(the numerator's 1/(2 G_ab) is Chang & Chang's; the paper's eq. 27 drops it, which
leaves it without a consistent dimension). beta (`fibre_shear_weight`, default 1, as
LS-DYNA's MAT_054 BETA) weights the shear term in fibre tension: at 1 a ply whose
in-plane shear reaches S_c breaks its fibre bonds whatever their load ("fibre-matrix
shearing"), at 0 the fibres fail by their own stress alone. The two compression modes are optional
(`fibre_compression` X_c, `matrix_compression` Y_c): without them the criterion is
the tension modes' alone, the same kernel as before they existed.

Matrix compression is the form of F.-K. Chang and K.-Y. Chang, "A progressive damage
model for laminated composites containing stress concentrations", J. Compos. Mater.
21 (1987) 834-855, as LS-DYNA's composite-damage models (MAT_022, MAT_054) and other
public implementations carry it, with Y_c a positive strength and s_bb signed: with
no shear it reaches 1 at s_bb = -Y_c, since (Y_c / 2 S_c)^2 - [(Y_c / 2 S_c)^2 - 1] = 1.
Fibre compression is the maximum-stress form those models use (Chang & Chang's
laminate analysis left fibre compression out).

A mode at >= 1 makes damaging only the bonds of i on one side of the crack plane it
opens or crushes: direction . n > 0 with n = a for both fibre modes, b for both matrix
modes, c for delamination (a bond in the plane is on neither side: the core makes its
component 0 whatever the round-off of the axes, core.damage.IN_PLANE). Under
compression nothing opens, and a kink band (fibre
compression) or a crushed matrix plane separates the two sides all the same; the
plane's normal is the axis of the stress that fails it, and one side, as for the
tension modes, gives each bond across the plane one owner, so a layer of particles at
the strength cuts one plane instead of cutting itself loose on both. The inclination
of real kink bands (10 - 30 degrees) and of matrix compression planes (about 53
degrees, Puck) is beyond this stress criterion, which gives no plane angle.

The mode that started a bond's damage is the one with the largest index among those
that select it (`chang_chang_mode`; ties to the first in `MODES`).
"""

from typing import Literal

import numpy as np
from pydantic import Field

from sphdmg.hookspecs import Config, InitiationCriterion, Q, Real, hookimpl, jit, quantity

Stress = quantity("pressure", gt=0)


class ChangChang(Config):
    law: Literal["chang_chang"]
    fibre_tension: Stress = Field(description="X_t")
    matrix_tension: Stress = Field(description="Y_t")
    shear: Stress = Field(description="S_c, in-plane shear strength")
    normal_tension: Stress = Field(description="S_n, through-thickness tensile strength")
    shear_bc: Stress = Field(description="S_bc, transverse shear strength")
    shear_ca: Stress = Field(description="S_ca, transverse shear strength")
    shear_modulus: Stress = Field(description="G_ab of the ply (G12)")
    alpha: quantity("inverse_pressure_cubed", ge=0) = Field(0.0, description="nonlinear shear term, Pa^-3 (0: linear)")
    fibre_compression: Stress | None = Field(None, description="X_c; absent: no fibre compression mode")
    matrix_compression: Stress | None = Field(None, description="Y_c, Chang & Chang's matrix compression; absent: no such mode")
    fibre_shear_weight: Real = Field(1.0, ge=0, le=1, description=(
        "beta, the weight of the shear term in fibre tension (as LS-DYNA's MAT_054 BETA): 1 Chang & Chang's "
        "fibre-matrix shearing, 0 maximum stress along the fibres"))


XT, YT, SC, SN, SBC, SCA, GAB, ALPHA, XC, YC, BETA = range(11)


MODES = ("fibre_tension", "fibre_compression", "matrix_tension", "matrix_compression", "delamination")
FIBRE_TENSION, FIBRE_COMPRESSION, MATRIX_TENSION, MATRIX_COMPRESSION, DELAMINATION = range(1, len(MODES) + 1)


@jit
def chang_chang_index(q, params):
    s_aa, s_bb, s_cc = q[Q.STRESS_I], q[Q.STRESS_I + 1], q[Q.STRESS_I + 2]
    s_bc, s_ca, s_ab = q[Q.STRESS_I + 3], q[Q.STRESS_I + 4], q[Q.STRESS_I + 5]
    g2 = 2.0 * params[GAB]
    a34 = 0.75 * params[ALPHA]
    shear = (s_ab * s_ab / g2 + a34 * s_ab**4) / (params[SC] ** 2 / g2 + a34 * params[SC] ** 4)
    index = 0.0
    if s_aa > 0.0 and q[Q.DIRECTION] > 0.0:
        index = max(index, (s_aa / params[XT]) ** 2 + params[BETA] * shear)
    if s_bb > 0.0 and q[Q.DIRECTION + 1] > 0.0:
        index = max(index, (s_bb / params[YT]) ** 2 + shear)
    if s_cc > 0.0 and q[Q.DIRECTION + 2] > 0.0:
        index = max(index, (s_cc / params[SN]) ** 2 + (s_bc / params[SBC]) ** 2 + (s_ca / params[SCA]) ** 2)
    return index


@jit(inline=True)
def _mode_indices(q, params):
    """The index of each mode in MODES order, 0 where the mode is off, does not select
    the bond, or its stress has the other sign."""
    return _indices_selecting(q, params, q[Q.DIRECTION] > 0.0, q[Q.DIRECTION + 1] > 0.0,
                              q[Q.DIRECTION + 2] > 0.0)


@jit(inline=True)
def _indices_selecting(q, params, fibre_side, matrix_side, normal_side):
    """_mode_indices, with the modes of each crack plane selecting the bond or not
    as the three flags say."""
    s_aa, s_bb, s_cc = q[Q.STRESS_I], q[Q.STRESS_I + 1], q[Q.STRESS_I + 2]
    s_bc, s_ca, s_ab = q[Q.STRESS_I + 3], q[Q.STRESS_I + 4], q[Q.STRESS_I + 5]
    g2 = 2.0 * params[GAB]
    a34 = 0.75 * params[ALPHA]
    shear = (s_ab * s_ab / g2 + a34 * s_ab**4) / (params[SC] ** 2 / g2 + a34 * params[SC] ** 4)
    fibre_t = fibre_c = matrix_t = matrix_c = delamination = 0.0
    if fibre_side:
        if s_aa > 0.0:
            fibre_t = (s_aa / params[XT]) ** 2 + params[BETA] * shear
        elif s_aa < 0.0 and params[XC] > 0.0:
            fibre_c = (s_aa / params[XC]) ** 2
    if matrix_side:
        if s_bb > 0.0:
            matrix_t = (s_bb / params[YT]) ** 2 + shear
        elif s_bb < 0.0 and params[YC] > 0.0:
            half = 0.5 / params[SC]
            matrix_c = ((s_bb * half) ** 2 + ((params[YC] * half) ** 2 - 1.0) * s_bb / params[YC] + shear)
    if s_cc > 0.0 and normal_side:
        delamination = (s_cc / params[SN]) ** 2 + (s_bc / params[SBC]) ** 2 + (s_ca / params[SCA]) ** 2
    return fibre_t, fibre_c, matrix_t, matrix_c, delamination


@jit
def chang_chang_with_compression(q, params):
    """The tension modes and those of X_c and Y_c that the deck gives (0: absent)."""
    fibre_t, fibre_c, matrix_t, matrix_c, delamination = _mode_indices(q, params)
    return max(0.0, fibre_t, fibre_c, matrix_t, matrix_c, delamination)


@jit
def chang_chang_row_bound(q, params):
    """The largest index any bond of the particle can have: every bond reads the
    particle's own stress, and its direction only picks which modes select it. With
    no compression strengths (0) both compression indices are 0, so this bounds
    chang_chang_index too."""
    fibre_t, fibre_c, matrix_t, matrix_c, delamination = _indices_selecting(q, params, True, True, True)
    return max(0.0, fibre_t, fibre_c, matrix_t, matrix_c, delamination)


@jit
def chang_chang_mode(q, params):
    """1-based into MODES: the mode with the largest index, the first of a tie."""
    indices = _mode_indices(q, params)
    best, largest = 1, indices[0]
    for k in range(1, len(indices)):
        if indices[k] > largest:
            best, largest = k + 1, indices[k]
    return best


def _compile(c: ChangChang):
    compression = c.fibre_compression is not None or c.matrix_compression is not None
    params = np.array([c.fibre_tension, c.matrix_tension, c.shear, c.normal_tension, c.shear_bc, c.shear_ca,
                       c.shear_modulus, c.alpha, c.fibre_compression or 0.0, c.matrix_compression or 0.0,
                       c.fibre_shear_weight])
    return (chang_chang_with_compression if compression else chang_chang_index), params


@hookimpl
def register_initiation_criteria(register):
    # strength_exponent None: the shear term is quadratic and quartic, and matrix compression
    # has a linear term, so no power of a strength factor divides the index exactly
    register(InitiationCriterion(name="chang_chang", config=ChangChang, compile=_compile, needs_axes=True,
                                 needs=frozenset({"material_stress", "material_direction"}),
                                 strength_exponent=None, modes=MODES, mode=chang_chang_mode,
                                 row_bound=chang_chang_row_bound))
