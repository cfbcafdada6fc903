"""Quick-look PNG of gauge histories from result files: one panel per recorded
quantity, every gauge of a file in it, several files overlaid; below them, for each
force component a load cell records, its load against the grips' displacement (or
stress against strain, where the deck gives the load cells' area and length)."""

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
_PANEL_ORDER = (*STRESS_QUANTITIES,
                *(f"{kind}_{axis}" for kind in ("velocity", "displacement", "position", "force") for axis in "xyz"))


def _unit(quantity: str) -> tuple[float, str]:
    """(factor from SI, axis unit) for a gauge quantity name."""
    if quantity.startswith(("stress", "pressure")):
        # the sign convention is not universal: shock papers plot compression positive
        return 1e-9, "GPa, tension positive"
    if quantity.startswith("velocity"):
        return 1.0, "m/s"
    if quantity.startswith(("displacement", "position")):
        return 1e3, "mm"
    if quantity.startswith("force"):
        return 1e-3, "kN"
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
    loads = [(q, *load_curves(h5_paths, q, labels, gauge)) for q, _, _ in panels if q.startswith("force_")]
    loads = [panel for panel in loads if panel[1]]
    titles = [t for _, _, ts in panels for t in ts]
    ends = [float(np.max(t)) for _, curves, _ in panels for t, _ in curves.values() if len(t)]
    t_factor, t_unit = _time_unit(max(ends, default=0.0))

    import matplotlib

    matplotlib.use("Agg")  # headless: runs on clusters and in CI
    import matplotlib.pyplot as plt

    # a curve keeps its colour from panel to panel, where a gauge records only some quantities
    names = [*dict.fromkeys(name for _, curves, _ in panels + loads for name in curves), *(reference or {})]
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {name: cycle[k % len(cycle)] for k, name in enumerate(names)}
    rows = len(panels) + len(loads)
    fig, axes = plt.subplots(rows, 1, squeeze=False, figsize=(7, 1.0 + 2.8 * rows))
    try:
        for ax in axes[1:len(panels), 0]:  # the histories share their time axis, the load panels have their own
            ax.sharex(axes[0, 0])
        for ax in axes[:len(panels) - 1, 0]:
            ax.tick_params(labelbottom=False)
        for k, (ax, (q, curves, _)) in enumerate(zip(axes[:, 0], panels)):
            factor, unit = _unit(q)
            for name, (t, y) in curves.items():
                ax.plot(np.asarray(t) * t_factor, np.asarray(y) * factor, label=name, color=colour[name])
            for label, (t, y) in (reference or {}).items() if k == 0 else ():
                ax.plot(np.asarray(t) * t_factor, np.asarray(y) * factor, "--", label=label, color=colour[label])
            ax.set_ylabel(f"{q} ({unit})", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        axes[len(panels) - 1, 0].set_xlabel(f"time ({t_unit})")
        for ax, (q, curves, stress) in zip(axes[len(panels):, 0], loads):
            axis = q.split("_")[1]
            for name, (x, y) in curves.items():
                if stress:  # MPa against %
                    ax.plot(np.asarray(x) * 100.0, np.asarray(y) * 1e-6, label=name, color=colour[name])
                else:  # kN against mm
                    ax.plot(np.asarray(x) * 1e3, np.asarray(y) * 1e-3, label=name, color=colour[name])
            if stress:
                ax.set_ylabel(f"stress {q} / area (MPa)", fontsize=9)
                ax.set_xlabel(f"strain {axis}: grip displacement / length (%)")
            else:
                ax.set_ylabel(f"load {q} (kN)", fontsize=9)
                ax.set_xlabel(f"grip displacement {axis} (mm)")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        # long deck titles wrap instead of running off the figure
        axes[0, 0].set_title(textwrap.fill(" | ".join(dict.fromkeys(titles)), 70), fontsize=10)
        save_figure(fig, png_path, dpi=120)
    finally:
        plt.close(fig)  # long batch scripts would otherwise pile up figures
    return png_path


def save_figure(fig, png_path: Path, dpi: int):
    """The figure, laid out, as a PNG; PlotError naming the file where it cannot be written."""
    fig.tight_layout()
    try:
        fig.savefig(png_path, dpi=dpi)
    except OSError as exc:
        raise PlotError(f"{png_path}: cannot write the plot: {exc.strerror or exc}") from None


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


def load_curves(h5_paths, force: str, labels: list[str] | None = None, gauge: str | None = None):
    """The curves of the load panel of `force` (force_x, ...): {legend label: (grip
    displacement, load)}, named as `overlay_curves` names them, and whether they are
    stress (force / area, Pa) against strain (displacement / length) rather than load
    (N) against displacement (m): so when every load cell drawn has an area and a length.

    The displacement is the change of distance between the grips: the sum of the
    file's load cells' displacements along the axis, each positive away from the body,
    so that a fixed grip's load cell is drawn against the moving grip's travel and two
    grips pulled apart add up; a grip without a load cell counts as fixed. A file whose
    load cells record no displacement along the axis has no curve (its force is drawn
    against time in its own panel)."""
    paths = _paths(h5_paths)
    labels = list(labels) if labels else [p.stem for p in paths]
    found = []
    for path, label in zip(paths, labels):
        mine = _read(path, lambda f: _load_cell_curves(f, path, force, gauge))
        for name, curve in mine.items():
            found.append((name if len(paths) == 1 else (label if len(mine) == 1 else f"{label}: {name}"), curve))
    stress = bool(found) and all(area and length for _, (_, _, area, length) in found)
    curves = {}
    for name, (displacement, load, area, length) in found:
        curves[name] = (displacement / length, load / area) if stress else (displacement, load)
    return curves, stress


def load_cells(f: h5py.File) -> dict[str, dict]:
    """The load cells of a result file's deck: {gauge name: its deck entry}; none where
    the deck is missing or unreadable."""
    try:
        gauges = json.loads(f.attrs["deck"]).get("gauges") or {}
        return {name: g for name, g in gauges.items() if isinstance(g, dict) and g.get("type") == "load_cell"}
    except (KeyError, TypeError, ValueError, AttributeError):
        return {}


def _load_cell_curves(f: h5py.File, path: Path, force: str, gauge: str | None) -> dict:
    """{load cell name: (grip displacement, force, area, length)} of one file."""
    displacement_name = "displacement_" + force.split("_")[1]
    groups, cells = _gauge_groups(f, path), load_cells(f)
    series = {name: groups[name] for name in cells if name in groups}
    travels = [g[displacement_name][()] for g in series.values() if displacement_name in g]
    if not travels or len({len(t) for t in travels}) != 1:
        return {}
    travel = np.sum(travels, axis=0)
    return {name: (travel, g[force][()], _positive(cells[name].get("area")), _positive(cells[name].get("length")))
            for name, g in series.items()
            if force in g and len(g[force]) == len(travel) and (gauge is None or name == gauge)}


def _positive(value) -> float | None:
    """A resolved deck's area or length (SI); anything else, such as the unit string of
    a deck that was not resolved, counts as not given."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value) and value > 0
    return float(value) if ok else None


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
