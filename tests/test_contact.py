"""The contact pair list (core.contact) is searched again only when a particle has
moved half its skin, and the pairs of bonds that fail are merged into it; in between
it must give the forces a fresh search gives, to the bit."""

import numpy as np
import pytest

from conftest import cracking_block
from sphdmg.core.contact import contact_forces, contact_pairs
from sphdmg.solver import Simulation


def _contact_only(sim, pairs):
    s = sim.scene
    force, energy, touching = np.zeros((s.n, 3)), np.zeros(s.n_total), np.zeros(s.n_total, np.int64)
    contact_forces(sim.state.x, sim.state.x, s.contact_layered, s.body, s.contact_candidates, s.n, s.contact_stiffness,
                   *pairs, force, np.zeros((0, 3)), energy, touching)
    return force, energy, touching


@pytest.mark.validation  # the cracking block, stepped
@pytest.mark.parametrize("cracking", [True, False], ids=["bonds fail", "bodies move"])
def test_the_kept_pair_list_gives_the_forces_of_a_fresh_search(cracking):
    deck = cracking_block()
    if not cracking:
        deck.bodies["block"].damage = None
    sim = Simulation(deck)
    s = sim.scene
    changes, touched = 0, 0
    kept, searched_before = sim.contact.pairs, sim.contact.searches
    for _ in range(120):
        sim.step(sim.stable_dt())
        if sim.contact.pairs is not kept:
            changes += 1
            kept = sim.contact.pairs
        fresh = contact_pairs(sim.backend.scan_pairs, sim.state.x, s.body, s.contact_candidates, s.n, s.dim, s.contact_allowed, s.contact_distance,
                              0.0, s.offsets, s.neighbours, sim.state.damage, sim.state.contact_rest)
        expected, got = _contact_only(sim, fresh), _contact_only(sim, kept)
        # to the bit: each row is sorted, so a list searched elsewhere sums in the same order (a restart
        # searches anew, and must go on as the run it continues)
        for got_term, expected_term in zip(got, expected):
            assert np.array_equal(got_term, expected_term)
        touched = max(touched, int(expected[2].sum()))
    assert touched > 0, "the slab must press the block"
    searches = sim.contact.searches - searched_before
    merges = changes - searches
    assert (sim.state.damage >= 1.0).any() == cracking, "bonds must fail"
    assert 1 < searches < 60, f"{searches} searches in 120 steps: the list must be kept, and renewed"
    assert (merges > 0) == cracking, f"{merges} lists with failed bonds merged in"


@pytest.mark.validation  # a Simulation's kernels
def test_a_bond_that_fails_compressed_starts_its_contact_unloaded():
    """A bond whose ends sit closer than the contact distance when it fails must not hand
    them a pressed spring: that energy came from nowhere, and through the matrix cracks of
    a laminate pulled along x (its plies contracting across) it blew the run up. The pair
    touches at the distance it had, and resists any further approach as a contact does."""
    deck = cracking_block()
    deck.bodies["slab"].velocity = [0.0, 0.0, 0.0]
    sim = Simulation(deck)
    s, st = sim.scene, sim.state
    block = np.flatnonzero(s.body[: s.n] == 0)
    centre = s.X[block].mean(axis=0)
    st.x[: s.n][block] = centre + 0.99 * (s.X[block] - centre)  # the block 1 % compressed, at rest
    st.v[:] = 0.0
    i = block[np.argmin(np.linalg.norm(s.X[block] - centre, axis=1))]
    row = slice(s.offsets[i], s.offsets[i + 1])
    spacing = s.volume[i] ** (1 / 3)
    k = s.offsets[i] + int(np.argmin(np.abs(np.linalg.norm(s.X[s.neighbours[row]] - s.X[i], axis=1) - spacing)))
    j = int(s.neighbours[k])
    for bond in (k, s.reverse[k]):
        st.damage[bond], st.failed[bond] = 1.0, True
    sim.damage_stage.update_bond_set()
    sim.contact.run()
    assert st.contact_rest[k] == st.contact_rest[s.reverse[k]] == pytest.approx(0.99 * spacing, rel=1e-6)
    assert st.contact_energy[[i, j]].sum() == 0.0
    push = 1e-3 * spacing
    st.x[j] += push * (st.x[i] - st.x[j]) / np.linalg.norm(st.x[i] - st.x[j])
    sim.contact.invalidate()
    sim.contact.run()
    stiffness = s.contact_stiffness[0, 0]
    assert st.contact_energy[[i, j]].sum() == pytest.approx(0.5 * stiffness * push**2, rel=1e-4)
