"""The deck model with the material models and damage laws the registry holds.

The base models (`models.Deck`) know no material model and no damage law; here
``materials`` becomes the discriminated union (by ``model``) of the material
table's configs (sphdmg.materials), and a body gains a ``damage`` block whose
``initiation``, ``growth`` and ``visibility`` are discriminated unions (by
``law`` / ``rule``) over the registered configs, and the law-independent
``weak_spots`` and ``scatter`` (per-particle strength factors, setup.laws). Built
per set of registered models and laws, never by mutating the base models.
"""

from __future__ import annotations

import functools
from typing import Annotated, Literal, Union

from pydantic import Field, create_model

from ..registry import Registry, get_registry
from . import models as m

_TAG = {"initiation": "law", "growth": "law", "visibility": "rule"}


class WeakSpot(m.Model):
    """Bonds with an end in `region` fail at `factor` times the initiation law's strengths
    (docs/architecture.md §5.7): below 1 a flaw where a fracture should start, above 1 a
    stronger part (a coupon's tabs, so that it does not break at the grips)."""

    region: m.Region = Field(description="particles whose reference position lies in this box (faces included)")
    factor: m.Real = Field(gt=0, description="strength factor of the particles in the region (several regions multiply)")


class Scatter(m.Model):
    """A strength factor per particle drawn from a Weibull distribution of mean 1
    (docs/architecture.md §5.7): reproducible, the same for one seed on any machine
    and thread count, recorded as /snapshots/<k>/strength."""

    distribution: Literal["weibull"] = Field(description="the distribution of the factors")
    modulus: m.Real = Field(gt=0, description="Weibull modulus m: the larger, the narrower (coefficient of variation about 1.2 / m)")
    seed: m.Integer = Field(0, ge=0, description="seed of numpy's random Generator")


def _union(registry: Registry, kind: str):
    configs = [registry.laws(kind)[name].law.config for name in sorted(registry.laws(kind))]
    if len(configs) == 1:
        return configs[0]
    return Annotated[Union[tuple(configs)], Field(discriminator=_TAG[kind])]


def deck_model(registry: Registry | None = None) -> type[m.Deck]:
    registry = registry or get_registry()
    key = tuple((kind, tuple(sorted((n, id(e.law.config)) for n, e in registry.laws(kind).items())))
                for kind in _TAG)
    key += (("materials", tuple((n, id(x.config)) for n, x in registry.materials().items())),)
    return _deck_model(key, registry)


def _materials(registry: Registry):
    configs = [model.config for model in registry.materials().values()]
    union = configs[0] if len(configs) == 1 else Annotated[Union[tuple(configs)], Field(discriminator="model")]
    return dict[str, union], Field(min_length=1)


@functools.lru_cache(maxsize=8)
def _deck_model(key, registry: Registry) -> type[m.Deck]:
    fields = {}
    for kind in _TAG:
        if not registry.laws(kind):
            continue
        union = _union(registry, kind)
        fields[kind] = (union | None, Field(None, description=f"{kind} law")) if kind == "visibility" else (union, ...)
    materials = _materials(registry)
    if "initiation" not in fields or "growth" not in fields:
        return create_model("Deck", __base__=m.Deck, materials=materials)
    fields["weak_spots"] = (list[WeakSpot], Field([], description="regions of other strength (factors multiply)"))
    fields["scatter"] = (Scatter | None, Field(None, description="random strength factor per particle"))
    fields["growth_while"] = (Literal["initiated", "loaded"], Field("initiated", description=(
        "initiated: a bond's damage grows in every step once its criterion has held; loaded: only in the steps "
        "in which the criterion holds (Cochran-Banner's opening 'loaded above the spall strength')")))
    fields["kinematics"] = (Literal["intact", "damaged"], Field("intact", description=(
        "intact: F and L count a damaging bond whole and only its force is scaled by 1 - w, as the paper's eq. 18; "
        "damaged: F and L weight it by 1 - w as well, so that the forces are the gradient of the stored energy and "
        "a partly damaged bond cannot pump energy (docs/decisions.md, Damage: Gradual growth that cannot pump). "
        "The same for immediate growth")))
    damage = create_model("Damage", __base__=m.Model,
                          __doc__="Damage on the bonds of a body (docs/architecture.md §4).", **fields)
    body = create_model("Body", __base__=m.Body,
                        damage=(damage | None, Field(None, description="damage laws of this body's bonds")))
    return create_model("Deck", __base__=m.Deck, materials=materials, bodies=(dict[str, body], Field(min_length=1)))
