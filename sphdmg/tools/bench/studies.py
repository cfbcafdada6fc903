"""The `studies` case of `sphdmg bench`: an 8-variant `sphdmg compare` of the 1D flyer
plate (eight spall strengths), end to end in a fresh interpreter each time, on the
default local Dask cluster and with `--workers 0` (one variant after another in
process), alternately, so that a machine whose load drifts weighs on both alike.
Cluster start-up, the workers' kernel loading and the results' trip home are in
the cluster's time; the plot and the table are in both."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPALL_STRENGTHS = "0.8 GPa,0.9 GPa,1.0 GPa,1.1 GPa,1.2 GPa,1.3 GPa,1.4 GPa,1.5 GPa"
ENGINES = {"in_process": ["--workers", "0"], "local_cluster": []}


def _compare(example: Path, engine: list[str]) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "sphdmg", "compare", str(example), "--vary",
                              f"bodies.target.damage.initiation.spall_strength={SPALL_STRENGTHS}", *engine,
                              "-o", tmp, "--quiet"], capture_output=True, text=True)
        wall = time.perf_counter() - start
    if out.returncode != 0:
        raise RuntimeError(f"the study failed:\n{out.stderr[-2000:]}")
    return wall


def run_studies(repeat: int, say) -> dict | None:
    from ..studies import cluster_size, usable_cores
    from .accuracy import examples_dir

    folder = examples_dir()
    if folder is None:
        say("studies: examples/flyer_plate_1d.json not found (run from a source checkout); skipped")
        return None
    example = folder / "flyer_plate_1d.json"
    with tempfile.TemporaryDirectory() as tmp:  # untimed: every kernel in the disk cache first
        subprocess.run([sys.executable, "-m", "sphdmg", "run", str(example), "--set", "time.end=0.5 us",
                        "-o", str(Path(tmp, "warm.h5")), "--quiet"], capture_output=True, env=dict(os.environ))
    walls = {name: [] for name in ENGINES}
    for _ in range(repeat):
        for name, engine in ENGINES.items():
            walls[name].append(_compare(example, engine))
    median = {name: sorted(w)[len(w) // 2] for name, w in walls.items()}
    workers, threads = cluster_size(8, usable_cores())
    result = {"variants": 8, "cores": usable_cores(), "workers": workers, "threads": threads,
              "in_process_s": median["in_process"], "local_cluster_s": median["local_cluster"],
              "speedup": median["in_process"] / median["local_cluster"],
              "in_process_runs": walls["in_process"], "local_cluster_runs": walls["local_cluster"]}
    say(f"8-variant compare of the 1D flyer plate: --workers 0 {result['in_process_s']:.1f} s, local Dask cluster "
        f"({workers} workers x {threads} threads) {result['local_cluster_s']:.1f} s: {result['speedup']:.2f} x "
        f"(medians of {repeat})")
    return result
