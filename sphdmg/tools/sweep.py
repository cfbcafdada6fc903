"""`sphdmg sweep`: one deck at several resolutions, and how its gauge converges.

`--refine 1,2,4` divides every body's spacing by 1, 2 and 4 (8 and 64 times the
particles in 3D). Each run's gauge history is compared with the finest run's (L1
per peak, as in `sphdmg compare`), and each pair of successive coarser runs gives
an observed order of convergence, p = log(d_k / d_k+1) / log(r_k+1 / r_k) with d
the distance to the finest and r the refinement: 1 for a first-order scheme, 2 for
a second-order one, whatever the error's size. The finest run is not exact, so p
comes out high unless it is much finer than the pair (docs/decisions.md, Tools).
"""

from __future__ import annotations

import math

from ..deck.load import DeckError, apply_overrides, parse_deck, read_deck_data
from .compare import compare


def parse_refinements(text: str) -> list[float]:
    """`1,2,4` -> [1.0, 2.0, 4.0]: at least two, each > 0, increasing."""
    try:
        factors = [float(v) for v in text.split(",")]
    except ValueError:
        factors = []
    if len(factors) < 2 or any(f <= 0 for f in factors) or factors != sorted(set(factors)):
        raise DeckError([("--refine", f"expected two or more increasing factors > 0 separated by commas, "
                                      f"e.g. 1,2,4; got {text!r}")])
    return factors


def refinement_variants(deck_path, factors: list[float], overrides: list[str] = ()) -> dict[str, list[str]]:
    """{label: overrides} that divide every body's spacing by each factor."""
    deck = parse_deck(apply_overrides(read_deck_data(deck_path), list(overrides)), str(deck_path))
    return {f"spacing / {f:g}": [f"bodies.{name}.spacing={body.spacing / f!r}" for name, body in deck.bodies.items()]
            for f in factors}


def observed_orders(rows: list[dict], factors: list[float]) -> None:
    """Add `order` to each row but the last two (the finest is the reference, so the
    second finest has no finer pair)."""
    d = [r.get("gauge_distance") for r in rows]
    for k in range(len(rows) - 2):
        if d[k] and d[k + 1]:
            rows[k]["order"] = math.log(d[k] / d[k + 1]) / math.log(factors[k + 1] / factors[k])


def sweep(deck_path, factors: list[float], output_dir, overrides: list[str] = (), gauge: str | None = None,
          quantity: str | None = None, progress: bool = True, say=print, scheduler: str | None = None,
          workers: int | None = None, threads: int | None = None) -> list[dict]:
    """Run the deck at each refinement; return the table's rows (`sphdmg compare`'s,
    with distances from the finest run and the observed orders). The runs are a
    study like compare's, on the same engine (`scheduler`, `workers`, `threads`)."""
    variants = refinement_variants(deck_path, factors, overrides)
    return compare(deck_path, variants, output_dir, overrides=overrides, gauge=gauge, quantity=quantity,
                   progress=progress, say=say, against="last", name="sweep",
                   annotate=lambda rows: observed_orders(rows, factors), scheduler=scheduler, workers=workers,
                   threads=threads)
