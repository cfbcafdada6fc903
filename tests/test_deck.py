"""The deck: what a user sees for a bad deck, `--set` overrides, units, the examples."""

import copy
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from sphdmg.deck.load import DeckError, apply_overrides, parse_deck
from sphdmg.deck.units import UnitError, to_si

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
BASE_DECK = EXAMPLES / "elastic_bar_impact_1d.json"


def _base() -> dict:
    return json.loads(BASE_DECK.read_text())


def _cli(*args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sphdmg", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def _set(*keys, value):
    """A modification that sets deck[k0][k1]... = value."""

    def modify(deck):
        node = deck
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value

    return modify


def _delete(*keys):
    def modify(deck):
        node = deck
        for key in keys[:-1]:
            node = node[key]
        del node[keys[-1]]

    return modify


def _malformed(deck):
    return "{," + json.dumps(deck)[1:]  # the JSON text itself, broken on line 1


# (case id, modification of the example deck, expected message lines after the head;
#  "{cwd}" stands for the directory the command runs in)
BAD_DECKS = [
    ("dimension_not_a_number", _set("dimension", value="one"),
     ["dimension: expected 1, 2 or 3, got 'one'"]),
    ("spacing_bool", _set("bodies", "flyer", "spacing", value=True),
     ["bodies.flyer.spacing: expected a number or a quantity string such as '5 mm', got true"]),
    ("missing_end_time", _delete("time", "end"),
     ["time.end: required field is missing"]),
    ("unknown_material", _set("bodies", "flyer", "material", value="steal"),
     ["bodies.flyer.material: unknown material 'steal'; defined: steel"]),
    ("pressure_in_m_per_s", _set("materials", "steel", "youngs_modulus", value="200 m/s"),
     ["materials.steel.youngs_modulus: '200 m/s' has the dimension of velocity (m/s), expected pressure (Pa)"]),
    ("negative_density", _set("materials", "steel", "density", value=-7850),
     ["materials.steel.density: must be greater than 0, got -7850"]),
    ("nan_velocity", _set("bodies", "flyer", "velocity", value=[float("nan")]),
     ["bodies.flyer.velocity.0: expected a finite number, got nan"]),
    ("unknown_geometry", _set("bodies", "flyer", "geometry", "type", value="cube"),
     ["bodies.flyer.geometry: unknown type 'cube'; expected one of 'box', 'cylinder', 'sphere', 'laminate'"]),
    ("malformed_json", _malformed,
     ["(deck): malformed JSON at line 1, column 2: Expecting property name enclosed in double quotes"]),
    ("unknown_field", _set("bodies", "flyer", "colour", value="red"),
     ["bodies.flyer.colour: unknown field; expected one of: material, spacing, geometry, velocity, axes, damage"]),
    ("poisson_ratio_too_large", _set("materials", "steel", "poisson_ratio", value=0.6),
     ["materials.steel.poisson_ratio: must be less than 0.5, got 0.6"]),
    ("spacing_larger_than_body", _set("bodies", "flyer", "spacing", value=0.01),
     ["bodies.flyer.spacing: 0.01 m is larger than the body (smallest extent 0.005 m)"]),
    ("overlapping_bodies", _set("bodies", "flyer", "geometry", "max", value=[0.002]),
     ["bodies.target.geometry: overlaps body 'flyer'"]),
    ("gauge_outside_body", _set("gauges", "mid", "at", value=[0.02]),
     ["gauges.mid.at: [0.02] is outside body 'target'"]),
    ("output_directory_missing", _set("output", "file", value="no/such/dir/out.h5"),
     ["output.file: cannot write 'no/such/dir/out.h5': directory '{cwd}/no/such/dir' does not exist"]),
    ("velocity_components", _set("bodies", "flyer", "velocity", value=[100.0, 0.0]),
     ["bodies.flyer.velocity: expected 1 component (dimension 1), got 2"]),
    ("unknown_contact_body", _set("contact", 0, "bodies", value=["flyer", "targt"]),
     ["contact.0.bodies.1: unknown body 'targt'; defined: flyer, target"]),
    ("velocity_not_a_vector", _set("bodies", "flyer", "velocity", value="100 m/s"),
     ["bodies.flyer.velocity: expected a list of components, or an object with type 'linear' or "
      "'cantilever_mode', got '100 m/s'"]),
]  # fmt: skip


def _write(tmp_path: Path, modify, name="deck.json") -> Path:
    deck = _base()
    text = modify(deck)
    path = tmp_path / name
    path.write_text(text if isinstance(text, str) else json.dumps(deck, indent=2))
    return path


@pytest.fixture(scope="module")
def bad_deck_runs(tmp_path_factory):
    """`sphdmg validate` on every bad deck, a few at a time (each run is mostly start-up)."""
    runs = {}
    for case, modify, _ in BAD_DECKS:
        folder = tmp_path_factory.mktemp(case)
        runs[case] = (folder, _write(folder, modify))
    with ThreadPoolExecutor(max_workers=min(8, 2 * (os.cpu_count() or 1))) as pool:
        futures = {case: pool.submit(_cli, "validate", path, cwd=folder) for case, (folder, path) in runs.items()}
        return {case: (*runs[case], future.result()) for case, future in futures.items()}


@pytest.mark.validation  # a `sphdmg validate` process per deck
@pytest.mark.parametrize("case, lines", [(c[0], c[2]) for c in BAD_DECKS], ids=[c[0] for c in BAD_DECKS])
def test_bad_deck_cli(bad_deck_runs, case, lines):
    folder, path, result = bad_deck_runs[case]
    cwd = str(folder.resolve())
    expected = "".join([f"invalid deck {path}:\n"] + [f"  {line.format(cwd=cwd)}\n" for line in lines])
    assert "Traceback" not in result.stdout + result.stderr
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stderr == expected
    assert result.stdout == ""


def test_nan_is_written_as_json_nan(tmp_path):
    """The NaN case above goes through the JSON text `NaN`, which Python's json reads."""
    path = _write(tmp_path, _set("bodies", "flyer", "velocity", value=[float("nan")]))
    assert "[\n        NaN\n      ]" in path.read_text()


# more messages, checked in-process (same text as the command line prints)
MESSAGES = [
    ("dimension_bool", _set("dimension", value=True), "dimension: expected 1, 2 or 3, got true"),
    ("h_factor_bool", _set("kernel", "h_factor", value=True), "kernel.h_factor: expected a number, got true"),
    ("h_factor_string", _set("kernel", "h_factor", value="big"), "kernel.h_factor: expected a number, got 'big'"),
    ("poisson_string", _set("materials", "steel", "poisson_ratio", value="0.3"),
     "materials.steel.poisson_ratio: expected a number, got '0.3'"),
    ("poisson_nan", _set("materials", "steel", "poisson_ratio", value=float("nan")),
     "materials.steel.poisson_ratio: expected a finite number, got nan"),
    ("cfl_too_large", _set("time", "cfl", value=2), "time.cfl: must be at most 0.5, got 2"),
    ("cfl_past_one_spacing", lambda deck: deck.update(time={**deck["time"], "cfl": 0.5}, kernel={"h_factor": 2.5}),
     "time.cfl: expected at most 1 / kernel.h_factor = 0.4 with h_factor 2.5, got 0.5"),
    ("end_time_unreadable", _set("time", "end", value="abc"),
     "time.end: cannot read quantity 'abc': expected '<number> <unit>', e.g. '4 us'"),
    ("end_time_null", _set("time", "end", value=None),
     "time.end: expected a number or a quantity string such as '4 us', got null"),
    ("contact_one_body", _set("contact", 0, "bodies", value=["flyer"]),
     "contact.0.bodies: expected at least 2 items, got 1"),
    ("bodies_list", _set("bodies", value=[]), "bodies: expected an object, got a list"),
    ("geometry_string", _set("bodies", "flyer", "geometry", value="box"),
     "bodies.flyer.geometry: expected an object, got 'box'"),
    ("min_not_a_list", _set("bodies", "flyer", "geometry", "min", value="0"),
     "bodies.flyer.geometry.min: expected a list, got '0'"),
    ("unknown_material_field", _set("materials", "steel", "colour", value=1),
     "materials.steel.colour: unknown field; expected one of: model, density, youngs_modulus, poisson_ratio, notes"),
    ("unknown_material_model", _set("materials", "steel", "model", value="rubber"),
     "materials.steel: unknown model 'rubber'; expected one of 'linear_elastic', 'orthotropic_elastic', 'elastic_plastic_hydro'"),
    ("missing_material_model", _delete("materials", "steel", "model"),
     "materials.steel: required field 'model' is missing"),
    ("unknown_velocity_type", _set("bodies", "flyer", "velocity", value={"type": "spin"}),
     "bodies.flyer.velocity: expected a list of components, or an object with type 'linear' or "
     "'cantilever_mode', got type 'spin'"),
    ("untyped_velocity", _set("bodies", "flyer", "velocity", value={"axis": 0, "from": 0, "to": 1}),
     "bodies.flyer.velocity: expected a list of components, or an object with type 'linear' or "
     "'cantilever_mode', got an object without type"),
    ("linear_velocity_field", _set("bodies", "flyer", "velocity", value={"type": "linear", "axis": 0, "from": 0}),
     "bodies.flyer.velocity.to: required field is missing"),  # no pydantic tag 'linear' in the path
    ("linear_velocity_extra", _set("bodies", "flyer", "velocity",
                                   value={"type": "linear", "axis": 0, "from": 0, "to": 1, "x": 2}),
     "bodies.flyer.velocity.x: unknown field; expected one of: type, axis, from, to, component"),
    ("axis_float", _set("bodies", "flyer", "velocity", value={"type": "linear", "axis": 0.0, "from": 0, "to": 1}),
     "bodies.flyer.velocity.axis: expected an integer, got 0.0"),
    ("angle_in_metres", _set("bodies", "flyer", "geometry",
                             value={"type": "laminate", "min": [0], "max": [1], "stacking": ["45 m"], "ply_thickness": 1}),
     "bodies.flyer.geometry.stacking.0: '45 m' has the dimension of length (m), expected angle (deg)"),
    ("unknown_boundary", _set("boundaries", value=[{"type": "wall"}]),
     "boundaries.0: unknown type 'wall'; expected one of 'symmetry', 'fixed', 'velocity'"),
    ("unknown_gauge_quantity", _set("gauges", "mid", "record", value=["stress"]),
     "gauges.mid.record.0: expected 'stress_xx', 'stress_yy', 'stress_zz', 'stress_yz', 'stress_xz', 'stress_xy', "
     "'velocity_x', 'velocity_y', 'velocity_z', 'displacement_x', 'displacement_y' or 'displacement_z', got 'stress'"),
]  # fmt: skip


@pytest.mark.parametrize("modify, line", [c[1:] for c in MESSAGES], ids=[c[0] for c in MESSAGES])
def test_bad_deck_message(tmp_path, modify, line):
    deck = _base()
    modify(deck)
    with pytest.raises(DeckError) as err:
        parse_deck(deck, "deck.json", base_dir=tmp_path)
    assert str(err.value) == f"invalid deck deck.json:\n  {line}"


def test_not_an_object():
    with pytest.raises(DeckError) as err:
        parse_deck([1, 2], "deck.json")
    assert str(err.value) == "invalid deck deck.json:\n  (deck): a deck is a JSON object, got list"


def test_example_deck_parses(tmp_path):
    deck = parse_deck(_base(), "deck.json", base_dir=tmp_path)
    assert deck.time.end == pytest.approx(4e-6)
    assert deck.materials["steel"].youngs_modulus == pytest.approx(200e9)
    assert deck.bodies["flyer"].velocity == [100.0]


# ---------------------------------------------------------------- --set overrides


def test_override_value_with_unit(tmp_path):
    data = apply_overrides(_base(), ['time.end="2 us"', "time.cfl=0.2"])
    assert data["time"] == {"end": "2 us", "cfl": 0.2}
    assert parse_deck(data, base_dir=tmp_path).time.end == pytest.approx(2e-6)
    # unquoted, as the shell passes --set time.end='2 us': not JSON, so taken as a string
    assert apply_overrides(_base(), ["time.end=2 us"])["time"]["end"] == "2 us"


def test_override_list_and_index(tmp_path):
    data = apply_overrides(_base(), ["bodies.flyer.velocity=[50]", "contact.0.distance_factor=1.2"])
    deck = parse_deck(data, base_dir=tmp_path)
    assert deck.bodies["flyer"].velocity == [50.0]
    assert deck.contact[0].distance_factor == 1.2
    assert deck.contact[0].bodies == ["flyer", "target"]


def test_override_creates_nested_keys(tmp_path):
    data = _base()
    assert "hourglass" not in data
    data = apply_overrides(data, ["hourglass.coefficient=5"])
    assert data["hourglass"] == {"coefficient": 5}
    assert parse_deck(data, base_dir=tmp_path).hourglass.coefficient == 5.0
    assert apply_overrides({}, ["a.b.c=1"]) == {"a": {"b": {"c": 1}}}


@pytest.mark.parametrize(
    "override, line",
    [
        ("title.x=1", "title.x: title is 'Elastic bar impact, 1D', not an object"),
        ("time.end.value=1", "time.end.value: time.end is '4 us', not an object"),
        ("contact.3.distance_factor=1", "contact.3.distance_factor: '3' is not an index of the list at contact"),
        ("contact.first.distance_factor=1", "contact.first.distance_factor: 'first' is not an index of the list at contact"),
        ("time.end", "time.end: an override is PATH=VALUE, e.g. time.end='2 us'"),
        ("time..end=1", "time..end: an override path is field names joined by '.', e.g. time.end"),
    ],
)
def test_override_errors(override, line):
    with pytest.raises(DeckError) as err:
        apply_overrides(_base(), [override])
    assert str(err.value) == f"invalid deck --set:\n  {line}"


def test_override_cli(tmp_path):
    path = tmp_path / "deck.json"
    path.write_text(BASE_DECK.read_text())
    result = _cli("validate", path, "--set", "time.end=2 us", "--set", "title.x=1", cwd=tmp_path)
    assert "Traceback" not in result.stdout + result.stderr
    assert result.returncode == 2
    assert result.stderr == "invalid deck --set:\n  title.x: title is 'Elastic bar impact, 1D', not an object\n"


def test_override_cli_missing_equals(tmp_path):
    path = tmp_path / "deck.json"
    path.write_text(BASE_DECK.read_text())
    result = _cli("validate", path, "--set", "time.end", cwd=tmp_path)
    assert "Traceback" not in result.stdout + result.stderr
    assert result.returncode == 2
    assert result.stderr == "invalid deck --set:\n  time.end: an override is PATH=VALUE, e.g. time.end='2 us'\n"


# ---------------------------------------------------------------- units


@pytest.mark.parametrize(
    "text, dimension, si",
    [
        ("304 m/s", "velocity", 304.0),
        ("4 us", "time", 4e-6),
        ("4 µs", "time", 4e-6),  # micro sign
        ("4 μs", "time", 4e-6),  # Greek mu
        ("200 GPa", "pressure", 200e9),
        ("1.2 GPa", "pressure", 1.2e9),
        ("2703 kg/m^3", "density", 2703.0),
        ("2703 kg / m^3", "density", 2703.0),
        ("5 mm", "length", 5e-3),
        ("1 m s^-1", "velocity", 1.0),  # a space multiplies: not "ms^-1"
        ("2.9e-8 MPa^-3", "inverse_pressure_cubed", 2.9e-8 * 1e-18),
        ("45 deg", "angle", 45.0),
        ("45", "angle", 45.0),
        (45, "angle", 45.0),
        (0.5 * math.pi, "length", 0.5 * math.pi),
        (7, "pressure", 7.0),
    ],
)
def test_to_si(text, dimension, si):
    value = to_si(text, dimension)
    assert isinstance(value, float)
    assert value == pytest.approx(si, rel=1e-12)


def test_radians_to_degrees():
    assert to_si(f"{math.pi / 4} rad", "angle") == pytest.approx(45.0)


@pytest.mark.parametrize(
    "value, dimension, message",
    [
        ("200 m/s", "pressure", "'200 m/s' has the dimension of velocity (m/s), expected pressure (Pa)"),
        ("abc", "pressure", "cannot read quantity 'abc': expected '<number> <unit>', e.g. '200 GPa'"),
        ("5 furlongs", "length", "unknown unit 'furlongs'"),
        ("5 m m", "length", "'5 m m' has the dimension of m^2, expected length (m)"),
        ("45 m", "angle", "'45 m' has the dimension of length (m), expected angle (deg)"),
        (True, "velocity", "expected a number or a quantity string such as '304 m/s', got true"),
        ([1.0], "time", "expected a number or a quantity string such as '4 us', got a list"),
    ],
)
def test_to_si_errors(value, dimension, message):
    with pytest.raises(UnitError) as err:
        to_si(value, dimension)
    assert str(err.value) == message


# ---------------------------------------------------------------- examples


def example_decks() -> list[Path]:
    return sorted(p for p in EXAMPLES.rglob("*.json") if "custom_plugin" not in p.relative_to(EXAMPLES).parts)


# decks at the paper's full resolution: more than a workstation holds, so validating one
# builds no scene, and their test checks the estimate instead
FULL = ("sphere_laminate_impact_full.json",)


@pytest.mark.validation  # a `sphdmg validate` process per example
@pytest.mark.parametrize("path", [p for p in example_decks() if p.name not in FULL],
                         ids=lambda p: str(p.relative_to(EXAMPLES)))
def test_example_validates(tmp_path, path):
    result = _cli("validate", path, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"{path}: valid. ")
    assert result.stderr == ""


def test_the_full_sphere_panel_is_estimated_before_any_particle_is_made(tmp_path):
    """The paper's 200 x 200 mm panel at one particle per 0.26 mm ply: 14.2 million
    particles; held to a million, validation says so from the geometry alone."""
    code, out, err = _validate(tmp_path, None, "--max-particles", "1000000", text=(EXAMPLES / FULL[0]).read_text())
    assert code == 2 and out == ""
    assert err == ("invalid deck deck.json:\n  bodies.panel.spacing: the deck makes about 1.42e+07 particles "
                   "(volume / spacing^3; body 'panel' about 1.42e+07), about 196 GB at 2000 B a particle + 74 bonds "
                   "x 160 B; expected at most 1000000 particles, as --max-particles sets: coarsen the spacing, or "
                   "set the limit with --max-particles N\n")


# ---------------------------------------------------------------- hostile input (issue 15)


def _validate(tmp_path, deck=None, *args, text=None) -> tuple[int, str, str]:
    """`sphdmg validate` in process on a deck (a dict, JSON text or bytes): (code, stdout, stderr)."""
    import contextlib
    import io

    from sphdmg.cli import main

    path = tmp_path / "deck.json"
    if text is None:
        text = json.dumps(deck)
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(tmp_path), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["validate", str(path), *args])
    return code, out.getvalue(), err.getvalue().replace(str(path), "deck.json")


