"""Mutations of the example decks, as hypothesis strategies.

Each case is a deck file's bytes, the path of the field it changed, and whether the
change certainly makes the deck invalid: by its kind (a NaN, a boolean, a lone
surrogate, an unknown field, a negative density, a quantity in the wrong unit, ...)
or because the checked-in JSON Schema refuses it (`schemas/deck.schema.json`, which
is generated from the models and so can only be looser than them).
"""

from __future__ import annotations

import copy
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
SCHEMA = ROOT / "schemas" / "deck.schema.json"

# fields that must be > 0, or >= 0 (models.py, materials, plugins): a negative number there is certainly invalid
POSITIVE = {"density", "spacing", "youngs_modulus", "shear_modulus", "bulk_modulus", "radius", "ply_thickness",
            "end", "every", "dt", "cfl", "h_factor", "distance_factor", "stiffness_factor", "c0",
            "e1", "e2", "e3", "g12", "g13", "g23", "spall_strength", "critical_damage", "duration", "strength",
            "limit", "cone"}
NON_NEGATIVE = {"yield_stress", "hardening_modulus", "coefficient", "linear", "quadratic"}
# keys whose dict maps names to objects: a key there is a name, not a field
NAME_MAPS = {"materials", "bodies", "gauges"}

# a number and a unit, as units.QUANTITY_PATTERN reads them
_QUANTITY = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-zµμ][A-Za-zµμ/^*.\-0-9 ]*)$")
# strings the text stage replaces with what json.dumps cannot write (or Python cannot make)
DEEP = "\x00deep\x00"
DEEP_70 = "\x00deep70\x00"
DEEP_60 = "\x00deep60\x00"
HUGE_INT = "\x00hugeint\x00"
BAD_BYTES = "\x00bytes\x00"
_TEXT = {DEEP: "[" * 3000 + "0" + "]" * 3000, DEEP_70: "[" * 70 + "]" * 70, DEEP_60: "[" * 60 + "]" * 60,
         HUGE_INT: "-1" + "0" * 5000}


def example_paths() -> list[Path]:
    return sorted(p for p in EXAMPLES.glob("*.json"))


def _to_si_length(value) -> float:
    from sphdmg.deck.units import to_si

    return to_si(value, "length")


def base_decks() -> dict[str, dict]:
    """The examples, 3D ones at twice their spacing so that building a scene stays cheap."""
    out = {}
    for path in example_paths():
        data = json.loads(path.read_text())
        if data["dimension"] == 3:
            for body in data["bodies"].values():
                body["spacing"] = 2 * _to_si_length(body["spacing"])
        out[path.stem] = data
    return out


def nodes(data, path=()) -> list[tuple[tuple, object]]:
    """(path, value) of every node below the root, depth first."""
    out = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for key, value in items:
        out.append((path + (key,), value))
        out += nodes(value, path + (key,))
    return out


def get(data, path):
    for key in path:
        data = data[key]
    return data


def is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def is_numeric(value) -> bool:
    """A leaf that holds a number: a plain number or a quantity string."""
    return is_number(value) or (isinstance(value, str) and bool(_QUANTITY.match(value)))


def field_key(path) -> str | None:
    """The field a scalar at `path` is, where it is a field's whole value (not an item of a list)."""
    return path[-1] if path and isinstance(path[-1], str) else None


def dotted(path) -> str:
    return ".".join(str(k) for k in path)


@dataclass
class Case:
    deck: str  # the example it started from
    kind: str
    path: str  # the field it changed ("" for the whole text)
    certain: bool  # the deck is certainly invalid
    text: bytes
    data: object = None  # the mutated data, where the mutation is one of data (the schema oracle reads it)

    def __repr__(self):  # what hypothesis prints for a failing case
        shown = self.text if len(self.text) < 3000 else self.text[:1500] + b"..." + self.text[-1500:]
        return f"Case(deck={self.deck!r}, kind={self.kind!r}, path={self.path!r}, certain={self.certain}, text={shown!r})"


def _encode(data) -> bytes:
    text = json.dumps(data, indent=1)
    return _finish(text)


