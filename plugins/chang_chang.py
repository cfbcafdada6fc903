"""Chang-Chang composite failure (paper eqs. 27-29; Chang & Chang 1987) with the
one-sided bond selection of the paper's Fig. 2.

From the stress of particle i in its material axes a (fibre), b, c:

    shear term  t = (s_ab^2 / (2 G_ab) + 3/4 alpha s_ab^4) / (S_c^2 / (2 G_ab) + 3/4 alpha S_c^4)
    fibre       (s_aa / X_t)^2 + t                       when s_aa > 0
    matrix      (s_bb / Y_t)^2 + t                       when s_bb > 0
    delamination (s_cc / S_n)^2 + (s_bc / S_bc)^2 + (s_ca / S_ca)^2   when s_cc > 0

(the numerator's 1/(2 G_ab) is Chang & Chang's; the paper's eq. 27 drops it, which
leaves it without a consistent dimension). A mode at >= 1 makes damaging only the
bonds of i on one side of the crack plane it opens: direction . n > 0 with n = a
(fibre), b (matrix), c (delamination).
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


XT, YT, SC, SN, SBC, SCA, GAB, ALPHA = range(8)


@jit
def chang_chang_index(q, params):
    s_aa, s_bb, s_cc = q[Q.STRESS_I], q[Q.STRESS_I + 1], q[Q.STRESS_I + 2]
    s_bc, s_ca, s_ab = q[Q.STRESS_I + 3], q[Q.STRESS_I + 4], q[Q.STRESS_I + 5]
    g2 = 2.0 * params[GAB]
    a34 = 0.75 * params[ALPHA]
    shear = (s_ab * s_ab / g2 + a34 * s_ab**4) / (params[SC] ** 2 / g2 + a34 * params[SC] ** 4)
    index = 0.0
    if s_aa > 0.0 and q[Q.DIRECTION] > 0.0:
        index = max(index, (s_aa / params[XT]) ** 2 + shear)
    if s_bb > 0.0 and q[Q.DIRECTION + 1] > 0.0:
        index = max(index, (s_bb / params[YT]) ** 2 + shear)
    if s_cc > 0.0 and q[Q.DIRECTION + 2] > 0.0:
        index = max(index, (s_cc / params[SN]) ** 2 + (s_bc / params[SBC]) ** 2 + (s_ca / params[SCA]) ** 2)
    return index


def _compile(c: ChangChang):
    return chang_chang_index, np.array([c.fibre_tension, c.matrix_tension, c.shear, c.normal_tension,
                                        c.shear_bc, c.shear_ca, c.shear_modulus, c.alpha])


@hookimpl
def register_initiation_criteria(register):
    register(InitiationCriterion(name="chang_chang", config=ChangChang, compile=_compile, needs_axes=True,
                                 needs=frozenset({"material_stress", "material_direction"})))
