"""Orthotropic wave speeds: a slender bar carries a longitudinal wave at the bar
speed sqrt(E/rho) of its axis, sqrt(E1/rho) along the fibres and sqrt(E2/rho)
across them (IM7/8552, docs/architecture.md §8.3)."""

import numpy as np
import pytest

from conftest import deck_from
from sphdmg.analysis.elastic_impact import crossing_time
from sphdmg.solver import run

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py

PLY = {"model": "orthotropic_elastic", "density": 1580, "e1": "171.42 GPa", "e2": "9.08 GPa", "e3": "9.08 GPa",
       "g12": "5.29 GPa", "g13": "5.29 GPa", "g23": "2.99 GPa", "nu12": 0.32, "nu13": 0.32, "nu23": 0.52,
       "notes": "IM7/8552, docs/architecture.md §8.3 (NASA CompDam_DGD)"}


def bar_wave_speed(axes, spacing=1e-3, length=0.1, width=0.004, end_time=3.5e-5):
    """Front speed between two gauges of a bar pushed at one end at 1 m/s."""
    g1, g2 = 0.3 * length, 0.7 * length
    deck = deck_from({
        "title": "orthotropic bar wave", "dimension": 3, "time": {"end": end_time},
        "materials": {"ply": PLY},
        "bodies": {"bar": {"material": "ply", "spacing": spacing, "axes": axes,
                           "geometry": {"type": "box", "min": [0, 0, 0], "max": [length, width, width]}}},
        "boundaries": [{"type": "velocity", "region": {"min": [0, 0, 0], "max": [2 * spacing, width, width]},
                        "velocity": [1.0, None, None]}],
        "gauges": {"near": {"body": "bar", "at": [g1, width / 2, width / 2], "record": ["velocity_x"]},
                   "far": {"body": "bar", "at": [g2, width / 2, width / 2], "record": ["velocity_x"]}},
    })
    r = run(deck, write=False, progress=False)
    sc = r.simulation.scene
    x = [sc.X[g.particle, 0] for g in sc.gauges]
    t1 = crossing_time(r.gauges["near"]["time"], r.gauges["near"]["velocity_x"], 0.5)
    t2 = crossing_time(r.gauges["far"]["time"], r.gauges["far"]["velocity_x"], 0.5)
    return (x[1] - x[0]) / (t2 - t1)


def test_wave_speed_along_fibres():
    c = bar_wave_speed({"a": [1, 0, 0], "b": [0, 1, 0]}, end_time=9e-6)
    assert c / np.sqrt(171.42e9 / 1580) == pytest.approx(1, abs=0.02)


def test_wave_speed_across_fibres():
    c = bar_wave_speed({"a": [0, 1, 0], "b": [1, 0, 0]}, end_time=3.5e-5)
    assert c / np.sqrt(9.08e9 / 1580) == pytest.approx(1, abs=0.02)
