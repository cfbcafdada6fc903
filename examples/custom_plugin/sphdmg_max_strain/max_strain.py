"""Maximum bond strain: a bond starts to damage when its engineering strain
|x_ij| / |X_ij| - 1 reaches a critical value. Compression never initiates damage
(the index is negative), so this is a brittle tensile criterion. Pair it with any
growth law, e.g. `immediate`.
"""

from typing import Literal

import numpy as np
from pydantic import Field

# Everything a plugin needs comes from sphdmg.hookspecs, so the plugin does not
# depend on the layout of the core.
from sphdmg.hookspecs import Config, InitiationCriterion, Q, Real, hookimpl, jit


class MaxStrain(Config):
    # The Literal is the tag a deck writes in "law"; Config forbids unknown
    # fields, so a misspelt parameter is an error instead of being ignored.
    law: Literal["max_strain"]
    # Real (strict float) because a strain has no unit to convert; gt=0 keeps
    # the division in the kernel safe.
    critical_strain: Real = Field(
        gt=0, description="bond stretch |x_ij|/|X_ij| - 1 at which damage starts, a plain number (0.005: 0.5 %)")


# Called by the core for every intact bond at every step, inside its numba loop:
# it must be jitted and read only q and params (no Python objects).
@jit
def stretch_over_critical(q, params):
    return q[Q.STRETCH] / params[0]


@hookimpl
def register_initiation_criteria(register):
    # needs={"stretch"}: the core computes only the quantities some law asks for.
    register(InitiationCriterion(
        name="max_strain", config=MaxStrain, needs=frozenset({"stretch"}),
        compile=lambda c: (stretch_over_critical, np.array([c.critical_strain]))))
