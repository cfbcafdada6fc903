"""`sphdmg compare`: one deck in several variants, side by side (docs/architecture.md §6.1).

Each `--vary PATH=V1,V2,...` is one axis of variants, and the variants are every
combination of the axes: `--vary bodies.target.damage.visibility.mode=1,2,3` runs
the deck three times. Every variant is validated before the first runs, so a bad
value exits 2 naming its field without a run wasted.

The variants run as tasks of a Dask cluster, a local one by default, or one after
another in this process (`sphdmg.tools.studies`). Each is written to
`DIR/<deck>_<k>.h5` as it completes, with a record of the resolved deck it ran, so
an interrupted comparison keeps what it ran and the same command goes on with the
rest; Ctrl-C ends the variants running and the comparison, and the table covers
what ran. The table gives each variant's broken bonds, first bond failure, steps,
wall time, the L1 distance of its gauge history from the first variant's, and the
worker that ran it (a failed variant's message below it). The table also goes to
`DIR/<deck>_compare.json` and `DIR/<deck>_compare.csv`, and the overlaid gauges to
`DIR/<deck>_compare.png`.
"""

from __future__ import annotations

import copy
import itertools
import json
from pathlib import Path

import numpy as np

from ..deck.load import DeckError, apply_overrides, parse_deck, read_deck_data
from .studies import SPALL_COLUMNS


def parse_vary(text: str) -> tuple[str, list[str]]:
    """`PATH=V1,V2,...` -> (PATH, ["PATH=V1", "PATH=V2", ...]) as `--set` overrides.
    The values are read as one JSON list when they parse as one (numbers, null,
    quoted strings, lists: `1,2`, `null,[0,1]`), else split at the commas as plain
    strings (`max_stress,von_mises`)."""
    if "=" not in text:
        raise DeckError([(text, "a variation is PATH=V1,V2,..., e.g. bodies.target.damage.visibility.mode=1,2,3")],
                        "--vary")
    path, raw = text.split("=", 1)
    try:
        values = [json.dumps(v) for v in json.loads(f"[{raw}]")]
    except ValueError:
        values = [v.strip() for v in raw.split(",")]
    if not values or any(v == "" for v in values):
        raise DeckError([(path, f"expected values separated by commas, got {raw!r}")], "--vary")
    return path, [f"{path}={v}" for v in values]


def variants_of(axes: list[str]) -> dict[str, list[str]]:
    """{label: overrides} for every combination of the `--vary` axes, in order."""
    parsed = [parse_vary(a)[1] for a in axes]
    return {"; ".join(combo): list(combo) for combo in itertools.product(*parsed)}


def gauge_distance(reference: tuple[np.ndarray, np.ndarray], other: tuple[np.ndarray, np.ndarray]) -> float:
    """L1 distance of `other` from `reference` over the reference's times, per the
    reference's largest magnitude and duration (0.05: 5 % of the peak, on average)."""
    t, a = reference
    b = np.interp(t, *other)
    scale = np.max(np.abs(a)) * (t[-1] - t[0])
    return float(np.trapezoid(np.abs(a - b), t) / scale) if scale > 0 else 0.0


