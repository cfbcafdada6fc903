"""The paper's Figs. 4 and 6 in one plot: the PMMA gauge of the 1D flyer plate
(flyer_plate_1d.json) without damage, with Cochran-Banner and no visibility rule,
and with the visibility rule's modes 1, 2 and 3, over the converged reference
histories with and without a 1.2 GPa spall cutoff.

    python examples/flyer_plate_visibility_modes.py [-o DIR] [--spacing 50e-6]

It writes one result file per variant and DIR/flyer_plate_visibility_modes.png.
The same from the shell, one variant at a time:

    sphdmg run examples/flyer_plate_1d.json -o mode1.h5 --set bodies.target.damage.visibility.mode=1
    sphdmg plot no_damage.h5 none.h5 mode1.h5 mode2.h5 mode3.h5 --gauge pmma -o modes.png
"""

import argparse
from pathlib import Path

from sphdmg.analysis.reference import reference_history
from sphdmg.deck.load import apply_overrides, parse_deck, read_deck_data
from sphdmg.io.plot import plot_gauges
from sphdmg.simulation import run

DECK = Path(__file__).with_name("flyer_plate_1d.json")

VARIANTS = {
    "no damage": ["bodies.target.damage=null"],
    "damage, no visibility rule": ["bodies.target.damage.visibility=null"],
    "visibility mode 1": ["bodies.target.damage.visibility.mode=1"],
    "visibility mode 2": ["bodies.target.damage.visibility.mode=2"],
    "visibility mode 3 (deck)": [],
}


def main(argv=None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output-dir", default=".", help="where the result files and the PNG go")
    parser.add_argument("--spacing", type=float, help="particle spacing in m for all three bodies (deck: 50e-6)")
    args = parser.parse_args(argv)
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    spacing = [f"bodies.{b}.spacing={args.spacing!r}" for b in ("flyer", "target", "window")] if args.spacing else []
    files = []
    for k, (label, overrides) in enumerate(VARIANTS.items()):
        deck = parse_deck(apply_overrides(read_deck_data(DECK), overrides + spacing), str(DECK))
        result = run(deck, out / f"flyer_plate_variant_{k}.h5", progress=False)
        print(f"{label}: {result.summary.get('broken_bonds', 0)} broken bonds")
        files.append(result.output)
    reference = {f"converged, {case.replace('_', ' ')}": reference_history(case) for case in ("no_spall", "spall_cutoff")}
    png = plot_gauges(files, out / "flyer_plate_visibility_modes.png", labels=list(VARIANTS), gauge="pmma",
                      reference=reference)
    print(f"wrote {png}")
    return png


if __name__ == "__main__":
    main()
