"""Cochran-Banner spall (paper eqs. 22-26), as docs/architecture.md §4.5 specifies.

Initiation: the bond traction T_ij exceeds the spall strength Sigma.
Growth: the bond accumulates its positive volume increments dV_ij (eq. 23) and
    w = min(1, (sum dV / (|A_ij| w_crit)) ^ (2/3)),
the cumulative form of eq. 25, independent of the time step. sum dV / |A_ij| is
an opening length, so w_crit is a length too; Q.AREA carries the lattice factor
that makes it the same length in 1D and 3D (docs/decisions.md).

That opening is the volumetric strain times V / |A_ij|, a length proportional to
the spacing, so with one w_crit a finer body needs a larger strain to fail: its
damage spreads instead of localising (docs/decisions.md, Damage: *Spall that
converges*). With a `characteristic_length` l a bond fails at w_crit dx / l in a
body of spacing dx: the law of eq. 24 at dx = l, the same failure strain at every
spacing.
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
    characteristic_length: quantity("length", gt=0) | None = Field(None, description=(
        "l: the spacing at which w_crit holds; a body of spacing dx fails its bonds at w_crit dx / l, "
        "so the failure strain does not change with the spacing. Absent: w_crit at every spacing (eq. 24)"))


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


def compile_growth(config, body=None):
    critical = config.critical_damage
    if config.characteristic_length is not None:
        if body is None:
            raise ValueError("a characteristic length needs the body's spacing: compile(config, body)")
        critical *= body.spacing / config.characteristic_length
    return accumulated_opening, np.array([critical])


@hookimpl
def register_initiation_criteria(register):
    register(InitiationCriterion(
        name="cochran_banner", config=CochranBannerInitiation, needs=frozenset({"traction"}), monotone=True,
        compile=lambda c: (traction_over_strength, np.array([c.spall_strength]))))


@hookimpl
def register_growth_laws(register):
    register(GrowthLaw(
        name="cochran_banner", config=CochranBannerGrowth, needs=frozenset({"volume_increment", "area"}),
        state_size=1, per_body=True, compile=compile_growth))
