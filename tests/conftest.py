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
    from sphdmg.solver import Simulation

    d = example("elastic_bar_impact_1d.json")
    sim = Simulation(deck_from(d, **{"bodies.flyer.spacing": 1e-3, "bodies.target.spacing": 1e-3}))
    sim.step(sim.stable_dt())


AL = {"model": "elastic_plastic_hydro", "density": 2703, "shear_modulus": "27.6 GPa", "yield_stress": "0.29 GPa",
      "hardening_modulus": 0,
      "eos": {"type": "mie_gruneisen", "c0": 5240, "s1": 1.4, "s2": 0, "s3": 0, "gamma0": 1.97, "b": 0.48}}


def cracking_block():
    """A block torn apart along z onto a slab, so that contact, initiation, growth,
    failure, the visibility rule and the bond-set update all run."""
    side = 6e-4
    damage = {"initiation": {"law": "cochran_banner", "spall_strength": "20 MPa"},
              "growth": {"law": "cochran_banner", "critical_damage": "0.01 mm"},
              "visibility": {"rule": "neighbour_shadow", "mode": 3, "cone": 30}}
    return deck_from({
        "title": "threads", "dimension": 3, "kernel": {"h_factor": 1.3}, "time": {"end": 1.0},
        "viscosity": {"linear": 0.5, "quadratic": 1.0}, "materials": {"al": AL},
        "bodies": {
            "block": {"material": "al", "spacing": 1e-4, "damage": damage,
                      "velocity": {"type": "linear", "axis": 2, "from": "-200 m/s", "to": "200 m/s"},
                      "geometry": {"type": "box", "min": [0, 0, 0], "max": [side, side, side]}},
            "slab": {"material": "al", "spacing": 1e-4, "velocity": [0, 0, "-300 m/s"],
                     "geometry": {"type": "box", "min": [0, 0, side + 0.5e-4], "max": [side, side, side + 2.5e-4]}}},
        "contact": [{"bodies": ["block", "slab"]}], "output": {"file": "threads.h5"}})


@pytest.hookimpl(tryfirst=True)  # before `-m` picks a lane (pyproject.toml registers them; README: a command each)
def pytest_collection_modifyitems(items):
    """Every test in exactly one lane: `slow` if it (or its parameter) is marked so, else
    `validation` if it or its module is (``pytestmark = pytest.mark.validation``: whole
    runs, subprocesses, fresh compilations), else `unit`, which must stay under a minute.
    A slow test of a validation module is in the slow lane only, so a module's lane mark
    moves from the module onto each of its tests."""
    lanes = []
    for item in items:
        marks = {m.name for m in item.iter_markers()}
        lanes.append((item, "slow" if "slow" in marks else "validation" if "validation" in marks else "unit"))
    for item, lane in lanes:
        for node in item.listchain():
            node.own_markers[:] = [m for m in node.own_markers if m.name not in ("unit", "validation")]
        if lane != "slow":
            item.add_marker(lane)