def _bar(**changes) -> dict:
    deck = _base()
    for dotted, value in changes.items():
        _set(*[int(k) if k.isdigit() else k for k in dotted.split(".")], value=value)(deck)
    return deck


HOSTILE = [
    ("nested_3000_deep", dict(text=json.dumps(_base())[:-1] + ', "notes": ' + "[" * 3000 + "]" * 3000 + "}"),
     "notes.0.0.0.0.0.0.0.…(56 levels more): expected at most 64 levels of lists and objects inside one another, "
     "got more"),
    ("number_of_400_digits", dict(text=json.dumps(_base()).replace('"density": 7850', '"density": 1' + "0" * 400)),
     "materials.steel.density: expected a finite number, got inf"),
    ("number_of_5000_digits", dict(text=json.dumps(_base()).replace('"density": 7850', '"density": 1' + "0" * 5000)),
     "materials.steel.density: expected a finite number, got inf"),
    ("surrogate_in_body_name", dict(text=json.dumps(_base()).replace('"flyer": {', '"fl\\ud800": {')),
     "bodies.fl\\ud800: expected a name of valid Unicode text, got a lone surrogate U+D800 at character 3"),
    ("surrogate_in_gauge_name", dict(text=json.dumps(_base()).replace('"mid": {', '"m\\ud800": {')),
     "gauges.m\\ud800: expected a name of valid Unicode text, got a lone surrogate U+D800 at character 2"),
    ("surrogate_in_title", dict(deck=_bar(title="\ud800")),
     "title: expected valid Unicode text, got a lone surrogate U+D800 at character 1"),
    ("output_name_300_characters", dict(deck=_bar(**{"output.file": "a" * 300 + ".h5"})),
     "output.file: cannot write '" + "a" * 100 + "…" + "a" * 96 + ".h5': File name too long"),
    ("output_name_too_long_with_its_checkpoint", dict(deck=_bar(**{"output.file": "a" * 240 + ".h5"})),
     "output.file: expected a file name of at most 240 bytes, got 243: a run also writes "
     "'<stem>.checkpoint.h5.tmp' beside it, and this file system takes names of at most 255 bytes"),
    ("density_1e-300", dict(deck=_bar(**{"materials.steel.density": 1e-300})),
     "materials.steel.density: the wave speed sqrt(stiffness / density) is inf m/s; expected a finite positive "
     "speed, from a density and stiffness nearer each other"),
    ("symmetry_plane_removes_every_particle",
     dict(deck=_bar(boundaries=[{"type": "symmetry", "point": [0.02], "normal": [1]}])),
     "boundaries.0.normal: this symmetry plane cuts away every particle of body 'flyer'; expected the normal to "
     "point into the modelled half, where the body is"),
    ("box_of_1e308", dict(deck=_bar(**{"bodies.target.geometry": {"type": "box", "min": [-1e308], "max": [1e308]}})),
     "bodies.target.geometry: the body's extent (max - min, or 2 x radius) overflows; expected coordinates within "
     "float range of each other"),
    ("box_far_from_the_origin", dict(deck=_bar(**{"bodies.target.geometry.min": [1e10],
                                                   "bodies.target.geometry.max": [1e10 + 0.01],
                                                   "gauges": {}, "contact": []})),
     "bodies.target.spacing: the body reaches 1e+10 m from the origin, 2e+14 spacings: float64 cannot tell "
     "neighbouring particles apart there; expected at most 1e+12 spacings (move the body nearer the origin)"),
    ("spacing_1_nm_3d", dict(deck=None, text=(EXAMPLES / "elastic_bar_impact_3d.json").read_text().replace(
        '"0.25 mm"', '"1 nm"')), "bodies.target.spacing: the deck makes about 6e+19 particles (volume / spacing^3; body 'target' about 4e+19)"),
    ("not_utf8", dict(text=json.dumps(_base()).replace("Elastic", "\u00c9lastic").encode("latin-1")),
     "(deck): expected UTF-8 text, got byte 0xc9 at line 1, column 54"),
    ("body_of_one_particle", dict(deck=_bar(**{"bodies.target.spacing": 0.01, "gauges": {}})),
     "bodies.target.spacing: 1 particle(s) of body 'target' (1 in all) have no neighbour within the kernel support: "
     "expected a spacing that puts several particles across the body"),
    ("output_file_empty", dict(deck=_bar(**{"output.file": ""})),
     "output.file: expected a file name, got the directory ''"),
    ("output_file_a_directory", dict(deck=_bar(**{"output.file": "."})),
     "output.file: expected a file name, got the directory '.'"),
    ("output_file_nul", dict(deck=_bar(**{"output.file": "a\x00.h5"})),
     "output.file: expected a file name, got 'a\\x00.h5' with a NUL character"),
    ("gauge_records_a_quantity_twice", dict(deck=_bar(**{"gauges.mid.record": ["stress_xx", "velocity_x", "stress_xx"]})),
     "gauges.mid.record: expected each quantity once, got 'stress_xx' more than once"),
    ("gauge_name_dot", dict(deck=_bar(gauges={".": {"body": "target", "at": [0.005]}})),
     "gauges: names must be non-empty, not '.' or '..', and contain no '/' and no control characters, got '.'"),
    ("material_axes_of_1e308", dict(deck=_bar(**{"bodies.flyer.axes": {"a": [1e308, 1e308, 0], "b": [1e308, 1e308, 0]}})),
     "bodies.flyer.axes: a and b must be orthogonal"),
    ("unit_power_of_5000_digits", dict(deck=_bar(**{"time.end": "4 s^" + "9" * 5000})),
     "time.end: cannot read unit 's^" + "9" * 57 + "…'"),
    ("stiff_contact", dict(deck=_bar(**{"contact.0.stiffness_factor": 1e308})),
     "contact.0.stiffness_factor: the contact spring between 'flyer' and 'target' is too stiff to integrate "
     "(time step 0 s); expected a smaller stiffness"),
]  # fmt: skip


