"""Von Mises: a bond fails when the mean von Mises stress of its particles (eq. 21)
exceeds the limit."""

from typing import Literal

import numpy as np
from pydantic import Field

from sphdmg.hookspecs import Config, InitiationCriterion, Q, hookimpl, jit, quantity


class VonMises(Config):
    law: Literal["von_mises"]
    limit: quantity("pressure", gt=0) = Field(description="von Mises stress at which damage starts")


@jit
def von_mises_index(q, params):
    return q[Q.VON_MISES] / params[0]


@hookimpl
def register_initiation_criteria(register):
    register(InitiationCriterion(name="von_mises", config=VonMises, needs=frozenset({"von_mises"}), monotone=True,
                                 compile=lambda c: (von_mises_index, np.array([c.limit]))))
