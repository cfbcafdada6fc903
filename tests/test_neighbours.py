"""The cell-list bond search against brute force, on scattered points."""

import numpy as np

from sphdmg.setup.neighbours import reference_bonds, reverse_bonds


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
