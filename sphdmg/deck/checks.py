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
            if len(b.normal) == dim and not np.any(b.normal):
                issues.append((f"{p}.normal", "the normal must be non-zero"))
        else:
            need(f"{p}.region.min", b.region.min)
            need(f"{p}.region.max", b.region.max)
        if isinstance(b, m.PrescribedVelocity):
            need(f"{p}.velocity", b.velocity)
    for name, g in deck.gauges.items():
        need(f"gauges.{name}.at", g.at)
    return issues


def cross_check(deck: m.Deck, base_dir: Path) -> list[tuple[str, str]]:
    from ..materials import models as material_models
    from ..setup.geometry import contains, smallest_extent

    issues = _vector_issues(deck)
    if issues:
        return issues  # shapes are wrong: the geometric checks below would only repeat it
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
        if body_ref(f"gauges.{name}.body", g.body):
            body = deck.bodies[g.body]
            if not contains(body.geometry, np.array(g.at, float), dim, tol=0.5 * body.spacing)[0]:
                issues.append((f"gauges.{name}.at", f"{list(g.at)} is outside body '{g.body}'"))

    out = Path(deck.output.file)
    out = out if out.is_absolute() else base_dir / out
    parent = out.parent
    if not parent.is_dir():
        issues.append(("output.file", f"cannot write '{deck.output.file}': directory '{parent}' does not exist"))
    elif not os.access(parent, os.W_OK) or (out.exists() and not os.access(out, os.W_OK)):
        issues.append(("output.file", f"cannot write '{deck.output.file}': permission denied"))
    if not issues:
        issues += _overlaps(deck)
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
