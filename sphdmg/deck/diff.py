"""Which fields of two resolved decks differ: what a restart checks before it goes on
from a checkpoint written under another deck."""

from __future__ import annotations

import json

# what a restart may change without changing the physics of the steps already taken
FREE_ON_RESTART = ("$schema", "title", "notes", "output", "time.end", "guards")


def changed_fields(before_json: str, after_json: str, free: tuple[str, ...] = FREE_ON_RESTART) -> list[str]:
    """The dotted paths (`materials.al.density`, `bodies.target.box.min[0]`) at which the
    two decks differ, leaving out those under `free`."""
    before, after = _flat(json.loads(before_json)), _flat(json.loads(after_json))
    changed = sorted(p for p in before.keys() | after.keys() if before.get(p, _MISSING) != after.get(p, _MISSING))
    return [p for p in changed if not any(p == f or p.startswith(f + ".") or p.startswith(f + "[") for f in free)]


_MISSING = object()


def _flat(value, prefix: str = "") -> dict:
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            out.update(_flat(item, f"{prefix}.{key}" if prefix else key))
        return out or {prefix: {}}
    if isinstance(value, list):
        out = {}
        for k, item in enumerate(value):
            out.update(_flat(item, f"{prefix}[{k}]"))
        return out or {prefix: []}
    return {prefix: value}