def compare(deck_path, variants: dict[str, list[str]], output_dir, overrides: list[str] = (),
            gauge: str | None = None, quantity: str | None = None, reference=None, progress: bool = True,
            say=print, against: str = "first", name: str = "compare", annotate=None, scheduler: str | None = None,
            workers: int | None = None, threads: int | None = None) -> list[dict]:
    """Run `deck_path` once per variant ({label: overrides}, after the common
    `overrides`); return the table's rows. `gauge` and `quantity` pick the history
    that is compared and plotted (default: the deck's first gauge and the first
    quantity it records), and its distance is taken from the `against` = "first" or
    "last" variant's; `reference` adds dashed curves to the plot, as in
    `io.plot.plot_gauges`. `annotate(rows)` may add columns before the table is
    saved and printed. The table and the plot are named `<deck>_<name>`. Where the
    variants run (`scheduler`, `workers`, `threads`): `studies.engine`; a script
    that calls this for the default local cluster must start from an
    `if __name__ == "__main__":` block wherever the cluster spawns its workers
    (studies._worker_start_method: off Linux), since a spawned worker imports the
    script's main module (`workers=0` needs none)."""
    from ..io.plot import plot_gauges
    from .studies import Variant, deck_digest, run_study

    deck_path = Path(deck_path)
    out = Path(output_dir)
    base = read_deck_data(deck_path)
    decks, data = {}, {}
    for label, changes in variants.items():  # all validated before anything runs
        try:
            # apply_overrides edits the dict it is given
            data[label] = apply_overrides(copy.deepcopy(base), list(overrides) + changes)
            decks[label] = parse_deck(copy.deepcopy(data[label]), str(deck_path))
        except DeckError as exc:
            raise DeckError(exc.issues, f"{exc.source or deck_path} (variant {label})") from None
    first = next(iter(decks.values()))
    if first.gauges or gauge:
        gauge = gauge or next(iter(first.gauges))
        if gauge not in first.gauges:
            raise DeckError([("--gauge", f"the deck has no gauge {gauge!r}; it has {', '.join(first.gauges) or 'none'}")])
        recorded = first.gauges[gauge].record
        quantity = quantity or recorded[0]
        if quantity not in recorded:
            raise DeckError([("--quantity", f"gauge {gauge!r} records {', '.join(recorded)}, not {quantity!r}")])
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a file of that name, or a folder that cannot be made
        raise DeckError([("--output-dir", f"expected a directory to write the runs into, got '{out}' "
                                          f"({exc.strerror or exc})")]) from None
    from ..io.output_paths import OutputPathError, check_output_path

    paths = [out / f"{deck_path.stem}_{k}.h5" for k in range(len(decks))]
    for path in paths:  # before the first run: a refusal must not come half-way through a study
        try:
            check_output_path(path, deck_path, what="--output-dir")
        except OutputPathError as exc:
            raise DeckError([("--output-dir", str(exc))]) from None
    study = [Variant(k, label, data[label], str(deck_path), deck_digest(deck), paths[k])
             for k, (label, deck) in enumerate(decks.items())]
    rows = run_study(study, scheduler=scheduler, workers=workers, threads=threads, progress=progress, say=say)
    histories, files = {}, []
    for row in rows:
        if gauge and row["status"] in ("completed", "interrupted"):
            history = gauge_history(Path(row["file"]), gauge, quantity)
            if history is not None:
                histories[row["variant"]] = history
                files.append((row["variant"], Path(row["file"])))
    if histories:
        baseline = histories[list(histories)[0 if against == "first" else -1]]
        for row in rows:
            if row["variant"] in histories:
                row["gauge_distance"] = gauge_distance(baseline, histories[row["variant"]])
    if annotate is not None:
        annotate(rows)
    (out / f"{deck_path.stem}_{name}.json").write_text(json.dumps(
        {"deck": str(deck_path), "gauge": gauge, "quantity": quantity, "against": against, "variants": rows},
        indent=1))
    write_csv(out / f"{deck_path.stem}_{name}.csv", rows)
    say(format_table(rows, gauge, quantity, against))
    for row in rows:
        if row.get("message"):
            say(f"  {row['variant']}: {row['status']}: {row['message']}")
    if files:
        png = plot_gauges([p for _, p in files], out / f"{deck_path.stem}_{name}.png", quantity=quantity,
                          labels=[label for label, _ in files], gauge=gauge, reference=reference)
        say(f"gauge plot: {png}")
    return rows


def gauge_history(path: Path, gauge: str, quantity: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(time, quantity) of one gauge as the result file holds it, or None."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            group = f.get(f"gauges/{gauge}")
            if group is None or quantity not in group:
                return None
            return group["time"][()], group[quantity][()]
    except OSError:
        return None


CSV_COLUMNS = ("variant", "status", "worker", "particles", "broken_bonds", "first_bond_failure", "steps", "wall_time",
               "gauge_distance")


# columns a table has only when some variant has them: damaged decks' cuts and zones, a
# sweep's observed orders
OPTIONAL_COLUMNS = (*SPALL_COLUMNS, "order")


def write_csv(path: Path, rows: list[dict]) -> None:
    """The table as CSV: SI units (seconds, metres), empty where a variant has no value."""
    import csv

    extra = [k for k in OPTIONAL_COLUMNS if any(k in r for r in rows)]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, [*CSV_COLUMNS, *extra, "message", "file"], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def format_table(rows: list[dict], gauge: str | None, quantity: str | None, against: str = "first") -> str:
    def cell(row, key, fmt):
        value = row.get(key)
        return "-" if value is None or (key == "first_bond_failure" and value < 0) else fmt(value)

    cuts = any("first_cut_at" in r for r in rows)
    zones = any("broken_zone_min" in r for r in rows)
    orders = any("order" in r for r in rows)
    head = ["variant", "status", "worker", "particles", "broken bonds", "first failure (us)",
            *(["first cut (mm)", "cut at (us)"] if cuts else []), *(["broken zone (mm)"] if zones else []),
            "steps", "wall (s)", f"{gauge} {quantity} vs {against} (L1 %)" if gauge else "gauge",
            *(["order"] if orders else [])]

    def zone(r):
        return "-" if "broken_zone_min" not in r else f"{r['broken_zone_min'] * 1e3:.3f}-{r['broken_zone_max'] * 1e3:.3f}"

    body = [[r["variant"], r["status"], r.get("worker") or "-", cell(r, "particles", str), cell(r, "broken_bonds", str),
             cell(r, "first_bond_failure", lambda v: f"{v * 1e6:.4f}"),
             *([cell(r, "first_cut_at", lambda v: f"{v * 1e3:.3f}"), cell(r, "first_cut_time", lambda v: f"{v * 1e6:.4f}")]
               if cuts else []), *([zone(r)] if zones else []),
             cell(r, "steps", str), cell(r, "wall_time", lambda v: f"{v:.2f}"),
             cell(r, "gauge_distance", lambda v: f"{100 * v:.2f}"), *([cell(r, "order", lambda v: f"{v:.2f}")] if orders else [])]
            for r in rows]
    widths = [max(len(line[c]) for line in [head, *body]) for c in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(line, widths)).rstrip() for line in [head, *body])
