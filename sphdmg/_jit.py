"""The one jit decorator of the project.

Every kernel goes through here so that caching and the floating-point model
are decided in one place. ``fastmath`` stays off: it lets LLVM assume no NaN,
and the step must be able to see a NaN to stop a run that blew up.
"""

import os

# OpenMP worker threads spin while they wait by default; on a machine whose cores
# are shared (CI, a second run) that spinning starves the other process and the
# step slows down 10-30 x. A user who wants spinning can still set it.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402


def jit(fn=None, *, parallel: bool = False, cache: bool = True, inline: bool = False):
    """``cache=False`` for drivers that take a plugin's kernel as an argument: numba
    0.68 keys such specialisations by the kernel's address, so the disk cache never
    hits and its pickling can fail ("underlying object has vanished").
    ``inline=True`` for helpers with many array arguments called in a bond loop:
    LLVM leaves such calls in place, and passing the arrays costs more than the work."""

    def wrap(f):
        return numba.njit(cache=cache, fastmath=False, parallel=parallel, error_model="numpy",
                          inline="always" if inline else "never")(f)

    return wrap(fn) if fn is not None else wrap
