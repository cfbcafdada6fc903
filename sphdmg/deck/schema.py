"""JSON Schema of the deck, generated from the models and checked in."""

from __future__ import annotations

import json
from pathlib import Path

from .assemble import deck_model

SCHEMA_FILE = "deck.schema.json"


def deck_schema() -> dict:
    schema = deck_model().model_json_schema(by_alias=True, mode="validation")
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "sphdmg deck"
    return schema


def schema_text() -> str:
    return json.dumps(deck_schema(), indent=2, sort_keys=True) + "\n"


def write_schema(directory: Path) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / SCHEMA_FILE
    path.write_text(schema_text())
    return path
