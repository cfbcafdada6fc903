"""Bond-break visibility rules (the paper's multiple-bond-break criterion, §5.1).

``neighbour_shadow``: when bond ij has failed, bond ik breaks if k lies in the
cone of half-angle ``cone`` about the direction of ij and
- mode 1: beyond j (|X_ik| > |X_ij|): "if the 1st neighbour failed, the 2nd fails";
- mode 2: before j (|X_ik| < |X_ij|): "if the 2nd neighbour failed, the 1st fails";
- mode 3: either.
In 1D the cone holds exactly the bonds on the failed bond's side, so these are the
paper's three criteria.
``none``: bonds fail one by one.
"""

import math
from typing import Literal

import numpy as np
from pydantic import Field

from sphdmg.hookspecs import Config, VisibilityRule, hookimpl, jit, quantity


class NoVisibility(Config):
    rule: Literal["none"]


class NeighbourShadow(Config):
    rule: Literal["neighbour_shadow"]
    mode: Literal[1, 2, 3] = Field(3, description="1: near failed breaks far; 2: far breaks near; 3: both")
    cone: quantity("angle", gt=0) = Field(30.0, description="half-angle of the shadow cone, degrees")


@jit
def no_rule(directions, lengths, failed, params, out):
    pass


@jit
def shadow(directions, lengths, failed, params, out):
    mode, cos_cone = params[0], params[1]
    n = len(lengths)
    for a in range(n):
        if not failed[a]:
            continue
        for b in range(n):
            if failed[b]:
                continue
            c = directions[a, 0] * directions[b, 0] + directions[a, 1] * directions[b, 1] + directions[a, 2] * directions[b, 2]
            if c < cos_cone:
                continue
            farther = lengths[b] > lengths[a]
            if (farther and mode != 2.0) or (not farther and mode != 1.0):
                out[b] = True


@hookimpl
def register_visibility_rules(register):
    register(VisibilityRule(name="none", config=NoVisibility, compile=lambda c: (no_rule, np.zeros(1))))
    register(VisibilityRule(name="neighbour_shadow", config=NeighbourShadow,
                            compile=lambda c: (shadow, np.array([float(c.mode), math.cos(math.radians(c.cone))]))))
