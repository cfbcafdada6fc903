"""Bond rows are CSR and sorted by neighbour index (setup.neighbours): the one
bisection that the reverse bonds, the pair slabs and the contact search share, and
the bonds of a set of rows."""

import numpy as np

from .._jit import jit


def bonds_of(offsets: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The indices of every bond of `rows`, row by row (ascending where `rows` is)."""
    starts, lengths = offsets[rows], offsets[rows + 1] - offsets[rows]
    return np.repeat(starts - (np.cumsum(lengths) - lengths), lengths) + np.arange(int(lengths.sum()))


@jit(inline=True)
def first_bond_at_least(offsets, neighbours, i, j):
    """The first bond of row i whose neighbour is >= j (the row's end if none is)."""
    lo, hi = offsets[i], offsets[i + 1]
    while lo < hi:
        mid = (lo + hi) // 2
        if neighbours[mid] < j:
            lo = mid + 1
        else:
            hi = mid
    return lo
