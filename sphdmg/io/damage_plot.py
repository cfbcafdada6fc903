"""`sphdmg plot OUT.h5 --damage`: where a run's bodies broke, in the last snapshot.

For each body with damage laws, seen along the impact axis (the scene's last axis) in
the reference configuration, so that a crack is drawn where the material was:
- a laminate: every ply, its damaged particles coloured by the failure mode that
  started their damage (the front and back plies named), and the area delaminated
  at each interface between plies;
- any other body: its front and back faces coloured by mean damage (the paper's
  Fig. 15);
- its fragments, the largest in distinct colours and debris in grey.
Below them, every body gauge's force and velocity against time: on a projectile the
contact force and its slowing down.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from ..analysis.laminate_impact import interface_delamination
from ..deck.stacking import expand
from ..deck.units import to_si
from .plot import PlotError, _read, _time_unit, save_figure

COLUMNS = 4
LARGEST_FRAGMENTS = 9  # in colours of their own; the rest are debris, drawn grey
_MODE_COLOURS = ("#d62728", "#ff7f0e", "#1f77b4", "#17becf", "#9467bd", "#2ca02c", "#8c564b", "#e377c2")


def default_damage_png(h5_path) -> Path:
    h5_path = Path(h5_path)
    return h5_path.with_name(h5_path.stem + "_damage.png")


def plot_damage(h5_path, png_path) -> Path:
    """Damage maps of the last snapshot of a result file (module docstring); return the
    PNG path. Raises PlotError for a file that is not a readable sphdmg result, has no
    snapshot, or whose run had no damage laws, or a PNG that cannot be written."""
    h5_path, png_path = Path(h5_path), Path(png_path)
    if not png_path.parent.is_dir():
        raise PlotError(f"{png_path}: cannot write the plot: {png_path.parent} is not a directory")
    data = _read(h5_path, lambda f: _last_snapshot(f, h5_path))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [p for body in data["damaged"] for p in _body_panels(data, body)] + _history_panels(data)
    rows = (len(panels) + COLUMNS - 1) // COLUMNS
    fig, axes = plt.subplots(rows, COLUMNS, squeeze=False, figsize=(3.4 * COLUMNS, 3.1 * rows))
    try:
        for ax, draw in zip(axes.ravel(), panels):
            draw(ax)
        for ax in axes.ravel()[len(panels):]:
            ax.set_visible(False)
        fig.suptitle(f"{data['title']}: damage at t = {data['time'] * 1e6:.3g} µs", fontsize=10)
        save_figure(fig, png_path, dpi=110)
    finally:
        plt.close(fig)
    return png_path


def _last_snapshot(f: h5py.File, path: Path) -> dict:
    snapshots = f.get("snapshots")
    if "deck" not in f.attrs:
        raise PlotError(f"{path}: not a sphdmg result file (no 'deck' attribute)")
    if not isinstance(snapshots, h5py.Group) or not len(snapshots):
        raise PlotError(f"{path}: the run wrote no snapshot")
    snap = snapshots[sorted(snapshots)[-1]]
    if "fragment" not in snap:
        raise PlotError(f"{path}: the run had no damage laws: nothing to map (plot the gauges without --damage)")
    deck = json.loads(f.attrs["deck"])
    names = json.loads(f.attrs["body_names"])
    x = snap["position"][()]
    mode_type = h5py.check_enum_dtype(snap["failure_mode"].dtype) or {"none": 0}
    data = {
        "title": deck.get("title", path.stem), "time": float(snap.attrs["time"]), "deck": deck, "names": names,
        "X": x - snap["displacement"][()], "body": snap["body"][()], "damage": snap["damage"][()],
        "fragment": snap["fragment"][()], "mode": snap["failure_mode"][()].astype(int),
        "mode_names": {v: k for k, v in mode_type.items()},
        "ply": snap["ply"][()] if "ply" in snap else None,
        "broken": f["broken_bonds"][()] if "broken_bonds" in f else np.zeros((0, 2), np.int64),
        "gauges": {name: {q: g[q][()] for q in g} for name, g in f.get("gauges", {}).items()},
        "body_gauges": [name for name, g in deck.get("gauges", {}).items() if g.get("type") == "body"],
    }
    data["damaged"] = [b for b, name in enumerate(names) if deck["bodies"][name].get("damage")]
    return data


def _body_panels(data: dict, b: int) -> list:
    name = data["names"][b]
    body = data["deck"]["bodies"][name]
    rows = np.flatnonzero(data["body"] == b)
    X = data["X"][rows]
    front_is_top = _front_is_top(data, b)
    spacing = to_si(body["spacing"], "length")
    view = _view(X, data["damage"][rows] > 0.0, spacing)
    panels = []
    geometry = body["geometry"]
    if geometry.get("type") == "laminate" and data["ply"] is not None:
        stacking = geometry["stacking"]
        angles = expand(stacking) if isinstance(stacking, str) else [float(a) for a in stacking]
        ply = data["ply"][rows]
        top = len(angles) - 1
        for m in range(len(angles)):
            face = " (front face)" if m == (top if front_is_top else 0) else \
                " (back face)" if m == (0 if front_is_top else top) else ""
            panels.append(_mode_map(data, rows[ply == m], f"{name}: ply {m + 1} of {len(angles)}, "
                                                          f"{angles[m]:g}°{face}", view))
        panels.append(_delamination_bars(data, angles, spacing))
    else:
        z = X[:, 2]
        for label, level in (("front", z.max() if front_is_top else z.min()),
                             ("back", z.min() if front_is_top else z.max())):
            layer = rows[np.abs(z - level) < 0.5 * spacing]
            panels.append(_damage_map(data, layer, f"{name}: {label} face, mean damage", view))
    panels.append(_fragment_map(data, rows, f"{name}: fragments", view))
    return panels


def _front_is_top(data: dict, b: int) -> bool:
    """The front face looks at the other bodies: the top one when their centroid lies above."""
    others = data["body"] != b
    if not others.any():
        return True
    return bool(data["X"][others, 2].mean() > data["X"][data["body"] == b, 2].mean())


def _view(X, damaged, spacing) -> tuple:
    """(x0, x1, y0, y1, spacing): the damaged region and a margin of its size around it
    (at least 5 spacings), within the body; the whole body where nothing is damaged."""
    lo, hi = X[:, :2].min(axis=0), X[:, :2].max(axis=0)
    if damaged.any():
        d_lo, d_hi = X[damaged, :2].min(axis=0), X[damaged, :2].max(axis=0)
        centre, half = 0.5 * (d_lo + d_hi), 0.5 * (d_hi - d_lo)
        half = np.maximum(1.6 * half.max(), 5.0 * spacing)
        lo, hi = np.maximum(lo, centre - half), np.minimum(hi, centre + half)
    return lo[0], hi[0], lo[1], hi[1], spacing


PANEL_INCHES = 2.6  # the width of a map's axes in the figure


def _scatter(ax, X, values, title, view, **style):
    x0, x1, y0, y1, spacing = view
    inside = (X[:, 0] >= x0 - spacing) & (X[:, 0] <= x1 + spacing) & (X[:, 1] >= y0 - spacing) & (X[:, 1] <= y1 + spacing)
    # a marker as wide as a particle's spacing on the axes, in points
    width = 72.0 * PANEL_INCHES * spacing / max(x1 - x0, y1 - y0, spacing)
    ax.scatter(X[inside, 0] * 1e3, X[inside, 1] * 1e3, c=np.asarray(values)[inside], s=max(width, 0.5) ** 2,
               marker="s", linewidths=0, **style)
    ax.set_xlim(x0 * 1e3, x1 * 1e3)
    ax.set_ylim(y0 * 1e3, y1 * 1e3)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (mm)", fontsize=7)
    ax.set_ylabel("y (mm)", fontsize=7)


def _mode_map(data, rows, title, view):
    def draw(ax):
        from matplotlib.colors import ListedColormap
        from matplotlib.patches import Patch

        mode = np.where(data["damage"][rows] > 0.0, data["mode"][rows], 0)
        names = data["mode_names"]
        top = max(names) if names else 0
        colours = ["#dddddd"] + [_MODE_COLOURS[(k - 1) % len(_MODE_COLOURS)] for k in range(1, top + 1)]
        _scatter(ax, data["X"][rows], mode, title, view, cmap=ListedColormap(colours), vmin=-0.5, vmax=top + 0.5)
        seen = sorted(set(np.unique(mode).tolist()) - {0})
        if seen:
            ax.legend(handles=[Patch(color=colours[k], label=names.get(k, str(k)).replace("_", " ")) for k in seen],
                      fontsize=6, loc="upper right", framealpha=0.7)
    return draw


def _damage_map(data, rows, title, view):
    def draw(ax):
        _scatter(ax, data["X"][rows], data["damage"][rows], title, view, cmap="inferno_r", vmin=0.0, vmax=1.0)
    return draw


def _fragment_map(data, rows, title, view):
    def draw(ax):
        from matplotlib.colors import ListedColormap

        number = data["fragment"][rows]
        shown = np.minimum(number, LARGEST_FRAGMENTS)
        # the largest piece (the plate that is left) blue, the next ones the mode colours, debris dark grey
        colours = ["#4c72b0", *_MODE_COLOURS[: LARGEST_FRAGMENTS - 1], "#555555"]
        up = np.argsort(data["X"][rows, 2])  # seen from above: the top layer drawn last
        pieces = len(np.unique(number))
        _scatter(ax, data["X"][rows][up], shown[up], f"{title}: {pieces} (debris dark grey)", view,
                 cmap=ListedColormap(colours), vmin=-0.5, vmax=LARGEST_FRAGMENTS + 0.5)
    return draw


def _delamination_bars(data, angles, spacing):
    def draw(ax):
        area = interface_delamination(data["ply"], data["broken"], spacing) * 1e6
        labels = [f"{angles[m]:g}/{angles[m + 1]:g}" for m in range(len(angles) - 1)]
        same = [angles[m] == angles[m + 1] for m in range(len(angles) - 1)]
        ax.bar(range(len(area)), area, color=["#999999" if s else "#1f77b4" for s in same])
        ax.set_xticks(range(len(area)), labels, rotation=90, fontsize=6)
        ax.set_ylabel("delaminated area (mm²)", fontsize=7)
        ax.set_title("interfaces from the lowest up (grey: plies of one angle)", fontsize=8)
        ax.tick_params(labelsize=7)
    return draw


def _history_panels(data) -> list:
    panels = []
    for name in data["body_gauges"]:
        g = data["gauges"].get(name, {})
        t = g.get("time")
        if t is None or not len(t):
            continue
        factor, unit = _time_unit(float(t[-1]))
        for q in sorted(k for k in g if k.startswith(("force", "velocity"))):
            scale, label = (1e-3, "kN") if q.startswith("force") else (1.0, "m/s")

            def draw(ax, t=t, y=g[q], q=q, scale=scale, label=label, factor=factor, unit=unit, name=name):
                ax.plot(t * factor, y * scale)
                ax.set_title(f"{name}: {q.replace('_', ' ')}", fontsize=8)
                ax.set_xlabel(f"time ({unit})", fontsize=7)
                ax.set_ylabel(label, fontsize=7)
                ax.tick_params(labelsize=7)
                ax.grid(True, alpha=0.3)
            panels.append(draw)
    return panels
