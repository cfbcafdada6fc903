"""Files a run is handed that are not what it expects: `--restart` from a damaged,
truncated or foreign file, and output paths a run must not write (io/output_paths.py).
Each must end in exit 2 and one line on stderr, never a traceback."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from sphdmg.cli import main
from sphdmg.io.output_paths import OutputPathError, check_output_path

from .mutations import EXAMPLES

pytestmark = pytest.mark.validation  # short runs through the command line (the lanes: tests/conftest.py)

DECK = str(EXAMPLES / "elastic_bar_impact_1d.json")
COARSE = ["--set", "bodies.flyer.spacing=5e-4", "--set", "bodies.target.spacing=5e-4",
          "--set", "output.every=0.1 us", "--quiet"]


def _main(*args) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(map(str, args)))
    return code, out.getvalue(), err.getvalue()


def _one_line_exit_2(code, out, err):
    """Exit 2 and one problem: an `error: ...` line, or a deck error's head and one field line."""
    assert "Traceback" not in out + err, err
    assert code == 2, (code, out, err)
    lines = err.splitlines()
    assert err.endswith("\n") and (len(lines) == 1 and lines[0].startswith("error: ") or (
        len(lines) == 2 and lines[0].startswith("invalid deck ") and lines[1].startswith("  "))), (
        f"expected one line, got {err!r}")


@pytest.fixture(scope="module")
def result(tmp_path_factory) -> Path:
    """A short run's result file and its checkpoint beside it."""
    folder = tmp_path_factory.mktemp("result")
    path = folder / "good.h5"
    code, out, err = _main("run", DECK, "-o", path, "--set", "time.end=0.2 us", *COARSE)
    assert code == 0, err
    return path


def _checkpoint(path: Path) -> Path:
    from sphdmg.io.checkpoint import checkpoint_path

    return checkpoint_path(path)


def _text(folder, result):
    (folder / "x.h5").write_text("not an HDF5 file\n")
    return folder / "x.h5"


def _empty(folder, result):
    (folder / "x.h5").write_bytes(b"")
    return folder / "x.h5"


def _foreign_hdf5(folder, result):
    with h5py.File(folder / "x.h5", "w") as f:
        f["data"] = np.arange(10)
        f.attrs["deck"] = "{}"  # one of the two attributes only
    return folder / "x.h5"


def _damaged_result(how, checkpoint: bool):
    """The result file damaged by `how`, with or without its intact checkpoint beside it."""
    def make(folder, result):
        (folder / "x.h5").write_bytes(how(result.read_bytes()))
        if checkpoint:
            shutil.copy(_checkpoint(result), _checkpoint(folder / "x.h5"))
        return folder / "x.h5"

    make.__name__ = f"{how.__name__}_result" + ("_checkpoint_intact" if checkpoint else "")
    return make


def _halved(raw: bytes) -> bytes:
    return raw[: len(raw) // 2]


def _flipper(start):
    def flipped(raw: bytes) -> bytes:
        raw = bytearray(raw)
        for k in range(start, len(raw), 97):
            raw[k] ^= 0xFF
        return bytes(raw)

    flipped.__name__ = f"flipped_from_{start}"
    return flipped


def _without_checkpoint(folder, result):
    shutil.copy(result, folder / "x.h5")
    return folder / "x.h5"


def _checkpoint_damaged(how):
    def make(folder, result):
        shutil.copy(result, folder / "x.h5")
        target = _checkpoint(folder / "x.h5")
        shutil.copy(_checkpoint(result), target)
        how(target)
        return folder / "x.h5"

    make.__name__ = how.__name__
    return make


def _truncated(path):
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])


def _text_file(path):
    path.write_text("junk\n")


def _field_missing(path):
    with h5py.File(path, "a") as f:
        del f["fields"][sorted(f["fields"])[0]]


def _field_reshaped(path):
    with h5py.File(path, "a") as f:
        key = sorted(f["fields"])[0]
        del f["fields"][key]
        f["fields"][key] = np.zeros((2, 2))


def _attribute_garbled(path):
    with h5py.File(path, "a") as f:
        f.attrs["time"] = "soon"


def _directory(folder, result):
    (folder / "x.h5").mkdir()
    return folder / "x.h5"


_NAMES = {"ids": lambda c: getattr(c, "__name__", str(c))}

# nothing to go on from: refused
CASES = [_text, _empty, _foreign_hdf5, _without_checkpoint, _directory,
         _damaged_result(_halved, False), _damaged_result(_flipper(2048), False),
         _damaged_result(_flipper(2000), False),
         _checkpoint_damaged(_truncated), _checkpoint_damaged(_text_file), _checkpoint_damaged(_field_missing),
         _checkpoint_damaged(_field_reshaped),
         _checkpoint_damaged(_attribute_garbled)]

# a result a kill could have damaged, its checkpoint intact: rebuilt from the checkpoint, or refused
RECOVERABLE = [_damaged_result(_halved, True), _damaged_result(_flipper(2048), True),
               _damaged_result(_flipper(2000), True)]


@pytest.mark.parametrize("make", CASES, **_NAMES)
def test_restart_from_a_bad_file_exits_2_in_one_line(tmp_path, result, make):
    bad = make(tmp_path, result)
    code, out, err = _main("run", DECK, "--restart", bad, "--set", "time.end=0.4 us", *COARSE)
    _one_line_exit_2(code, out, err)