@pytest.mark.parametrize("case, line", [(c[1], c[2]) for c in HOSTILE], ids=[c[0] for c in HOSTILE])
def test_hostile_deck_exits_2_naming_the_field(tmp_path, case, line):
    code, out, err = _validate(tmp_path, **case)
    assert "Traceback" not in out + err
    assert (code, out) == (2, ""), err
    assert err.startswith(f"invalid deck deck.json:\n  {line}"), err
    assert err.count("\n") == 2, err


def test_deck_path_that_is_a_directory_or_missing(tmp_path, capsys):
    from sphdmg.cli import main

    assert main(["validate", str(tmp_path)]) == 2
    assert capsys.readouterr().err == f"invalid deck {tmp_path}:\n  (deck): cannot read deck: Is a directory\n"
    assert main(["validate", str(tmp_path / "none.json")]) == 2
    assert "(deck): cannot read deck: No such file or directory" in capsys.readouterr().err


def test_deck_larger_than_the_limit(tmp_path):
    from sphdmg.deck.load import MAX_DECK_BYTES

    code, out, err = _validate(tmp_path, text=" " * (MAX_DECK_BYTES + 1))
    assert code == 2 and err == "invalid deck deck.json:\n  (deck): expected at most 16 MiB of JSON, got a larger file\n"


