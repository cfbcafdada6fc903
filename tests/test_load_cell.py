"""Load cells: the reaction of a grip (the force a fixed or velocity boundary applies
to keep its motion) and the grip's displacement, signed positive away from the body.

Unit tests: the sum over the grip against a hand sum of made-up forces, the sign at
either end, which boundary a particle held twice answers to, and the deck's refusals
(exit 2, the exact text). End to end (validation): an elastic bar pulled at a constant
grip velocity reads the modulus of its stress state as the slope of force / area
against grip displacement / length, within 2 %, at both grips, which agree; a bar
held still reads no force."""

import json

import numpy as np
import pytest

from conftest import deck_from
from sphdmg.deck.load import DeckError, parse_deck
from sphdmg.io.recorder import Recorder
from sphdmg.setup.scene import build_scene

E = 200e9
LENGTH = 0.01
PULL = 1.0  # m/s: strain rate 100 /s, 0.1 % strain in the 10 us run, a wave crosses the bar in 2 us


def bar(dim: int = 1, particles: int = 100, fixed_grip: int = 2, moving_grip: int = 4, pull: float = PULL,
        end: float = 1e-5, poisson_ratio: float = 0.0, across: int = 4) -> dict:
    """A steel bar along x, `particles` long and `across` particles wide in 2D / 3D,
    with a grip of `fixed_grip` particles at x = 0 and one of `moving_grip` at x =
    LENGTH pulled at `pull`, its initial velocity linear from 0 to `pull` along the
    bar as a user writes it (which the grips hold a little differently, so it rings).
    In 1D the low grip is `fixed`; in 2D and 3D both grips hold x only, so that the
    lateral faces are free up to the grips and the stress uniaxial."""
    s = LENGTH / particles
    lo, hi = fixed_grip * s, LENGTH - moving_grip * s
    far = [-1.0] * dim, [1.0] * dim
    free = [None] * (dim - 1)
    low = ({"type": "fixed"} if dim == 1 else {"type": "velocity", "velocity": [0.0, *free]}) | {
        "region": {"min": far[0], "max": [lo, *far[1][1:]]}}
    high = {"type": "velocity", "region": {"min": [hi, *far[0][1:]], "max": far[1]}, "velocity": [pull, *free]}
    cell = {"record": ["force_x", "displacement_x"], "length": hi - lo + s,
            "area": (across * s) ** (dim - 1)}  # 1D: a bar of unit section; the length: between the grips' inner particles
    return {
        "title": "load cell bar", "dimension": dim, "time": {"end": end},
        "materials": {"steel": {"model": "linear_elastic", "density": 7850, "youngs_modulus": E,
                                "poisson_ratio": poisson_ratio}},
        "bodies": {"bar": {"material": "steel", "spacing": s,
                           "geometry": {"type": "box", "min": [0.0] * dim, "max": [LENGTH] + [across * s] * (dim - 1)},
                           "velocity": {"type": "linear", "axis": 0, "from": 0.0, "to": pull}}},
        "boundaries": [low, high],
        "gauges": {"fixed": {"type": "load_cell", "boundary": 0, **cell},
                   "moving": {"type": "load_cell", "boundary": 1, **cell}},
    }


class _State:
    """What the recorder reads of a state: time, positions, forces."""

    def __init__(self, scene, force, x=None):
        self.time, self.force = 0.0, force
        self.x = scene.X.copy() if x is None else x


def _sample(scene, state) -> dict:
    recorder = Recorder(scene, (), None, "{}", scene.dim, damage=False)
    recorder.sample_gauges(state)
    return {name: {q: v[0] for q, v in series.items()} for name, series in recorder.gauges.items()}


# ---------------------------------------------------------------- the sum, unit


def test_the_reading_is_the_negative_force_summed_over_the_grip_signed_away_from_the_body():
    d = bar(dim=2, particles=20, across=3)
    d["gauges"]["fixed"]["record"] = ["force_x", "displacement_x", "displacement_y"]
    scene = build_scene(deck_from(d))
    rng = np.random.default_rng(1)
    force = rng.normal(size=(scene.n_total, 3))
    x = scene.X + rng.normal(scale=1e-6, size=scene.X.shape)
    read = _sample(scene, _State(scene, force, x))
    s = LENGTH / 20
    low = np.nonzero(scene.X[: scene.n, 0] < 2 * s)[0]
    high = np.nonzero(scene.X[: scene.n, 0] > LENGTH - 4 * s)[0]
    assert (len(low), len(high)) == (6, 12)  # two and four columns of three
    # the grip pulls the body towards -x at x = 0 and towards +x at x = LENGTH: both read its pull
    assert read["fixed"]["force_x"] == pytest.approx(force[low, 0].sum(), rel=1e-12)
    assert read["moving"]["force_x"] == pytest.approx(-force[high, 0].sum(), rel=1e-12)
    u = x - scene.X
    assert read["fixed"]["displacement_x"] == pytest.approx(-u[low, 0].mean(), rel=1e-12)
    assert read["moving"]["displacement_x"] == pytest.approx(u[high, 0].mean(), rel=1e-12)
    # across the bar the grip sits centred: +y
    assert read["fixed"]["displacement_y"] == pytest.approx(u[low, 1].mean(), rel=1e-12)
    assert read["fixed"]["time"] == 0.0