def _finish(text: str) -> bytes:
    for placeholder, literal in _TEXT.items():
        text = text.replace(json.dumps(placeholder), literal)
    raw = text.encode("utf-8")
    return raw.replace(json.dumps(BAD_BYTES).encode(), b'"caf\xe9 \xff\xfe"')


# values put in place of a node: (value, certainly invalid in place of a numeric leaf,
# certainly invalid anywhere)
HOSTILE = [
    (None, False, False),
    (True, True, True),
    (False, True, True),
    (0, False, False),
    (-1, False, False),
    (1e308, False, False),
    (-1e308, False, False),
    (1e-320, False, False),
    (float("nan"), True, True),
    (float("inf"), True, True),
    (float("-inf"), True, True),
    (10**400, True, True),  # 401 digits
    (HUGE_INT, True, True),  # beyond int()'s digit limit
    ("", True, False),
    ("abc", True, False),
    ("7850", False, False),  # a numeric string: refused by strict fields, a dimensionless quantity elsewhere
    ("1 kg*s", True, False),  # a unit no field has
    ("1e999 m", False, False),
    ("1 m^99999999", True, False),
    ("x" * 100_000, True, False),
    ("\ud800", True, True),
    ("a\udfffb", True, True),
    ([], True, False),
    ({}, True, False),
    ([0] * 10_000, True, False),
    ({"zz_unknown": 1}, True, False),
    (DEEP, True, True),
    (DEEP_70, True, True),
    (DEEP_60, True, False),
    (BAD_BYTES, True, True),
]

HOSTILE_NAMES = [("", True), ("a/b", True), (".", True), ("..", True), ("a\x00b", True), ("\n", True),
                 ("x\ud800", True), ("x" * 300, False), ("ü ñ", False), (" ", False)]


