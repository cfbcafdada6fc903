"""Quantities with units in decks: ``"304 m/s"``, ``"4 us"``, ``"200 GPa"``.

A deck value may be a plain number (taken as SI) or a string ``"<number> <unit>"``.
The unit is parsed into powers of (m, kg, s) so that its dimension can be checked
against the field it is given for; a pressure given in ``m/s`` is an error, not a
silent number.
"""

from __future__ import annotations

import math
import re

# dimension = (length, mass, time) exponents
Dimension = tuple[int, int, int]

DIMENSIONS: dict[str, Dimension] = {
    "dimensionless": (0, 0, 0),
    "length": (1, 0, 0),
    "time": (0, 0, 1),
    "velocity": (1, 0, -1),
    "pressure": (-1, 1, -2),
    "density": (-3, 1, 0),
    "mass": (0, 1, 0),
    "inverse_pressure_cubed": (3, -3, 6),
    "angle": (0, 0, 0),
}

SI_UNIT: dict[str, str] = {
    "dimensionless": "",
    "length": "m",
    "time": "s",
    "velocity": "m/s",
    "pressure": "Pa",
    "density": "kg/m^3",
    "mass": "kg",
    "inverse_pressure_cubed": "Pa^-3",
    "angle": "deg",
}

# what an error message suggests for a field of each dimension
EXAMPLE: dict[str, str] = {
    "dimensionless": "0.5",
    "length": "5 mm",
    "time": "4 us",
    "velocity": "304 m/s",
    "pressure": "200 GPa",
    "density": "2703 kg/m^3",
    "mass": "1 kg",
    "inverse_pressure_cubed": "2.9e-8 MPa^-3",
    "angle": "45 deg",
}

# symbol -> (factor to SI, dimension)
_BASE: dict[str, tuple[float, Dimension]] = {
    "m": (1.0, (1, 0, 0)),
    "g": (1e-3, (0, 1, 0)),
    "s": (1.0, (0, 0, 1)),
    "Pa": (1.0, (-1, 1, -2)),
    "N": (1.0, (1, 1, -2)),
    "J": (1.0, (2, 1, -2)),
    "bar": (1e5, (-1, 1, -2)),
    "min": (60.0, (0, 0, 1)),
    "h": (3600.0, (0, 0, 1)),
    "rad": (1.0, (0, 0, 0)),
    "deg": (math.pi / 180.0, (0, 0, 0)),
}
_PREFIX = {"G": 1e9, "M": 1e6, "k": 1e3, "c": 1e-2, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "μ": 1e-6, "n": 1e-9, "p": 1e-12}
_NO_PREFIX = {"min", "h", "deg", "rad", "bar"}

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
QUANTITY_PATTERN = rf"^\s*{_NUMBER}\s*[A-Za-zµμ/^*.\-0-9 ]*$"
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*(.*?)\s*$")


class UnitError(ValueError):
    """A quantity string that cannot be read, or has the wrong dimension."""


def _show(text: str, limit: int = 60) -> str:
    """A quantity as a message repeats it: a hostile deck's megabyte string stays out of it."""
    return text if len(text) <= limit else f"{text[: limit - 1]}…"


def _symbol(symbol: str) -> tuple[float, Dimension]:
    if symbol in _BASE:
        return _BASE[symbol]
    if len(symbol) > 1 and symbol[0] in _PREFIX and symbol[1:] in _BASE and symbol[1:] not in _NO_PREFIX:
        factor, dim = _BASE[symbol[1:]]
        return _PREFIX[symbol[0]] * factor, dim
    raise UnitError(f"unknown unit '{_show(symbol)}'")


def parse_unit(text: str) -> tuple[float, Dimension]:
    """``"GPa"``, ``"kg/m^3"``, ``"m/s"``, ``"MPa^-3"`` -> (factor to SI, dimension)."""
    factor, dim = 1.0, [0, 0, 0]
    # a space between symbols multiplies ("N m", "m s^-1"): it must not glue "m s" into "ms"
    text = re.sub(r"\s+", "*", re.sub(r"\s*([/*.^])\s*", r"\1", text.strip()))
    if not text:
        return 1.0, (0, 0, 0)
    # "a/b/c" divides by b and c; "a*b" or "a.b" multiplies
    for k, part in enumerate(text.split("/")):
        sign = 1 if k == 0 else -1
        for token in re.split(r"[*.]", part):
            if not token:
                raise UnitError(f"cannot read unit '{_show(text)}'")
            # powers of a few digits: a unit to the 10^4000 is no unit, and int() refuses it
            m = re.fullmatch(r"([A-Za-zµμ]+)(?:\^?([+-]?\d{1,3}))?", token)
            if not m:
                raise UnitError(f"cannot read unit '{_show(text)}'")
            f, d = _symbol(m.group(1))
            power = sign * int(m.group(2) or 1)
            try:
                factor *= f**power
            except OverflowError:
                factor = math.inf  # the dimension check or the finite-number check reports it
            for a in range(3):
                dim[a] += d[a] * power
    return factor, (dim[0], dim[1], dim[2])


def format_dimension(dim: Dimension) -> str:
    for name, d in DIMENSIONS.items():
        if d == dim and name != "angle":
            return f"{name} ({SI_UNIT[name] or 'no unit'})"
    parts = [f"{s}^{p}" for s, p in zip(("m", "kg", "s"), dim) if p]
    return " ".join(parts)


def _expected(dimension: str) -> str:
    return f"{dimension.replace('_', ' ')} ({SI_UNIT[dimension] or 'no unit'})"


def to_si(value, dimension: str) -> float:
    """A number (SI) or a quantity string -> float in SI, dimension checked."""
    example = EXAMPLE[dimension]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:  # an integer beyond float range
            return math.inf if value > 0 else -math.inf
    if not isinstance(value, str):
        kind = {type(None): "null", bool: str(value).lower(), list: "a list", dict: "an object"}.get(type(value), type(value).__name__)
        raise UnitError(f"expected a number or a quantity string such as '{example}', got {kind}")
    m = _QUANTITY.match(value)
    if not m:
        raise UnitError(f"cannot read quantity '{_show(value)}': expected '<number> <unit>', e.g. '{example}'")
    number = float(m.group(1))
    if dimension == "angle" and not m.group(2):
        return number  # angles without a unit are degrees, as in a stacking sequence
    factor, dim = parse_unit(m.group(2))
    if dim != DIMENSIONS[dimension]:
        raise UnitError(
            f"'{_show(value)}' has the dimension of {format_dimension(dim)}, expected {_expected(dimension)}"
        )
    if dimension == "angle":
        return number * factor * 180.0 / math.pi
    return number * factor  # inf * 0 is nan: the caller's finite-number check refuses both
