"""The hook points of sphdmg and the law interface every damage plugin implements.

Damage lives on bonds (eq. 18: the interaction area A_ij is scaled by 1 - w_ij).
Three kinds of law decide it, one hook point each:

- an **initiation criterion** gives a failure index per bond; at >= 1 the bond
  starts to damage, irreversibly;
- a **growth law** gives the new damage of a damaging bond, non-decreasing, <= 1;
- a **visibility rule** may break more bonds of a particle when one reaches 1
  (the paper's multiple-bond-break criterion).

A plugin is a module or object with ``@hookimpl`` functions; each hook receives
a ``register`` callback and calls it with law objects. Hooks run once, when the
registry loads, never during a run: a law hands the core numba-jitted kernels
(`Law.compile`), and the step calls those.

Kernels are module-level ``@jit`` functions: the core imports them by name into a
damage driver that numba caches (``core/drivers.py``) and compiles criterion and
growth into its bond loop; a kernel defined inside a function works too, but
compiles in every run. They run for every bond in every step, so they should not
call libm's fractional powers (``**``, ``np.cbrt``): ``two_thirds_power`` here is
the inlinable x^(2/3). Their fixed signatures (all arguments float64 arrays or
scalars):

``criterion(q, params) -> float``
    q is the bond's row of quantities (see ``Q``), params the law's packed floats.
``growth(q, params, state, damage) -> float``
    ``state`` is the bond's row of ``state_size`` floats, which the law owns and may
    update in place (e.g. accumulated volume); returns the new damage (the core
    keeps the maximum of old and new, clipped to 1).
``visibility(directions, lengths, failed, params, out) -> None``
    for one particle with a bond that has just reached damage 1: ``directions[a]``
    the unit reference direction of its bond a, ``lengths[a]`` its reference length,
    ``failed[a]`` True where damage is 1; sets ``out[b] = True`` for bonds to break.
``mode(q, params) -> int`` (optional, with an initiation criterion)
    called only for a bond whose index has just reached 1, with the row and the
    parameters its criterion saw: which of the law's ``modes`` started the damage,
    1 for the first. Never called per bond per step, so it may branch freely. A growth
    law that needs ``mode`` reads that number in ``q[Q.MODE]``, and a config field of
    ``by_mode(type)`` takes its values per mode by name (``BodyLattice.modes``).

Weak spots and strength scatter (a body's ``damage.weak_spots`` and
``damage.scatter``) give each particle a strength factor f; a bond takes the
smaller f of its two ends and must fail at f times the law's strengths. The core
does that from the criterion's ``strength_exponent`` (see ``Law``), so a criterion
kernel never sees f (docs/architecture.md §5.7).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Callable, ClassVar

import numpy as np
import pluggy
from pydantic import BaseModel

PROJECT = "sphdmg"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


class Q(IntEnum):
    """Slots of a bond's quantity row ``q``; the core fills only those a law needs.
    An IntEnum, so kernels can index with ``q[Q.TRACTION]`` in nopython mode."""

    TRACTION = 0  # T_ij = 1/2 (n.sigma_i.n + n.sigma_j.n), n the current bond direction (eqs. 19-20)
    VON_MISES = 1  # 1/2 (von Mises_i + von Mises_j) (eq. 21)
    MAX_PRINCIPAL = 2  # 1/2 (largest principal stress of i + of j)
    STRESS_I = 3  # 6 slots: stress of i in its material axes, in sphdmg.voigt's order (11 22 33 23 13 12)
    STRESS_J = 9  # 6 slots: stress of j in i's material axes
    DIRECTION = 15  # 3 slots: reference bond direction X_ij / |X_ij| in i's material axes
    VOLUME_INCREMENT = 18  # dV_ij of this step, 1/2 (V0_i dJ_i + V0_j dJ_j) (eq. 23)
    # |A_ij| = V_i V_j |L_i^-1 grad W_ij| in the reference configuration (eq. 15), the larger
    # of |A_ij| and |A_ji| so that both copies of a bond read the same value, times the
    # lattice factor R_d (1 in 1D; core.damage.lattice_area_scale) so that a volume over
    # this area is the same opening length in 1, 2 and 3 D
    AREA = 19
    STRETCH = 20  # |x_ij| / |X_ij| - 1, the bond's engineering strain
    DT = 21  # the time step
    # the failure mode that started the bond's damage, 1-based into its criterion's modes
    # (hookspecs.Law.modes; 1 for a criterion of one mode); filled for damaging bonds only
    MODE = 22
    SIZE = 23


#: names a law may list in ``needs``, and the slots they fill
QUANTITIES = {
    "traction": (Q.TRACTION,),
    "von_mises": (Q.VON_MISES,),
    "max_principal": (Q.MAX_PRINCIPAL,),
    "material_stress": tuple(range(Q.STRESS_I, Q.STRESS_J + 6)),
    "material_direction": tuple(range(Q.DIRECTION, Q.DIRECTION + 3)),
    "volume_increment": (Q.VOLUME_INCREMENT,),
    "area": (Q.AREA,),
    "stretch": (Q.STRETCH,),
    "mode": (Q.MODE,),
}


@dataclass
class Law:
    """A damage law as a plugin registers it.

    name
        what a deck writes in ``law`` (or ``rule`` for a visibility rule)
    config
        a pydantic model with ``law: Literal[name]`` (``rule`` for visibility),
        ``extra="forbid"``, and units and descriptions on its fields
    compile
        ``compile(config) -> (kernel, params)``: a numba ``@njit`` function with the
        signature of its hook point, and a float64 array of parameters
    needs
        bond quantities the kernel reads (keys of ``QUANTITIES``); nothing else is computed.
        Either a set, or ``needs(config) -> set`` for a law whose options pick what it
        reads (max-stress reads the traction or the principal stress, not both)
    state_size
        growth laws only: floats of per-bond state the law keeps
    needs_axes
        the law reads material axes, so the body must have them (orthotropic)
    monotone
        initiation criteria only: the failure index never decreases when a quantity
        it reads increases. If it reads only ``traction``, ``max_principal`` and
        ``von_mises``, the core then skips the rows of particles whose bonds cannot
        reach 1 at the largest value each quantity can take there (core.damage); a
        body far from failing pays almost nothing for its criterion.
    row_bound
        initiation criteria only, for one that reads ``material_stress`` and nothing
        of the bond's other end: ``row_bound(q, params) -> float``, at least the index
        of every bond of a particle, from a row whose ``STRESS_I`` slots hold that
        particle's stress in its material axes (``STRESS_J`` and ``DIRECTION`` are
        zero). With it the core skips the rows below 1 as it does for a ``monotone``
        criterion (Chang-Chang: its index with every mode selecting the bond).
    strength_exponent
        initiation criteria only: how the index scales with the load, so that a bond
        of strength factor f (weak spots, scatter) fails at f times every strength
        of the law. An integer p says the index is homogeneous of degree p in the
        quantities it reads, index(q / f) = index(q) / f**p: the core divides the
        index by f**p (1: linear in the stress, as max-stress or von Mises; 2: a
        quadratic form such as Tsai-Hill). Dividing a quadratic index by f alone
        would fail the bond at sqrt(f) times the strength. ``None`` says the index
        mixes degrees (Chang-Chang: a quartic shear term, a linear term in matrix
        compression): the core then evaluates it on a copy of the row whose stress
        quantities (``traction``, ``von_mises``, ``max_principal``,
        ``material_stress``) are divided by f, which scales every stress-valued
        constant of the law by f exactly; a law whose index reads other quantities
        (``stretch``, ``volume_increment``) must give an integer.
    modes
        initiation criteria only: names of the failure modes the criterion tells
        apart (e.g. fibre tension, matrix tension); empty: one mode, named after the
        law. The mode that started each bond's damage is recorded (docs/architecture.md §6.4).
    mode
        initiation criteria with ``modes`` only: the jitted ``mode(q, params) -> int``
        kernel (module level, ``@jit``), 1-based into ``modes``; None for one mode.
    per_body
        ``compile`` takes a second argument, the ``BodyLattice`` of the body the law
        damages, for parameters that depend on the particle spacing (a characteristic
        length); the kernel is the same, so this costs nothing per bond.
    """

    name: str
    config: type[BaseModel]
    compile: Callable[[BaseModel], tuple[Callable, np.ndarray]]
    needs: frozenset[str] | Callable[[BaseModel], frozenset[str]] = frozenset()
    state_size: int = 0
    needs_axes: bool = False
    monotone: bool = False
    row_bound: Callable | None = None
    strength_exponent: int | None = 1
    modes: tuple[str, ...] = ()
    mode: Callable | None = None
    per_body: bool = False
    kind: ClassVar[str] = ""

    def needs_of(self, config: BaseModel) -> frozenset[str]:
        """The quantities this law reads when configured by ``config``."""
        return frozenset(self.needs(config) if callable(self.needs) else self.needs)

    def compile_for(self, config: BaseModel, body: "BodyLattice") -> tuple[Callable, np.ndarray]:
        """The kernel and parameters for one body: ``compile(config, body)`` for a law
        with ``per_body``, ``compile(config)`` for any other."""
        return self.compile(config, body) if self.per_body else self.compile(config)


@dataclass(frozen=True)
class BodyLattice:
    """What a ``per_body`` law's ``compile`` learns of the body it damages."""

    spacing: float  # the body's particle spacing (m)
    dimension: int  # of the scene: 1, 2 or 3
    # the modes of the body's initiation criterion, in the order ``Q.MODE`` numbers them
    # from 1, for a growth law with parameters per mode
    modes: tuple[str, ...] = ()


