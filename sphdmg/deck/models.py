"""The input deck, as pydantic models.

These models are the deck format: `schemas/deck.schema.json` is generated from
them (``sphdmg schema``) and the examples are validated against them. Field
checks live on the fields; checks that need several fields (a body's material
exists, a gauge lies inside its body) are in `sphdmg.deck.checks`, so that each
error can name the exact path of the field at fault.
"""

from __future__ import annotations

import math
import types
import typing
from typing import Annotated, Literal, Union, get_args

import numpy as np
from pydantic import (
    AfterValidator,
    Discriminator,
    Tag,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    Strict,
    TypeAdapter,
    WithJsonSchema,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from ..voigt import STRESS_QUANTITIES
from .units import QUANTITY_PATTERN, SI_UNIT, UnitError, to_si


def quantity(dimension: str, *, gt: float | None = None, ge: float | None = None):
    """A float field that takes SI numbers or strings with units of `dimension`."""

    def convert(value):
        try:
            number = to_si(value, dimension)
        except UnitError as exc:
            raise PydanticCustomError("quantity", str(exc)) from None
        if not math.isfinite(number):
            raise PydanticCustomError("finite", "expected a finite number, got {value}", {"value": value})
        return number

    def bound(number: float) -> float:
        if gt is not None and not number > gt:
            raise PydanticCustomError("greater_than", "must be greater than {gt}, got {value}", {"gt": gt, "value": number})
        if ge is not None and not number >= ge:
            raise PydanticCustomError("greater_equal", "must be at least {ge}, got {value}", {"ge": ge, "value": number})
        return number

    unit = SI_UNIT[dimension]
    number_schema: dict = {"type": "number"}
    if gt is not None:
        number_schema["exclusiveMinimum"] = gt
    if ge is not None:
        number_schema["minimum"] = ge
    schema = {
        "anyOf": [number_schema, {"type": "string", "pattern": QUANTITY_PATTERN}],
        "description": f"{dimension.replace('_', ' ')}: a number in {unit or 'SI'} or a string with a unit"
        + (f", e.g. '1 {unit}'" if unit else ""),
    }
    return Annotated[float, BeforeValidator(convert), AfterValidator(bound), WithJsonSchema(schema)]


class _ByMode:
    """Marks a law's field that takes one value per failure mode of its body's criterion."""


BY_MODE = _ByMode()


def by_mode(value_type):
    """A field of one `value_type` per failure mode of the body's criterion, keyed by the
    mode's name (hookspecs.Law.modes); `sphdmg.deck.checks` asks for every mode, and no other."""
    return Annotated[dict[str, value_type], BY_MODE]


def annotated_metadata(annotation) -> list:
    """The Annotated metadata of a field's type, of the members of its union and of the
    values of its dict (an optional quantity, `by_mode`), outermost first."""
    found = []
    if typing.get_origin(annotation) is Annotated:
        annotation, *own = typing.get_args(annotation)
        found += own
    if typing.get_origin(annotation) in (typing.Union, types.UnionType, dict):
        for member in typing.get_args(annotation):
            found += annotated_metadata(member)
    return found


Length = quantity("length")
PositiveLength = quantity("length", gt=0)
PositiveTime = quantity("time", gt=0)
Velocity = quantity("velocity")
PositivePressure = quantity("pressure", gt=0)
PositiveDensity = quantity("density", gt=0)
Angle = quantity("angle")
Number = quantity("dimensionless")

Vector = list[Length]
VelocityVector = list[Velocity]

# plain numbers: strict, so that `true` or "0.3" is an error as in the schema, not 1.0 or 0.3
Real = Annotated[float, Strict()]
Integer = Annotated[int, Strict()]


def unit_vector(v: np.ndarray) -> np.ndarray | None:
    """`v` / |v|, or None for a zero vector: scaled by its largest component first, so
    that components near the float limits (1e308, 1e-320) neither overflow nor vanish."""
    scale = np.max(np.abs(v)) if len(v) else 0.0
    if not scale > 0 or not np.isfinite(scale):
        return None
    v = v / scale
    return v / np.linalg.norm(v)


def _dimension_not_bool(value):
    if isinstance(value, bool):  # True == 1 would pass the literal
        raise PydanticCustomError("dimension", "expected 1, 2 or 3, got {value}", {"value": str(value).lower()})
    return value


class Model(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True, allow_inf_nan=False)


# ---------------------------------------------------------------- kernel and time


class Kernel(Model):
    type: Literal["cubic_spline"] = "cubic_spline"
    h_factor: Real = Field(1.3, gt=0.5, le=3.0, description="smoothing length h = h_factor x spacing (paper: 1.3)")


class Time(Model):
    end: PositiveTime = Field(description="simulated end time")
    # the bounds come from the largest CFL measured stable (docs/decisions.md, Stability)
    cfl: Real = Field(0.3, gt=0, le=0.5, description="dt = cfl * min h / (c + |v|); cfl * kernel.h_factor at most 1")
    dt: quantity("time", gt=0) | None = Field(None, description="fixed time step instead of the CFL estimate (still capped by it)")


class Guards(Model):
    """Limits past which a run stops with exit 1, naming the cause, instead of running away;
    the last good state is written first. Free to change on a restart."""

    dt_floor: Real = Field(1e-6, gt=0, lt=1, description="smallest time step, relative to the first one")
    step_factor: Real = Field(100.0, gt=1, description="most steps, as a multiple of the estimate end time / first time step")
    max_steps: Annotated[int, Strict()] = Field(100_000_000, gt=0, description="most steps a run may take, or be estimated to take at its start")
    energy_growth: Real = Field(
        0.1, gt=0, description="largest rise of the total energy less the boundary work, relative to the initial (0.1: +10 %)"
    )


class Hourglass(Model):
    coefficient: Real = Field(
        10.0, ge=0, description="Ganzenmueller hourglass control: penalty on the bond mismatch F X_ij - x_ij (0: off)"
    )


class Viscosity(Model):
    """Monaghan artificial viscosity, Pi = (-linear c mu + quadratic mu^2) / rho between
    approaching particles. Off unless the deck has this block."""

    linear: Real = Field(1.0, ge=0, description="coefficient of the linear term (Monaghan's alpha)")
    quadratic: Real = Field(2.0, ge=0, description="coefficient of the quadratic term (Monaghan's beta)")


# ---------------------------------------------------------------- materials

# A material's config lives with its model, in sphdmg.materials (or a plugin):
# deck.assemble gives `Deck.materials` the union of the configs the material table
# holds. Here a material is any object with a `model`, so that the base models
# import no material.


class AnyMaterial(Model):
    model_config = ConfigDict(extra="allow")
    model: str


# ---------------------------------------------------------------- geometry


class Box(Model):
    type: Literal["box"]
    min: Vector
    max: Vector


class Cylinder(Model):
    """A circular cylinder (3D only) from `start` to `end` of its axis."""

    type: Literal["cylinder"]
    start: Vector
    end: Vector
    radius: PositiveLength


class Sphere(Model):
    """A ball; in 2D a disc, in 1D a segment."""

    type: Literal["sphere"]
    center: Vector
    radius: PositiveLength


def _expand_stacking(value):
    """A stacking string in laminate notation -> its list of angles (deck.stacking)."""
    from .stacking import EXAMPLE, StackingError, expand

    if isinstance(value, str):
        try:
            return expand(value)
        except StackingError as exc:
            raise PydanticCustomError("stacking", "{message}", {"message": str(exc)}) from None
    if not isinstance(value, list):
        got = {dict: "an object", bool: str(value).lower(), type(None): "null"}.get(type(value), repr(value))
        raise PydanticCustomError("stacking", "expected a list of angles in degrees or a stacking string such as "
                                  "{example}, got {got}", {"example": repr(EXAMPLE), "got": got})
    return value


_STACKING_SCHEMA = {
    "anyOf": [
        {**TypeAdapter(list[Angle]).json_schema(), "minItems": 1},
        {"type": "string", "description": "laminate notation, e.g. '[-45/0/45/90]3s': angles separated by '/', "
                                          "'±45', a ply repeat '0_2', a group count, 's' for symmetric"},
    ],
}


class Laminate(Model):
    """A box cut into plies along `normal_axis`, ply k with fibres at `stacking[k]`
    degrees from `reference_axis`; plies are stacked from `min` upwards.

    A positive angle turns the fibre counter-clockwise about the normal, seen from its
    tip (right-handed about +normal_axis): with normal z and reference x, +45 puts the
    fibres along (1, 1, 0)/sqrt(2). `stacking` may be a string in laminate notation,
    "[-45/0/45/90]3s" (sphdmg.deck.stacking gives the grammar), expanded here: the
    model holds the list, `notation` the string as written."""

    type: Literal["laminate"]
    min: Vector
    max: Vector
    stacking: Annotated[list[Angle], BeforeValidator(_expand_stacking), WithJsonSchema(_STACKING_SCHEMA)] = Field(
        min_length=1, description="ply angles in degrees, from the lowest ply up: a list, or a string such as "
                                  "'[-45/0/45/90]3s'")
    ply_thickness: PositiveLength
    normal_axis: Integer = Field(2, ge=0, le=2)
    reference_axis: Integer = Field(0, ge=0, le=2)
    _notation: str | None = PrivateAttr(None)

    @model_validator(mode="wrap")
    @classmethod
    def _keep_notation(cls, data, handler):
        laminate = handler(data)
        if isinstance(data, dict) and isinstance(data.get("stacking"), str):
            laminate._notation = data["stacking"]
        return laminate

    @property
    def notation(self) -> str | None:
        """The stacking string as the deck wrote it; None when it gave a list."""
        return self._notation


Geometry = Annotated[Union[Box, Cylinder, Sphere, Laminate], Field(discriminator="type")]


class Region(Model):
    """An axis-aligned box that selects particles by their reference position."""

    min: Vector
    max: Vector


# ---------------------------------------------------------------- bodies


class LinearVelocity(Model):
    """Velocity component `component` (default: `axis`) varying linearly along
    coordinate `axis`, from `from` at the body's lowest extent to `to` at its highest."""

    type: Literal["linear"]
    axis: Integer = Field(ge=0, le=2)
    from_: Velocity = Field(alias="from")
    to: Velocity
    component: Integer | None = Field(None, ge=0, le=2)


class CantileverModeVelocity(Model):
    """The first bending mode of a cantilever clamped at `clamp` along `axis`, as the
    velocity of `component`: the oscillating-plate test (Gray, Monaghan & Swift 2001).
    Zero at the clamp and behind it, `tip_velocity` at `clamp + length`."""

    type: Literal["cantilever_mode"]
    axis: Integer = Field(0, ge=0, le=2)
    component: Integer = Field(1, ge=0, le=2)
    clamp: Length
    length: PositiveLength
    tip_velocity: Velocity


def _velocity_kind(value):
    if isinstance(value, BaseModel):
        return value.type
    if isinstance(value, dict):
        return value.get("type")
    return "vector" if isinstance(value, (list, tuple)) else None


InitialVelocity = Annotated[
    Union[
        Annotated[VelocityVector, Tag("vector")],
        Annotated[LinearVelocity, Tag("linear")],
        Annotated[CantileverModeVelocity, Tag("cantilever_mode")],
    ],
    Discriminator(
        _velocity_kind,
        custom_error_type="velocity_kind",
        custom_error_message="expected a list of components, or an object with type 'linear' or 'cantilever_mode'",
    ),
]


class MaterialAxes(Model):
    """Material axes of an orthotropic body: `a` (fibre) and `b`; `c = a x b`."""

    a: list[Real]
    b: list[Real]

    @model_validator(mode="after")
    def _orthogonal(self):
        a, b = np.array(self.a, float), np.array(self.b, float)
        if a.shape != (3,) or b.shape != (3,):
            raise PydanticCustomError("axes", "a and b need 3 components each")
        a, b = unit_vector(a), unit_vector(b)
        if a is None or b is None:
            raise PydanticCustomError("axes", "a and b must be non-zero")
        if abs(a @ b) > 1e-6:
            raise PydanticCustomError("axes", "a and b must be orthogonal")
        return self


class Body(Model):
    material: str
    spacing: PositiveLength
    geometry: Geometry
    velocity: InitialVelocity | None = Field(None, description="initial velocity: a vector, or a linear field")
    axes: MaterialAxes | None = None


# ---------------------------------------------------------------- boundaries, contact, gauges, output


class Symmetry(Model):
    type: Literal["symmetry"]
    point: Vector
    normal: list[Real]


class Fixed(Model):
    type: Literal["fixed"]
    region: Region
    body: str | None = None


class PrescribedVelocity(Model):
    type: Literal["velocity"]
    region: Region
    velocity: list[Velocity | None] = Field(description="per component; null leaves a component free")
    body: str | None = None


Boundary = Annotated[Union[Symmetry, Fixed, PrescribedVelocity], Field(discriminator="type")]


class Contact(Model):
    bodies: list[str] = Field(min_length=2, description="every pair of these bodies may touch")
    distance_factor: Real = Field(1.0, gt=0, description="contact distance = factor x mean spacing of the pair")
    stiffness_factor: Real = Field(1.0, gt=0, description="penalty stiffness relative to one spacing of the softer body")
    surface: Literal["particles", "layers"] = Field(
        "particles", description="particles: the penalty presses the outermost particles; layers: it presses each "
                                 "outermost particle's surface point and loads the surface layers as the internal "
                                 "force of a uniform stress does, so that a stress crosses the interface as it "
                                 "crosses the interior (docs/architecture.md, contact)")


GaugeQuantity = Literal[(  # the stress components in sphdmg.voigt's order
    *STRESS_QUANTITIES,
    "velocity_x", "velocity_y", "velocity_z",
    "displacement_x", "displacement_y", "displacement_z",
)]  # fmt: skip


def _each_once(value: list):
    # the recorder keeps one series per quantity: a second entry would append to it twice a step
    twice = sorted({q for q in value if value.count(q) > 1})
    if twice:
        raise PydanticCustomError("unique", "expected each quantity once, got {twice} more than once",
                                  {"twice": ", ".join(repr(q) for q in twice)})
    return value


class Gauge(Model):
    """Records the particle of `body` nearest to `at` (reference position) every step."""

    # excluded from the resolved deck, so that a deck of before load cells keeps its
    # resolved text (and a restart from its checkpoint sees no change); absent means this
    type: Literal["particle"] = Field("particle", exclude=True, description="a particle gauge (the default)")
    body: str
    at: Vector
    record: Annotated[list[GaugeQuantity], AfterValidator(_each_once)] = Field(
        ["stress_xx"], min_length=1, json_schema_extra={"uniqueItems": True})


def _area(value):
    """A section area: a number in m^2 or a string with a unit ('5 mm^2'); units.py
    has no area among its dimensions, so the unit's dimension is checked here."""
    import re

    from .units import format_dimension, parse_unit

    if not isinstance(value, str):
        return to_si(value, "dimensionless")  # the number checks of every quantity
    match = re.fullmatch(r"\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*", value)
    if not match:
        raise UnitError(f"cannot read quantity {value[:60]!r}: expected '<number> <unit>', e.g. '5 mm^2'")
    factor, dim = parse_unit(match.group(2))
    if dim != (2, 0, 0):
        raise UnitError(f"{value[:60]!r} has the dimension of {format_dimension(dim)}, expected area (m^2)")
    return float(match.group(1)) * factor


def _positive_area(value):
    try:
        number = _area(value)
    except UnitError as exc:
        raise PydanticCustomError("quantity", str(exc)) from None
    if not (math.isfinite(number) and number > 0):
        raise PydanticCustomError("positive_area", "expected a finite area greater than 0, got {value}", {"value": value})
    return number


PositiveArea = Annotated[float, BeforeValidator(_positive_area), WithJsonSchema({
    "anyOf": [{"type": "number", "exclusiveMinimum": 0}, {"type": "string", "pattern": QUANTITY_PATTERN}],
    "description": "area: a number in m^2 or a string with a unit, e.g. '5 mm^2'"})]

LoadCellQuantity = Literal["force_x", "force_y", "force_z", "displacement_x", "displacement_y", "displacement_z"]


class LoadCell(Model):
    """The reaction of a grip, every step: `boundary` indexes a fixed or velocity
    boundary, and `force_<a>` is the force it applies to the body to keep its motion,
    summed over its particles, `displacement_<a>` their mean displacement; both
    positive away from the body (a coupon pulled apart reads positive at either grip),
    or along +a where the grip sits centred on its body along a. With `area` and
    `length`, `sphdmg plot` draws stress (force / area) against strain (the grips'
    separation change / length)."""

    type: Literal["load_cell"]
    # an index, not a second region: the boundary stays the one place that says which
    # particles the grip holds, so the gauge cannot measure a set the grip does not hold
    boundary: Integer = Field(ge=0, description="index into boundaries of the fixed or velocity boundary (the grip)")
    record: Annotated[list[LoadCellQuantity], AfterValidator(_each_once)] = Field(
        min_length=1, json_schema_extra={"uniqueItems": True})
    area: PositiveArea | None = Field(None, description="section area: stress = force / area (1D: a bar of 1 m^2 "
                                                        "section; 2D: a slab 1 m thick)")
    length: PositiveLength | None = Field(None, description="gauge length: strain = separation change of the grips / length")


BodyQuantity = Literal["force_x", "force_y", "force_z", "velocity_x", "velocity_y", "velocity_z",
                       "position_x", "position_y", "position_z"]


class BodyGauge(Model):
    """A whole body every step: force_<a>, the net force on it, which is what contact
    and boundaries apply (its internal forces cancel pairwise); velocity_<a> and
    position_<a>, its centre of mass's. On a projectile: the contact force and the
    velocity against time."""

    type: Literal["body"]
    body: str
    record: Annotated[list[BodyQuantity], AfterValidator(_each_once)] = Field(
        min_length=1, json_schema_extra={"uniqueItems": True})


def _gauge_kind(value):
    if isinstance(value, BaseModel):
        return value.type
    if isinstance(value, dict):
        # a gauge with a grip and no body is a load cell that lost its `type`, and one with
        # a body, no position and a quantity only a whole body has (its force or position)
        # a body gauge: say that, not that a particle gauge lacks a body or a position and
        # cannot record what it was asked to
        default = "particle"
        if "boundary" in value and "body" not in value:
            default = "load_cell"
        elif "body" in value and "at" not in value and _records_a_body_quantity(value.get("record")):
            default = "body"
        return value.get("type", default)
    return None


# what a body gauge records and a particle gauge cannot
_ONLY_A_BODY = frozenset(get_args(BodyQuantity)) - frozenset(get_args(GaugeQuantity))


def _records_a_body_quantity(record) -> bool:
    # strings only: a mutated deck's record may hold lists or objects, which do not hash
    return isinstance(record, list) and any(isinstance(q, str) and q in _ONLY_A_BODY for q in record)


AnyGauge = Annotated[
    Union[Annotated[Gauge, Tag("particle")], Annotated[LoadCell, Tag("load_cell")],
          Annotated[BodyGauge, Tag("body")]],
    Discriminator(_gauge_kind, custom_error_type="gauge_kind",
                  custom_error_message="expected a particle gauge (body, at, record; type 'particle' or none), "
                                       "a load cell (type 'load_cell', boundary, record) or a body gauge "
                                       "(type 'body', body, record)"),
]


class Output(Model):
    file: str = "sphdmg.h5"
    every: quantity("time", gt=0) | None = Field(None, description="time between snapshots (default: end / 20)")


class Deck(Model):
    schema_: str | None = Field(None, alias="$schema")
    title: str
    notes: str | None = None
    dimension: Annotated[Literal[1, 2, 3], BeforeValidator(_dimension_not_bool)]
    kernel: Kernel = Kernel()
    time: Time
    hourglass: Hourglass = Hourglass()
    viscosity: Viscosity | None = Field(None, description="artificial viscosity; off when absent")
    materials: dict[str, AnyMaterial] = Field(min_length=1)
    bodies: dict[str, Body] = Field(min_length=1)
    boundaries: list[Boundary] = []
    contact: list[Contact] = []
    gauges: dict[str, AnyGauge] = {}
    output: Output = Output()
    guards: Guards = Guards()

    @field_validator("bodies", "materials", "gauges")
    @classmethod
    def _names(cls, value: dict):
        # names become HDF5 group names and JSON keys of the result file: HDF5 cuts a
        # name at a NUL and reads '.' as the group itself
        for name in value:
            if not name or "/" in name or name in (".", "..") or any(ord(c) < 32 or ord(c) == 127 for c in name):
                shown = name if len(name) <= 60 else name[:59] + "…"
                raise PydanticCustomError("name", "names must be non-empty, not '.' or '..', and contain no '/' "
                                                  "and no control characters, got {name}", {"name": repr(shown)})
        return value
