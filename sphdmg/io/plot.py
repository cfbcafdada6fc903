"""Quick-look PNG of gauge histories from result files: one panel per recorded
quantity, every gauge of a file in it, several files overlaid."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import h5py
import numpy as np

from ..voigt import STRESS_QUANTITIES


class PlotError(ValueError):
    """A result file that cannot be read as one, or a PNG that cannot be written;
    the message starts with the path."""


# the order of the panels; quantities not listed follow, alphabetically
_PANEL_ORDER = (*STRESS_QUANTITIES, *(f"{kind}_{axis}" for kind in ("velocity", "displacement") for axis in "xyz"))


def _unit(quantity: str) -> tuple[float, str]:
    """(factor from SI, axis unit) for a gauge quantity name."""
    if quantity.startswith(("stress", "pressure")):
        # the sign convention is not universal: shock papers plot compression positive
        return 1e-9, "GPa, tension positive"
    if quantity.startswith("velocity"):
        return 1.0, "m/s"
    if quantity.startswith("displacement"):
        return 1e3, "mm"
    return 1.0, "SI"


def _time_unit(t_end: float) -> tuple[float, str]:
    """Impacts last microseconds, a plate's oscillation a good part of a second."""
    if t_end < 1e-3:
        return 1e6, "µs"
    if t_end < 1.0:
        return 1e3, "ms"
    return 1.0, "s"


def default_png(h5_paths) -> Path:
    """Where `plot_gauges` writes unless told: `<stem>_gauges.png` beside one file; an
    overlay of several gets a name of its own, so it never replaces a run's plot."""
    paths = _paths(h5_paths)
    if len(paths) == 1:
        return paths[0].with_name(paths[0].stem + "_gauges.png")
    stem = "_".join(p.stem for p in paths)
    if len(stem) > 100:  # file names have a length limit
        stem = f"{paths[0].stem}_and_{len(paths) - 1}_more"
    return paths[0].with_name(stem + "_overlay.png")


