"""JSON Schema of the deck, generated from the models and checked in."""

from __future__ import annotations

import json
from pathlib import Path

from .assemble import deck_model

SCHEMA_FILE = "deck.schema.json"


def deck_schema(with_plugins: bool = False) -> dict:
    """The deck's JSON Schema with the built-in laws (the checked-in file), or with
    every installed plugin's laws."""
    from ..registry import builtin_registry, get_registry

    registry = get_registry() if with_plugins else builtin_registry()
    schema = deck_model(registry).model_json_schema(by_alias=True, mode="validation")
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "sphdmg deck"
    return schema


def schema_text(with_plugins: bool = False) -> str:
    return json.dumps(deck_schema(with_plugins), indent=2, sort_keys=True) + "\n"


def write_schema(directory: Path, with_plugins: bool = False) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / SCHEMA_FILE
    path.write_text(schema_text(with_plugins))
    return path
