"""Growth laws that combine with any initiation criterion: immediate (w -> 1, the
brittle failure of the paper's tensile and cube-impact scenes) and gradual (w
rises linearly over a given time after initiation)."""

from typing import Literal

import numpy as np
from pydantic import Field

from sphdmg.hookspecs import Config, GrowthLaw, Q, hookimpl, jit, quantity


class Immediate(Config):
    law: Literal["immediate"]


class Gradual(Config):
    law: Literal["gradual"]
    duration: quantity("time", gt=0) = Field(description="time from initiation to failure")


@jit
def immediate(q, params, state, damage):
    return 1.0


@jit
def linear_in_time(q, params, state, damage):
    state[0] += q[Q.DT]
    return min(1.0, state[0] / params[0])


@hookimpl
def register_growth_laws(register):
    register(GrowthLaw(name="immediate", config=Immediate, compile=lambda c: (immediate, np.zeros(1))))
    register(GrowthLaw(name="gradual", config=Gradual, state_size=1,
                       compile=lambda c: (linear_in_time, np.array([c.duration]))))
