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


def plot_gauges(h5_path, png_path, quantity: str = "stress_xx",
                reference: dict[str, tuple[np.ndarray, np.ndarray]] | None = None) -> Path:
    """Plot ``quantity`` of every gauge against time; return the PNG path.

    ``reference`` maps a label to (time [s], value [SI]) curves drawn dashed,
    e.g. an analytic solution or an experiment.
    """
    import matplotlib

    matplotlib.use("Agg")  # headless: runs on clusters and in CI
    import matplotlib.pyplot as plt

    factor, unit = _unit(quantity)
    with h5py.File(h5_path, "r") as f:
        title = _title(f.attrs.get("deck"), Path(h5_path).stem)
        curves = {}
        available = set()
        for name, gauge in f.get("gauges", {}).items():
            available.update(gauge.keys())
            if quantity in gauge and "time" in gauge:
                curves[name] = (gauge["time"][()], gauge[quantity][()])
    if not curves:
        raise ValueError(f"no gauge in {h5_path} records {quantity!r} "
                         f"(available: {sorted(available - {'time'}) or 'none'})")

    fig, ax = plt.subplots(figsize=(7, 4.5))
    try:
        for name, (t, y) in curves.items():
            ax.plot(np.asarray(t) * 1e6, np.asarray(y) * factor, label=name)
        for label, (t, y) in (reference or {}).items():
            ax.plot(np.asarray(t) * 1e6, np.asarray(y) * factor, "--", label=label)
        ax.set_xlabel("time (µs)")
        ax.set_ylabel(f"{quantity} ({unit})")
        ax.set_title(textwrap.fill(title, 70), fontsize=10)  # long deck titles wrap instead of running off the figure
        ax.grid(True, alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(png_path, dpi=120)
    finally:
        plt.close(fig)  # long batch scripts would otherwise pile up figures
    return Path(png_path)


def _title(deck, fallback: str) -> str:
    try:
        return str(json.loads(deck).get("title") or fallback)
    except (TypeError, ValueError, AttributeError):
        return fallback
