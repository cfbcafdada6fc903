"""The PMMA gauge's reload in the 1D flyer plate under refinement, with the paper's
Cochran-Banner law and with the two settings that make spall converge
(`growth_while: loaded`, `characteristic_length`; docs/decisions.md, *Spall that
converges*). Prints, per law and spacing, the pullback (the least compression after the
plateau, 3.3-4.5 us), the reload's level (the mean over 0.2-0.8 us after it), the first
cut and the broken bonds, and the whole-history L1 distance between successive spacings.

    python examples/flyer_plate_reload.py [SPACING_UM ...]     (default 100 50 25 12.5)
"""

import copy
import json
import sys
from pathlib import Path

import numpy as np

from sphdmg.analysis.reference import reference_history
from sphdmg.deck.load import parse_deck
from sphdmg.solver import run

DECK = Path(__file__).with_name("flyer_plate_1d.json")
PLATEAU = 0.768e9  # the reference's PMMA plateau, the scale of the L1 distance
TIMES = np.linspace(0.0, 8e-6, 3201)


def pullback_and_reload(stress: np.ndarray) -> tuple[float, float, float]:
    window = np.flatnonzero((TIMES > 3.3e-6) & (TIMES < 4.5e-6))
    k = window[np.argmax(stress[window])]
    after = (TIMES >= TIMES[k] + 0.2e-6) & (TIMES <= TIMES[k] + 0.8e-6)
    return TIMES[k], stress[k], stress[after].mean()


def distance(a: np.ndarray, b: np.ndarray) -> float:
    return np.trapezoid(np.abs(a - b), TIMES) / (PLATEAU * (TIMES[-1] - TIMES[0]))


def gauge(spacing: float, converging: bool) -> tuple[np.ndarray, dict]:
    data = json.loads(DECK.read_text())
    data.pop("$schema", None)
    for body in data["bodies"].values():
        body["spacing"] = spacing
    if converging:
        damage = data["bodies"]["target"]["damage"]
        damage["growth_while"] = "loaded"
        damage["growth"]["characteristic_length"] = "50 um"
    data["output"]["file"] = "unused.h5"
    result = run(parse_deck(copy.deepcopy(data), str(DECK)), write=False, progress=False)
    g = result.gauges["pmma"]
    return np.interp(TIMES, g["time"], g["stress_xx"]), result.summary


def main(spacings_um: list[float]) -> dict:
    t_ref, s_ref = reference_history("spall_cutoff")
    t, pull, level = pullback_and_reload(np.interp(TIMES, t_ref, s_ref))
    print(f"reference (spall cutoff): pullback {t * 1e6:.3f} us at {pull / 1e9:.3f} GPa, reload {level / 1e9:.3f} GPa")
    table = {}
    for law, converging in (("paper's law", False), ("both settings", True)):
        histories = []
        for dx in spacings_um:
            stress, summary = gauge(dx * 1e-6, converging)
            histories.append(stress)
            t, pull, level = pullback_and_reload(stress)
            cut = (f"{summary['first_cut_at'] * 1e3:.3f} mm at {summary['first_cut_time'] * 1e6:.3f} us"
                   if "first_cut_at" in summary else "none")
            table.setdefault(law, []).append({"spacing_um": dx, "pullback_us": t * 1e6, "pullback_gpa": pull / 1e9,
                                              "reload_gpa": level / 1e9, "broken_bonds": summary["broken_bonds"]})
            print(f"{law}, {dx:g} um: pullback {t * 1e6:.3f} us at {pull / 1e9:.3f} GPa, reload {level / 1e9:.3f} GPa, "
                  f"first cut {cut}, {summary['broken_bonds']} broken bonds", flush=True)
        for (a, ga), (b, gb) in zip(zip(spacings_um, histories), zip(spacings_um[1:], histories[1:])):
            d = distance(ga, gb)
            table[law].append({"between_um": [a, b], "l1": d})
            print(f"{law}: L1 between {a:g} and {b:g} um {100 * d:.2f} %")
    return table


if __name__ == "__main__":
    main([float(v) for v in sys.argv[1:]] or [100.0, 50.0, 25.0, 12.5])