@pytest.mark.parametrize("make", RECOVERABLE, **_NAMES)
def test_restart_from_a_damaged_result_with_its_checkpoint_goes_on_or_exits_2(tmp_path, result, make):
    bad = make(tmp_path, result)
    code, out, err = _main("run", DECK, "--restart", bad, "--set", "time.end=0.4 us", *COARSE)
    if code != 0:
        _one_line_exit_2(code, out, err)


def test_restart_appends_to_its_result(tmp_path, result):
    path = tmp_path / "again.h5"
    shutil.copy(result, path)
    shutil.copy(_checkpoint(result), _checkpoint(path))
    code, out, err = _main("run", DECK, "--restart", path, "--set", "time.end=0.3 us", *COARSE)
    assert code == 0, err


# ---------------------------------------------------------------- output paths


def test_run_refuses_to_write_over_the_deck(tmp_path):
    deck = tmp_path / "deck.json"
    deck.write_text(Path(DECK).read_text())
    code, out, err = _main("run", deck, "-o", deck, *COARSE)
    _one_line_exit_2(code, out, err)
    assert err.startswith(f"error: --output '{deck}': the result would overwrite the deck")
    assert json.loads(deck.read_text())["title"]  # untouched


def test_run_refuses_a_foreign_file_and_a_symlink_onto_one_unless_forced(tmp_path):
    precious = tmp_path / "notes.txt"
    precious.write_text("mine\n")
    link = tmp_path / "out.h5"
    link.symlink_to(precious)
    for target in (precious, link):
        code, out, err = _main("run", DECK, "-o", target, "--set", "time.end=0.05 us", *COARSE)
        _one_line_exit_2(code, out, err)
        assert "exists and is not a sphdmg result" in err
    assert precious.read_text() == "mine\n"
    code, out, err = _main("run", DECK, "-o", precious, "--set", "time.end=0.05 us", "--force", *COARSE)
    assert code == 0, err
    assert h5py.is_hdf5(precious)


def test_run_refuses_an_xdmf_name_even_when_forced(tmp_path):
    for force in ([], ["--force"]):
        code, out, err = _main("run", DECK, "-o", tmp_path / "out.xdmf", *force, *COARSE)
        _one_line_exit_2(code, out, err)
        assert "suffix .xdmf" in err
    assert not (tmp_path / "out.xdmf").exists()


def test_run_writes_over_an_earlier_result(tmp_path, result):
    path = tmp_path / "again.h5"
    shutil.copy(result, path)
    code, out, err = _main("run", DECK, "-o", path, "--set", "time.end=0.05 us", *COARSE)
    assert code == 0, err


def test_check_output_path_rules(tmp_path, result):
    deck = tmp_path / "deck.json"
    deck.write_text("{}")
    assert check_output_path(tmp_path / "new.h5", deck) == tmp_path / "new.h5"
    assert check_output_path(result, deck) == result
    (tmp_path / "dangling.h5").symlink_to(tmp_path / "nowhere.h5")
    assert check_output_path(tmp_path / "dangling.h5", deck)  # overwrites nothing
    xdmf_deck = tmp_path / "case.xdmf"  # the XDMF a result case.h5 writes beside it
    xdmf_deck.write_text("{}")
    with pytest.raises(OutputPathError, match="'case.xdmf' it writes beside the result would overwrite the deck"):
        check_output_path(tmp_path / "case.h5", xdmf_deck)
    with pytest.raises(OutputPathError, match="is a directory"):
        check_output_path(tmp_path, deck, force=True)
    with pytest.raises(OutputPathError, match="suffix .xdmf"):
        check_output_path(tmp_path / "r.XDMF", deck, force=True)
    os.link(deck, tmp_path / "hard.json")
    with pytest.raises(OutputPathError, match="would overwrite the deck"):
        check_output_path(tmp_path / "hard.json", deck)
    assert check_output_path(tmp_path / "hard.json", deck, force=True)


def test_a_foreign_file_beside_the_result_is_not_replaced(tmp_path, capsys):
    from sphdmg import cli

    bar, out = str(EXAMPLES / "elastic_bar_impact_1d.json"), tmp_path / "run.h5"
    short = ["--quiet", "--set=time.end=0.1 us"]
    (tmp_path / "run.xdmf").write_text("<notes of my own/>")
    assert cli.main(["run", bar, "-o", str(out), *short]) == 2
    assert "'run.xdmf' beside it exists and is not the XDMF of a sphdmg result" in capsys.readouterr().err
    (tmp_path / "run.xdmf").unlink()
    (tmp_path / "run.checkpoint.h5").write_text("not a checkpoint")
    assert cli.main(["run", bar, "-o", str(out), *short]) == 2
    assert "'run.checkpoint.h5' beside it exists and is not a sphdmg checkpoint" in capsys.readouterr().err
    assert cli.main(["run", bar, "-o", str(out), "--force", *short]) == 0
    assert cli.main(["run", bar, "-o", str(out), *short]) == 0  # its own XDMF and checkpoint are replaced


def test_compare_refuses_to_write_a_variant_over_a_foreign_file(tmp_path, capsys):
    from sphdmg import cli

    (tmp_path / "elastic_bar_impact_1d_1.h5").write_text("results of another program")
    code = cli.main(["compare", str(EXAMPLES / "elastic_bar_impact_1d.json"), "--vary", "time.cfl=0.2,0.3",
                     "-o", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "--output-dir: --output-dir '" in err and "elastic_bar_impact_1d_1.h5' exists and is not a sphdmg result" in err
    assert not (tmp_path / "elastic_bar_impact_1d_0.h5").exists()  # refused before the first run
