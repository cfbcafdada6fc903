"""Runs that run away stop, naming the cause, with exit 1 and their last good state
written (docs/architecture.md §2.4, the deck's `guards`)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from sphdmg import cli
from sphdmg.solver import Simulation
from sphdmg.solver.timestep import TimeStepPolicy

pytestmark = pytest.mark.validation  # whole runs

BAR = str(Path(__file__).resolve().parents[1] / "examples" / "elastic_bar_impact_1d.json")


def _run(tmp_path, capsys, *sets, name="run.h5"):
    out = tmp_path / name
    code = cli.main(["run", BAR, "-o", str(out), "--quiet", *(f"--set={s}" for s in sets)])
    return code, capsys.readouterr().err, out


@pytest.mark.parametrize("change, limit", [
    ("bodies.flyer.velocity=[1e300]", "speed 1e+300 m/s"),
    ("materials.steel.density=1e-30", "sound speed 5.189e+20 m/s"),
    ("time.cfl=1e-300", "first time step 1.007e-308 s"),
])
def test_a_run_that_would_never_end_does_not_start(tmp_path, capsys, change, limit):
    code, err, out = _run(tmp_path, capsys, change)
    assert code == 1
    first = err.splitlines()[0]
    assert first.startswith("run failed: the run would take about ") and "more than guards.max_steps" in first
    assert "set by the CFL limit at particle 0 (body 'flyer')" in first and limit in first
    with h5py.File(out) as f:
        assert f["summary"].attrs["status"] == "failed" and f["summary"].attrs["steps"] == 0


def test_a_time_step_that_collapses_stops_the_run(tmp_path, capsys, monkeypatch):
    stable_dt = TimeStepPolicy.stable_dt

    def collapsing(self, state):
        return stable_dt(self, state) * (1e-7 if state.step >= 30 else 1.0)

    monkeypatch.setattr(TimeStepPolicy, "stable_dt", collapsing)
    code, err, out = _run(tmp_path, capsys)
    assert code == 1
    assert err.startswith("run failed: step 30 (t = ") and "fell below guards.dt_floor = 1e-06 times the first" in err
    assert "it is set by the CFL limit at particle " in err
    with h5py.File(tmp_path / "run.checkpoint.h5") as f:  # the state it stopped in, to go on from
        assert f.attrs["step"] == 30
    # the guards may change on a restart: a wider floor lets it go on
    monkeypatch.setattr(TimeStepPolicy, "stable_dt", stable_dt)
    code = cli.main(["run", BAR, "--restart", str(out), "--quiet", "--set=guards.dt_floor=1e-9"])
    assert code == 0, capsys.readouterr().err


def test_a_run_that_takes_far_more_steps_than_estimated_stops(tmp_path, capsys, monkeypatch):
    stable_dt = TimeStepPolicy.stable_dt
    monkeypatch.setattr(TimeStepPolicy, "stable_dt",
                        lambda self, state: stable_dt(self, state) * (1.0 if state.step == 0 else 1e-3))
    code, err, _ = _run(tmp_path, capsys, "guards.dt_floor=1e-9")
    assert code == 1
    assert "steps, where about " in err and "were estimated at the start (guards.step_factor = 100" in err


def test_energy_that_grows_stops_the_run(tmp_path, capsys, monkeypatch):
    step = Simulation.step

    def heating(self, dt):
        step(self, dt)
        if self.step_count > 40:
            self.state.v[3, 0] *= 1.05  # a particle that gains speed from nowhere

    monkeypatch.setattr(Simulation, "step", heating)
    code, err, out = _run(tmp_path, capsys)
    assert code == 1
    assert "the total energy rose by " in err and "past guards.energy_growth = 10 %" in err
    assert "the fastest particle is 3 (body 'flyer')" in err
    with h5py.File(out) as f:
        assert f["summary"].attrs["status"] == "failed"
        assert "guards.energy_growth" in f["summary"].attrs["message"]


def test_a_run_ended_by_an_exception_is_recorded_failed(tmp_path, capsys, monkeypatch):
    step = Simulation.step

    def breaks(self, dt):
        if self.step_count == 12:
            raise ZeroDivisionError("in a law of a plugin")
        step(self, dt)

    monkeypatch.setattr(Simulation, "step", breaks)
    code, err, out = _run(tmp_path, capsys)
    assert code == 1
    assert err.splitlines()[0] == ("run failed: ZeroDivisionError: in a law of a plugin "
                                   "(SPHDMG_TRACEBACK=1 shows where)")
    with h5py.File(out) as f:
        assert f["summary"].attrs["status"] == "failed"
        assert f["summary"].attrs["message"] == "ZeroDivisionError: in a law of a plugin"


def test_the_finite_check_runs_every_step(tmp_path, capsys, monkeypatch):
    step = Simulation.step

    def poisoned(self, dt):
        step(self, dt)
        if self.step_count == 17:
            self.state.sigma[5, 0, 1] = np.inf

    monkeypatch.setattr(Simulation, "step", poisoned)
    code, err, out = _run(tmp_path, capsys)
    assert code == 1
    assert err.startswith("run failed: step 17 (t = ") and "stress of particle 5 (body 'flyer') is not finite" in err
    with h5py.File(out) as f:  # the gauges never saw it
        assert np.isfinite(f["gauges/mid/stress_xx"][()]).all() and len(f["gauges/mid/time"]) == 17
