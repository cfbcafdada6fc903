"""The checked-in deck JSON Schema: generated from the models, referenced by every example."""

import json
from pathlib import Path

import pytest

from sphdmg.deck.schema import SCHEMA_FILE, schema_text

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "schemas" / SCHEMA_FILE
EXAMPLES = ROOT / "examples"


def example_decks() -> list[Path]:
    return sorted(p for p in EXAMPLES.rglob("*.json") if "custom_plugin" not in p.relative_to(EXAMPLES).parts)


def _ids(path: Path) -> str:
    return str(path.relative_to(EXAMPLES))


def test_schema_is_up_to_date():
    assert SCHEMA.read_text() == schema_text(), (
        f"{SCHEMA.relative_to(ROOT)} is out of date with sphdmg/deck/models.py: run `sphdmg schema` and commit the result"
    )


def test_there_are_examples():
    assert example_decks()


@pytest.mark.parametrize("path", example_decks(), ids=_ids)
def test_example_points_at_schema(path):
    ref = json.loads(path.read_text()).get("$schema")
    assert ref is not None, f"{_ids(path)} has no \"$schema\""
    assert not Path(ref).is_absolute() and "://" not in ref, f"{_ids(path)}: \"$schema\" should be a relative path, got {ref!r}"
    target = path.parent / ref
    assert target.is_file(), f"{_ids(path)}: \"$schema\" {ref!r} does not exist"
    assert target.resolve() == SCHEMA.resolve(), f"{_ids(path)}: \"$schema\" {ref!r} is not {SCHEMA.relative_to(ROOT)}"


@pytest.mark.parametrize("path", example_decks(), ids=_ids)
def test_example_matches_schema(path):
    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads(SCHEMA.read_text())
    validator = jsonschema.Draft202012Validator(schema)
    errors = [f"{'.'.join(map(str, e.absolute_path)) or '(deck)'}: {e.message}" for e in validator.iter_errors(json.loads(path.read_text()))]
    assert not errors, "\n".join(errors)


def test_schema_is_valid_json_schema():
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.Draft202012Validator.check_schema(json.loads(SCHEMA.read_text()))