def test_nesting_in_an_override(tmp_path):
    code, out, err = _validate(tmp_path, _base(), "--set", "notes=" + "[" * 5000 + "]" * 5000)
    assert code == 2 and err.startswith("invalid deck --set:\n  notes: the value is expected at most 64 levels")


def test_particle_bound_from_memory_and_from_the_option(tmp_path, monkeypatch):
    """The default bound is what fits in memory; --max-particles sets another, either way."""
    from sphdmg.deck import limits

    deck = _base()  # 300 particles
    code, out, err = _validate(tmp_path, deck, "--max-particles", "299")
    assert code == 2 and err == (
        "invalid deck deck.json:\n  bodies.target.spacing: the deck makes about 300 particles (volume / spacing^1; "
        "body 'target' about 200), about 830 kB at 2000 B a particle + 5 bonds x 160 B; expected at most 299 "
        "particles, as --max-particles sets: coarsen the spacing, or set the limit with --max-particles N\n")
    assert _validate(tmp_path, deck, "--max-particles", "300")[0] == 0
    monkeypatch.setattr(limits, "machine_memory", lambda: 300_000)  # 108 particles of this deck
    code, out, err = _validate(tmp_path, deck)
    assert code == 2 and "expected at most 108 particles, what fits in this machine's 300 kB of memory" in err
    assert _validate(tmp_path, deck, "--max-particles", "1000")[0] == 0  # the option raises it


