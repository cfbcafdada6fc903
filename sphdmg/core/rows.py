"""Bond rows are CSR and sorted by neighbour index (setup.neighbours): the one
bisection that the reverse bonds, the pair slabs and the contact search share."""

from .._jit import jit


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
