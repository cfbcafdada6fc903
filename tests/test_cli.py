"""The command line end to end: run writes HDF5 + XDMF (+ PNG), a real XDMF
reader opens the result, a run that blows up exits 1 with the step and particle."""

import json
import subprocess
import sys

import h5py
import numpy as np

from conftest import EXAMPLES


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
        assert point_data["stress"].shape == (len(points), 6)
        # the flyer moved: the last snapshot's positions differ from the reference ones
        assert np.abs(point_data["position"] - points).max() > 1e-5


def test_run_that_blows_up_exits_1_naming_step_and_particle(tmp_path, monkeypatch, capsys):
    """No stable deck blows up on purpose (the time step guards every spring), so a
    NaN is planted in particle 7 at step 20 and the command must report it."""
    from sphdmg import cli
    from sphdmg.simulation import Simulation

    step = Simulation.step

    def poisoned(self, dt):
        step(self, dt)
        if self.step_count == 20:
            self.v[7, 0] = np.nan

    monkeypatch.setattr(Simulation, "step", poisoned)
    out = tmp_path / "bad.h5"
    code = cli.main(["run", str(EXAMPLES / "elastic_bar_impact_1d.json"), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1
    assert "run failed: step 20 " in err and "velocity of particle 7 (body 'flyer') is not finite" in err
    with h5py.File(out) as f:  # the state reached is kept
        assert f["summary"].attrs["status"] == "failed"
        assert f["checkpoint"].attrs["step"] == 20
