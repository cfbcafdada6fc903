"""Quick-look PNG of gauge histories from a result file."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import h5py
import numpy as np


def _unit(quantity: str) -> tuple[float, str]:
    """(factor from SI, unit label) for a gauge quantity name."""
    if quantity.startswith(("stress", "pressure")):
        return 1e-9, "GPa"
    if quantity.startswith("velocity"):
        return 1.0, "m/s"
    return 1.0, "SI"


def plot_gauges(h5_paths, png_path, quantity: str = "stress_xx",
                reference: dict[str, tuple[np.ndarray, np.ndarray]] | None = None,
                labels: list[str] | None = None, gauge: str | None = None) -> Path:
    """Plot ``quantity`` of every gauge against time; return the PNG path.

    ``h5_paths`` is one result file or several: several runs of a deck with one
    option changed (a damage law, a visibility mode) are overlaid, each curve
    labelled by its file's ``labels`` entry (default: the file's stem) and, where a
    file has more than one gauge, the gauge's name. ``gauge`` keeps only the gauge
    of that name. ``reference`` maps a label to (time [s], value [SI]) curves drawn
    dashed, e.g. an analytic solution or an experiment.
    """
    import matplotlib

    matplotlib.use("Agg")  # headless: runs on clusters and in CI
    import matplotlib.pyplot as plt

    factor, unit = _unit(quantity)
    curves, titles = overlay_curves(h5_paths, quantity, labels, gauge)

    fig, ax = plt.subplots(figsize=(7, 4.5))
    try:
        for name, (t, y) in curves.items():
            ax.plot(np.asarray(t) * 1e6, np.asarray(y) * factor, label=name)
        for label, (t, y) in (reference or {}).items():
            ax.plot(np.asarray(t) * 1e6, np.asarray(y) * factor, "--", label=label)
        ax.set_xlabel("time (µs)")
        ax.set_ylabel(f"{quantity} ({unit})")
        # long deck titles wrap instead of running off the figure
        ax.set_title(textwrap.fill(" | ".join(dict.fromkeys(titles)), 70), fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(png_path, dpi=120)
    finally:
        plt.close(fig)  # long batch scripts would otherwise pile up figures
    return Path(png_path)


def overlay_curves(h5_paths, quantity: str, labels: list[str] | None = None, gauge: str | None = None):
    """The curves `plot_gauges` draws, {legend label: (time, values)}, and the decks'
    titles. One file: a curve per gauge, by gauge name. Several: by the file's label,
    with the gauge's name after it where the file has several gauges."""
    paths = [Path(h5_paths)] if isinstance(h5_paths, (str, Path)) else [Path(p) for p in h5_paths]
    labels = list(labels) if labels else [p.stem for p in paths]
    if len(labels) != len(paths):
        raise ValueError(f"{len(labels)} labels for {len(paths)} files")
    curves, titles = {}, []
    for path, label in zip(paths, labels):
        mine, available, title = _gauge_curves(path, quantity, gauge)
        if not mine:
            wanted = f"gauge {gauge!r} recording {quantity!r}" if gauge else f"gauge recording {quantity!r}"
            raise ValueError(f"no {wanted} in {path} (available: {sorted(available) or 'none'})")
        for name, curve in mine.items():
            curves[name if len(paths) == 1 else (label if len(mine) == 1 else f"{label}: {name}")] = curve
        titles.append(title)
    return curves, titles


def _gauge_curves(path: Path, quantity: str, gauge: str | None):
    """{gauge name: (time, values)} of the file's gauges that record `quantity`, what
    the file's gauges record (or, with `gauge`, which gauges it has), and its deck's title."""
    curves, available = {}, set()
    with h5py.File(path, "r") as f:
        title = _title(f.attrs.get("deck"), path.stem)
        for name, g in f.get("gauges", {}).items():
            if gauge is not None and name != gauge:
                available.add(name)
                continue
            available.update(set(g.keys()) - {"time"})
            if quantity in g and "time" in g:
                curves[name] = (g["time"][()], g[quantity][()])
    return curves, available, title


def _title(deck, fallback: str) -> str:
    try:
        return str(json.loads(deck).get("title") or fallback)
    except (TypeError, ValueError, AttributeError):
        return fallback
