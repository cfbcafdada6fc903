"""The cell-list bond search against brute force, on scattered points, and the
slabs of rows the force pass runs in."""

import numpy as np

from sphdmg.setup.neighbours import pair_slabs, reference_bonds, reverse_bonds


def test_bonds_and_reverse_bonds_match_brute_force():
    rng = np.random.default_rng(7)
    X = rng.uniform(0, 1e-3, (400, 3))
    X[:, 2] *= 0.1  # a flat cloud: some cells empty, others crowded
    h = np.full(400, 0.6e-4)
    body = (X[:, 0] > 0.5e-3).astype(np.int32)
    n = 300  # the last 100 play ghosts: neighbours, but no rows
    offsets, neighbours = reference_bonds(X, h, body, n)
    d = np.linalg.norm(X[:, None, :] - X[None, :, :], axis=2)
    for i in range(n):
        expected = np.nonzero((d[i] < 2 * h[i] * (1 - 1e-12)) & (body == body[i]) & (np.arange(400) != i))[0]
        assert neighbours[offsets[i]:offsets[i + 1]].tolist() == expected.tolist()
    reverse = reverse_bonds(offsets, neighbours, n)
    rows = np.repeat(np.arange(n), np.diff(offsets))
    ghost = neighbours >= n
    assert np.all(reverse[ghost] == -1)
    assert np.array_equal(neighbours[reverse[~ghost]], rows[~ghost])
    assert np.array_equal(rows[reverse[~ghost]], neighbours[~ghost])


def test_pair_slabs_start_each_row_at_its_first_higher_neighbour_and_span_every_pair():
    """core.forces runs slabs `width` rows wide, even ones and then odd ones: that
    no two slabs of one parity write the same row needs every bond between real
    particles to span less than `width` rows, and a width no larger keeps the
    slabs as many as they can be."""
    rng = np.random.default_rng(5)
    X = rng.uniform(0, 1e-3, (500, 3))
    X = X[np.argsort(X[:, 0])]  # in layer order along x, as a lattice is
    n = 450
    offsets, neighbours = reference_bonds(X, np.full(500, 0.5e-4), np.zeros(500, np.int32), n)
    upper, width = pair_slabs(offsets, neighbours, n)
    rows = np.repeat(np.arange(n), np.diff(offsets))
    for i in range(n):
        row = neighbours[offsets[i]:offsets[i + 1]]
        assert upper[i] == offsets[i] + np.count_nonzero(row <= i)
    real = (neighbours < n).nonzero()[0]
    assert np.abs(neighbours[real].astype(np.int64) - rows[real]).max() == width - 1
    assert n // width >= 4
