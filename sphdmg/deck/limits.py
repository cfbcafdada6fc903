"""How many particles a deck may make: estimated from its geometry before any
particle exists, and refused at validation where the scene would not fit in memory.

The estimate is a body's volume / spacing^dim particles, each costing the state's
per-particle fields and its bonds' rows (docs/architecture.md §7.3), with the
bonds a particle has inside a kernel support of radius 2 h. The default bound is
what that leaves fitting in this machine's memory; ``--max-particles N`` sets it.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os

import numpy as np

from . import models as m

# bytes of a particle's rows in the state and the scene, bonds apart, and of a bond's
# rows: a run's peak memory less the interpreter's, with setup's and the recorder's
# temporaries, kept on the high side of what runs measure so that the bound errs
# towards refusing (docs/benchmarks.md, *The sphere on the laminate*: a bound from the
# arrays alone let a scene four times too large through)
PARTICLE_BYTES = 2000
BOND_BYTES = 160
# bytes a lattice point costs while a curved body's bounding grid is cut down to it
GRID_POINT_BYTES = 64

UNIT_BALL = {1: 2.0, 2: math.pi, 3: 4.0 * math.pi / 3.0}

_max_particles: contextvars.ContextVar[int | None] = contextvars.ContextVar("max_particles", default=None)


@contextlib.contextmanager
def particle_limit(n: int | None):
    """Within this block decks are held to `n` particles (None: the default bound),
    so that a command's --max-particles reaches every deck it validates."""
    token = _max_particles.set(n)
    try:
        yield
    finally:
        _max_particles.reset(token)


def machine_memory() -> int | None:
    """Bytes of memory this process can have: the machine's, or its control group's
    limit where that is lower; None where neither can be read."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        total = None
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as f:
                limit = int(f.read().strip())
        except (OSError, ValueError):  # absent, or "max"
            continue
        if limit > 0 and (total is None or limit < total):
            total = limit
    return total if total and total > 0 else None


def bonds_per_particle(dim: int, h_factor: float) -> float:
    """Lattice points inside a particle's kernel support (radius 2 h, h = h_factor spacings)."""
    return UNIT_BALL[dim] * (2.0 * h_factor) ** dim


def body_counts(geometry, spacing: float, dim: int) -> tuple[float, float]:
    """(particles, lattice points generated) of a body, as floats so that no deck can
    overflow them: a box's lattice exactly, a curved body's volume / spacing^dim and
    the bounding grid its lattice is cut from (setup.geometry.lattice)."""
    from ..setup.geometry import bounds

    with np.errstate(all="ignore"):
        lo, hi = bounds(geometry, dim)
        extent = np.asarray(hi - lo, float)
        if isinstance(geometry, (m.Box, m.Laminate)):
            n = float(np.prod(np.maximum(1.0, np.rint(extent / spacing))))
            return n, n
        grid = float(np.prod(2.0 * np.ceil(extent / (2.0 * spacing))))
        radius, spacing = np.float64(geometry.radius), np.float64(spacing)  # powers overflow to inf, not raise
        if isinstance(geometry, m.Sphere):
            volume = UNIT_BALL[dim] * radius**dim
        else:  # a cylinder, 3D
            length = np.linalg.norm(np.subtract(geometry.end, geometry.start))
            volume = math.pi * radius**2 * length
        return float(volume / spacing**dim), grid


def _bytes(n: float) -> str:
    if not math.isfinite(n):
        return "more than any machine has"
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def _count(n: float) -> str:
    return f"{n:.3g}" if math.isfinite(n) else "more than 1e308"


def resource_issues(deck: m.Deck, max_particles: int | None = None) -> list[tuple[str, str]]:
    """The bound on particles, checked on the estimate: an issue naming the spacing of
    the largest body when the deck would make more particles than the bound (or a
    curved body's lattice a grid larger than the memory the bound stands for)."""
    dim = deck.dimension
    bonds = bonds_per_particle(dim, deck.kernel.h_factor)
    per_particle = PARTICLE_BYTES + bonds * BOND_BYTES
    counts = {name: body_counts(body.geometry, body.spacing, dim) for name, body in deck.bodies.items()}
    given = max_particles if max_particles is not None else _max_particles.get()
    if given is not None:
        limit, source = given, "as --max-particles sets"
    else:
        memory = machine_memory()
        if memory is None:
            return []
        limit = int(memory // per_particle)
        source = f"what fits in this machine's {_bytes(memory)} of memory"
    total = sum(p for p, _ in counts.values())
    name = max(counts, key=lambda k: counts[k][0])
    advice = "coarsen the spacing, or set the limit with --max-particles N"
    if not total <= limit:  # also where the estimate is inf or nan
        share = f"; body '{name}' about {_count(counts[name][0])}" if len(counts) > 1 else ""
        return [(f"bodies.{name}.spacing",
                 f"the deck makes about {_count(total)} particles (volume / spacing^{dim}{share}), about "
                 f"{_bytes(total * per_particle)} at {PARTICLE_BYTES} B a particle + {bonds:.0f} bonds x {BOND_BYTES} B; "
                 f"expected at most {limit} particles, {source}: {advice}")]
    grid_name = max(counts, key=lambda k: counts[k][1])
    grid = counts[grid_name][1]
    if not grid * GRID_POINT_BYTES <= limit * per_particle:
        return [(f"bodies.{grid_name}.geometry",
                 f"the lattice of this body is cut from a grid of about {_count(grid)} points around it "
                 f"(its bounding box / spacing^{dim}), {_bytes(grid * GRID_POINT_BYTES)} while it is built; "
                 f"expected at most {_bytes(limit * per_particle)}, {source}: {advice}")]
    return []
