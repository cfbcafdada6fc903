"""Which files a run may write, checked before it writes any.

A run writes its result file (HDF5) at the output path and, beside it, the files
named by `written_beside`. A deck or a typo in ``-o`` must not make it write over
something that is not a run's result: the deck itself, another program's file, or
its own result through the XDMF name (docs/architecture.md §6.2).
"""

from __future__ import annotations

import os
from pathlib import Path

# the root attributes every sphdmg result file carries (io.hdf5), and a foreign file lacks
RESULT_ATTRS = ("deck", "body_names")


class OutputPathError(ValueError):
    """An output path a run refuses to write; the message names the option or field."""


def written_beside(path: Path) -> list[Path]:
    """The files a run writes next to its result file `path`: the XDMF (and the
    temporary name it is renamed from), the checkpoint (and its temporary name), the
    gauge plot of --plot, and the name a damaged result is moved to on restart."""
    stem = path.stem
    return [path.with_name(stem + ".xdmf"), path.with_name(stem + ".xdmf.tmp"),
            path.with_name(stem + ".checkpoint.h5"), path.with_name(stem + ".checkpoint.h5.tmp"),
            path.with_name(stem + "_gauges.png"), path.with_name(path.name + ".damaged")]


def is_result_file(path: Path) -> bool:
    """Whether `path` is an HDF5 file whose root has the attributes of a sphdmg result."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return all(key in f.attrs for key in RESULT_ATTRS)
    except Exception:  # h5py raises OSError for most foreign files, other errors for some damaged ones
        return False


def has_own_checkpoint(path: Path) -> bool:
    """Whether a sphdmg checkpoint beside `path` names it as its result file: a result
    a killed run damaged, which a restart rebuilds from that checkpoint."""
    import h5py

    from .checkpoint import KIND, checkpoint_path

    try:
        with h5py.File(checkpoint_path(path), "r") as f:
            return f.attrs.get("kind") == KIND and f.attrs.get("result_file") == path.name
    except Exception:  # as in is_result_file
        return False


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output_path(path, deck_path, force: bool = False, what: str = "output.file") -> Path:
    """Refuse (OutputPathError) to write the result of a run at `path`, given as `what`
    (``--output``, ``--restart``, ``output.file``), where that would overwrite:

    - the deck file `deck_path` itself, also through a link;
    - an existing file that is not a sphdmg result (``--restart OUT.h5`` appends to a
      result, which is allowed), also through a symlink; a damaged result whose
      checkpoint beside it names it counts as a result, since a restart rebuilds it;
    - the result itself, through the XDMF: the XDMF is the result's name with suffix
      `.xdmf`, so a result named `*.xdmf` would be replaced by its own XDMF.

    `force` allows the first two, never the third; a directory is refused in any case.
    Returns the path."""
    path = Path(path)
    shown = f"{what} '{path}'"
    if path.suffix.lower() == ".xdmf":
        raise OutputPathError(f"{shown}: the XDMF file beside a result is named like it with suffix .xdmf, so it "
                              f"would replace this result; expected another suffix, e.g. '{path.with_suffix('.h5')}'")
    deck_path = Path(deck_path) if deck_path is not None else None
    for target in [path, *written_beside(path)]:
        if deck_path is not None and _same(target, deck_path) and not force:
            which = "the result" if target == path else f"the file '{target.name}' it writes beside the result"
            raise OutputPathError(f"{shown}: {which} would overwrite the deck '{deck_path}'; "
                                  f"expected another file name (or --force)")
    if not force:
        _check_companions(path, shown)
    if not os.path.lexists(path):
        return path
    real = Path(os.path.realpath(path))
    through = f" (a link to '{real}')" if path.is_symlink() else ""
    if real.is_dir():  # not even --force: HDF5 cannot write a directory
        raise OutputPathError(f"{shown}{through} is a directory; expected a file name")
    if force or not real.exists():
        return path  # a dangling link: writing creates its target, overwriting nothing
    if not (is_result_file(real) or has_own_checkpoint(real)):
        raise OutputPathError(f"{shown}{through} exists and is not a sphdmg result (an HDF5 file whose root has "
                              f"the attributes {' and '.join(RESULT_ATTRS)}), so the run would destroy it; "
                              f"expected a new file name, or an earlier result (or --force)")
    return path


def _check_companions(path: Path, shown: str) -> None:
    """The XDMF and the checkpoint a run writes beside its result replace what is there:
    refuse when that is not a run's own."""
    from .checkpoint import KIND, checkpoint_path

    xdmf, checkpoint = path.with_suffix(".xdmf"), checkpoint_path(path)
    if os.path.lexists(xdmf) and not _is_own_xdmf(xdmf, path.name):
        raise OutputPathError(f"{shown}: '{xdmf.name}' beside it exists and is not the XDMF of a sphdmg result "
                              f"named '{path.name}', and the run would replace it; expected another file name "
                              f"(or --force)")
    if os.path.lexists(checkpoint):
        import h5py

        try:
            with h5py.File(checkpoint, "r") as f:
                ours = f.attrs.get("kind") == KIND
        except Exception:  # as in is_result_file
            ours = False
        if not ours:
            raise OutputPathError(f"{shown}: '{checkpoint.name}' beside it exists and is not a sphdmg checkpoint, "
                                  f"and the run would replace it; expected another file name (or --force)")


def _is_own_xdmf(xdmf: Path, result_name: str) -> bool:
    """Whether `xdmf` is the XDMF a sphdmg run wrote for a result named `result_name`."""
    try:
        with open(xdmf, "rb") as handle:
            head = handle.read(1 << 16)
    except OSError:
        return False
    return head.lstrip().startswith(b"<?xml") and f"{result_name}:/snapshots/".encode() in head
