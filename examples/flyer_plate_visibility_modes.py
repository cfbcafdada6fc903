"""The paper's Figs. 4 and 6 in one plot: the PMMA gauge of the 1D flyer plate
(flyer_plate_1d.json) without damage, with Cochran-Banner and no visibility rule,
and with the visibility rule's modes 1, 2 and 3, over the converged reference
histories with and without a 1.2 GPa spall cutoff.

    python examples/flyer_plate_visibility_modes.py [-o DIR] [--spacing 50e-6]

It writes one result file per variant, the comparison table
(DIR/flyer_plate_1d_compare.json) and DIR/flyer_plate_1d_compare.png. The modes
alone, from the shell:

    sphdmg compare examples/flyer_plate_1d.json --vary bodies.target.damage.visibility.mode=1,2,3
"""

import argparse
from pathlib import Path

from sphdmg.analysis.reference import reference_history
from sphdmg.tools.compare import compare

DECK = Path(__file__).with_name("flyer_plate_1d.json")

VARIANTS = {
    "no damage": ["bodies.target.damage=null"],
    "damage, no visibility rule": ["bodies.target.damage.visibility=null"],
    "visibility mode 1": ["bodies.target.damage.visibility.mode=1"],
    "visibility mode 2": ["bodies.target.damage.visibility.mode=2"],
    "visibility mode 3 (the deck's)": [],
}


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output-dir", default=".", help="where the result files, the table and the PNG go")
    parser.add_argument("--spacing", type=float, help="particle spacing in m for all three bodies (deck: 50e-6)")
    args = parser.parse_args(argv)
    spacing = [f"bodies.{b}.spacing={args.spacing!r}" for b in ("flyer", "target", "window")] if args.spacing else []
    reference = {f"converged, {case.replace('_', ' ')}": reference_history(case) for case in ("no_spall", "spall_cutoff")}
    return compare(DECK, VARIANTS, args.output_dir, overrides=spacing, gauge="pmma", reference=reference,
                   progress=False)


if __name__ == "__main__":
    main()