def plot_gauges(h5_paths, png_path, quantity: str | list[str] | None = None,
                reference: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
                labels: list[str] | None = None, gauge: str | None = None) -> Path:
    """Plot gauge histories against time, one panel per quantity; return the PNG path.

    ``quantity`` is one quantity name, several (a list, or a string separated by
    commas), or None: every quantity a gauge of the files records. ``h5_paths`` is
    one result file or several: several runs of a deck with one option changed (a
    damage law, a visibility mode) are overlaid, each curve labelled by its file's
    ``labels`` entry (default: the file's stem) and, where a file has more than one
    gauge, the gauge's name. ``gauge`` keeps only the gauge of that name.
    ``reference`` maps a label to (time [s], value [SI]) curves drawn dashed in the
    first panel, e.g. an analytic solution or an experiment.

    Raises PlotError for a file that is not a readable sphdmg result or a PNG that
    cannot be written, ValueError for a gauge or quantity that is not recorded.
    """
    png_path = Path(png_path)
    if not png_path.parent.is_dir():
        raise PlotError(f"{png_path}: cannot write the plot: {png_path.parent} is not a directory")
    chosen = _quantities(quantity)
    panels = [(q, *overlay_curves(h5_paths, q, labels, gauge, every_file=bool(chosen)))
              for q in chosen or recorded_quantities(h5_paths, gauge)]
    titles = [t for _, _, ts in panels for t in ts]
    ends = [float(np.max(t)) for _, curves, _ in panels for t, _ in curves.values() if len(t)]
    t_factor, t_unit = _time_unit(max(ends, default=0.0))

    import matplotlib

    matplotlib.use("Agg")  # headless: runs on clusters and in CI
    import matplotlib.pyplot as plt

    # a curve keeps its colour from panel to panel, where a gauge records only some quantities
    names = [*dict.fromkeys(name for _, curves, _ in panels for name in curves), *(reference or {})]
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {name: cycle[k % len(cycle)] for k, name in enumerate(names)}
    fig, axes = plt.subplots(len(panels), 1, sharex=True, squeeze=False, figsize=(7, 1.0 + 2.8 * len(panels)))
    try:
        for k, (ax, (q, curves, _)) in enumerate(zip(axes[:, 0], panels)):
            factor, unit = _unit(q)
            for name, (t, y) in curves.items():
                ax.plot(np.asarray(t) * t_factor, np.asarray(y) * factor, label=name, color=colour[name])
            for label, (t, y) in (reference or {}).items() if k == 0 else ():
                ax.plot(np.asarray(t) * t_factor, np.asarray(y) * factor, "--", label=label, color=colour[label])
            ax.set_ylabel(f"{q} ({unit})", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        axes[-1, 0].set_xlabel(f"time ({t_unit})")
        # long deck titles wrap instead of running off the figure
        axes[0, 0].set_title(textwrap.fill(" | ".join(dict.fromkeys(titles)), 70), fontsize=10)
        fig.tight_layout()
        try:
            fig.savefig(png_path, dpi=120)
        except OSError as exc:
            raise PlotError(f"{png_path}: cannot write the plot: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)  # long batch scripts would otherwise pile up figures
    return png_path


def recorded_quantities(h5_paths, gauge: str | None = None) -> list[str]:
    """Every quantity some gauge (or the gauge named `gauge`) of the files records,
    stresses first in Voigt order, then velocities and displacements."""
    found = set()
    for path in _paths(h5_paths):
        gauges = _read(path, lambda f: {name: set(g) - {"time"} for name, g in _gauge_groups(f, path).items()})
        if gauge is not None:
            if gauge not in gauges:
                raise ValueError(f"no gauge {gauge!r} in {path} (available: {sorted(gauges)})")
            gauges = {gauge: gauges[gauge]}
        mine = set().union(*gauges.values())
        if not mine:
            raise PlotError(f"{path}: no gauge{f' {gauge!r}' if gauge else ''} records a quantity")
        found |= mine
    order = {q: k for k, q in enumerate(_PANEL_ORDER)}
    return sorted(found, key=lambda q: (order.get(q, len(order)), q))


def overlay_curves(h5_paths, quantity: str, labels: list[str] | None = None, gauge: str | None = None,
                   every_file: bool = True):
    """The curves `plot_gauges` draws in the panel of `quantity`, {legend label: (time,
    values)}, and the decks' titles. One file: a curve per gauge, by gauge name.
    Several: by the file's label, with the gauge's name after it where the file has
    several gauges. With `every_file`, a file without the quantity is an error."""
    paths = _paths(h5_paths)
    labels = list(labels) if labels else [p.stem for p in paths]
    if len(labels) != len(paths):
        raise ValueError(f"{len(labels)} labels for {len(paths)} files")
    curves, titles = {}, []
    for path, label in zip(paths, labels):
        mine, available, title = _read(path, lambda f: _gauge_curves(f, path, quantity, gauge))
        if not mine and every_file:
            wanted = f"gauge {gauge!r} recording {quantity!r}" if gauge else f"gauge recording {quantity!r}"
            raise ValueError(f"no {wanted} in {path} (available: {sorted(available) or 'none'})")
        for name, curve in mine.items():
            curves[name if len(paths) == 1 else (label if len(mine) == 1 else f"{label}: {name}")] = curve
        titles.append(title)
    return curves, titles


def _gauge_curves(f: h5py.File, path: Path, quantity: str, gauge: str | None):
    """{gauge name: (time, values)} of the file's gauges that record `quantity`, what
    the file's gauges record (or, with `gauge`, which gauges it has), and its deck's title."""
    curves, available = {}, set()
    for name, g in _gauge_groups(f, path).items():
        if gauge is not None and name != gauge:
            available.add(name)
            continue
        available.update(set(g) - {"time"})
        if quantity in g and "time" in g:
            curves[name] = (g["time"][()], g[quantity][()])
    return curves, available, _title(f.attrs.get("deck"), path.stem)


def _gauge_groups(f: h5py.File, path: Path) -> dict:
    gauges = f.get("gauges")
    if not isinstance(gauges, h5py.Group):
        if "deck" not in f.attrs:
            raise PlotError(f"{path}: not a sphdmg result file (no /gauges group and no 'deck' attribute)")
        raise PlotError(f"{path}: the run recorded no gauges (no /gauges group)")
    return {name: g for name, g in gauges.items() if isinstance(g, h5py.Group)}


def _read(path: Path, read):
    """`read(f)` on the open result file, its failures reported as PlotError naming it."""
    if path.is_dir():
        raise PlotError(f"{path}: is a directory, not a result file")
    if not path.exists():
        raise PlotError(f"{path}: no such file")
    if not h5py.is_hdf5(path):
        raise PlotError(f"{path}: not an HDF5 file")
    try:
        with h5py.File(path, "r") as f:
            return read(f)
    except (OSError, KeyError, RuntimeError) as exc:
        # a truncated or damaged file opens, then fails as its data are read
        raise PlotError(f"{path}: unreadable HDF5 file (truncated or damaged?): {' '.join(str(exc).split())}") from None


def _quantities(quantity) -> list[str]:
    if quantity is None:
        return []
    names = quantity.split(",") if isinstance(quantity, str) else list(quantity)
    return list(dict.fromkeys(q.strip() for q in names if q.strip()))


def _paths(h5_paths) -> list[Path]:
    return [Path(h5_paths)] if isinstance(h5_paths, (str, Path)) else [Path(p) for p in h5_paths]


def _title(deck, fallback: str) -> str:
    try:
        return str(json.loads(deck).get("title") or fallback)
    except (TypeError, ValueError, AttributeError):
        return fallback
