"""Shared fixtures. Numba kernels are cached on disk (cache=True), so only the
first test session on a machine pays for compilation."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from sphdmg.deck.load import parse_deck

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def example(name: str) -> dict:
    return json.loads((EXAMPLES / name).read_text())


def deck_from(data: dict, **changes):
    """A validated deck from a dict, with dotted-path changes: deck_from(d, **{"time.end": 1e-6})."""
    data = copy.deepcopy(data)
    for path, value in changes.items():
        node = data
        keys = path.split(".")
        for key in keys[:-1]:
            node = node[int(key)] if isinstance(node, list) else node.setdefault(key, {})
        node[keys[-1]] = value
    data.setdefault("output", {})["file"] = "unused.h5"
    return parse_deck(data)


def flyer_plate_pair(spacing: float) -> tuple[dict, dict]:
    """The 1D flyer plate and the 3D column of 4 x 4 particles per layer (four
    symmetry planes), both at `spacing`, the column's gauge at a particle's centre."""
    one, three = example("flyer_plate_1d.json"), example("flyer_plate_3d.json")
    width = 4 * spacing
    for deck in (one, three):
        for body in deck["bodies"].values():
            body["spacing"] = spacing
    for body in three["bodies"].values():
        body["geometry"]["max"][:2] = [width, width]
    for plane in three["boundaries"]:
        plane["point"] = [width if v else 0 for v in plane["point"]]
    three["gauges"]["pmma"]["at"][:2] = [1.5 * spacing, 1.5 * spacing]
    return one, three


@pytest.fixture(scope="session", autouse=True)
def warm_kernels():
    """Compile (or load from cache) the step kernels once, on the smallest scene."""
    from sphdmg.simulation import Simulation

    d = example("elastic_bar_impact_1d.json")
    sim = Simulation(deck_from(d, **{"bodies.flyer.spacing": 1e-3, "bodies.target.spacing": 1e-3}))
    sim.step(sim.stable_dt())
