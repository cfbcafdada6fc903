"""Read a deck: JSON text -> overrides -> pydantic models -> cross-field checks.

Every failure becomes a `DeckError` holding (field path, message) pairs, so the
command line can print them and exit 2 without a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import ValidationError

from .models import Deck

_DISCRIMINATORS = ("model", "type", "law", "rule")


class DeckError(Exception):
    """An invalid deck; `issues` are (path, message) pairs."""

    def __init__(self, issues: list[tuple[str, str]], source: str | None = None):
        self.issues = issues
        self.source = source
        super().__init__(self.format())

    def format(self) -> str:
        head = f"invalid deck {self.source}" if self.source else "invalid deck"
        lines = [f"{head}:"] + [f"  {path or '(deck)'}: {msg}" for path, msg in self.issues]
        return "\n".join(lines)


def _clean_loc(data, loc: tuple) -> str:
    """JSON path of a pydantic error location, without the union-tag steps
    pydantic inserts (``materials.steel.linear_elastic.density``)."""
    parts, node = [], data
    for step in loc:
        if isinstance(step, str) and node is not None and not isinstance(node, dict):
            continue  # a union tag such as 'vector'
        if isinstance(node, dict) and step not in node and isinstance(step, str):
            if any(node.get(d) == step for d in _DISCRIMINATORS):
                continue
        parts.append(str(step))
        if isinstance(node, dict):
            node = node.get(step)
        elif isinstance(node, list) and isinstance(step, int) and step < len(node):
            node = node[step]
        else:
            node = None
    return ".".join(parts)


def _message(err: dict) -> str:
    kind = err["type"]
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "union_tag_invalid":
        ctx = err["ctx"]
        return f"unknown {ctx['discriminator'].strip(chr(39))} {ctx['tag']!r}; expected one of {ctx['expected_tags']}"
    if kind == "union_tag_not_found":
        return f"required field {err['ctx']['discriminator']} is missing"
    if kind == "literal_error":
        return f"expected {err['ctx']['expected']}, got {err['input']!r}"
    return err["msg"]


def _from_validation_error(exc: ValidationError, data) -> list[tuple[str, str]]:
    issues, seen = [], set()
    for err in exc.errors():
        path = _clean_loc(data, err["loc"])
        key = (path, _message(err))
        if key not in seen:
            seen.add(key)
            issues.append(key)
    return issues


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """``a.b.c=VALUE`` -> data["a"]["b"]["c"] = VALUE (JSON if it parses, else a string)."""
    for item in overrides:
        if "=" not in item:
            raise DeckError([(item, "an override is PATH=VALUE, e.g. time.end='2 us'")], "--set")
        path, raw = item.split("=", 1)
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        keys = path.strip().split(".")
        node = data
        for k, key in enumerate(keys):
            last = k == len(keys) - 1
            if isinstance(node, list):
                if not key.isdigit() or int(key) >= len(node):
                    raise DeckError([(path, f"'{key}' is not an index of the list at {'.'.join(keys[:k]) or '(deck)'}")], "--set")
                key = int(key)
            elif not isinstance(node, dict):
                raise DeckError([(path, f"{'.'.join(keys[:k])} is not an object")], "--set")
            if last:
                node[key] = value
            else:
                if isinstance(node, dict) and key not in node:
                    node[key] = {}
                node = node[key]
    return data


def parse_deck(data, source: str | None = None, base_dir: Path | None = None) -> Deck:
    """Validate a deck given as a dict: models, then cross-field checks."""
    from .checks import cross_check

    if not isinstance(data, dict):
        raise DeckError([("", f"a deck is a JSON object, got {type(data).__name__}")], source)
    try:
        deck = Deck.model_validate(data)
    except ValidationError as exc:
        raise DeckError(_from_validation_error(exc, data), source) from None
    issues = cross_check(deck, base_dir or Path.cwd())
    if issues:
        raise DeckError(issues, source)
    return deck


def read_deck_data(path: str | Path) -> dict:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise DeckError([("", f"cannot read deck: {exc.strerror}")], str(path)) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DeckError([("", f"malformed JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}")], str(path)) from None


def load_deck(path: str | Path, overrides: list[str] = (), output: str | None = None) -> Deck:
    """Read, override and validate a deck file. Relative output paths are taken
    from the current directory, as a user running the command expects."""
    data = read_deck_data(path)
    if overrides:
        data = apply_overrides(data, list(overrides))
    if output is not None:
        data.setdefault("output", {})["file"] = str(output)
    return parse_deck(data, str(path))
