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

With `critical_damage_by_mode` each failure mode of the body's criterion has its own
w_crit, and a bond grows against that of the mode that started it (Q.MODE): after
Chang-Chang, as the paper's §4.2.2 lets its bonds accumulate damage, an opening for
fibre, matrix and delamination cracks each (docs/decisions.md, Damage: *The sphere on
the laminate*, sets them from the ply's toughness).
"""

from typing import Literal

import numpy as np
from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from sphdmg.hookspecs import (Config, GrowthLaw, InitiationCriterion, Q, by_mode, hookimpl, jit, quantity,
                              two_thirds_power)


class CochranBannerInitiation(Config):
    law: Literal["cochran_banner"]
    spall_strength: quantity("pressure", gt=0) = Field(description="Sigma: damage starts when T_ij exceeds it")


Opening = quantity("length", gt=0)


class CochranBannerGrowth(Config):
    law: Literal["cochran_banner"]
    critical_damage: Opening | None = Field(None, description=(
        "w_crit: the void opening sum(dV)/|A_ij| at which the bond fails (a length)"))
    critical_damage_by_mode: by_mode(Opening) | None = Field(None, description=(
        "w_crit for each failure mode of the body's criterion, by name: a bond fails at the opening of the "
        "mode that started its damage (instead of critical_damage)"))
    characteristic_length: quantity("length", gt=0) | None = Field(None, description=(
        "l: the spacing at which w_crit holds; a body of spacing dx fails its bonds at w_crit dx / l, "
        "so the failure strain does not change with the spacing. Absent: w_crit at every spacing (eq. 24)"))

    @model_validator(mode="after")
    def _one_opening(self):
        if (self.critical_damage is None) == (self.critical_damage_by_mode is None):
            raise PydanticCustomError("one_of", "expected one of critical_damage and critical_damage_by_mode")
        return self


@jit
def traction_over_strength(q, params):
    return q[Q.TRACTION] / params[0]


@jit(inline=True)
def _opened(q, state, damage, critical):
    """The damage of a bond that fails at the opening `critical` (w_crit)."""
    dv = q[Q.VOLUME_INCREMENT]
    if dv <= 0.0:
        return damage  # only opening grows the damage; skipping the power here halves the stage's cost
    state[0] += dv
    relative_opening = state[0] / (q[Q.AREA] * critical)
    if relative_opening >= 1.0:
        return 1.0
    # not ** or np.cbrt: a bond that opens every step would spend most of the stage in libm
    return two_thirds_power(relative_opening)


@jit
def accumulated_opening(q, params, state, damage):
    return _opened(q, state, damage, params[0])


@jit
def accumulated_opening_by_mode(q, params, state, damage):
    """With the w_crit of the mode the bond started in, params[mode - 1]."""
    return _opened(q, state, damage, params[int(q[Q.MODE]) - 1])


def compile_growth(config, body=None):
    if body is None and (config.characteristic_length is not None or config.critical_damage_by_mode is not None):
        raise ValueError("a characteristic length or an opening per mode needs the body: compile(config, body)")
    scale = 1.0 if config.characteristic_length is None else body.spacing / config.characteristic_length
    if config.critical_damage_by_mode is None:
        return accumulated_opening, np.array([config.critical_damage * scale])
    # the deck's check has made the names those of body.modes (deck.checks)
    return accumulated_opening_by_mode, np.array([config.critical_damage_by_mode[m] * scale for m in body.modes])


def _needs(config):
    base = {"volume_increment", "area"}
    return frozenset(base | {"mode"} if config.critical_damage_by_mode is not None else base)


@hookimpl
def register_initiation_criteria(register):
    register(InitiationCriterion(
        name="cochran_banner", config=CochranBannerInitiation, needs=frozenset({"traction"}), monotone=True,
        compile=lambda c: (traction_over_strength, np.array([c.spall_strength]))))


@hookimpl
def register_growth_laws(register):
    register(GrowthLaw(
        name="cochran_banner", config=CochranBannerGrowth, needs=_needs, state_size=1, per_body=True,
        compile=compile_growth))