def test_a_particle_two_grips_hold_answers_to_the_later_one_which_sets_its_velocity():
    d = bar(dim=1, particles=20)
    s = LENGTH / 20
    # a second fixed boundary over the first grip's inner particle, and a load cell on it
    d["boundaries"].append({"type": "fixed", "region": {"min": [1.0 * s], "max": [2.0 * s]}})
    d["gauges"]["inner"] = {"type": "load_cell", "boundary": 2, "record": ["force_x", "displacement_x"]}
    scene = build_scene(deck_from(d))
    force = np.zeros((scene.n_total, 3))
    force[:, 0] = np.arange(scene.n_total) + 1.0
    x = scene.X.copy()
    x[:2, 0] -= [1e-6, 3e-6]
    read = _sample(scene, _State(scene, force, x))
    assert read["fixed"]["force_x"] == 1.0  # particle 0 alone: particle 1 answers to boundary 2
    assert read["inner"]["force_x"] == 2.0
    # the displacement is of the region's particles, whoever holds them
    assert read["fixed"]["displacement_x"] == pytest.approx(2e-6, rel=1e-12)


def test_a_grip_every_particle_of_which_a_later_boundary_holds_is_refused():
    d = bar(dim=1, particles=20)
    d["boundaries"].append({"type": "fixed", "region": {"min": [-1.0], "max": [0.01]}})
    with pytest.raises(DeckError) as err:
        build_scene(deck_from(d))
    assert err.value.issues == [("gauges.fixed.boundary", "every particle of boundary 0 is also held along x by a "
                                 "later boundary, which sets its velocity: this grip applies no force along x")]


def test_a_particle_gauge_deck_resolves_to_the_same_text_as_before_load_cells():
    deck = deck_from(bar(dim=1) | {"gauges": {"mid": {"body": "bar", "at": [0.005]}}})
    resolved = json.loads(deck.model_dump_json(by_alias=True))
    assert resolved["gauges"] == {"mid": {"body": "bar", "at": [0.005], "record": ["stress_xx"]}}
    assert parse_deck(resolved | {"output": {"file": "unused.h5"}}).gauges["mid"].type == "particle"


# ---------------------------------------------------------------- bad input, unit


def _message(tmp_path, d) -> str:
    d.setdefault("output", {})["file"] = "out.h5"
    with pytest.raises(DeckError) as err:
        parse_deck(d, "deck.json", base_dir=tmp_path)
    return str(err.value)


def _with(**changes) -> dict:
    d = bar(dim=2, particles=20, across=3)
    for path, value in changes.items():
        node = d
        keys = path.split(".")
        for key in keys[:-1]:
            node = node[int(key)] if isinstance(node, list) else node[key]
        if value is None:
            del node[keys[-1]]
        else:
            node[keys[-1]] = value
    return d


SYMMETRY = {"type": "symmetry", "point": [0.0, 0.0], "normal": [0.0, 1.0]}

BAD = [
    ("boundary_out_of_range", dict(**{"gauges.moving.boundary": 2}),
     "gauges.moving.boundary: expected the index of a fixed or velocity boundary (0, 1), got 2; the deck has 2 "
     "boundaries"),
    ("no_grip_at_all", dict(boundaries=[]),
     "gauges.fixed.boundary: expected the index of a fixed or velocity boundary (none: the deck has no fixed or "
     "velocity boundary), got 0; the deck has 0 boundaries\n  "
     "gauges.moving.boundary: expected the index of a fixed or velocity boundary (none: the deck has no fixed or "
     "velocity boundary), got 1; the deck has 0 boundaries"),
    ("symmetry_plane", dict(boundaries=[SYMMETRY, *bar(dim=2, particles=20, across=3)["boundaries"]]),
     "gauges.fixed.boundary: boundary 0 is a symmetry plane, which holds no particle; expected the index of a "
     "fixed or velocity boundary (1, 2)"),
    ("negative_index", dict(**{"gauges.fixed.boundary": -1}),
     "gauges.fixed.boundary: must be at least 0, got -1"),
    ("free_component", dict(**{"gauges.moving.record": ["displacement_y", "force_y"]}),
     "gauges.moving.record.1: boundary 1 leaves component y free (its velocity is null there), so it applies no "
     "force along y; expected a force component the boundary holds"),
    ("beyond_the_dimension", dict(**{"gauges.moving.record": ["force_z"]}),
     "gauges.moving.record.0: expected a component of the deck's dimension 2 (force_x, force_y), got 'force_z'"),
    ("area_without_length", dict(**{"gauges.fixed.length": None}),
     "gauges.fixed.length: required with area: the stress-strain curve needs both the section area and the "
     "gauge length"),
    # the slow lane's mutated decks found this one ending in a traceback (KeyError 'gt')
    ("zero_area", dict(**{"gauges.fixed.area": 0.0}),
     "gauges.fixed.area: expected a finite area greater than 0, got 0.0"),
    ("area_in_metres", dict(**{"gauges.fixed.area": "5 mm"}),
     "gauges.fixed.area: '5 mm' has the dimension of length (m), expected area (m^2)"),
    ("particle_quantity", dict(**{"gauges.fixed.record": ["stress_xx"]}),
     "gauges.fixed.record.0: expected 'force_x', 'force_y', 'force_z', 'displacement_x', 'displacement_y' or "
     "'displacement_z', got 'stress_xx'"),
    ("no_record", dict(**{"gauges.fixed.record": None}),
     "gauges.fixed.record: required field is missing"),
    # a grip and no body: a load cell that lost its type, not a particle gauge without a body
    ("no_type", dict(**{"gauges.fixed.type": None}),
     "gauges.fixed.type: required field is missing"),
    ("unknown_kind", dict(**{"gauges.fixed.type": "strain_gauge"}),
     "gauges.fixed: expected a particle gauge (body, at, record; type 'particle' or none), a load cell "
     "(type 'load_cell', boundary, record) or a body gauge (type 'body', body, record)"),
]  # fmt: skip


