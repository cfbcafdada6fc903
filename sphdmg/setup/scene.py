"""Deck -> scene: particles of every body, mirror ghosts, bonds, constraints.

The scene is plain arrays (struct of arrays) that the core kernels take as
they are. Real particles come first, body by body; ghosts (images across
symmetry planes) follow, so a kernel loops over ``range(n)`` for the real ones
and reads ghosts as neighbours only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..deck import models as m
from ..deck.load import DeckError
from ..core.kernel import reference_bond_weights
from ..materials import kernels as material_kernels
from ..materials import models as material_models
from . import geometry as geo
from .neighbours import damage_partners, reference_bonds, pair_slabs, reverse_bonds
from .surface import SurfaceOperator, surface_operator
from .laws import failure_mode_names, particles_weighing_damage, strength_factors

SPRING_SAFETY = 0.5  # fraction of 2 / omega of a penalty spring taken as its time-step bound


LOAD_CELL, BODY_GAUGE = -1, -2  # Gauge.particle of the gauges that record a set of particles


@dataclass
class Gauge:
    """A particle gauge records `particle`. A body gauge (`particle` -2) records, for
    each quantity, over the body's particles `grip[k]`: the sum of force along
    `axis[k]`, or the mass-weighted mean of v or x. A load cell (`particle` -1) records, for
    each quantity of `record` in turn, over the particles `grip[k]`: force_<a> the sum
    of -force along `axis[k]` (the reaction of a grip that holds its velocity
    constant), displacement_<a> the mean of x - `reference[k]`, both times
    `outward[k]`, +1 or -1, so that they are positive away from the body."""

    name: str
    particle: int
    record: list[str]
    grip: list[np.ndarray] = field(default_factory=list)
    axis: list[int] = field(default_factory=list)
    outward: list[float] = field(default_factory=list)
    reference: list[np.ndarray] = field(default_factory=list)


@dataclass
class Scene:
    dim: int
    n: int  # real particles
    body_names: list[str]
    X: np.ndarray  # (n_total, 3) reference positions, ghosts included
    volume: np.ndarray  # (n_total,)
    h: np.ndarray  # (n_total,) smoothing length
    body: np.ndarray  # (n_total,) int32
    mass: np.ndarray  # (n,)
    velocity: np.ndarray  # (n, 3) initial
    material: np.ndarray  # (n_total,) index into stiffness
    stiffness: np.ndarray  # (n_materials, 6, 6) in material axes
    model: np.ndarray  # (n_materials,) int64, the index of the material's kernel in `stress_kernels`
    params: np.ndarray  # (n_materials, longest row) the models' parameter rows (MaterialModel.parameters)
    rate_form: np.ndarray  # (n_materials,) bool, the model keeps material_state (MaterialModel.rate_form)
    stress_kernels: tuple  # the material table's kernels, which the deformation pass dispatches on (core.kinematics)
    axes: np.ndarray  # (n_total, 3, 3) rows a, b, c
    ply: np.ndarray  # (n_total,) int32 ply of a laminate's particles, -1 elsewhere, a ghost its source's; empty without laminates
    wave_speed: np.ndarray  # (n_total,) largest longitudinal speed of the material
    density: np.ndarray  # (n_total,) reference density
    hourglass_modulus: np.ndarray  # (n_total,)
    offsets: np.ndarray  # (n + 1,) CSR over real particles
    neighbours: np.ndarray  # (n_bonds,) uint32, may point at ghosts
    reverse: np.ndarray  # (n_bonds,) index of bond ji for bond ij, -1 when j is a ghost
    damage_partner: np.ndarray  # (n_bonds,) the bond sharing bond k's damage: its reverse, or its mirror image across symmetry planes
    upper: np.ndarray  # (n,) first bond of row i to a j > i (core.forces computes each pair once)
    slab_width: int  # rows this far apart share no pair (neighbours.pair_slabs)
    gradient_weight: np.ndarray  # (n_bonds,) float32, grad_i W_ij = gradient_weight X_ij (core.kernel)
    hourglass_weight: np.ndarray  # (n_bonds,) float32 W_ij / |X_ij|^2; empty without hourglass control
    ghost_source: np.ndarray  # (n_ghost,) real particle each ghost mirrors
    ghost_R: np.ndarray  # (n_ghost, 3, 3)
    ghost_t: np.ndarray  # (n_ghost, 3)
    constraint_index: np.ndarray
    constraint_mask: np.ndarray
    constraint_value: np.ndarray
    contact_candidates: np.ndarray  # particles (real and ghost) of bodies that can touch
    contact_allowed: np.ndarray  # (n_bodies, n_bodies) bool
    contact_distance: np.ndarray  # (n_bodies, n_bodies)
    contact_stiffness: np.ndarray  # (n_bodies, n_bodies)
    contact_dt: float  # time-step bound from the stiffest contact spring (with SPRING_SAFETY), contact_springs at once
    contact_layered: np.ndarray  # (n_bodies, n_bodies) bool: the pair touches by surface points (setup.surface)
    surface: SurfaceOperator  # the surface points of the layered bodies' particles
    # c_i, 1 for the particles (and ghosts) of bodies whose F and L weight a bond by its
    # damage (the damage block's `kinematics: damaged`), else 0; n_total rows, which the
    # kernels read unchecked (setup.laws.particles_weighing_damage)
    weighs_damage: np.ndarray
    gauges: list[Gauge] = field(default_factory=list)
    # the damage blocks' strength factor of each particle (setup.laws.strength_factors; a ghost its image's),
    # empty when no body has weak spots or scatter; and the names of the failure modes the run records, 1-based
    strength: np.ndarray = field(default_factory=lambda: np.zeros(0))
    failure_modes: tuple = ()

    @property
    def n_total(self) -> int:
        return len(self.X)

    @property
    def n_bonds(self) -> int:
        return len(self.neighbours)


def _material_data(model, material) -> tuple[np.ndarray, float, float, float]:
    """(stiffness C, density, longitudinal wave speed bound, hourglass modulus).

    For a rate-form material C is the isotropic stiffness of its initial elastic
    response (K from the EOS, G): it gives the wave speed and the contact and
    hourglass moduli, not the stress."""
    C = model.stiffness(material)
    c = np.sqrt(np.max(np.diag(C)[:3]) / material.density)
    return C, material.density, c, model.hourglass_modulus(material)


def _initial_velocity(body: m.Body, X: np.ndarray, dim: int) -> np.ndarray:
    v = np.zeros((len(X), 3))
    spec = body.velocity
    if isinstance(spec, list):
        v[:, :dim] = spec
    elif isinstance(spec, m.LinearVelocity):
        lo, hi = geo.bounds(body.geometry, dim)
        a = spec.axis
        s = (X[:, a] - lo[a]) / (hi[a] - lo[a])
        comp = spec.axis if spec.component is None else spec.component
        v[:, comp] = spec.from_ + s * (spec.to - spec.from_)
    elif isinstance(spec, m.CantileverModeVelocity):
        from ..analysis.plate import cantilever_mode

        x = (X[:, spec.axis] - spec.clamp) / spec.length
        v[:, spec.component] = spec.tip_velocity * cantilever_mode(x)
    return v


def _reflection(point, normal, dim):
    n = np.zeros(3)
    n[:dim] = m.unit_vector(np.array(normal, float))  # deck.checks refuses a normal without a direction
    p = np.zeros(3)
    p[:dim] = point
    R = np.eye(3) - 2.0 * np.outer(n, n)
    with np.errstate(all="ignore"):  # a plane far out overflows its offset, but mirrors no particle
        return R, 2.0 * (p @ n) * n, p, n


def build_scene(deck: m.Deck) -> Scene:
    dim = deck.dimension
    names = list(deck.bodies)
    material_names = list(deck.materials)
    table = material_models()
    models = [table[deck.materials[k].model] for k in material_names]
    mat_data = [_material_data(x, deck.materials[k]) for x, k in zip(models, material_names)]

    X, V, H, B, MAT, AX, VEL = [], [], [], [], [], [], []
    for b, name in enumerate(names):
        body = deck.bodies[name]
        pos, vol = geo.lattice(body.geometry, body.spacing, dim)
        k = material_names.index(body.material)
        if isinstance(body.geometry, m.Laminate):
            axes = geo.ply_axes(body.geometry, pos)
        elif body.axes is not None:
            a = np.array(body.axes.a, float)
            a /= np.linalg.norm(a)
            bb = np.array(body.axes.b, float)
            bb /= np.linalg.norm(bb)
            axes = np.broadcast_to(np.stack([a, bb, np.cross(a, bb)]), (len(pos), 3, 3))
        else:
            axes = np.broadcast_to(np.eye(3), (len(pos), 3, 3))
        X.append(pos)
        V.append(vol)
        H.append(np.full(len(pos), deck.kernel.h_factor * vol[0] ** (1.0 / dim)))
        B.append(np.full(len(pos), b, np.int32))
        MAT.append(np.full(len(pos), k, np.int32))
        AX.append(np.array(axes))
        with np.errstate(all="ignore"):  # a mode shape far beyond its length overflows: refused just below
            VEL.append(_initial_velocity(body, pos, dim))
        if not np.all(np.isfinite(VEL[-1])):
            raise DeckError([(f"bodies.{name}.velocity", "the initial velocity is not finite at some particles; "
                              "expected a field with finite values over the body")])
    X, volume, h, body_id = np.concatenate(X), np.concatenate(V), np.concatenate(H), np.concatenate(B)
    material, axes, velocity = np.concatenate(MAT), np.concatenate(AX), np.concatenate(VEL)
    keep = _modelled_side(deck, X, h, body_id, names)
    X, volume, h, body_id, material, axes, velocity = (a[keep] for a in (X, volume, h, body_id, material, axes, velocity))
    n = len(X)
    density = np.array([d[1] for d in mat_data])
    mass = volume * density[material]

    ghost_source, ghost_R, ghost_t = _ghosts(deck, X, h, body_id)
    if len(ghost_source):
        X = np.concatenate([X, np.einsum("gab,gb->ga", ghost_R, X[ghost_source]) + ghost_t])
        volume = np.concatenate([volume, volume[ghost_source]])
        h = np.concatenate([h, h[ghost_source]])
        body_id = np.concatenate([body_id, body_id[ghost_source]])
        material = np.concatenate([material, material[ghost_source]])
        axes = np.concatenate([axes, np.einsum("gab,gcb->gca", ghost_R, axes[ghost_source])])

    ply = _plies(deck, names, X, body_id, n, ghost_source)
    offsets, neighbours = reference_bonds(X, h, body_id, n)
    _check_bonded(offsets, body_id, names)
    reverse = reverse_bonds(offsets, neighbours, n)
    damage_partner = damage_partners(offsets, neighbours, reverse, n, ghost_source, ghost_R, ghost_t)
    upper, slab_width = pair_slabs(offsets, neighbours, n)
    gradient_weight = np.empty(len(neighbours), np.float32)
    hourglass_weight = np.empty(len(neighbours) if deck.hourglass.coefficient > 0 else 0, np.float32)
    reference_bond_weights(X, offsets, neighbours, h, dim, n, gradient_weight, hourglass_weight)

    stiffness = np.array([d[0] for d in mat_data])
    materials = [deck.materials[k] for k in material_names]
    stress_kernels = material_kernels(table)
    model = np.array([stress_kernels.index(x.kernel) for x in models], np.int64)
    rows = [np.asarray(x.parameters(y), float) for x, y in zip(models, materials)]
    params = np.zeros((len(rows), max(len(r) for r in rows)))
    for k, r in enumerate(rows):
        params[k, : len(r)] = r
    rate_form = np.array([x.rate_form for x in models], bool)
    wave = np.array([d[2] for d in mat_data])[material]
    hg_modulus = np.array([d[3] for d in mat_data])[material]

    ci, cm, cv = _constraints(deck, X[:n], body_id[:n], names)
    layered_bodies = np.zeros(len(names), bool)
    for c in deck.contact:
        if c.surface == "layers":
            layered_bodies[[names.index(x) for x in c.bodies]] = True
    surface = surface_operator(X, volume, h, offsets, neighbours, gradient_weight, dim, n, ghost_source, ghost_R,
                               layered_bodies[body_id[:n]])
    contact = _contact(deck, names, body_id, volume, mass, mat_data, material_names, surface.gain)
    gauges = _gauges(deck, X[:n], body_id[:n], names)
    return Scene(dim=dim, n=n, body_names=names, X=np.ascontiguousarray(X), volume=volume, h=h, body=body_id,
                 mass=mass, velocity=velocity, material=material, stiffness=stiffness, model=model, params=params,
                 rate_form=rate_form, stress_kernels=stress_kernels, axes=np.ascontiguousarray(axes), ply=ply,
                 wave_speed=wave, density=density[material], hourglass_modulus=hg_modulus, offsets=offsets, neighbours=neighbours, reverse=reverse,
                 damage_partner=damage_partner,
                 upper=upper, slab_width=slab_width,
                 gradient_weight=gradient_weight, hourglass_weight=hourglass_weight,
                 ghost_source=ghost_source, ghost_R=ghost_R, ghost_t=ghost_t,
                 constraint_index=ci, constraint_mask=cm, constraint_value=cv, gauges=gauges, **contact, surface=surface,
                 strength=strength_factors(deck, X[:n], body_id[:n], names, ghost_source),
                 failure_modes=failure_mode_names(deck),
                 weighs_damage=particles_weighing_damage(deck, body_id[:n], names, ghost_source))


def _plies(deck: m.Deck, names, X, body_id, n, ghost_source) -> np.ndarray:
    """Each particle's ply (geometry.ply_index), -1 outside laminates; no rows at all
    when no body is a laminate, so such a scene writes no ply dataset."""
    laminates = [b for b, name in enumerate(names) if isinstance(deck.bodies[name].geometry, m.Laminate)]
    if not laminates:
        return np.zeros(0, np.int32)
    ply = np.full(len(X), -1, np.int32)
    for b in laminates:
        rows = np.nonzero(body_id[:n] == b)[0]
        ply[rows] = geo.ply_index(deck.bodies[names[b]].geometry, X[rows])
    ply[n:] = ply[ghost_source]
    return ply


def _modelled_side(deck: m.Deck, X, h, body_id, names) -> np.ndarray:
    """A symmetry plane's normal points into the modelled half: particles behind it
    are cut away, so a quarter model can be given as the whole sphere or cylinder.
    A plane that cuts away a whole body is an error: the body would have no particles."""
    keep = np.ones(len(X), bool)
    for k, bnd in enumerate(deck.boundaries):
        if isinstance(bnd, m.Symmetry):
            _, _, p, nrm = _reflection(bnd.point, bnd.normal, deck.dimension)
            with np.errstate(all="ignore"):  # a plane far out: inf distances keep or cut as their sign says
                d = (X - p) @ nrm
            if np.any(np.abs(d) < 1e-9 * h):
                raise DeckError([(f"boundaries.{k}.point", "particles lie on this symmetry plane: put it on a face "
                                  "of the particle lattice (half a spacing from the nearest particles)")])
            before = np.bincount(body_id[keep], minlength=len(names))
            keep &= d > 0.0
            after = np.bincount(body_id[keep], minlength=len(names))
            gone = [names[b] for b in range(len(names)) if before[b] and not after[b]]
            if gone:
                raise DeckError([(f"boundaries.{k}.normal", f"this symmetry plane cuts away every particle of body "
                                  f"'{gone[0]}'; expected the normal to point into the modelled half, where the body is")])
    return keep


def _check_bonded(offsets, body_id, names):
    """Every real particle needs a neighbour of its body: a particle without one has no
    deformation gradient, and a body of one particle has no bonds at all."""
    lonely = np.nonzero(np.diff(offsets) == 0)[0]
    if len(lonely):
        name = names[body_id[lonely[0]]]
        count = int(np.count_nonzero(body_id[: len(offsets) - 1] == body_id[lonely[0]]))
        raise DeckError([(f"bodies.{name}.spacing", f"{len(lonely)} particle(s) of body '{name}' ({count} in all) have "
                          f"no neighbour within the kernel support: expected a spacing that puts several particles "
                          f"across the body")])


def _ghosts(deck: m.Deck, X, h, body_id):
    """Images of the particles within the kernel support of each symmetry plane.

    Planes are taken in turn and ghosts are mirrored again by later planes, so the
    corner of two planes gets its doubly-mirrored images too.
    """
    dim = deck.dimension
    src = list(range(len(X)))
    Rs = [np.eye(3)] * len(X)
    ts = [np.zeros(3)] * len(X)
    pos = list(X)
    for k, bnd in enumerate(deck.boundaries):
        if not isinstance(bnd, m.Symmetry):
            continue
        R, t, p, nrm = _reflection(bnd.point, bnd.normal, dim)
        P = np.array(pos)
        d = (P - p) @ nrm
        near = np.nonzero(np.abs(d) < 2.0 * h[np.array(src)])[0]
        for q in near:
            s = src[q]
            pos.append(R @ pos[q] + t)
            Rs.append(R @ Rs[q])
            ts.append(R @ ts[q] + t)
            src.append(s)
    n = len(X)
    if len(src) == n:
        return np.zeros(0, np.int64), np.zeros((0, 3, 3)), np.zeros((0, 3))
    return np.array(src[n:], np.int64), np.array(Rs[n:]), np.array(ts[n:])



def _region_members(region: m.Region, X, dim):
    lo = np.array(region.min, float)
    hi = np.array(region.max, float)
    return np.all((X[:, :dim] >= lo) & (X[:, :dim] <= hi), axis=1)


def _held_particles(bnd, X, body_id, names, dim) -> np.ndarray:
    """The real particles a fixed or velocity boundary holds."""
    sel = _region_members(bnd.region, X, dim)
    if bnd.body is not None:
        sel &= body_id == names.index(bnd.body)
    return np.nonzero(sel)[0]


def _held_components(bnd) -> list[int]:
    if isinstance(bnd, m.Fixed):
        return [0, 1, 2]
    return [a for a, comp in enumerate(bnd.velocity) if comp is not None]


def _constraints(deck: m.Deck, X, body_id, names):
    dim = deck.dimension
    index, mask, value = [], [], []
    for k, bnd in enumerate(deck.boundaries):
        if isinstance(bnd, m.Symmetry):
            continue
        idx = _held_particles(bnd, X, body_id, names, dim)
        if len(idx) == 0:
            raise DeckError([(f"boundaries.{k}.region", "selects no particle")])
        msk = np.zeros((len(idx), 3), bool)
        val = np.zeros((len(idx), 3))
        if isinstance(bnd, m.Fixed):
            msk[:, :] = True
        else:
            for a, comp in enumerate(bnd.velocity):
                if comp is not None:
                    msk[:, a] = True
                    val[:, a] = comp
        index.append(idx)
        mask.append(msk)
        value.append(val)
    if not index:
        return np.zeros(0, np.int64), np.zeros((0, 3), bool), np.zeros((0, 3))
    return np.concatenate(index), np.concatenate(mask), np.concatenate(value)


def contact_springs(dim: int) -> int:
    """Contacts one particle of a flat face presses at once; the time step is scaled
    down at run time where rubble gives a particle more."""
    return 2 ** (dim - 1)


def _contact(deck: m.Deck, names, body_id, volume, mass, mat_data, material_names, surface_gain):
    dim = deck.dimension
    nb = len(names)
    allowed = np.zeros((nb, nb), bool)
    layered = np.zeros((nb, nb), bool)
    distance = np.zeros((nb, nb))
    stiffness = np.zeros((nb, nb))
    spacing = np.array([volume[np.argmax(body_id == b)] ** (1.0 / dim) for b in range(nb)])
    cell_volume = spacing**dim
    modulus = np.empty(nb)
    for b, name in enumerate(names):
        C = mat_data[material_names.index(deck.bodies[name].material)][0]
        modulus[b] = np.max(np.diag(C)[:3])
    dt = np.inf
    pairs = [([names.index(x) for x in c.bodies], c.distance_factor, c.stiffness_factor, False, f"contact.{k}",
              c.surface == "layers") for k, c in enumerate(deck.contact)]
    # a body that can break touches its own fragments, particle on particle
    pairs += [([b], 1.0, 1.0, True, f"bodies.{name}.damage", False) for b, name in enumerate(names)
              if getattr(deck.bodies[name], "damage", None)]
    for ids, distance_factor, stiffness_factor, itself, where, on_surface in pairs:
        for a in ids:
            for b in ids:
                if a == b and not itself:
                    continue
                rc = distance_factor * 0.5 * (spacing[a] + spacing[b])
                # the stiffness of one spacing of the softer body, over the contact face of the smaller particle
                face = min(cell_volume[a], cell_volume[b]) ** ((dim - 1) / dim)
                with np.errstate(all="ignore"):  # a stiffness beyond float range is refused below
                    k = stiffness_factor * min(modulus[a], modulus[b]) * face / rc
                allowed[a, b] = True
                layered[a, b] = on_surface
                distance[a, b] = rc
                stiffness[a, b] = k
                m_min = min(mass[body_id[: len(mass)] == a].min(), mass[body_id[: len(mass)] == b].min())
                springs = contact_springs(dim)
                with np.errstate(all="ignore"):
                    # a surface point moves as sum_j w_j x_j: its spring acts on the particles as one
                    # sum_j w_j^2 times stiffer
                    omega = np.sqrt(springs * k * (surface_gain if on_surface else 1.0) * 2.0 / m_min)
                    pair_dt = SPRING_SAFETY * 2.0 / omega
                if not pair_dt > 0:  # a spring so stiff its time step is 0: the run could never advance
                    field = f"{where}.stiffness_factor" if where.startswith("contact") else where
                    raise DeckError([(field, f"the contact spring between '{names[a]}' and '{names[b]}' is too "
                                      f"stiff to integrate (time step {pair_dt:g} s); expected a smaller stiffness")])
                dt = min(dt, pair_dt)
    candidates = np.nonzero(np.any(allowed, axis=1)[body_id])[0].astype(np.int64)
    return dict(contact_candidates=candidates, contact_allowed=allowed, contact_distance=distance,
                contact_stiffness=stiffness, contact_dt=float(dt), contact_layered=layered)


def _load_cell(deck: m.Deck, name: str, g: m.LoadCell, X, body_id, names) -> Gauge:
    """The index arrays a load cell sums over, built once (deck.checks has refused a
    boundary that is not a grip and a force component it leaves free)."""
    dim, k = deck.dimension, g.boundary
    held = _held_particles(deck.boundaries[k], X, body_id, names, dim)
    # the grip's side of its bodies: a spacing apart at least, or it counts as centred
    bodies = np.isin(body_id, np.unique(body_id[held]))
    spacing = max(deck.bodies[names[b]].spacing for b in np.unique(body_id[held]))
    offset = X[held, :dim].mean(axis=0) - X[bodies, :dim].mean(axis=0)
    gauge = Gauge(name, LOAD_CELL, list(g.record))
    for quantity in g.record:
        kind, axis = quantity.split("_")
        a = "xyz".index(axis)
        particles = held
        if kind == "force":
            # a particle held on this component by a later boundary too takes that one's
            # velocity (core.boundaries applies them in order): its reaction is the later one's
            later = [_held_particles(b, X, body_id, names, dim) for b in deck.boundaries[k + 1:]
                     if not isinstance(b, m.Symmetry) and a in _held_components(b)]
            if later:
                particles = np.setdiff1d(held, np.concatenate(later))
            if not len(particles):
                raise DeckError([(f"gauges.{name}.boundary", f"every particle of boundary {k} is also held along "
                                  f"{axis} by a later boundary, which sets its velocity: this grip applies no force "
                                  f"along {axis}")])
        gauge.grip.append(np.ascontiguousarray(particles, np.int64))
        gauge.axis.append(a)
        gauge.outward.append(-1.0 if offset[a] < -0.5 * spacing else 1.0)
        gauge.reference.append(X[particles, a].copy())
    return gauge


def _gauges(deck: m.Deck, X, body_id, names):
    dim = deck.dimension
    out = []
    for name, g in deck.gauges.items():
        if isinstance(g, m.LoadCell):
            out.append(_load_cell(deck, name, g, X, body_id, names))
            continue
        members = np.nonzero(body_id == names.index(g.body))[0]
        if isinstance(g, m.BodyGauge):
            axes = ["xyz".index(q.split("_")[1]) for q in g.record]
            out.append(Gauge(name, BODY_GAUGE, list(g.record), grip=[members] * len(axes), axis=axes))
            continue
        d = np.linalg.norm(X[members, :dim] - np.array(g.at, float), axis=1)
        out.append(Gauge(name, int(members[np.argmin(d)]), list(g.record)))
    return out
