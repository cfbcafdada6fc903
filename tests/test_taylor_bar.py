"""Taylor bar (copper at 227 m/s on a rigid wall, examples/taylor_bar_3d.json):
the final length against the published 21.4-21.7 mm."""

import numpy as np
import pytest

from conftest import deck_from, example
from sphdmg.solver import run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

PUBLISHED = (21.4e-3, 21.7e-3)


def final_length(spacing: str) -> float:
    d = deck_from(example("taylor_bar_3d.json"), **{"bodies.bar.spacing": spacing})
    r = run(d, write=False, progress=False)
    sim = r.simulation
    m = sim.scene.mass
    mean_velocity = m @ sim.state.v[: sim.scene.n, 2] / m.sum()
    assert abs(mean_velocity) < 0.05 * 227, "the bar has not come to rest (what is left is elastic ringing)"
    # the top face lies half a cell above the top particles
    cell = sim.scene.volume[0] / float(spacing.split()[0]) ** 2 * 1e6
    return sim.state.x[: sim.scene.n, 2].max() + 0.5 * cell


@pytest.mark.parametrize("spacing", [pytest.param("0.8 mm", id="coarse"),
                                     pytest.param("0.4 mm", id="full", marks=pytest.mark.slow)])
def test_final_length_within_ten_percent_of_published(spacing):
    length = final_length(spacing)
    print(f"final length {length * 1e3:.2f} mm at spacing {spacing}")
    assert 0.9 * PUBLISHED[0] <= length <= 1.1 * PUBLISHED[1]