class InitiationCriterion(Law):
    kind = "initiation"


class GrowthLaw(Law):
    kind = "growth"


class VisibilityRule(Law):
    kind = "visibility"


@hookspec
def register_initiation_criteria(register: Callable[[InitiationCriterion], None]) -> None:
    """Register damage initiation criteria.

    Called once when the registry loads. Call ``register(InitiationCriterion(...))``
    for each criterion; its kernel is ``criterion(q, params) -> float``, a failure
    index where >= 1 starts damage on the bond. Declare ``strength_exponent`` (how
    the index scales with the stress; weak spots and scatter rely on it) and, for a
    criterion with several failure modes, ``modes`` and the ``mode`` kernel.
    """


@hookspec
def register_growth_laws(register: Callable[[GrowthLaw], None]) -> None:
    """Register damage growth laws.

    Called once when the registry loads. Call ``register(GrowthLaw(...))`` for each
    law; its kernel is ``growth(q, params, state, damage) -> float``, the new damage
    of a bond that is damaging, with ``state`` its ``state_size`` floats.
    """


@hookspec
def register_visibility_rules(register: Callable[[VisibilityRule], None]) -> None:
    """Register bond-break visibility rules (the paper's multiple-bond-break criteria).

    Called once when the registry loads. Call ``register(VisibilityRule(...))`` for
    each rule; its kernel is ``visibility(directions, lengths, failed, params, out)``,
    run for a particle when one of its bonds has just reached damage 1.
    """


