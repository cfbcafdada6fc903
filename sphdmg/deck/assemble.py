"""The deck model with the damage laws the registry holds.

The base models (`models.Deck`) know no damage law; here a body gains a
``damage`` block whose ``initiation``, ``growth`` and ``visibility`` are
discriminated unions (by ``law`` / ``rule``) over the registered configs.
Built per set of registered laws, never by mutating the base models.
"""

from __future__ import annotations

import functools
from typing import Annotated, Union

from pydantic import Field, create_model

from ..registry import Registry, get_registry
from . import models as m

_TAG = {"initiation": "law", "growth": "law", "visibility": "rule"}


def _union(registry: Registry, kind: str):
    configs = [registry.laws(kind)[name].law.config for name in sorted(registry.laws(kind))]
    if len(configs) == 1:
        return configs[0]
    return Annotated[Union[tuple(configs)], Field(discriminator=_TAG[kind])]


def deck_model(registry: Registry | None = None) -> type[m.Deck]:
    registry = registry or get_registry()
    key = tuple((kind, tuple(sorted((n, id(e.law.config)) for n, e in registry.laws(kind).items())))
                for kind in _TAG)
    return _deck_model(key, registry)


@functools.lru_cache(maxsize=8)
def _deck_model(key, registry: Registry) -> type[m.Deck]:
    fields = {}
    for kind in _TAG:
        if not registry.laws(kind):
            continue
        union = _union(registry, kind)
        fields[kind] = (union | None, Field(None, description=f"{kind} law")) if kind == "visibility" else (union, ...)
    if "initiation" not in fields or "growth" not in fields:
        return m.Deck
    damage = create_model("Damage", __base__=m.Model, __doc__="Damage on the bonds of a body (DESIGN §4).",
                          **fields)
    body = create_model("Body", __base__=m.Body,
                        damage=(damage | None, Field(None, description="damage laws of this body's bonds")))
    return create_model("Deck", __base__=m.Deck, bodies=(dict[str, body], Field(min_length=1)))
