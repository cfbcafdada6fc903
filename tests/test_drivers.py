"""Damage drivers are generated per set of laws and cached across processes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sphdmg.core.damage import needs_mask
from sphdmg.core.drivers import drivers
from sphdmg.hookspecs import jit
from sphdmg.registry import get_registry

PROBE = """
import json
from sphdmg.deck.load import load_deck
from sphdmg.solver import Simulation
sim = Simulation(load_deck("examples/flyer_plate_1d.json", ["time.end=1 ns"]))
sim.step(sim.stable_dt())
driver = sim.damage_laws[0].driver
builds = (driver.damage_bonds.serial, driver.damage_bonds.threaded)
print(json.dumps({"file": driver.__file__, "hits": sum(sum(b.stats.cache_hits.values()) for b in builds)}))
"""


ROOT = Path(__file__).resolve().parents[1]


def _probe():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.validation  # two fresh processes
def test_a_second_process_loads_the_driver_from_the_cache():
    first, second = _probe(), _probe()
    assert first["file"] == second["file"]
    assert second["hits"] >= 1


def test_one_module_per_set_of_laws():
    cb_init = get_registry().laws("initiation")["cochran_banner"].law
    cb_grow = get_registry().laws("growth")["cochran_banner"].law
    immediate = get_registry().laws("growth")["immediate"].law
    crit = cb_init.compile(cb_init.config(law="cochran_banner", spall_strength=1e9))[0]
    grow = cb_grow.compile(cb_grow.config(law="cochran_banner", critical_damage=1e-5))[0]
    now = immediate.compile(immediate.config(law="immediate"))[0]
    assert drivers(crit, grow) is drivers(crit, grow)
    assert drivers(crit, grow) is not drivers(crit, now)


@pytest.mark.validation  # compiles a driver afresh
def test_kernels_defined_in_a_function_still_drive_damage():
    @jit
    def always(q, params):
        return 2.0

    @jit
    def halve(q, params, state, damage):
        return damage + 0.5

    driver = drivers(always, halve)
    X = np.array([[0.0, 0, 0], [1e-3, 0, 0]])
    offsets, neighbours = np.array([0, 1, 2]), np.array([1, 0])
    damage, damaging, failed = np.zeros(2), np.zeros(2, np.bool_), np.zeros(2, np.bool_)
    nothing = needs_mask([])
    sigma = np.zeros((2, 3, 3))
    axes = np.ascontiguousarray(np.broadcast_to(np.eye(3), (2, 3, 3)))
    for expected in (0.5, 1.0):
        driver.damage_bonds(0, 2, np.zeros(1), nothing, np.zeros(1), nothing, False, np.zeros(0), 0.0, 0.0, False, np.zeros(2, np.int64), np.full(2, -1), X.copy(), X, offsets,
                            neighbours, sigma, axes, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(0), 1e-9, damage,
                            damaging, np.zeros(2, np.bool_), np.zeros((2, 1)), failed, np.zeros(2, np.bool_),
                            np.zeros(0), np.zeros(0),
                            np.array([0, 1], np.int8), np.zeros(2, np.int8), np.zeros(2, np.bool_))
        assert damage.tolist() == [expected, expected]
    assert failed.all()
