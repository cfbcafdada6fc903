"""A deck's damage blocks -> the kernels the damage stage runs, per body.

Plugins are asked for their kernels here, once, at setup; the step only calls
what this returns.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Callable

import numpy as np

from ..core.damage import ONE_SIDED, SCREENABLE, needs_mask
from ..core.drivers import drivers
from ..registry import get_registry


@dataclass
class BodyDamage:
    first: int  # particle range of the body
    last: int
    criterion: Callable
    criterion_params: np.ndarray
    growth: Callable
    growth_params: np.ndarray
    rule: Callable | None
    rule_params: np.ndarray
    needs_initiation: int  # core.damage.NEED_ bits
    needs_growth: int
    state_size: int
    driver: ModuleType  # damage_bonds and visibility_bonds compiled with these kernels (core.drivers)
    screened: bool = False  # rows that cannot initiate are skipped (a monotone criterion of SCREENABLE quantities)
    pairs_once: bool = False  # no ONE_SIDED quantity: each pair is grown once, for both its bonds

    def needs(self, quantity: str) -> bool:
        return bool((self.needs_initiation | self.needs_growth) & needs_mask([quantity]))


def compile_damage(deck, scene) -> list[BodyDamage]:
    registry = get_registry()
    out = []
    for b, name in enumerate(scene.body_names):
        damage = getattr(deck.bodies[name], "damage", None)
        if damage is None:
            continue
        rows = np.nonzero(scene.body[: scene.n] == b)[0]
        if len(rows) == 0:
            continue
        initiation = registry.laws("initiation")[damage.initiation.law].law
        growth = registry.laws("growth")[damage.growth.law].law
        criterion, p_init = initiation.compile(damage.initiation)
        grow, p_grow = growth.compile(damage.growth)
        rule, p_rule = None, np.zeros(1)
        if damage.visibility is not None and damage.visibility.rule != "none":
            rule, p_rule = registry.laws("visibility")[damage.visibility.rule].law.compile(damage.visibility)
        out.append(BodyDamage(int(rows[0]), int(rows[-1]) + 1, criterion, np.asarray(p_init, float), grow,
                              np.asarray(p_grow, float), rule, np.asarray(p_rule, float),
                              needs_mask(initiation.needs), needs_mask(growth.needs), growth.state_size,
                              drivers(criterion, grow, rule),
                              screened=initiation.monotone and initiation.needs <= SCREENABLE,
                              pairs_once=not ((initiation.needs | growth.needs) & ONE_SIDED)))
    return out
