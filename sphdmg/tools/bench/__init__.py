"""`sphdmg bench`: how fast, and how accurate for the time spent, measured the same
way every time. Speed cases are in `speed`, the error-against-time case in
`accuracy`, the speed-up of a study on the local Dask cluster in `studies`; this
module runs the ones asked for and writes ``bench.json``."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from .accuracy import RESOLUTIONS, run_accuracy
from .speed import run_speed
from .studies import run_studies

SPEED_CASES = ("throughput", "damage_cost", "startup", "impacts", "lammps")
CASES = SPEED_CASES + ("accuracy", "studies")
PROBLEMS = tuple(RESOLUTIONS)


def run_bench(sizes: list[int], threads: list[int], steps: int, only: set[str], output_dir: Path,
              problems: tuple[str, ...] = PROBLEMS, repeat: int = 1, stream=sys.stdout) -> dict:
    def say(text: str):
        print(text, file=stream, flush=True)

    output_dir.mkdir(parents=True, exist_ok=True)
    results: dict = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}}
    results.update(run_speed(sizes, threads, steps, only & set(SPEED_CASES), say, repeat))
    if "accuracy" in only:
        results["accuracy"] = run_accuracy(list(problems), say, output_dir)
    if "studies" in only:
        results["studies"] = run_studies(repeat, say)
    path = output_dir / "bench.json"
    path.write_text(json.dumps(results, indent=2))
    say(f"wrote {path}")
    return results
