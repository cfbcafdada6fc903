"""Reference correction L, deformation gradient F and the stress at each particle.

The deformation pass (F, the stress) is compiled per table of material kernels:
`deformation_pass` below, from deformation_template.py.

Bonds at damage 1 have left the particle: they count neither in L nor in F, so a
crack face becomes a free surface of the corrected gradient.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import numpy as np
from numba import prange

from .._jit import _SOURCES, ThreadedKernel, jit
from .drivers import _import_path, _scratch_dir, cache_dir, generated_module
from .linalg import det3, inv3, symmetric_eigen_extremes

# A particle whose correction matrix is this close to singular has lost the
# support that defines F (too few intact bonds, or all on one line/plane) ...
SINGULAR_DET = 1e-6
# ... and so has one left with less than this fraction of its reference bonds:
# its F would rest on a few neighbours across a crack and can invert ...
MIN_INTACT_FRACTION = 0.1
# ... and one whose L has an eigenvalue below this (1 with full support, 0.5 at a
# face, 0.175 at the corner of a cube): L^-1 would amplify any motion along that
# direction, and in a spall zone such particles reached 30 GPa (eigenvalues 0.01-0.05).
MIN_EIGENVALUE = 0.1


@jit(inline=True)
def _add_bond(L, s, d0, d1, d2):
    """L + s d (x) d, the term of one bond of weight s along d."""
    g = (s * d0, s * d1, s * d2)
    for a in range(3):
        L[a, 0] += g[a] * d0
        L[a, 1] += g[a] * d1
        L[a, 2] += g[a] * d2


@jit(parallel=True)
def correction(X, volume, offsets, neighbours, damage, weighs_damage, gradient_weight, dim, n, Linv, supported,
               rows):
    """Linv_i = (sum_j (1 - c_i w_ij) V_j grad W_ij (x) X_ji)^-1 over intact bonds, for
    the real particles flagged in `rows` (those whose bond set or bond weights changed);
    c_i = weighs_damage[i], 0 unless the body's F and L weight a bond by its damage.
    Support is judged on the unweighted sum: weights scale L and its eigenvalues down,
    and the thresholds would otherwise fail a particle whose bonds are only damaging."""
    for i in prange(n):
        if not rows[i]:
            continue
        weighted = weighs_damage[i]
        L = np.zeros((3, 3))
        whole = np.zeros((3, 3)) if weighted != 0.0 else L
        intact = 0
        for k in range(offsets[i], offsets[i + 1]):
            if damage[k] >= 1.0:
                continue
            intact += 1
            j = neighbours[k]
            d0, d1, d2 = X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
            _add_bond(L, volume[j] * gradient_weight[k] * (1.0 - weighted * damage[k]), d0, d1, d2)
            if weighted != 0.0:
                _add_bond(whole, volume[j] * gradient_weight[k], d0, d1, d2)
        for a in range(dim, 3):
            L[a, a] = 1.0
            whole[a, a] = 1.0
        det = inv3(L, Linv[i])
        if weighted != 0.0:
            det = det3(whole)
        enough = intact >= max(dim, MIN_INTACT_FRACTION * (offsets[i + 1] - offsets[i]))
        supported[i] = det > SINGULAR_DET and enough and symmetric_eigen_extremes(whole)[0] > MIN_EIGENVALUE
        if not supported[i]:
            Linv[i, :, :] = 0.0


# The ids of the built-in models' kernels (sphdmg.materials.kernels of the built-in
# table): for code that has not moved to Scene.rate_form yet.
MODEL_ELASTIC, MODEL_PLASTIC_HYDRO = 0, 1

_HERE = Path(__file__).resolve().parent
TEMPLATE = _HERE / "deformation_template.py"
_COMPILED_FROM = (TEMPLATE, _HERE / "linalg.py", _HERE.parent / "_jit.py", _HERE.parent / "materials" / "base.py")
_MATERIALS_LINE = "stress_0 = None  # MATERIALS"
_DISPATCH_MARK = "  # DISPATCH"
_loaded: dict[tuple, ModuleType] = {}


def _dispatch(line: str, n: int) -> str:
    """The DISPATCH line as one branch per kernel: the last id first, kernel 0 the
    `else` (with the two built-in kernels, the chain this pass was written with)."""
    line = line[: -len(_DISPATCH_MARK)]
    indent = line[: len(line) - len(line.lstrip())]
    if n == 1:
        return line
    branches = []
    for k in range(n - 1, 0, -1):
        branches.append(f"{indent}{'if' if k == n - 1 else 'elif'} model[mat] == {k}:")
        branches.append(f"    {line.replace('stress_0(', f'stress_{k}(')}")
    return "\n".join(branches + [f"{indent}else:", f"    {line}"])


def _source(kernels: tuple, importable: bool) -> str:
    text = TEMPLATE.read_text()
    if importable:
        header = "\n".join(f"from {m} import {name} as stress_{k}"
                           for k, (m, name) in enumerate(_import_path(kernel) for kernel in kernels))
    else:
        header = " = ".join(f"stress_{k}" for k in range(len(kernels))) + " = None  # set after loading"
    text = text.replace(_MATERIALS_LINE, header)
    lines = text.split("\n")
    at = next(k for k, line in enumerate(lines) if line.endswith(_DISPATCH_MARK))
    lines[at] = _dispatch(lines[at], len(kernels))
    return "\n".join(lines)


def deformation_pass(kernels: tuple | None = None) -> ThreadedKernel:
    """`deformation_and_stress` for a table's stress kernels (a Scene's `stress_kernels`;
    by default those of the material table of this process): a copy of
    deformation_template.py that imports them, cached on disk as the damage drivers
    are (core.drivers), under a name hashed from everything it compiles from."""
    if kernels is None:
        from ..materials import kernels as table_kernels
        from ..materials import models

        kernels = table_kernels(models())
    kernels = tuple(kernels)
    if kernels in _loaded:
        return _loaded[kernels].deformation_and_stress
    importable = all(_import_path(k) is not None for k in kernels)
    # a folder of its own per version of the sources: numba's cache of a copy is
    # emptied when other sources stamped its folder (_jit.clear_if_stale), and two
    # checkouts run in turn would otherwise recompile this, the largest kernel, each time
    folder = cache_dir() / f"deformation_{_SOURCES[:12]}" if importable else _scratch_dir()
    module = generated_module("sphdmg_deformation", _source(kernels, importable), _COMPILED_FROM,
                              [(None, k) for k in kernels], importable, folder)
    if not importable:  # numba reads globals when it compiles, on the first call
        for k, kernel in enumerate(kernels):
            setattr(module, f"stress_{k}", kernel)
    _loaded[kernels] = module
    return module.deformation_and_stress


def __getattr__(name):
    # `kinematics.deformation_and_stress`: the pass for the material table of this process
    if name == "deformation_and_stress":
        return deformation_pass()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
