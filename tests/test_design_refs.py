"""The design lives in the repository (docs/architecture.md §1.3): every reference of the
form ``docs/architecture.md §N`` (or ``§N.M``) in a text file of the repository names a
numbered heading of that file, references use that one form, and nothing refers to a
design document or a file outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARCHITECTURE = ROOT / "docs" / "architecture.md"

SUFFIXES = {".py", ".md", ".json", ".toml", ".txt", ".cfg", ".ini", ".yml", ".yaml"}
SKIP_DIRS = {".git", ".venv", "venv", "build", "dist", "out", "__pycache__", ".pytest_cache", ".benchmarks",
             ".mypy_cache", ".ruff_cache", ".tox", ".eggs", "node_modules"}

SECTION = r"(?:§|\\u00a7)\s*(\d+(?:\.\d+)*)"  # JSON files may hold the sign escaped
REFERENCE = re.compile(r"docs/architecture\.md " + SECTION)
# anything that looks like a reference to a section of the file, in whatever form
LOOSE = re.compile(r"architecture\.md[\s,:;(]*(?:§|\\u00a7|sections?\s+\d)")
HEADING = re.compile(r"^#{2,4}\s+(\d+(?:\.\d+)*)\.?\s+\S")

# written in pieces so that this file does not contain them
OUTSIDE = ("DESIGN" + " §", "DESIGN" + " \\u00a7", "DESIGN" + ".md", "MATERIALS" + ".md", "../" + "shared",
           "/work/" + "shared")


def text_files():
    """Every text file of the repository that a reference could be in."""
    for path in sorted(ROOT.rglob("*")):
        rel = path.relative_to(ROOT)
        if any(part in SKIP_DIRS or part.endswith(".egg-info") for part in rel.parts[:-1]):
            continue
        if not path.is_file():
            continue
        if path.suffix in SUFFIXES or (not path.suffix and path.read_bytes()[:2] == b"#!"):
            yield path


def lines_of(path: Path):
    for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        yield f"{path.relative_to(ROOT)}:{number}", line


def sections() -> set[str]:
    found = [m.group(1) for line in ARCHITECTURE.read_text(encoding="utf-8").splitlines()
             if (m := HEADING.match(line))]
    assert len(found) == len(set(found)), f"docs/architecture.md numbers a heading twice: {sorted(found)}"
    return set(found)


def test_architecture_md_has_numbered_sections():
    numbers = sections()
    assert {"1", "2", "3", "4", "5", "6", "7", "8"} <= numbers
    for number in numbers:  # a subsection N.M sits under a section N
        parent = number.rpartition(".")[0]
        assert not parent or parent in numbers, f"docs/architecture.md: §{number} has no §{parent} above it"


def test_every_reference_names_a_section_of_architecture_md():
    numbers = sections()
    missing = [f"{where}: docs/architecture.md §{m.group(1)} (no such section)"
               for path in text_files() for where, line in lines_of(path)
               for m in REFERENCE.finditer(line) if m.group(1) not in numbers]
    assert not missing, ("references to sections that docs/architecture.md does not have "
                         f"(its sections: {', '.join(sorted(numbers, key=_key))}):\n" + "\n".join(missing))


def test_references_to_architecture_md_have_one_form():
    canonical = re.compile(r"docs/architecture\.md (?:§|\\u00a7)(?:\d|N\b)")  # N: the form itself, in prose
    odd = []
    for path in text_files():
        if path.resolve() == Path(__file__).resolve():  # its messages quote the form in pieces
            continue
        for where, line in lines_of(path):
            for m in LOOSE.finditer(line):
                start = m.start() - len("docs/")
                if start < 0 or not canonical.match(line, start):
                    odd.append(f"{where}: {line.strip()[:120]}")
    assert not odd, "write references as 'docs/architecture.md §N' (or §N.M):\n" + "\n".join(odd)


def test_the_sections_architecture_md_cites_of_itself_exist():
    numbers = sections()
    missing = [f"{where}: §{m.group(1)}" for where, line in lines_of(ARCHITECTURE)
               for m in re.finditer(r"§(\d+(?:\.\d+)*)", line) if m.group(1) not in numbers]
    assert not missing, "docs/architecture.md cites sections it does not have:\n" + "\n".join(missing)


def test_nothing_refers_to_files_outside_the_repository():
    me = Path(__file__).resolve()
    found = [f"{where}: {text!r}" for path in text_files() if path.resolve() != me
             for where, line in lines_of(path) for text in OUTSIDE if text in line]
    assert not found, ("references to a design document or a file outside the repository "
                       "(cite docs/architecture.md §N, or ship the file):\n" + "\n".join(found))


def _key(number: str) -> tuple[int, ...]:
    return tuple(int(p) for p in number.split("."))
