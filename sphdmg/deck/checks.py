"""Checks across fields of a parsed deck; each issue names the field at fault."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from . import models as m


def _vector_issues(deck: m.Deck) -> list[tuple[str, str]]:
    dim = deck.dimension
    issues = []

    def need(path, vec, n=dim):
        if vec is not None and len(vec) != n:
            issues.append((path, f"expected {n} component{'s' if n > 1 else ''} (dimension {dim}), got {len(vec)}"))

    for name, body in deck.bodies.items():
        g, p = body.geometry, f"bodies.{name}.geometry"
        if isinstance(g, m.Cylinder):
            if dim != 3:
                issues.append((f"{p}.type", f"a cylinder needs dimension 3, the deck has {dim}"))
            need(f"{p}.start", g.start, 3)
            need(f"{p}.end", g.end, 3)
            if len(g.start) == len(g.end) == 3 and np.allclose(g.start, g.end):
                issues.append((f"{p}.end", "the cylinder axis has zero length"))
        for field in ("min", "max", "center"):
            if hasattr(g, field):
                need(f"{p}.{field}", getattr(g, field))
        if isinstance(g, (m.Box, m.Laminate)) and len(g.min) == len(g.max) == dim:
            for k in range(dim):
                if g.max[k] <= g.min[k]:
                    issues.append((f"{p}.max", f"max must exceed min in every component (component {k})"))
        if isinstance(g, m.Laminate):
            if g.normal_axis >= dim or g.reference_axis >= dim or g.normal_axis == g.reference_axis:
                issues.append((f"{p}.normal_axis", "normal_axis and reference_axis must be two different axes of the deck's dimension"))
            elif len(g.min) == len(g.max) == dim:
                thickness = g.max[g.normal_axis] - g.min[g.normal_axis]
                stack = len(g.stacking) * g.ply_thickness
                if abs(thickness - stack) > 1e-6 * stack:
                    issues.append((f"{p}.max", f"the laminate is {thickness:g} m thick along axis {g.normal_axis} but "
                                   f"{len(g.stacking)} plies x {g.ply_thickness:g} m = {stack:g} m"))
                else:
                    issues += _ply_layer_issues(f"bodies.{name}.spacing", g, body.spacing)
        v = body.velocity
        if isinstance(v, list):
            need(f"bodies.{name}.velocity", v)
        elif isinstance(v, m.LinearVelocity):
            for field in ("axis", "component"):
                k = getattr(v, field)
                if k is not None and k >= dim:
                    issues.append((f"bodies.{name}.velocity.{field}", f"must be below the dimension {dim}, got {k}"))
    for k, b in enumerate(deck.boundaries):
        p = f"boundaries.{k}"
        if isinstance(b, m.Symmetry):
            need(f"{p}.point", b.point)
            need(f"{p}.normal", b.normal)
            if len(b.normal) == dim and m.unit_vector(np.array(b.normal, float)) is None:
                issues.append((f"{p}.normal", "the normal must be non-zero"))
        else:
            need(f"{p}.region.min", b.region.min)
            need(f"{p}.region.max", b.region.max)
        if isinstance(b, m.PrescribedVelocity):
            need(f"{p}.velocity", b.velocity)
    for name, g in deck.gauges.items():
        if isinstance(g, m.Gauge):
            need(f"gauges.{name}.at", g.at)
    return issues


def _ply_layer_issues(path: str, laminate: m.Laminate, spacing: float) -> list[tuple[str, str]]:
    """Every ply needs the same whole number of particle layers, at least one: a ply
    without a layer is missing from the body, and plies of unequal layers weigh their
    angles unequally, so the laminate would not have its stacking's stiffness."""
    from ..setup.geometry import ply_layers

    plies, layers = len(laminate.stacking), ply_layers(laminate, spacing)
    if not layers <= MAX_COORDINATE_SPACINGS or layers % plies == 0:  # too many layers to count: _range_issues
        return []
    layers = int(layers)
    t = laminate.ply_thickness
    fits = f"expected a spacing of {t:g} m (one layer a ply) or {t / 2:g} m (two)"
    if layers < plies:
        return [(path, f"{spacing:g} m makes {layers} particle layer{'s' if layers > 1 else ''} across the "
                       f"{plies} plies of the laminate: some plies would have none; {fits}")]
    return [(path, f"{spacing:g} m makes {layers} particle layers across the {plies} plies of the laminate: plies "
                   f"would hold unequal numbers of layers and weigh unequally; {fits}")]


