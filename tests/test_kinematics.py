"""The deformation pass (core.kinematics): the rate a rate-form material integrates."""

import numpy as np

from conftest import deck_from, example
from sphdmg.solver import Simulation


def _spall_through(rate_from_velocities_always: bool, end=4e-6):
    sim = Simulation(deck_from(example("flyer_plate_1d.json")))
    while sim.time < end:
        if rate_from_velocities_always:
            sim.state.rate_from_velocities[:] = True
        sim.step(sim.stable_dt())
    return sim


def test_the_rate_from_the_change_of_F_is_the_rate_from_the_velocities():
    """The drift moves each particle by dt v, so (F - F_last) / dt sums the same
    terms as sum_j (v_j - v_i) (x) V_j grad W_ij L^-1: the two differ by round-off.
    The 1D flyer plate runs through its spall (first failure at 3.06 us), where the
    rows whose bonds failed must sum the velocities: with the jump of F across the
    failure taken as a rate, the deviators differ by 16 % and the damage by 0.02."""
    by_difference, by_velocities = _spall_through(False), _spall_through(True)
    assert (by_velocities.state.damage >= 1.0).sum() > 0, "bonds must fail for the rows that sum velocities"
    assert ((by_difference.state.damage >= 1.0) == (by_velocities.state.damage >= 1.0)).all()
    assert np.abs(by_difference.state.damage - by_velocities.state.damage).max() < 1e-8
    scale = np.abs(by_velocities.state.deviator).max()
    assert np.abs(by_difference.state.deviator - by_velocities.state.deviator).max() < 1e-7 * scale
    assert np.allclose(by_difference.state.x, by_velocities.state.x, rtol=0, atol=1e-10 * np.abs(by_velocities.state.x).max())
