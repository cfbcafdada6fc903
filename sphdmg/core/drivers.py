"""Damage drivers for one set of laws, compiled once per machine, not per run.

A driver that took a plugin's kernel as an argument would compile in every
process: numba keys such a specialisation by the kernel's address, which its
disk cache cannot match. So each set of laws gets its own copy of
`damage_template.py` whose LAWS line imports that set's kernels, and numba
caches the copy like any module. The copy is named by a hash of everything it
compiles from (the template, the core modules it calls, the kernels' source
files), so an edit anywhere makes a new copy instead of reusing a stale cache.

Kernels that cannot be imported by name (defined inside a function) are set
on a copy in a per-process folder instead: correct, but compiled every run.

The SWITCHES line is written into every copy, so a body with weak spots or scatter
and one without get drivers of their own, and the second's bond loop is today's.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType

import numba

_HERE = Path(__file__).resolve().parent
TEMPLATE = _HERE / "damage_template.py"
_COMPILED_FROM = (TEMPLATE, _HERE / "damage.py", _HERE / "kernel.py", _HERE / "powers.py", _HERE / "linalg.py",
                  _HERE.parent / "hookspecs.py", _HERE.parent / "_jit.py")
_LAWS_LINE = "criterion = growth = rule = row_bound = None  # LAWS"
_SWITCHES_LINE = "WEAKENED = SCALE_STRESS = GROW_WHILE_LOADED = False  # SWITCHES"
_loaded: dict[str, ModuleType] = {}
_scratch: Path | None = None


def cache_dir() -> Path:
    """Beside numba's own cache when NUMBA_CACHE_DIR is set (so an empty one is a cold
    start for both), else ~/.cache/sphdmg/drivers."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / "sphdmg_drivers"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "sphdmg" / "drivers"


def _import_path(kernel) -> tuple[str, str] | None:
    """(module, name) that imports `kernel` back, or None."""
    func = getattr(kernel, "py_func", None)
    if func is None:
        return None
    module, name = func.__module__, func.__qualname__
    if "<locals>" in name or getattr(sys.modules.get(module), name, None) is not kernel:
        return None
    return module, name


def _source_of(kernel) -> bytes:
    try:
        return Path(inspect.getsourcefile(kernel.py_func)).read_bytes()
    except (TypeError, OSError):
        return repr(kernel).encode()


def drivers(criterion, growth, rule=None, mode=None, weakened: bool = False, scale_stress: bool = False,
            grow_while_loaded: bool = False, row_bound=None) -> ModuleType:
    """The module whose `damage_bonds` and `visibility_bonds` call these kernels; `mode`
    None: the criterion's one mode (core.damage.single_mode); `row_bound` None: the
    screen bounds a row with the criterion itself. `weakened`: the body has
    strength factors; `scale_stress`: its criterion reads the stress divided by them
    (hookspecs.Law.strength_exponent None) instead of having its index divided;
    `grow_while_loaded`: a damaging bond grows only in steps in which its criterion
    holds (the deck's `growth_while: loaded`)."""
    kernels = {"criterion": criterion, "growth": growth, "rule": rule, "mode": mode, "row_bound": row_bound}
    paths = {role: _import_path(k) for role, k in kernels.items() if k is not None}
    importable = all(p is not None for p in paths.values())
    header = _LAWS_LINE
    if importable:
        header = "\n".join(f"from {m} import {n} as {role}" for role, (m, n) in paths.items())
        header += "\ncriterion, growth = inlined(criterion), inlined(growth)"
        if rule is None:
            header += "\nrule = None"
        if row_bound is None:
            header += "\nrow_bound = criterion"
    switches = (f"WEAKENED, SCALE_STRESS, GROW_WHILE_LOADED = {bool(weakened)}, {bool(weakened and scale_stress)}, "
                f"{bool(grow_while_loaded)}  # SWITCHES")
    source = TEMPLATE.read_text().replace(_SWITCHES_LINE, switches)
    if importable and mode is not None:  # the template's default mode line would undo the import
        source = source.replace("\nmode = single_mode\n", "\n")
    source = source.replace(_LAWS_LINE, header)
    folder = cache_dir() if importable else _scratch_dir()
    module = generated_module("sphdmg_damage_driver", source, _COMPILED_FROM, kernels.items(), importable, folder)
    if not importable:  # numba reads globals when it compiles, on the first call
        module.criterion, module.growth, module.rule = module.inlined(criterion), module.inlined(growth), rule
        module.row_bound = row_bound if row_bound is not None else module.criterion
        if mode is not None:
            module.mode = mode
    return module


def generated_module(prefix: str, source: str, compiled_from, kernels, importable: bool, folder: Path) -> ModuleType:
    """The module generated from `source` (a template with its kernels' imports filled in),
    written to `folder` and imported under `prefix` and a hash of everything it compiles
    from: the source, the files in `compiled_from`, the kernels' own source files
    ((role, kernel) pairs), numba and Python. Kernels that cannot be imported by name
    get one copy per set of objects, whose globals the caller sets."""
    digest = hashlib.sha1(source.encode())
    for path in compiled_from:
        digest.update(path.read_bytes())
    for role, k in kernels:
        digest.update(str(role).encode() + (_source_of(k) if k is not None else b"-"))
    digest.update(f"{numba.__version__} {sys.version}".encode())
    key = digest.hexdigest()[:16]
    if not importable:  # the same source may then hold other kernels: one copy per set of objects
        key += "_" + "_".join(f"{id(k):x}" for _, k in kernels)
    name = f"{prefix}_{key}"
    if name in _loaded:
        return _loaded[name]
    path = folder / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        folder.mkdir(parents=True, exist_ok=True)
        temporary = path.with_suffix(f".{os.getpid()}.tmp")
        temporary.write_text(source)
        temporary.replace(path)  # atomic: two processes may generate the same copy
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    _loaded[name] = module
    return module


def _scratch_dir() -> Path:
    global _scratch
    if _scratch is None:
        _scratch = Path(tempfile.mkdtemp(prefix="sphdmg-drivers-"))
    return _scratch
