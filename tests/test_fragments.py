"""Connected components of intact bonds (sphdmg.analysis.fragments)."""

import numpy as np
import pytest

from conftest import deck_from
from sphdmg.analysis.fragments import components, radial_cracks
from sphdmg.setup.scene import build_scene


def test_components_of_a_chain_cut_in_two():
    # 0-1-2-3  4-5 and an isolated 6, edges given in a scrambled order and both ways
    i = np.array([3, 1, 5, 0, 2, 4])
    j = np.array([2, 2, 4, 1, 1, 5])
    assert components(7, i, j).tolist() == [0, 0, 0, 0, 4, 4, 6]


def test_components_of_a_long_chain_against_a_plain_search():
    rng = np.random.default_rng(3)
    n = 2000
    order = rng.permutation(n)
    keep = rng.random(n - 1) > 0.01  # about 20 cuts
    i, j = order[:-1][keep], order[1:][keep]
    label = components(n, i, j)
    # the oracle: walk the chain in order, a new piece after each cut
    expected = np.empty(n, int)
    piece = [order[0]]
    for k in range(1, n):
        if not keep[k - 1]:
            expected[piece] = min(piece)
            piece = []
        piece.append(order[k])
    expected[piece] = min(piece)
    assert np.array_equal(label, expected)


@pytest.mark.parametrize("angles, open_arc, expected", [
    ([20.0, 45.0, 70.0], True, 3), ([], True, 0), ([30.0], True, 1),
    ([10.0, 100.0, 200.0, 300.0], False, 4), ([10.0], False, 0)])
def test_radial_cracks_counts_the_cuts_through_the_thickness(angles, open_arc, expected):
    """A plate whose bonds are cut along radial lines from the centre, through the whole
    thickness: the count is the number of lines (a whole ring needs two to come apart).
    A cut through half the thickness splits nothing."""
    full = not open_arc
    lo = -0.01 if full else 0.0
    scene = build_scene(deck_from({
        "title": "plate", "dimension": 3, "time": {"end": 1e-6},
        "materials": {"m": {"model": "linear_elastic", "density": 1000, "youngs_modulus": 1e9, "poisson_ratio": 0.3}},
        "bodies": {"plate": {"material": "m", "spacing": 5e-4,
                             "geometry": {"type": "box", "min": [lo, lo, 0], "max": [0.01, 0.01, 0.002]}}},
    }))
    rows = np.repeat(np.arange(scene.n), np.diff(scene.offsets))
    a, b = scene.X[rows], scene.X[scene.neighbours]
    damage = np.zeros(len(rows))
    for angle in angles:
        t = np.radians(angle)
        side_a = np.sign(-np.sin(t) * a[:, 0] + np.cos(t) * a[:, 1])
        side_b = np.sign(-np.sin(t) * b[:, 0] + np.cos(t) * b[:, 1])
        ahead = (np.cos(t) * (a[:, 0] + b[:, 0]) + np.sin(t) * (a[:, 1] + b[:, 1])) > 0
        damage[(side_a != side_b) & ahead] = 1.0
    assert radial_cracks(scene, damage, "plate", (0.0, 0.0), 0.004, 0.008, open_arc=open_arc) == expected
    if angles:
        half = damage.copy()
        half[(a[:, 2] > 0.001) | (b[:, 2] > 0.001)] = 0.0  # the cuts in the lower half only
        assert radial_cracks(scene, half, "plate", (0.0, 0.0), 0.004, 0.008, open_arc=open_arc) == 0


def test_each_snapshot_carries_its_fragments(tmp_path):
    """A pulled bar that snaps (tests/test_conservation.py): every snapshot numbers each
    particle's fragment, heaviest first, and /fragments/<k> holds each fragment's mass,
    centre of mass and velocity, which the snapshot's own positions, velocities and the
    particles' masses reproduce; the summary counts the last snapshot's fragments."""
    import h5py

    from sphdmg.solver import run
    from test_conservation import _snapping_bar

    deck = _snapping_bar(0.3)
    deck.output.every = 2e-6
    result = run(deck, output=tmp_path / "snap.h5", progress=False)
    mass = result.simulation.scene.mass
    with h5py.File(tmp_path / "snap.h5") as f:
        names = sorted(f["snapshots"])
        assert sorted(f["fragments"]) == names
        last = None
        for name in names:
            snap, table = f["snapshots"][name], f["fragments"][name]
            fragment = snap["fragment"][()]
            count = len(table["mass"])
            assert sorted(set(fragment.tolist())) == list(range(count))
            assert np.all(np.diff(table["mass"][()]) <= 0)
            for k in range(count):
                members = fragment == k
                m = mass[members].sum()
                assert table["mass"][k] == pytest.approx(m, rel=1e-12)
                assert table["particles"][k] == members.sum()
                np.testing.assert_allclose(table["centre_of_mass"][k], mass[members] @ snap["position"][members] / m,
                                           rtol=1e-12, atol=1e-15)
                np.testing.assert_allclose(table["velocity"][k], mass[members] @ snap["velocity"][members] / m,
                                           rtol=1e-9, atol=1e-12)
            last = count
        assert len(f["fragments"][names[0]]["mass"]) == 1  # whole at t = 0
        assert last >= 2  # and in pieces at the end
        assert f["summary"].attrs["fragments"] == last
        assert f["summary"].attrs["largest_fragments"][0] == pytest.approx(f["fragments"][names[-1]]["mass"][0])