def cross_check(deck: m.Deck, base_dir: Path, max_particles: int | None = None) -> list[tuple[str, str]]:
    """The issues of a parsed deck; `max_particles` bounds its particles (limits.py:
    default, what fits in memory, or the command's --max-particles)."""
    from ..materials import models as material_models
    from ..setup.geometry import contains, smallest_extent
    from .limits import resource_issues

    issues = _vector_issues(deck) + _weak_spot_vector_issues(deck) + _per_mode_issues(deck)
    if issues:
        return issues  # shapes are wrong: the geometric checks below would only repeat it
    issues = _range_issues(deck)
    if issues:
        return issues  # extents or masses beyond float range: every later check would compute with inf
    if deck.time.cfl * deck.kernel.h_factor > 1.0:
        # dt = cfl h / c: past one spacing's wave transit a step outruns the stencil (docs/decisions.md, Stability)
        issues.append(("time.cfl", f"expected at most 1 / kernel.h_factor = {1 / deck.kernel.h_factor:.3g} with "
                                   f"h_factor {deck.kernel.h_factor:g}, got {deck.time.cfl:g}"))
    dim = deck.dimension
    materials = ", ".join(deck.materials)
    table = material_models()
    with_axes = " or ".join(name for name, model in table.items() if model.needs_axes)
    bodies = ", ".join(deck.bodies)

    for name, body in deck.bodies.items():
        p = f"bodies.{name}"
        material = deck.materials.get(body.material)
        if material is None:
            issues.append((f"{p}.material", f"unknown material '{body.material}'; defined: {materials}"))
        extent = smallest_extent(body.geometry, dim)
        if body.spacing > extent:
            issues.append((f"{p}.spacing", f"{body.spacing:g} m is larger than the body (smallest extent {extent:g} m)"))
        orthotropic = material is not None and table[material.model].needs_axes
        if isinstance(body.geometry, m.Laminate) and material is not None and not orthotropic:
            issues.append((f"{p}.material", f"a laminate needs an {with_axes} material, '{body.material}' is {material.model}"))
        if orthotropic and body.axes is None and not isinstance(body.geometry, m.Laminate):
            issues.append((f"{p}.axes", f"material '{body.material}' is orthotropic: give the material axes a and b"))
        issues += _damage_issues(p, body)

    def body_ref(path, name):
        if name is not None and name not in deck.bodies:
            issues.append((path, f"unknown body '{name}'; defined: {bodies}"))
            return False
        return name is not None

    for k, c in enumerate(deck.contact):
        for j, name in enumerate(c.bodies):
            body_ref(f"contact.{k}.bodies.{j}", name)
    for k, b in enumerate(deck.boundaries):
        if not isinstance(b, m.Symmetry):
            body_ref(f"boundaries.{k}.body", b.body)
    for name, g in deck.gauges.items():
        if isinstance(g, m.BodyGauge):
            body_ref(f"gauges.{name}.body", g.body)
        if isinstance(g, m.Gauge) and body_ref(f"gauges.{name}.body", g.body):
            body = deck.bodies[g.body]
            if not contains(body.geometry, np.array(g.at, float), dim, tol=0.5 * body.spacing)[0]:
                issues.append((f"gauges.{name}.at", f"{list(g.at)} is outside body '{g.body}'"))

    issues += _load_cell_issues(deck)
    issues += _output_issues(deck.output.file, base_dir)
    if not issues:
        # before _overlaps, which builds lattices: a deck too large for memory stops here
        issues += resource_issues(deck, max_particles)
    if not issues:
        issues += _overlaps(deck)
    return issues


def _load_cell_issues(deck: m.Deck) -> list[tuple[str, str]]:
    """A load cell needs a grip: a fixed or velocity boundary that holds every
    component whose force it records, within the deck's dimension; `area` and `length`
    come as a pair (the stress-strain curve needs both)."""
    dim, issues = deck.dimension, []
    grips = [k for k, b in enumerate(deck.boundaries) if not isinstance(b, m.Symmetry)]
    grip_list = ", ".join(map(str, grips)) or "none: the deck has no fixed or velocity boundary"
    for name, g in deck.gauges.items():
        if not isinstance(g, m.LoadCell):
            continue
        p = f"gauges.{name}"
        if g.boundary >= len(deck.boundaries):
            issues.append((f"{p}.boundary", f"expected the index of a fixed or velocity boundary ({grip_list}), got "
                           f"{g.boundary}; the deck has {len(deck.boundaries)} boundar"
                           f"{'y' if len(deck.boundaries) == 1 else 'ies'}"))
            continue
        grip = deck.boundaries[g.boundary]
        if isinstance(grip, m.Symmetry):
            issues.append((f"{p}.boundary", f"boundary {g.boundary} is a symmetry plane, which holds no particle; "
                           f"expected the index of a fixed or velocity boundary ({grip_list})"))
            continue
        for j, quantity in enumerate(g.record):
            kind, axis = quantity.split("_")
            a = "xyz".index(axis)
            if a >= dim:
                issues.append((f"{p}.record.{j}", f"expected a component of the deck's dimension {dim} "
                               f"({', '.join(f'{kind}_{c}' for c in 'xyz'[:dim])}), got '{quantity}'"))
            elif kind == "force" and isinstance(grip, m.PrescribedVelocity) and grip.velocity[a] is None:
                issues.append((f"{p}.record.{j}", f"boundary {g.boundary} leaves component {axis} free (its velocity "
                               f"is null there), so it applies no force along {axis}; expected a force component "
                               f"the boundary holds"))
        for given, missing in (("area", "length"), ("length", "area")):
            if getattr(g, given) is not None and getattr(g, missing) is None:
                issues.append((f"{p}.{missing}", f"required with {given}: the stress-strain curve needs both the "
                               f"section area and the gauge length"))
    return issues


