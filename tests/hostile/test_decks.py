"""`sphdmg validate` on mutated example decks: exit 0 or 2, never a traceback; a 2 with
one line per problem naming a field path; a certainly invalid deck is never accepted.

The decks are validated in process through `sphdmg.cli.main`, with a particle bound
(`--max-particles`) that keeps every scene a mutation lets through cheap to build.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re

import pytest
from hypothesis import HealthCheck, given, settings

from sphdmg.cli import main
from sphdmg.deck.load import _printable

from .mutations import SCHEMA, base_decks, mutated_deck

pytestmark = pytest.mark.validation  # whole commands, a few hundred of them (the lanes: tests/conftest.py)

BASES = base_decks()
MAX_PARTICLES = "20000"
LINE = re.compile(r"^  (?P<path>\S.*?|\(deck\)): (?P<message>\S.*)$")


def _schema_validator():
    jsonschema = pytest.importorskip("jsonschema")
    return jsonschema.Draft202012Validator(json.loads(SCHEMA.read_text()))


def _related(a: str, b: str) -> bool:
    """One field path is the other or lies inside it."""
    a_parts, b_parts = a.split("."), b.split(".")
    n = min(len(a_parts), len(b_parts))
    return a_parts[:n] == b_parts[:n]


def _check(case, folder, validator, tally):
    path = os.path.join(folder, "deck.json")
    with open(path, "wb") as f:
        f.write(case.text)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["validate", path, "--max-particles", MAX_PARTICLES])
    out, err = out.getvalue(), err.getvalue()
    tally["cases"] += 1
    assert "Traceback" not in out + err, err
    assert code in (0, 2), (code, out, err)
    certain = case.certain
    if not certain and case.data is not None:
        certain = not validator.is_valid(case.data)  # the schema refuses it, so must the models
    if code == 0:
        assert not certain, f"a certainly invalid deck ({case.kind} at {case.path!r}) was accepted: {out}"
        assert out.startswith(f"{path}: valid. ") and err == "", (out, err)
        tally["valid"] += 1
        return
    tally["invalid"] += 1
    assert out == "", out
    head, *lines = err.rstrip("\n").split("\n")
    assert head == f"invalid deck {path}:", err
    assert lines, err
    paths = []
    for line in lines:
        match = LINE.match(line)
        assert match, f"not '  field.path: message': {line!r}"
        paths.append(match["path"])
    if certain and case.kind not in ("truncate", "rename") and case.path:
        shown = _printable(case.path)
        assert any(p == "(deck)" or _related(p, shown) for p in paths), (
            f"{case.kind} at {shown!r}: no message names it or a field around it:\n{err}")


def _run(examples: int, tmp_path_factory):
    folder = str(tmp_path_factory.mktemp("hostile"))
    validator = _schema_validator()
    tally = {"cases": 0, "valid": 0, "invalid": 0}

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None, print_blob=False,
              suppress_health_check=list(HealthCheck))
    @given(mutated_deck(BASES))
    def check(case):
        with contextlib.chdir(folder):  # a relative output.file is checked here, never in the repository
            _check(case, folder, validator, tally)

    check()
    return tally


def test_mutated_decks(tmp_path_factory):
    tally = _run(320, tmp_path_factory)
    assert tally["cases"] >= 300, tally
    assert tally["valid"] > 0 and tally["invalid"] > 0, tally


@pytest.mark.slow
def test_mutated_decks_many(tmp_path_factory):
    tally = _run(2200, tmp_path_factory)
    assert tally["cases"] >= 2000, tally
