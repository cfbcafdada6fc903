"""The command line end to end: run writes HDF5 + XDMF (+ PNG), a real XDMF
reader opens the result, a run that blows up exits 1 with the step and particle."""

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import EXAMPLES

pytestmark = pytest.mark.validation  # the lanes: tests/conftest.py


def sphdmg(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sphdmg", *args], capture_output=True, text=True, cwd=cwd)


def test_run_writes_hdf5_xdmf_and_plot(tmp_path):
    out = tmp_path / "bar.h5"
    r = sphdmg("run", str(EXAMPLES / "elastic_bar_impact_1d.json"), "-o", str(out), "--plot", "--quiet",
               "--set", "time.end=1.5 us", "--set", "output.every=0.5 us")
    assert r.returncode == 0, r.stderr
    assert "completed:" in r.stdout and "drift" in r.stdout
    assert (tmp_path / "bar.xdmf").exists() and (tmp_path / "bar_gauges.png").stat().st_size > 1000
    with h5py.File(out) as f:
        deck = json.loads(f.attrs["deck"])
        assert deck["time"]["end"] == 1.5e-6  # the resolved deck, overrides and units applied
        times = sorted(float(g.attrs["time"]) for g in f["snapshots"].values())
        assert times[0] == 0.0 and times[-1] == 1.5e-6 and len(times) == 4
        assert f["summary"].attrs["steps"] > 0

    import meshio

    with meshio.xdmf.TimeSeriesReader(tmp_path / "bar.xdmf") as reader:
        points, _ = reader.read_points_cells()
        assert reader.num_steps == 4
        t, point_data, _ = reader.read_data(reader.num_steps - 1)
        assert t == 1.5e-6
        assert point_data["velocity"].shape == (len(points), 3)
        # the flyer moved: the last snapshot's positions differ from the reference ones
        assert np.abs(point_data["position"] - points).max() > 1e-5


def test_run_that_blows_up_exits_1_naming_step_and_particle(tmp_path, monkeypatch, capsys):
    """No stable deck blows up on purpose (the time step guards every spring), so a
    NaN is planted in particle 7 at step 20 and the command must report it."""
    from sphdmg import cli
    from sphdmg.solver import Simulation

    step = Simulation.step

    def poisoned(self, dt):
        step(self, dt)
        if self.step_count == 20:
            self.state.v[7, 0] = np.nan

    monkeypatch.setattr(Simulation, "step", poisoned)
    out = tmp_path / "bad.h5"
    code = cli.main(["run", str(EXAMPLES / "elastic_bar_impact_1d.json"), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    assert "run failed: step 20 " in err and "velocity of particle 7 (body 'flyer') is not finite" in err
    with h5py.File(out) as f:  # the state reached is kept to look at, and the checkpoint before it to go on from
        assert f["summary"].attrs["status"] == "failed"
        assert "velocity of particle 7" in f["summary"].attrs["message"]
        last = f["snapshots"][sorted(f["snapshots"])[-1]]
        assert last.attrs["step"] == 20 and np.isnan(last["velocity"][7, 0])
    with h5py.File(tmp_path / "bad.checkpoint.h5") as f:
        assert f.attrs["step"] == 0 and np.isfinite(f["fields/velocity"][()]).all()


def test_restart_goes_on_from_the_checkpoint(tmp_path):
    deck = str(EXAMPLES / "elastic_bar_impact_1d.json")
    first, whole = tmp_path / "first.h5", tmp_path / "whole.h5"
    every = ["--set", "output.every=0.5 us", "--quiet"]
    assert sphdmg("run", deck, "-o", str(first), "--set", "time.end=1.5 us", *every).returncode == 0
    r = sphdmg("run", deck, "--restart", str(first), "--set", "time.end=3 us", *every)
    assert r.returncode == 0, r.stderr
    assert sphdmg("run", deck, "-o", str(whole), "--set", "time.end=3 us", *every).returncode == 0
    with h5py.File(first) as a, h5py.File(whole) as b:
        times = [float(a["snapshots"][k].attrs["time"]) for k in sorted(a["snapshots"])]
        assert np.allclose(times, [0, 0.5e-6, 1e-6, 1.5e-6, 2e-6, 2.5e-6, 3e-6], rtol=1e-6)
        ta, sa = a["gauges/mid/time"][()], a["gauges/mid/stress_xx"][()]
        tb, sb = b["gauges/mid/time"][()], b["gauges/mid/stress_xx"][()]
        assert np.all(np.diff(ta) > 0)
        # the restarted run only differs by where the last step before 1.5 us was cut
        diff = np.trapezoid(np.abs(np.interp(tb, ta, sa) - sb), tb) / (np.abs(sb).max() * tb[-1])
        assert diff < 2e-3, diff
        assert abs(a["summary"].attrs["energy_drift"]) < 5e-3


def test_restart_from_a_file_without_checkpoint_exits_2(tmp_path):
    from sphdmg.io.hdf5 import OutputWriter

    empty = tmp_path / "empty.h5"
    OutputWriter(empty, "{}", ["flyer", "target"], 1).close()  # a result file whose run wrote no snapshot
    r = sphdmg("run", str(EXAMPLES / "elastic_bar_impact_1d.json"), "--restart", str(empty), "--quiet")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (f"error: --restart {empty}: no checkpoint beside it ('empty.checkpoint.h5' is "
                                f"missing): the run wrote none (it stopped before its first snapshot, or without "
                                f"output)")


def test_profile_names_the_stages_and_the_kernel_builds_that_ran(tmp_path, capsys):
    from sphdmg import cli

    out = tmp_path / "bar.h5"
    code = cli.main(["run", str(EXAMPLES / "elastic_bar_impact_1d.json"), "-o", str(out), "--quiet", "--profile",
                     "--set", "time.end=0.5 us"])
    printed = capsys.readouterr().out
    assert code == 0
    # a 1D bar is far below 20 000 bonds: one thread, the serial builds, and no damage stage
    assert "stages of the step loop (compilation excluded; serial kernel builds on 1 thread):" in printed
    assert "bond forces" in printed and "damage" not in printed
    with h5py.File(out) as f:
        assert f["summary"].attrs["kernel_builds"] == "serial" and f["summary"].attrs["threads"] == 1


def test_plot_overlays_runs_and_checks_its_labels(tmp_path):
    runs = []
    for v in (50, 100):
        out = tmp_path / f"v{v}.h5"
        r = sphdmg("run", str(EXAMPLES / "elastic_bar_impact_1d.json"), "-o", str(out), "--quiet",
                   "--set", "time.end=0.5 us", "--set", f"bodies.flyer.velocity=[{v}]")
        assert r.returncode == 0, r.stderr
        runs.append(str(out))
    r = sphdmg("plot", *runs, "--gauge", "mid", "--labels", "50 m/s,100 m/s", "-o", str(tmp_path / "both.png"))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "both.png").stat().st_size > 1000
    r = sphdmg("plot", *runs, "--labels", "one")
    assert r.returncode == 2
    assert r.stderr.strip() == "error: --labels: expected 2 labels, one per file, got 1"
    r = sphdmg("plot", *runs, "--gauge", "tip")
    assert r.returncode == 2
    assert r.stderr.startswith("error: --gauge: no gauge 'tip' in ")


def test_a_checkpoint_of_a_later_format_is_refused_with_exit_2(tmp_path):
    from sphdmg.state import FORMAT_VERSION

    deck, out = str(EXAMPLES / "elastic_bar_impact_1d.json"), tmp_path / "later.h5"
    assert sphdmg("run", deck, "-o", str(out), "--set", "time.end=0.2 us", "--quiet").returncode == 0
    with h5py.File(tmp_path / "later.checkpoint.h5", "a") as f:
        assert f.attrs["format_version"] == FORMAT_VERSION
        f.attrs["format_version"] = FORMAT_VERSION + 1
    r = sphdmg("run", deck, "--restart", str(out), "--set", "time.end=0.4 us", "--quiet")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (f"error: --restart {out}: its checkpoint has format version {FORMAT_VERSION + 1}, "
                                f"and this sphdmg reads versions up to {FORMAT_VERSION}: restart it with the sphdmg "
                                f"that wrote it, or a newer one")


def test_a_reader_that_closes_the_pipe_gets_no_traceback():
    """`sphdmg plugins | head -1`, with the reader gone before the first line: the command
    stops quietly with the shell's code for SIGPIPE."""
    proc = subprocess.Popen([sys.executable, "-m", "sphdmg", "plugins"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # no reader: the first write fails, whatever the pipe's buffer holds
    stderr = proc.stderr.read().decode()
    assert proc.wait() == 141, stderr
    assert stderr == "", stderr
