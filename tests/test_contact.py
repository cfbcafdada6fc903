"""The contact pair list (core.contact) is searched again only when a particle has
moved half its skin or a bond has failed; in between it must give the forces a
fresh search gives, to the bit."""

import numpy as np
import pytest

from conftest import cracking_block
from sphdmg.core.contact import contact_forces, contact_pairs
from sphdmg.solver import Simulation


def _contact_only(sim, pairs):
    s = sim.scene
    force, energy, touching = np.zeros((s.n, 3)), np.zeros(s.n_total), np.zeros(s.n_total, np.int64)
    contact_forces(sim.state.x, s.body, s.contact_candidates, s.n, s.contact_distance, s.contact_stiffness, *pairs, force,
                   energy, touching)
    return force, energy, touching


@pytest.mark.validation  # the cracking block, stepped
@pytest.mark.parametrize("cracking", [True, False], ids=["bonds fail", "bodies move"])
def test_the_kept_pair_list_gives_the_forces_of_a_fresh_search(cracking):
    deck = cracking_block()
    if not cracking:
        deck.bodies["block"].damage = None
    sim = Simulation(deck)
    s = sim.scene
    searches, touched = 0, 0
    kept = sim.contact.pairs
    for _ in range(120):
        sim.step(sim.stable_dt())
        if sim.contact.pairs is not kept:
            searches += 1
            kept = sim.contact.pairs
        fresh = contact_pairs(sim.backend.scan_pairs, sim.state.x, s.body, s.contact_candidates, s.n, s.dim, s.contact_allowed, s.contact_distance,
                              0.0, s.offsets, s.neighbours, sim.state.damage)
        expected, got = _contact_only(sim, fresh), _contact_only(sim, kept)
        # to the bit: each row is sorted, so a list searched elsewhere sums in the same order (a restart
        # searches anew, and must go on as the run it continues)
        for got_term, expected_term in zip(got, expected):
            assert np.array_equal(got_term, expected_term)
        touched = max(touched, int(expected[2].sum()))
    assert touched > 0, "the slab must press the block"
    assert (sim.state.damage >= 1.0).any() == cracking, "bonds must fail, which searches again"
    assert 1 < searches < 100, f"{searches} searches in 120 steps: the list must be kept, and renewed"
