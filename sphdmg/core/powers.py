"""Fractional powers for bond loops, without a libm call.

Cochran-Banner's growth takes x^(2/3) of every opening bond in every step. numba
compiles np.cbrt and ** to calls into libm that LLVM can neither inline nor
overlap with the next bond's work: 16 ns a bond, two thirds of the whole damage
stage when every bond opens. The version here is multiplies only, so it inlines
and pipelines (6 ns), and is within 7e-16 of cbrt(x)^2 (tests/test_powers.py).
"""

import numpy as np
from numba import types
from numba.extending import intrinsic

from .._jit import jit


@intrinsic
def _bits(typingctx, x):
    """The IEEE-754 bits of a float64, as an int64 (a register move, no memory)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))
    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, i):
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))
    return types.float64(types.int64), codegen


# Dividing the bits by 3 divides the exponent by 3; this offset, fitted to the
# smallest worst case over all mantissas, leaves x^(-1/3) within 3.5 %.
_INVERSE_CUBE_ROOT_SEED = 0x553EF0D844D013AA
_SEEDED_RANGE = (1e-100, 1e100)  # outside it y^4 in the iteration can overflow or underflow


@jit(inline=True)
def two_thirds_power(x):
    """x^(2/3) for x >= 0, as x * x^(-1/3). Four Newton steps for y = x^(-1/3),
    y <- (4 y - x y^4) / 3, take the seed's 3.5 % to rounding (3.5e-2, 2.4e-3,
    1.1e-5, 2.6e-10, then below 1e-15); none divides."""
    if not (_SEEDED_RANGE[0] <= x <= _SEEDED_RANGE[1]):  # NaN too: it stays NaN
        if x <= 0.0:
            return 0.0
        c = np.cbrt(x)
        return c * c
    y = _from_bits(_INVERSE_CUBE_ROOT_SEED - _bits(x) // 3)
    x_third = x * (1.0 / 3.0)
    for _ in range(4):
        y2 = y * y
        y = (4.0 / 3.0) * y - x_third * (y2 * y2)
    return x * y