@pytest.mark.parametrize("changes, line", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_a_bad_load_cell_names_its_field(tmp_path, changes, line):
    assert _message(tmp_path, _with(**changes)) == f"invalid deck deck.json:\n  {line}"


def test_an_area_takes_units(tmp_path):
    d = _with(**{"gauges.fixed.area": "2.5 mm^2"})
    d["output"] = {"file": "out.h5"}
    assert parse_deck(d, base_dir=tmp_path).gauges["fixed"].area == pytest.approx(2.5e-6, rel=1e-12)


def test_a_bad_load_cell_exits_2_at_the_command_line(tmp_path):
    from sphdmg import cli

    d = _with(**{"gauges.moving.boundary": 7})
    d["output"] = {"file": str(tmp_path / "out.h5")}
    path = tmp_path / "deck.json"
    path.write_text(json.dumps(d))
    assert cli.main(["validate", str(path)]) == 2


# ---------------------------------------------------------------- end to end


def _pulled(d: dict):
    from sphdmg.solver import run

    result = run(deck_from(d), write=False, progress=False)
    fixed, moving = result.gauges["fixed"], result.gauges["moving"]
    cell = d["gauges"]["fixed"]
    # the grips' separation change: both displacements are positive away from the body
    strain = (fixed["displacement_x"] + moving["displacement_x"]) / cell["length"]
    return fixed, moving, strain, cell["area"]


def _slope(strain, stress) -> float:
    """Least-squares slope over the last three quarters: past the first wave transits."""
    late = slice(len(strain) // 4, None)
    return float(np.polyfit(strain[late], stress[late], 1)[0])


def _check_pulled_bar(d: dict, modulus: float, agreement: float):
    fixed, moving, strain, area = _pulled(d)
    assert fixed["displacement_x"].max() == 0.0  # the fixed grip does not move
    assert strain[-1] == pytest.approx(PULL * moving["time"][-1] / d["gauges"]["fixed"]["length"], rel=1e-9)
    for grip in (fixed, moving):
        assert grip["force_x"][-1] > 0  # pulled apart: both grips read tension
        assert _slope(strain, grip["force_x"] / area) / modulus - 1 == pytest.approx(0, abs=0.02)
    late = slice(len(strain) // 2, None)
    difference = np.abs(fixed["force_x"] - moving["force_x"])[late].max()
    assert difference <= agreement * moving["force_x"][-1]


@pytest.mark.validation  # a whole run
def test_a_pulled_1d_bar_reads_the_modulus_at_both_grips_which_agree():
    # 1D is uniaxial strain: with Poisson's ratio 0 its modulus lambda + 2 mu is E
    _check_pulled_bar(bar(dim=1), E, agreement=0.01)


@pytest.mark.validation  # a whole run
def test_a_pulled_3d_bar_with_free_lateral_faces_reads_youngs_modulus():
    # 40 x 4 x 4 particles, Poisson's ratio 0.3: uniaxial stress, so E and not lambda + 2 mu (35 % more)
    _check_pulled_bar(bar(dim=3, particles=40, poisson_ratio=0.3), E, agreement=0.02)


@pytest.mark.validation  # a whole run
def test_a_bar_held_still_at_both_ends_reads_no_force():
    d = bar(dim=1, pull=0.0)
    d["bodies"]["bar"]["velocity"] = [0.0]
    d["boundaries"][1] = {"type": "fixed", "region": d["boundaries"][1]["region"]}
    fixed, moving, strain, _ = _pulled(d)
    assert len(fixed["time"]) > 100
    for grip in (fixed, moving):
        assert np.all(grip["force_x"] == 0.0) and np.all(grip["displacement_x"] == 0.0)
