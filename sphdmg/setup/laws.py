"""A deck's damage blocks -> the kernels the damage stage runs, per body; and what a
damage block gives each particle: its strength factor (weak spots, scatter) and
the numbering of the failure modes the run records.

Plugins are asked for their kernels here, once, at setup; the step only calls
what this returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import ModuleType
from typing import Callable

import numpy as np

from ..core.damage import ONE_SIDED, SCREENABLE, needs_mask
from ..core.drivers import drivers
from ..hookspecs import BodyLattice
from ..registry import get_registry

# A factor below this is a particle without strength; the floor keeps f^-p finite.
SMALLEST_FACTOR = 1e-30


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
    # rows that cannot initiate are skipped: a monotone criterion of SCREENABLE quantities, or one with a row bound
    screened: bool = False
    pairs_once: bool = False  # no ONE_SIDED quantity: each pair is grown once, for both its bonds
    # f^-p per particle (n_total; f the strength factor, p the criterion's strength exponent, 1 without one),
    # and its largest over each row and its neighbours (n): empty for a body without weak spots or scatter
    weakness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    row_weakness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # the run's number (Scene.failure_modes, 1-based) of the criterion's mode k at [k]; [0] = 0
    mode_codes: np.ndarray = field(default_factory=lambda: np.zeros(2, np.int8))

    def needs(self, quantity: str) -> bool:
        return bool((self.needs_initiation | self.needs_growth) & needs_mask([quantity]))


def _criterion(deck, name):
    damage = getattr(deck.bodies[name], "damage", None)
    if damage is None:
        return None, None
    return damage, get_registry().laws("initiation")[damage.initiation.law].law


def criterion_modes(law) -> tuple[str, ...]:
    """The names of a criterion's modes: its own, or one named after the law."""
    return tuple(law.modes) or (law.name,)


def failure_mode_names(deck) -> tuple[str, ...]:
    """The run's failure modes, numbered from 1 in this order: every body's
    criterion's modes, in deck order, each name once (two bodies with one law share
    its numbers)."""
    names: list[str] = []
    for body in deck.bodies:
        _, law = _criterion(deck, body)
        if law is not None:
            names += [m for m in criterion_modes(law) if m not in names]
    if len(names) > np.iinfo(np.int8).max:
        from ..deck.load import DeckError

        raise DeckError([("bodies", f"the damage laws name {len(names)} failure modes; at most "
                                    f"{np.iinfo(np.int8).max} can be recorded")])
    return tuple(names)


def weibull_scale(modulus: float) -> float:
    """The Weibull scale of mean 1 for this modulus: mean = scale * Gamma(1 + 1/m)."""
    return 1.0 / math.gamma(1.0 + 1.0 / modulus)


def particles_weighing_damage(deck, body_id, names, ghost_source) -> np.ndarray:
    """1 for each particle (ghosts: their image's) of a body whose damage block weights F
    and L by its bonds' damage (`kinematics: damaged`), else 0: F and L weight bond k of
    row i by 1 - c_i damage[k] (Scene.weighs_damage)."""
    weighted = [b for b, name in enumerate(names)
                if getattr(getattr(deck.bodies[name], "damage", None), "kinematics", "intact") == "damaged"]
    real = np.isin(body_id, weighted).astype(np.float64)
    return np.concatenate([real, real[ghost_source]])