@st.composite
def mutated_deck(draw, bases: dict[str, dict]):
    name = draw(st.sampled_from(sorted(bases)))
    deck = copy.deepcopy(bases[name])
    everything = nodes(deck)
    kind = draw(st.sampled_from(["replace", "replace", "replace", "delete", "unknown_key", "scale", "negate",
                                 "unit", "rename", "empty", "random_value", "truncate", "spacing"]))

    if kind == "truncate":
        text = _encode(deck)
        cut = draw(st.integers(0, len(text) - 2))
        raw = text[:cut]
        try:
            json.loads(raw)
            certain = False
        except ValueError:
            certain = True
        return Case(name, kind, "", certain, raw)

    if kind == "rename":
        maps = [k for k in NAME_MAPS if deck.get(k)]
        where = draw(st.sampled_from(sorted(maps)))
        old = draw(st.sampled_from(sorted(deck[where])))
        new, certain = draw(st.sampled_from(HOSTILE_NAMES))
        deck[where] = {(new if k == old else k): v for k, v in deck[where].items()}
        return Case(name, kind, f"{where}.{new}", certain, _encode(deck), deck)

    if kind == "spacing":  # hostile at scale: far finer or coarser than the deck's
        body = draw(st.sampled_from(sorted(deck["bodies"])))
        factor = draw(st.sampled_from([1e-9, 1e-6, 1e-3, 0.1, 0.5, 10.0, 1e3, 1e300]))
        spacing = _to_si_length(deck["bodies"][body]["spacing"]) * factor
        unit = draw(st.sampled_from(["", " m", " nm"]))
        deck["bodies"][body]["spacing"] = spacing if not unit else f"{spacing / (1e-9 if unit == ' nm' else 1)} {unit.strip()}"
        return Case(name, kind, f"bodies.{body}.spacing", False, _encode(deck), deck)

    if kind == "unknown_key":
        dicts = [((), deck)] + [(p, v) for p, v in everything if isinstance(v, dict)]
        path, node = draw(st.sampled_from(dicts))
        key = draw(st.sampled_from(["zz_unknown", "colour", "Density", "type ", "\u00e9t\u00e9"]))
        if key in node:
            key += "_x"
        node[key] = draw(st.sampled_from([1, "red", None, {}, []]))
        return Case(name, kind, dotted(path + (key,)), True, _encode(deck), deck)

    if kind == "delete":
        keyed = [(p, v) for p, v in everything if isinstance(p[-1], str)]
        path, _ = draw(st.sampled_from(keyed))
        del get(deck, path[:-1])[path[-1]]
        return Case(name, kind, dotted(path), False, _encode(deck), deck)

    if kind == "empty":
        containers = [(p, v) for p, v in everything if isinstance(v, (dict, list)) and v]
        path, value = draw(st.sampled_from(containers))
        get(deck, path[:-1])[path[-1]] = type(value)()
        return Case(name, kind, dotted(path), False, _encode(deck), deck)

    if kind in ("scale", "negate", "unit"):
        leaves = [(p, v) for p, v in everything if is_numeric(v)]
        if kind == "unit":
            leaves = [(p, v) for p, v in leaves if isinstance(v, str)]
        path, value = draw(st.sampled_from(leaves))
        key = field_key(path)
        if kind == "unit":
            number = _QUANTITY.match(value).group(1)
            new = f"{number} {draw(st.sampled_from(['kg*s', 'kg/s^3', 'm^4', 'furlong', 's^-7']))}"
            certain = True
        else:
            magnitude = _to_number(value)
            if kind == "negate":
                new = -abs(magnitude) if magnitude else -1.0
                if isinstance(value, str) and draw(st.booleans()):
                    new = "-" + value.strip().lstrip("+-")
                certain = key in POSITIVE or key in NON_NEGATIVE
            else:
                exponent = draw(st.sampled_from([-400, -320, -300, -30, -3, 3, 30, 300, 400]))
                with_exponent = magnitude * 10.0**exponent if abs(exponent) < 308 else (
                    0.0 if exponent < 0 else math.copysign(math.inf, magnitude or 1.0))
                new = with_exponent
                certain = (not math.isfinite(new)) or (new == 0 and key in POSITIVE)
                if not math.isfinite(new):  # written as a JSON literal beyond float range, not as Infinity
                    new = int("1" + "0" * 400) * (1 if new > 0 else -1)
        get(deck, path[:-1])[path[-1]] = new
        return Case(name, kind, dotted(path), certain, _encode(deck), deck)

    if kind == "random_value":
        path, old = draw(st.sampled_from(everything))
        new = draw(st.recursive(
            st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
            lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4),
            max_leaves=10))
        get(deck, path[:-1])[path[-1]] = new
        certain = _certain_in_place(old, new)
        return Case(name, kind, dotted(path), certain, _encode(deck), deck)

    # replace a node with a hostile value
    path, old = draw(st.sampled_from(everything))
    new, bad_for_numbers, bad_anywhere = draw(st.sampled_from(HOSTILE))
    get(deck, path[:-1])[path[-1]] = copy.deepcopy(new)
    certain = bad_anywhere or (bad_for_numbers and is_numeric(old))
    if is_number(new) and is_numeric(old) and abs(new) < 1e308:
        key = field_key(path)
        certain = certain or (new <= 0 and key in POSITIVE) or (new < 0 and key in NON_NEGATIVE)
    keep = new not in _TEXT and new != BAD_BYTES if isinstance(new, str) else True
    return Case(name, kind, dotted(path), certain, _encode(deck), deck if keep else None)


def _certain_in_place(old, new) -> bool:
    """A generated value certainly invalid where `old` stood."""
    if isinstance(new, bool):
        return True
    if isinstance(new, float) and not math.isfinite(new):
        return True
    if isinstance(new, str) and any(0xD800 <= ord(c) <= 0xDFFF for c in new):
        return True
    if is_numeric(old) and isinstance(new, (list, dict)):
        return True
    if isinstance(old, str) and not is_numeric(old) and isinstance(new, (int, float, list, dict)) and new is not None:
        return True  # a name, a type tag or a text: never a number or a container
    return False


def _to_number(value) -> float:
    if is_number(value):
        return float(value)
    return float(_QUANTITY.match(value).group(1))
