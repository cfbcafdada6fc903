"""Restart after any interruption gives the run that was never interrupted, to the bit.

Each trial starts `sphdmg run` in a process of its own, kills it with SIGKILL at a
random moment of its step loop (while it steps, or while it writes a snapshot or
its checkpoint), then restarts it with `--restart` until it completes, and compares
every dataset and attribute of the result file with those of the run that was not
killed. The scenes have damage and contact, and the 3D one symmetry ghosts and
threaded kernel builds (docs/architecture.md §2.4).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import sphdmg

pytestmark = pytest.mark.validation  # whole runs

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# the 1D flyer plate, to the spall and a little after, with a snapshot every 0.1 us
FLYER_1D = (EXAMPLES / "flyer_plate_1d.json", ["time.end=4 us", "output.every=0.1 us"])
# the 3D column, coarse and short: 320 particles, 24 664 bonds (threaded builds), the spall at 1.3 us
FLYER_3D = (EXAMPLES / "flyer_plate_3d.json", [
    "bodies.flyer.spacing=100 um", "bodies.target.spacing=100 um", "bodies.window.spacing=100 um",
    'bodies.flyer.geometry.min=[0,0,"-2 mm"]', 'bodies.target.geometry.max=[0.0002,0.0002,"4 mm"]',
    'bodies.window.geometry.min=[0,0,"4 mm"]', 'bodies.window.geometry.max=[0.0002,0.0002,"6 mm"]',
    "time.end=2.5 us", "output.every=0.1 us", 'gauges.pmma.at=[5e-5,5e-5,"4.15 mm"]'])

# what may differ between two runs of a deck: how long they took, and where the file was
UNCOMPARED = {"wall_time", "profile"}


def _command(deck, sets, *extra):
    return [sys.executable, "-m", "sphdmg", "run", str(deck), *(f"--set={s}" for s in sets), "--quiet", *extra]


def _env(threads):
    return {**os.environ, "NUMBA_NUM_THREADS": str(max(threads, 1))}


def _run(deck, sets, out, threads, *extra) -> subprocess.CompletedProcess:
    return subprocess.run(_command(deck, sets, "-o", str(out), f"--threads={threads}", *extra),
                          capture_output=True, text=True, env=_env(threads))


def _timed_run(deck, sets, out, threads) -> tuple[float, float]:
    """Runs to the end; returns (seconds until its first checkpoint, seconds after it)."""
    started = time.monotonic()
    process = subprocess.Popen(_command(deck, sets, "-o", str(out), f"--threads={threads}"),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env(threads))
    checkpoint = out.with_name(out.stem + ".checkpoint.h5")
    while not checkpoint.exists() and process.poll() is None:
        time.sleep(0.005)
    first = time.monotonic() - started
    _, err = process.communicate()
    assert process.returncode == 0, err
    return first, time.monotonic() - started - first


def _killed_then_restarted(deck, sets, out, threads, moment: float) -> list[str]:
    """Kills a run `moment` seconds after it wrote its first checkpoint, then restarts it
    until it completes; returns what each restart printed."""
    process = subprocess.Popen(_command(deck, sets, "-o", str(out), f"--threads={threads}"),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env(threads))
    checkpoint = out.with_name(out.stem + ".checkpoint.h5")
    while not checkpoint.exists() and process.poll() is None:
        time.sleep(0.002)
    time.sleep(moment)
    process.send_signal(signal.SIGKILL)
    process.wait()
    said = []
    for _ in range(3):
        r = subprocess.run(_command(deck, sets, "--restart", str(out), f"--threads={threads}"),
                           capture_output=True, text=True, env=_env(threads))
        said.append(r.stderr.strip())
        if r.returncode == 0:
            return said
    raise AssertionError(f"the restart did not complete: {said}")


def differences(a_path: Path, b_path: Path) -> list[str]:
    """Every dataset and attribute of two result files that differs in its bits."""
    found = []
    with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
        items = {}

        def collect(side):
            def visit(name, obj):
                items.setdefault(name, [None, None])[side] = obj
            return visit

        a.visititems(collect(0))
        b.visititems(collect(1))
        for name, (x, y) in sorted(items.items()):
            if x is None or y is None:
                found.append(f"/{name} only in {'b' if x is None else 'a'}")
                continue
            if isinstance(x, h5py.Dataset) and not _same(x[()], y[()]):
                found.append(f"/{name}")
            for key in set(x.attrs) | set(y.attrs):
                if key in UNCOMPARED or key == "deck":
                    continue
                if key not in x.attrs or key not in y.attrs or not _same(x.attrs[key], y.attrs[key]):
                    found.append(f"/{name}@{key}")
        deck_a, deck_b = json.loads(a.attrs["deck"]), json.loads(b.attrs["deck"])
        deck_a["output"].pop("file"), deck_b["output"].pop("file")
        if deck_a != deck_b:
            found.append("/@deck")
    return found


def _same(x, y) -> bool:
    x, y = np.asarray(x), np.asarray(y)
    if x.dtype.kind in "OSU" or y.dtype.kind in "OSU":
        return x.shape == y.shape and bool(np.all(x == y))
    return x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()


def _trials(scene, threads, moments, tmp_path):
    deck, sets = scene
    # the disk cache first: a kernel compiled in the process gives other round-off than
    # the same kernel loaded from the cache (docs/decisions.md), and every run here loads it
    assert _run(deck, sets + ["time.end=0.05 us"], tmp_path / "warm.h5", threads).returncode == 0
    reference = tmp_path / "reference.h5"
    first, loop = _timed_run(deck, sets, reference, threads)
    rng = np.random.default_rng(15)
    failures, restarts = [], []
    for k in range(moments):
        out = tmp_path / f"killed{k}.h5"
        moment = float(rng.uniform(0.0, loop))
        restarts.append(_killed_then_restarted(deck, sets, out, threads, moment))
        if differences(reference, out):
            failures.append((k, round(moment, 3), differences(reference, out)[:6]))
    return failures, restarts


@pytest.mark.parametrize("scene, threads, moments", [
    pytest.param(FLYER_1D, 1, 10, id="1d"),
    pytest.param(FLYER_3D, 1, 10, id="3d-1-thread"),
    pytest.param(FLYER_3D, 2, 10, id="3d-2-threads"),
])
@pytest.mark.slow
def test_a_run_killed_at_random_moments_restarts_to_the_bit(scene, threads, moments, tmp_path):
    failures, restarts = _trials(scene, threads, moments, tmp_path)
    resumed = sum("resuming" in line for said in restarts for line in said)
    assert not failures, failures
    assert resumed >= moments // 2, restarts  # most kills land after the first checkpoint


def test_a_run_killed_twice_restarts_to_the_bit(tmp_path):
    failures, restarts = _trials(FLYER_1D, 1, 2, tmp_path)
    assert not failures, failures


def test_a_run_whose_f_and_l_weight_the_damage_restarts_to_the_bit(tmp_path):
    """With `kinematics: damaged` each step rebuilds the L^-1 of the rows whose damage
    grew; a restart rebuilds every L^-1 from the restored damage, which must give the
    same. The 1D flyer plate's Cochran-Banner growth is gradual, so its spall zone
    reweights rows in most steps."""
    deck, sets = FLYER_1D
    failures, restarts = _trials((deck, sets + ["bodies.target.damage.kinematics=damaged", "time.end=7 us"]), 1, 2,
                                 tmp_path)
    assert not failures, failures
    assert any("resuming" in line for said in restarts for line in said), restarts


def test_an_interrupted_run_goes_on_to_the_bit_and_says_how(tmp_path):
    """SIGINT stops the run at the end of a step: it keeps that state, prints the command
    that goes on from it, and the restart gives the run that was not stopped."""
    deck, sets = FLYER_1D
    reference, stopped = tmp_path / "reference.h5", tmp_path / "stopped.h5"
    assert _run(deck, sets, reference, 1).returncode == 0
    process = subprocess.Popen(_command(deck, sets, "-o", str(stopped), "--threads=1"),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(1))
    checkpoint = stopped.with_name("stopped.checkpoint.h5")
    while not checkpoint.exists():
        time.sleep(0.002)
    time.sleep(0.3)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate()
    assert process.returncode == 1, err
    assert out.startswith("interrupted: ")
    command = err.strip().splitlines()[-1]
    assert command.startswith("the last checkpoint is beside ") and "; to go on: sphdmg run " in command
    with h5py.File(checkpoint) as f:
        step = int(f.attrs["step"])
    with h5py.File(reference) as f:
        assert 0 < step < f["summary"].attrs["steps"]
    r = subprocess.run(_command(deck, sets, "--restart", str(stopped), "--threads=1"), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stderr.startswith(f"resuming stopped.h5 from step {step}, t = ")
    assert differences(reference, stopped) == []


def test_a_restart_refuses_a_deck_whose_physics_changed(tmp_path):
    deck, sets = FLYER_1D
    out = tmp_path / "short.h5"
    assert _run(deck, sets + ["time.end=0.3 us"], out, 1).returncode == 0
    r = subprocess.run(_command(deck, sets + ["materials.al6061.density=5000", "time.cfl=0.2"], "--restart", str(out)),
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == (f"error: --restart {out}: the deck differs from the one the checkpoint ran, in "
                                f"materials.al6061.density, time.cfl; give --restart-with-changes to go on with "
                                f"the new values")
    r = subprocess.run(_command(deck, sets + ["time.cfl=0.2"], "--restart", str(out), "--restart-with-changes"),
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "changed: time.cfl" in r.stderr


def test_a_checkpoint_from_before_a_field_existed_restarts_without_changes(tmp_path):
    """A checkpoint written before a field was added has no value for it; this version
    fills in its default, which is what the checkpoint ran with. The restart must not
    take that for a change (it did: a Chang-Chang checkpoint from before
    `fibre_shear_weight` needed --restart-with-changes). A field whose old value was not
    the default still counts."""
    from sphdmg.io.checkpoint import deck_digest

    deck, sets = FLYER_1D
    out = tmp_path / "short.h5"
    assert _run(deck, sets + ["time.end=0.3 us"], out, 1).returncode == 0
    with h5py.File(tmp_path / "short.checkpoint.h5", "r+") as f:
        older = json.loads(f.attrs["deck"])
        assert older["bodies"]["target"]["damage"].pop("growth_while") == "initiated"  # the default
        older["bodies"]["target"]["damage"]["visibility"]["mode"] = 2  # the run's is 3
        f.attrs["deck"] = json.dumps(older)
        f.attrs["deck_sha256"] = deck_digest(f.attrs["deck"])
    r = subprocess.run(_command(deck, sets, "--restart", str(out)), capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip() == (
        f"error: --restart {out}: the deck differs from the one the checkpoint ran, in "
        f"bodies.target.damage.visibility.mode; give --restart-with-changes to go on with the new values")


@pytest.mark.parametrize("written_with", ["another build", "no record"])
def test_a_restart_says_when_the_checkpoint_came_from_another_build_of_the_solver(tmp_path, written_with):
    """The version string stays while a checkout's physics changes: a ball checkpoint
    from before a fix resumed without a word, and the energy guard stopped it 16 steps
    later (docs/decisions.md, Restart). The restart goes on, and says so; from the same
    build it says nothing."""
    deck, sets = FLYER_1D
    out = tmp_path / "short.h5"
    assert _run(deck, sets + ["time.end=0.3 us"], out, 1).returncode == 0
    same = subprocess.run(_command(deck, sets + ["time.end=0.4 us"], "--restart", str(out)), capture_output=True,
                          text=True)
    assert same.returncode == 0 and "note:" not in same.stderr, same.stderr
    with h5py.File(tmp_path / "short.checkpoint.h5", "r+") as f:
        if written_with == "another build":
            f.attrs["solver_sha256"] = "0" * 64
        else:
            del f.attrs["solver_sha256"]
    r = subprocess.run(_command(deck, sets + ["time.end=0.5 us"], "--restart", str(out)), capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    build = ("another build of the solver (its physics' source differs)" if written_with == "another build"
             else "a solver that did not record its build")
    assert (f"note: sphdmg {sphdmg.__version__} wrote the checkpoint with {build}; the run goes on, but where the "
            f"physics changed its results can jump at the restart") in r.stderr.splitlines()


def test_a_restart_after_the_last_checkpoint_keeps_the_whole_result(tmp_path):
    """Killed after its last snapshot, or restarted when it had finished: nothing is left to
    step, and the rebuilt result file must still hold every history."""
    deck, sets = FLYER_1D
    reference, again = tmp_path / "reference.h5", tmp_path / "again.h5"
    sets = sets + ["time.end=1 us"]
    assert _run(deck, sets, reference, 1).returncode == 0
    assert _run(deck, sets, again, 1).returncode == 0
    r = subprocess.run(_command(deck, sets, "--restart", str(again), "--threads=1"), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert differences(reference, again) == []
