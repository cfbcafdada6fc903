"""The one jit decorator of the project.

Every kernel goes through here so that caching and the floating-point model
are decided in one place. ``fastmath`` stays off: it lets LLVM assume no NaN,
and the step must be able to see a NaN to stop a run that blew up.
"""

import numba


def jit(fn=None, *, parallel: bool = False):
    def wrap(f):
        return numba.njit(cache=True, fastmath=False, parallel=parallel, error_model="numpy")(f)

    return wrap(fn) if fn is not None else wrap