# coordinates / spacing beyond this leave float64 too few digits to place particles apart
MAX_COORDINATE_SPACINGS = 1e12


def _range_issues(deck: m.Deck) -> list[tuple[str, str]]:
    """Numbers each valid alone that overflow together: an extent max - min beyond
    float range, coordinates so far from the origin that neighbouring particles
    round to one position, a particle mass or wave speed that is not a finite
    positive number."""
    from ..materials import models as material_models
    from ..setup.geometry import bounds

    dim, issues = deck.dimension, []
    table = material_models()
    with np.errstate(all="ignore"):
        for name, material in deck.materials.items():
            try:
                C = np.asarray(table[material.model].stiffness(material), float)
                speed = float(np.sqrt(np.max(np.diag(C)[:3]) / material.density))
            except (ValueError, ArithmeticError, np.linalg.LinAlgError):
                speed = float("nan")
            if not (np.isfinite(speed) and speed > 0):
                issues.append((f"materials.{name}.density", f"the wave speed sqrt(stiffness / density) is {speed:g} "
                               f"m/s; expected a finite positive speed, from a density and stiffness nearer each other"))
        for name, body in deck.bodies.items():
            p = f"bodies.{name}"
            lo, hi = bounds(body.geometry, dim)
            far = float(np.max(np.maximum(np.abs(lo), np.abs(hi))))
            if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(np.isfinite(hi - lo))):
                issues.append((f"{p}.geometry", "the body's extent (max - min, or 2 x radius) overflows; "
                               "expected coordinates within float range of each other"))
                continue
            if far / body.spacing > MAX_COORDINATE_SPACINGS:
                issues.append((f"{p}.spacing", f"the body reaches {far:g} m from the origin, {far / body.spacing:.3g} "
                               f"spacings: float64 cannot tell neighbouring particles apart there; expected at most "
                               f"{MAX_COORDINATE_SPACINGS:g} spacings (move the body nearer the origin)"))
            material = deck.materials.get(body.material)
            if material is not None:
                mass = material.density * np.float64(body.spacing) ** dim  # numpy's power overflows to inf
                if not (np.isfinite(mass) and mass >= np.finfo(float).tiny):
                    issues.append((f"{p}.spacing", f"a particle's mass, density x spacing^{dim}, is {mass:g} kg; "
                                   f"expected a finite positive mass"))
    return issues


def _output_issues(file: str, base_dir: Path) -> list[tuple[str, str]]:
    """What makes `file` impossible to write, found before a run writes it: an empty
    or directory name, a missing or read-only directory, a name longer than the file
    system takes, counting the longest name written beside it (io.output_paths)."""
    from ..io.output_paths import written_beside

    shown = repr(file if len(file) <= 200 else f"{file[:100]}…{file[-99:]}")  # both ends of a path tell
    if not file or file.endswith(("/", os.sep)) or Path(file).name in ("", ".", ".."):
        return [("output.file", f"expected a file name, got the directory {shown}")]
    if "\x00" in file:
        return [("output.file", f"expected a file name, got {shown} with a NUL character")]
    out = Path(file)
    out = out if out.is_absolute() else base_dir / out
    try:
        if out.is_dir():
            return [("output.file", f"expected a file name, got the directory {shown}")]
        parent = out.parent
        if not parent.is_dir():
            return [("output.file", f"cannot write {shown}: directory '{parent}' does not exist")]
        if not os.access(parent, os.W_OK) or (out.exists() and not os.access(out, os.W_OK)):
            return [("output.file", f"cannot write {shown}: permission denied")]
        try:
            name_max = os.pathconf(parent, "PC_NAME_MAX")
        except (OSError, ValueError):
            name_max = 255
        size = len(os.fsencode(out.name))
        longest = max(written_beside(out), key=lambda q: len(os.fsencode(q.name)))
        extra = len(os.fsencode(longest.name)) - size
        if size + extra > name_max:
            return [("output.file", f"expected a file name of at most {name_max - extra} bytes, got {size}: a run "
                     f"also writes '<stem>{longest.name[len(out.stem):]}' beside it, and this file system takes "
                     f"names of at most {name_max} bytes")]
        for beside in written_beside(out):
            if beside.is_dir():
                return [("output.file", f"cannot write {shown}: '{beside.name}', which a run writes beside it, "
                         f"is a directory")]
    except (OSError, ValueError) as exc:  # a path too long in all, a name the OS refuses
        return [("output.file", f"cannot write {shown}: {getattr(exc, 'strerror', None) or exc}")]
    return []