def strength_factors(deck, X, body_id, names, ghost_source) -> np.ndarray:
    """Each particle's strength factor f (ghosts: their image's), or an empty array when
    no body has weak spots or scatter. f is the product of the factors of the weak spots
    whose region holds the particle's reference position (boundaries inclusive, as a
    boundary region) and of its scatter draw: Weibull of modulus m and mean 1, drawn
    with numpy's Generator seeded by the deck, one value per real particle of the body
    in particle order. Raises DeckError for a weak spot that holds no particle of its body."""
    from ..deck.load import DeckError

    dim = deck.dimension
    n = len(body_id)
    factors = np.ones(n)
    weakened = False
    issues = []
    for b, name in enumerate(names):
        damage = getattr(deck.bodies[name], "damage", None)
        if damage is None:
            continue
        mine = body_id == b
        for k, spot in enumerate(damage.weak_spots):
            lo, hi = np.array(spot.region.min, float), np.array(spot.region.max, float)
            inside = mine & np.all((X[:n, :dim] >= lo) & (X[:n, :dim] <= hi), axis=1)
            if not inside.any():
                issues.append((f"bodies.{name}.damage.weak_spots.{k}.region",
                               f"holds no particle of body '{name}'; expected a region around at least one particle's "
                               f"centre (the particles of a box lie half a spacing inside its faces)"))
                continue
            factors[inside] *= spot.factor
            weakened = True
        if damage.scatter is not None:
            s = damage.scatter
            draws = np.random.default_rng(s.seed).weibull(s.modulus, int(mine.sum())) * weibull_scale(s.modulus)
            factors[mine] *= draws
            weakened = True
    if issues:
        raise DeckError(issues)
    if not weakened:
        return np.zeros(0)
    factors = np.maximum(factors, SMALLEST_FACTOR)
    return np.concatenate([factors, factors[ghost_source]])


def _weakness(scene, first, last, exponent: int) -> tuple[np.ndarray, np.ndarray]:
    """f^-p per particle and its largest over each row of first..last-1 and its neighbours."""
    weakness = scene.strength ** -float(exponent)
    rows = np.ones(scene.n)
    lo, hi = scene.offsets[first], scene.offsets[last]
    # every real particle has a bond (setup.scene._check_bonded), so no segment is empty
    of_neighbours = np.maximum.reduceat(weakness[scene.neighbours[lo:hi]], scene.offsets[first:last] - lo)
    rows[first:last] = np.maximum(weakness[first:last], of_neighbours)
    return weakness, rows


def compile_damage(deck, scene) -> list[BodyDamage]:
    registry = get_registry()
    out = []
    numbers = {name: k + 1 for k, name in enumerate(scene.failure_modes)}
    for b, name in enumerate(scene.body_names):
        damage = getattr(deck.bodies[name], "damage", None)
        if damage is None:
            continue
        rows = np.nonzero(scene.body[: scene.n] == b)[0]
        if len(rows) == 0:
            continue
        first, last = int(rows[0]), int(rows[-1]) + 1
        initiation = registry.laws("initiation")[damage.initiation.law].law
        growth = registry.laws("growth")[damage.growth.law].law
        lattice = BodyLattice(spacing=float(deck.bodies[name].spacing), dimension=scene.dim,
                              modes=criterion_modes(initiation))
        criterion, p_init = initiation.compile_for(damage.initiation, lattice)
        grow, p_grow = growth.compile_for(damage.growth, lattice)
        rule, p_rule = None, np.zeros(1)
        if damage.visibility is not None and damage.visibility.rule != "none":
            rule, p_rule = registry.laws("visibility")[damage.visibility.rule].law.compile_for(damage.visibility, lattice)
        weakened = bool(damage.weak_spots) or damage.scatter is not None
        scale_stress = initiation.strength_exponent is None
        weakness = row_weakness = np.zeros(0)
        if weakened:
            weakness, row_weakness = _weakness(scene, first, last, initiation.strength_exponent or 1)
        mode_codes = np.array([0] + [numbers[m] for m in criterion_modes(initiation)], np.int8)
        initiation_needs = initiation.needs_of(damage.initiation)
        growth_needs = growth.needs_of(damage.growth)
        screened = (initiation.monotone and initiation_needs <= SCREENABLE) or initiation.row_bound is not None
        out.append(BodyDamage(first, last, criterion, np.asarray(p_init, float), grow,
                              np.asarray(p_grow, float), rule, np.asarray(p_rule, float),
                              needs_mask(initiation_needs), needs_mask(growth_needs), growth.state_size,
                              drivers(criterion, grow, rule, initiation.mode, weakened, scale_stress,
                                      damage.growth_while == "loaded", initiation.row_bound),
                              # the screen's bound divides by the row's weakest factor only for an index
                              # with an exponent; a row of stress divided by f has no such bound
                              screened=screened and not (weakened and scale_stress),
                              pairs_once=not ((initiation_needs | growth_needs) & ONE_SIDED),
                              weakness=weakness, row_weakness=row_weakness, mode_codes=mode_codes))
    return out
