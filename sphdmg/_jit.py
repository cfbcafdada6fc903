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


def jit(fn=None, *, parallel: bool = False):
    def wrap(f):
        return numba.njit(cache=True, fastmath=False, parallel=parallel, error_model="numpy")(f)

    return wrap(fn) if fn is not None else wrap
