"""`sphdmg bench` on a tiny scene: what it reports adds up (no timing asserted)."""

import json
import subprocess
import sys

import pytest


def _bench(tmp_path, *args):
    return subprocess.run([sys.executable, "-m", "sphdmg", "bench", "-o", str(tmp_path), *args],
                          capture_output=True, text=True)


def test_bench_reports_consistent_figures(tmp_path):
    out = _bench(tmp_path, "--sizes", "4", "--threads", "1", "--steps", "2", "--only", "throughput,damage_cost")
    assert out.returncode == 0, out.stderr
    result = json.loads((tmp_path / "bench.json").read_text())
    (row,) = result["throughput"]
    assert row["particle_steps_per_s"] * row["wall_s"] == pytest.approx(row["particles"] * 2)
    assert sum(row["stage_share"].values()) == pytest.approx(1.0)
    assert 0 < row["bytes_per_particle"] < 1e5
    cost = result["damage_cost"]
    assert cost["all"]["damaging_bonds"] == cost["all"]["bonds"]
    assert cost["never"]["damaging_bonds"] == 0
    assert "damage" not in cost["none"]["stage_share"]  # no laws, no stage
    assert "damage stage" in out.stdout


def test_bench_bad_options_exit_2(tmp_path):
    out = _bench(tmp_path, "--sizes", "ten")
    assert out.returncode == 2
    assert out.stderr.strip() == "error: --sizes: expected positive integers separated by commas, got 'ten'"
    out = _bench(tmp_path, "--only", "speed")
    assert out.returncode == 2
    assert out.stderr.strip() == ("error: --only: unknown case(s) speed; expected some of throughput, damage_cost, "
                                  "startup, lammps")