@hookspec
def register_materials(register: Callable) -> None:
    """Register material models.

    Called once when the registry loads. Call ``register(MaterialModel(...))``
    (sphdmg.materials.base) for each model: its deck config, its stress kernel
    ``stress(i, mat, F, Fdot, dt, axes, stiffness, params, deviator, state, sigma,
    sound_speed, stored_energy, P, work)``, a module-level ``@jit(inline=True)`` function
    that the deformation pass compiles in, and how a deck material becomes its
    stiffness and parameter row.
    """


# What a plugin needs besides the hooks, so that it imports this module only:
# the project's jit decorator (kernels are cached on disk like the core's), the
# field types that read units from decks ("1.2 GPa"), and math for bond loops.
from ._jit import jit  # noqa: E402
from .core.powers import two_thirds_power  # noqa: E402
from .deck.models import Model as Config  # noqa: E402  (extra="forbid")
from .deck.models import Real, by_mode, quantity  # noqa: E402
from .materials.base import MaterialModel  # noqa: E402

__all__ = ["hookimpl", "hookspec", "Q", "QUANTITIES", "Law", "InitiationCriterion", "GrowthLaw",
           "VisibilityRule", "MaterialModel", "jit", "Config", "Real", "quantity", "by_mode", "two_thirds_power"]
