"""The serial and the threaded build of every kernel (sphdmg._jit.ThreadedKernel)
step a scene alike, on one thread and on two."""

import numba
import numpy as np
import pytest

from conftest import cracking_block, deck_from, example
from sphdmg.solver import Simulation, run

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


@pytest.mark.validation  # the cracking block, stepped twice
@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_the_threaded_builds_step_alike_on_one_thread_and_two():
    one, two = _steps(False, 1), _steps(False, 2)
    broken, growing = (one.state.damage >= 1.0).sum(), ((one.state.damage > 0) & (one.state.damage < 1)).sum()
    assert broken > 0 and growing > 0, "the scene must grow and break bonds to cover the damage stage"
    for name in ("damage", "x", "v", "sigma"):
        assert np.array_equal(getattr(one.state, name), getattr(two.state, name)), name


@pytest.mark.validation  # the cracking block, stepped twice
def test_the_serial_builds_step_as_the_threaded_ones_to_round_off():
    """The force pass is SLP-vectorised (sphdmg._jit, `superword`), and LLVM packs the
    serial loop and the threaded one's outlined body differently: a multiply-add
    fused in one is two roundings in the other."""
    serial, threaded = _steps(True, 1), _steps(False, 1)
    assert ((serial.state.damage >= 1.0) == (threaded.state.damage >= 1.0)).all()
    assert np.abs(serial.state.damage - threaded.state.damage).max() < 1e-10
    assert np.allclose(threaded.state.x, serial.state.x, rtol=0, atol=1e-12 * np.abs(serial.state.x).max())
    assert np.allclose(threaded.state.v, serial.state.v, rtol=0, atol=1e-9 * np.abs(serial.state.v).max())


def test_a_small_scene_runs_serial_builds_on_one_thread_whatever_was_asked():
    deck = deck_from(example("elastic_bar_impact_1d.json"), **{"bodies.flyer.spacing": 1e-3,
                                                               "bodies.target.spacing": 1e-3, "time.end": 1e-7})
    one = run(deck, write=False, progress=False)
    assert one.simulation.backend.serial and one.summary["kernel_builds"] == "serial"
    if numba.config.NUMBA_NUM_THREADS >= 2:
        two = run(deck, write=False, progress=False, threads=2)
        assert two.simulation.backend.serial and two.summary["threads"] == 1
        assert np.array_equal(one.simulation.state.x, two.simulation.state.x)