def test_particle_estimate_needs_no_particles(monkeypatch):
    """The bound is checked on the estimate before any lattice is made."""
    from sphdmg.setup import geometry

    def no_lattice(*args):
        raise AssertionError("a lattice was built")

    monkeypatch.setattr(geometry, "lattice", no_lattice)
    data = json.loads((EXAMPLES / "taylor_bar_3d.json").read_text())
    data["bodies"]["bar"]["spacing"] = "1 nm"
    with pytest.raises(DeckError) as err:
        parse_deck(data, "deck.json")
    assert "bodies.bar.spacing: the deck makes about 1.04e+21 particles (volume / spacing^3)" in str(err.value)


@pytest.mark.parametrize("command", ["validate", "run", "compare", "sweep"])
def test_max_particles_must_be_positive(command, capsys):
    from sphdmg.cli import main

    extra = ["--vary", "time.end=1,2"] if command == "compare" else []
    with pytest.raises(SystemExit) as exit_:
        main([command, str(BASE_DECK), *extra, "--max-particles", "0"])
    assert exit_.value.code == 2
    assert "argument --max-particles: expected a positive integer, got '0'" in capsys.readouterr().err


def test_ctrl_c_before_the_step_loop_is_one_line_and_exit_130(monkeypatch, capsys):
    from sphdmg.cli import main
    from sphdmg.setup import scene

    def interrupted(deck):
        raise KeyboardInterrupt

    monkeypatch.setattr(scene, "build_scene", interrupted)
    assert main(["validate", str(BASE_DECK)]) == 130
    assert capsys.readouterr().err == "interrupted\n"


