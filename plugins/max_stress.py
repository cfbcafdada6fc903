"""Brittle maximum stress: a bond fails when its traction T_ij, or the mean of the
largest principal stresses of its two particles, exceeds the strength."""

from typing import Literal

import numpy as np
from pydantic import Field

from sphdmg.hookspecs import Config, InitiationCriterion, Q, hookimpl, jit, quantity


class MaxStress(Config):
    law: Literal["max_stress"]
    strength: quantity("pressure", gt=0) = Field(description="failure stress")
    measure: Literal["traction", "principal"] = Field(
        "traction", description="traction: T_ij along the bond; principal: the largest principal stress")


@jit
def traction_index(q, params):
    return q[Q.TRACTION] / params[0]


@jit
def principal_index(q, params):
    return q[Q.MAX_PRINCIPAL] / params[0]


def _needs(c: MaxStress):
    # each measure reads one slot; asking for max_principal costs an eigen-solve a particle a step
    return frozenset({"traction"} if c.measure == "traction" else {"max_principal"})


def _compile(c: MaxStress):
    kernel = traction_index if c.measure == "traction" else principal_index
    return kernel, np.array([c.strength])


@hookimpl
def register_initiation_criteria(register):
    register(InitiationCriterion(name="max_stress", config=MaxStress, compile=_compile,
                                 needs=_needs, monotone=True))
