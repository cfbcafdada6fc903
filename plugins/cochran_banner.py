"""Cochran-Banner spall (paper eqs. 22-26), as docs/architecture.md §4.5 specifies.

Initiation: the bond traction T_ij exceeds the spall strength Sigma.
Growth: the bond accumulates its positive volume increments dV_ij (eq. 23) and
    w = min(1, (sum dV / (|A_ij| w_crit)) ^ (2/3)),
the cumulative form of eq. 25, independent of the time step. sum dV / |A_ij| is
an opening length, so w_crit is a length too; Q.AREA carries the lattice factor
that makes it the same length in 1D and 3D (docs/decisions.md).
"""

from typing import Literal

import numpy as np
from pydantic import Field

from sphdmg.hookspecs import Config, GrowthLaw, InitiationCriterion, Q, hookimpl, jit, quantity, two_thirds_power


class CochranBannerInitiation(Config):
    law: Literal["cochran_banner"]
    spall_strength: quantity("pressure", gt=0) = Field(description="Sigma: damage starts when T_ij exceeds it")


class CochranBannerGrowth(Config):
    law: Literal["cochran_banner"]
    critical_damage: quantity("length", gt=0) = Field(
        description="w_crit: the void opening sum(dV)/|A_ij| at which the bond fails (a length)")


@jit
def traction_over_strength(q, params):
    return q[Q.TRACTION] / params[0]


@jit
def accumulated_opening(q, params, state, damage):
    dv = q[Q.VOLUME_INCREMENT]
    if dv <= 0.0:
        return damage  # only opening grows the damage; skipping the power here halves the stage's cost
    state[0] += dv
    relative_opening = state[0] / (q[Q.AREA] * params[0])
    if relative_opening >= 1.0:
        return 1.0
    # not ** or np.cbrt: a bond that opens every step would spend most of the stage in libm
    return two_thirds_power(relative_opening)


@hookimpl
def register_initiation_criteria(register):
    register(InitiationCriterion(
        name="cochran_banner", config=CochranBannerInitiation, needs=frozenset({"traction"}), monotone=True,
        compile=lambda c: (traction_over_strength, np.array([c.spall_strength]))))


@hookimpl
def register_growth_laws(register):
    register(GrowthLaw(
        name="cochran_banner", config=CochranBannerGrowth, needs=frozenset({"volume_increment", "area"}),
        state_size=1, compile=lambda c: (accumulated_opening, np.array([c.critical_damage]))))