def _weak_spot_vector_issues(deck: m.Deck) -> list[tuple[str, str]]:
    """A weak spot's region needs the deck's dimension of components (whether it holds a
    particle of its body is asked when the scene is built: setup.laws.strength_factors)."""
    dim, issues = deck.dimension, []
    for name, body in deck.bodies.items():
        damage = getattr(body, "damage", None)
        for k, spot in enumerate(getattr(damage, "weak_spots", None) or []):
            for end in ("min", "max"):
                vec = getattr(spot.region, end)
                if len(vec) != dim:
                    issues.append((f"bodies.{name}.damage.weak_spots.{k}.region.{end}",
                                   f"expected {dim} component{'s' if dim > 1 else ''} (dimension {dim}), got {len(vec)}"))
    return issues


def _damage_issues(path: str, body) -> list[tuple[str, str]]:
    from ..registry import get_registry

    damage = getattr(body, "damage", None)
    if damage is None:
        return []
    laws = get_registry()
    has_axes = body.axes is not None or isinstance(body.geometry, m.Laminate)
    issues = []
    for kind in ("initiation", "growth"):
        name = getattr(damage, kind).law
        if laws.laws(kind)[name].law.needs_axes and not has_axes:
            issues.append((f"{path}.damage.{kind}.law", f"'{name}' reads the stress in material axes: the body needs "
                           "axes (an orthotropic material, a laminate, or an axes block)"))
    return issues


def _per_mode_issues(deck: m.Deck) -> list[tuple[str, str]]:
    """A law's fields of one value per mode (deck.models.by_mode) name every mode of the
    body's criterion, and no other: like a field's shape, checked before anything is
    computed from the deck."""
    from ..registry import get_registry

    issues = []
    for name, body in deck.bodies.items():
        damage = getattr(body, "damage", None)
        if damage is None:
            continue
        criterion = get_registry().laws("initiation")[damage.initiation.law].law
        for kind in ("initiation", "growth", "visibility"):
            if getattr(damage, kind, None) is not None:
                issues += _by_mode_issues(f"bodies.{name}.damage.{kind}", getattr(damage, kind), criterion)
    return issues


def _by_mode_issues(path: str, config, criterion) -> list[tuple[str, str]]:
    from ..setup.laws import criterion_modes

    modes = criterion_modes(criterion)
    issues = []
    for name, field in type(config).model_fields.items():
        values = getattr(config, name)
        if values is None or not any(meta is m.BY_MODE for meta in m.annotated_metadata(field.annotation)):
            continue
        for key in values:
            if key not in modes:
                issues.append((f"{path}.{name}.{key}", f"not a failure mode of '{criterion.name}'; its modes: "
                               + ", ".join(modes)))
        missing = [mode for mode in modes if mode not in values]
        if missing:
            issues.append((f"{path}.{name}", f"missing the mode{'s' if len(missing) > 1 else ''} "
                           + ", ".join(missing) + f" of '{criterion.name}'"))
    return issues


def _overlaps(deck: m.Deck) -> list[tuple[str, str]]:
    """Bodies whose particles fall inside another body (touching is fine)."""
    from ..setup.geometry import bounds, contains, lattice

    dim, names = deck.dimension, list(deck.bodies)
    issues = []
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            A, B = deck.bodies[names[a]], deck.bodies[names[b]]
            lo_a, hi_a = bounds(A.geometry, dim)
            lo_b, hi_b = bounds(B.geometry, dim)
            if np.any(np.minimum(hi_a, hi_b) - np.maximum(lo_a, lo_b) <= 0):
                continue
            pts, _ = lattice(B.geometry, B.spacing, dim)
            # shrink A by a little so that lattices meeting at a shared face do not count
            if np.any(contains(A.geometry, pts[:, :dim], dim, tol=-0.25 * min(A.spacing, B.spacing))):
                issues.append((f"bodies.{names[b]}.geometry", f"overlaps body '{names[a]}'"))
    return issues
