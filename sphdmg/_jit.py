"""The one jit decorator of the project.

Every kernel goes through here so that caching, the floating-point model and the
builds a scene runs (ThreadedKernel) are decided in one place. Of ``fastmath``
only ``contract`` is on (CONTRACT_ONLY): the rest lets LLVM assume no NaN, and the
step must be able to see a NaN to stop a run that blew up. A disk cache compiled
from other sources is emptied before numba can load it (clear_if_stale).
"""

import os

# OpenMP worker threads spin while they wait by default; on a machine whose cores
# are shared (CI, a second run) that spinning starves the other process and the
# step slows down 10-30 x. A user who wants spinning can still set it.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import contextlib  # noqa: E402
import hashlib  # noqa: E402
import importlib.util  # noqa: E402
import types  # noqa: E402
from pathlib import Path  # noqa: E402

import numba  # noqa: E402


# Below this many bonds a step is a few microseconds of work per kernel: waking a
# second thread for each of a dozen kernels costs more than it saves (the 1D flyer
# plate runs 1.7 x faster on one thread), and the kernels' compile time is most of
# the run, so such scenes run the serial builds (ThreadedKernel).
SERIAL_BELOW_BONDS = 20_000

# a * b + c as one fused multiply-add, rounded once: the bond loops are chains of
# them, and fused they run 1.4 x faster (the deformation gradient's bond loop: 8.1
# against 5.9 ns a bond). It changes results at round-off only, and sees NaN as before.
CONTRACT_ONLY = {"contract"}


@contextlib.contextmanager
def _superword_vectoriser():
    """LLVM's SLP (superword) vectoriser on for what compiles inside. numba turns it
    off by default since 0.57 (numba#8852, after miscompilations in older LLVMs) and
    reads the switch each time it builds a pass pipeline, so it can be on for one
    kernel's compilation only."""
    before = numba.core.config.SLP_VECTORIZE
    numba.core.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.core.config.SLP_VECTORIZE = before


class ThreadedKernel:
    """A prange kernel built twice, threaded and serial, each compiled on its first
    call, so a run pays for the one it uses.

    The serial build compiles in half the time, because numba outlines and compiles
    every prange loop on its own: the 1D flyer plate's cold start is 28 s with
    threaded builds, 13-14 s with serial ones. The threaded build is still the faster
    code, even on one thread (the 24^3 bench scene: 15.9 against 17.3 ns a
    bond-step, the serial deformation pass 6.2 against 4.6), so large scenes run it
    whatever the thread count, and small ones,
    whose run is mostly compile time, the serial build. Particle loops write only
    their own rows, or (the force pass) rows in an order no thread count changes, so
    the threaded build gives the same numbers on any thread count, and the serial one
    the same to round-off (tests/test_threads.py; `superword` below).

    numba's serial builds keep the reference counts of every array an inlined helper
    takes once that helper branches (50-100 ns a bond); the parfor pipeline drops
    them. Keep the branches of a bond loop in the loop (core.damage_template).

    Which build a run calls is the run's choice, made once (solver.backend.Backend
    holds the builds it chose); called directly, as tests and setup do, a
    ThreadedKernel runs its serial build."""

    def __init__(self, f, superword=False, **options):
        self.superword = superword
        self.threaded = numba.njit(parallel=True, **options)(f)
        # a copy under another name: numba's disk cache files a function under its
        # name and line, not under its parallel flag, and the builds would swap
        twin = types.FunctionType(f.__code__, f.__globals__, f.__name__, f.__defaults__, f.__closure__)
        twin.__qualname__ = f"{f.__qualname__}__serial"
        twin.__doc__ = f.__doc__
        self.serial = numba.njit(parallel=False, **options)(twin)
        self.__doc__ = f.__doc__
        self.__name__ = f.__name__

    def build(self, serial: bool):
        """The serial or the threaded build, as a callable."""
        build = self.serial if serial else self.threaded
        if not self.superword:
            return build
        return _Superword(build)

    def __call__(self, *args):
        return self.build(serial=True)(*args)


class _Superword:
    """A build compiled with the SLP vectoriser on: numba compiles on the first call
    for each new argument types, so every call must switch it on."""

    def __init__(self, build):
        self.build = build

    def __call__(self, *args):
        with _superword_vectoriser():
            return self.build(*args)


def _source_digest() -> str:
    """A hash of every source file of sphdmg and of its built-in plugins, and of numba."""
    roots = [Path(__file__).resolve().parent]
    plugins = importlib.util.find_spec("sphdmg_plugins")
    if plugins is not None and plugins.submodule_search_locations:
        roots += [Path(p) for p in plugins.submodule_search_locations]
    digest = hashlib.sha1(numba.__version__.encode())
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            digest.update(path.read_bytes())
    return digest.hexdigest()


_SOURCES = _source_digest()


def source_digest() -> str:
    """The digest of the sources the kernels compile from (what the caches are stamped with)."""
    return _SOURCES
_STAMP = "sphdmg-sources"
_checked: set[str] = set()


def clear_if_stale(cache_path: Path, sources: str) -> bool:
    """Empties a numba cache folder written from other sources than `sources`, and
    stamps it; returns whether it did. numba keys a cached kernel by its own file's
    time stamp only, so after an edit of a module it calls (a material, a 3x3 helper)
    the caller's cache would still load the old code, and a run would silently use
    it. With the stamp, an edit anywhere in the package recompiles everything once."""
    stamp = cache_path / _STAMP
    try:
        if stamp.read_text() == sources:
            return False
    except OSError:
        pass
    cache_path.mkdir(parents=True, exist_ok=True)
    for old in [*cache_path.glob("*.nbi"), *cache_path.glob("*.nbc")]:
        old.unlink(missing_ok=True)
    stamp.write_text(sources)
    return True


def _guard_cache(dispatcher):
    path = getattr(getattr(dispatcher, "_cache", None), "_cache_path", None)
    if path is None or path in _checked:
        return
    _checked.add(path)
    try:
        clear_if_stale(Path(path), _SOURCES)
    except OSError:  # a cache we cannot write is one numba cannot either
        pass


def jit(fn=None, *, parallel: bool = False, cache: bool = True, inline: bool = False, superword: bool = False):
    """``cache=False`` for drivers that take a plugin's kernel as an argument: numba
    0.68 keys such specialisations by the kernel's address, so the disk cache never
    hits and its pickling can fail ("underlying object has vanished").
    ``inline=True`` for helpers with many array arguments called in a bond loop:
    LLVM leaves such calls in place, and passing the arrays costs more than the work.
    ``parallel=True`` gives a ThreadedKernel, callable from Python only.
    ``superword=True`` (ThreadedKernels only) compiles it with LLVM's SLP vectoriser,
    which packs the x, y, z of a bond's arithmetic into vector instructions: the force
    pass runs 10 % faster with it (11.1 against 10.0 ns a bond on the bench scene),
    the deformation pass no faster. Where it splits a multiply from its add, a
    fused pair rounds twice: the forces move by 3e-16 of the largest. Both builds of
    a kernel get it, so they still agree to the bit (tests/test_threads.py)."""

    def wrap(f):
        options = dict(cache=cache, fastmath=CONTRACT_ONLY, error_model="numpy", inline="always" if inline else "never")
        kernel = ThreadedKernel(f, superword, **options) if parallel else numba.njit(**options)(f)
        _guard_cache(kernel.serial if parallel else kernel)
        return kernel

    return wrap(fn) if fn is not None else wrap
