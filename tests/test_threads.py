"""The serial and the threaded build of every kernel (sphdmg._jit.ThreadedKernel)
step a scene alike, on one thread and on two."""

import numba
import numpy as np
import pytest

import sphdmg._jit
from conftest import cracking_block, deck_from, example
from sphdmg.simulation import Simulation, run

def _steps(serial_builds, threads, count=40):
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        sim = Simulation(cracking_block(), serial_builds=serial_builds)
        for _ in range(count):
            sim.step(sim.stable_dt())
        return sim
    finally:
        numba.set_num_threads(before)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_serial_and_threaded_builds_step_alike():
    serial, threaded = _steps(True, 1), _steps(False, 2)
    broken, growing = (serial.damage >= 1.0).sum(), ((serial.damage > 0) & (serial.damage < 1)).sum()
    assert broken > 0 and growing > 0, "the scene must grow and break bonds to cover the damage stage"
    assert (threaded.damage == serial.damage).all()
    # the only sums whose order threads change are the energy tallies
    assert np.allclose(threaded.x, serial.x, rtol=0, atol=1e-12 * np.abs(serial.x).max())
    assert np.allclose(threaded.v, serial.v, rtol=0, atol=1e-9 * np.abs(serial.v).max())


def test_a_small_scene_runs_serial_builds_unless_more_threads_are_asked_for():
    deck = deck_from(example("elastic_bar_impact_1d.json"), **{"bodies.flyer.spacing": 1e-3,
                                                               "bodies.target.spacing": 1e-3, "time.end": 1e-7})
    run(deck, write=False, progress=False)
    assert sphdmg._jit._serial_builds
    if numba.config.NUMBA_NUM_THREADS >= 2:
        run(deck, write=False, progress=False, threads=2)
        assert not sphdmg._jit._serial_builds