def test_openings_per_mode_name_every_mode_of_the_criterion_and_no_other(tmp_path):
    deck = json.loads((EXAMPLES / "ball_cross_ply_impact.json").read_text())
    modes = ("fibre_tension", "fibre_compression", "matrix_tension", "matrix_compression", "delamination")
    openings = {mode: "20 um" for mode in modes if mode != "delamination"} | {"shear": "20 um"}
    deck["bodies"]["plate"]["damage"]["growth"] = {"law": "cochran_banner", "critical_damage_by_mode": openings}
    with pytest.raises(DeckError) as err:
        parse_deck(deck, "deck.json", base_dir=tmp_path)
    path = "bodies.plate.damage.growth.critical_damage_by_mode"
    assert str(err.value) == (
        f"invalid deck deck.json:\n  {path}.shear: not a failure mode of 'chang_chang'; its modes: " + ", ".join(modes)
        + f"\n  {path}: missing the mode delamination of 'chang_chang'")
    del openings["shear"]
    openings["delamination"] = "20 um"
    parse_deck(deck, "deck.json", base_dir=tmp_path)
    deck["bodies"]["plate"]["damage"]["growth"]["critical_damage"] = "20 um"
    with pytest.raises(DeckError) as err:
        parse_deck(deck, "deck.json", base_dir=tmp_path)
    assert str(err.value) == ("invalid deck deck.json:\n  bodies.plate.damage.growth: expected one of "
                              "critical_damage and critical_damage_by_mode")
