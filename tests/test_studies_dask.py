"""`sphdmg compare --scheduler` on a real Dask cluster: a `dask scheduler` and two
`dask worker` processes on 127.0.0.1 (ports the system picks), torn down after each
test. The variants' gauge histories are the in-process runs' to the bit, a worker
killed in a task loses no variant, and a killed client's re-run runs only what was
not finished. The default local cluster, whose workers are forked from the client on
Linux, the same: its histories are the in-process runs', and a worker killed in a
task is replaced and loses no variant."""

import contextlib
import copy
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

from conftest import EXAMPLES
from sphdmg import cli
from sphdmg.tools import studies

pytestmark = pytest.mark.validation  # subprocesses, whole runs

DECK = str(EXAMPLES / "flyer_plate_1d.json")
# the flyer plate at twice the spacing, until the shock has crossed into the PMMA: about 1 s a run
SHORT = ["--set", "time.end=2.5 us", "--set", "bodies.flyer.spacing=100 um", "--set", "bodies.target.spacing=100 um",
         "--set", "bodies.window.spacing=100 um"]
FOUR = ["--vary", "bodies.flyer.velocity=[250],[300],[350],[400]"]
# one numba thread per process, so that each variant runs the same builds wherever it lands
ENV = dict(os.environ, NUMBA_NUM_THREADS="1")


def _wait_for(condition, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@contextlib.contextmanager
def dask_cluster(folder, names=("w1", "w2")):
    """(scheduler address, {worker name: its process, address}) of a cluster of
    subprocesses; workers without a nanny, so that killing one kills that worker."""
    from distributed import Client

    folder.mkdir(parents=True, exist_ok=True)
    log = open(folder / "cluster.log", "w")
    processes = []
    try:
        info = folder / "scheduler.json"
        processes.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(info)], env=ENV, stdout=log, stderr=subprocess.STDOUT))
        address = _wait_for(lambda: info.is_file() and json.loads(info.read_text() or "{}").get("address"), 60,
                            "the scheduler")
        workers = {}
        for name in names:
            workers[name] = subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--host", "127.0.0.1", "--nthreads",
                 "1", "--no-nanny", "--no-dashboard", "--name", name, "--local-directory", str(folder / name)],
                env=ENV, stdout=log, stderr=subprocess.STDOUT)
            processes.append(workers[name])
        with Client(address, set_as_default=False, timeout="30s") as client:
            client.wait_for_workers(len(names), timeout=60)
            by_name = {w["name"]: a for a, w in client.scheduler_info(n_workers=-1)["workers"].items()}
        yield address, {name: (workers[name], by_name[name]) for name in names}
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        log.close()


def _started(client) -> list[dict]:
    """The events the variants' tasks logged as they started, oldest first."""
    return [msg for _, msg in client.get_events(studies.EVENTS)]


@contextlib.contextmanager
def _watching(address):
    from distributed import Client

    with Client(address, set_as_default=False, timeout="30s") as client:
        yield client


def _gauges(path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        return {f"{g}/{q}": f["gauges"][g][q][()] for g in f["gauges"] for q in f["gauges"][g]}


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory):
    """Every kernel of the deck in numba's disk cache before the variants run, so that
    each process loads the same machine code rather than compiling its own
    (a kernel compiled in the process can round differently, docs/decisions.md)."""
    out = tmp_path_factory.mktemp("warm") / "warm.h5"
    subprocess.run([sys.executable, "-m", "sphdmg", "run", DECK, *SHORT, "--set", "time.end=0.5 us", "-o", str(out),
                    "--quiet"], env=ENV, check=True, capture_output=True)


def test_a_study_on_a_real_cluster_matches_the_in_process_runs_to_the_bit(tmp_path, monkeypatch, warm_cache):
    # every result comes home in pieces, through the tasks that read them on their worker
    monkeypatch.setattr(studies, "INLINE_BYTES", 100_000)
    monkeypatch.setattr(studies, "CHUNK_BYTES", 300_000)
    command = ["compare", DECK, *FOUR, *SHORT, "--quiet"]
    with dask_cluster(tmp_path / "cluster") as (address, workers):
        assert cli.main([*command, "--scheduler", address, "-o", str(tmp_path / "dask")]) == 0
        with _watching(address) as watch:
            started = _started(watch)
    local = subprocess.run([sys.executable, "-m", "sphdmg", *command, "--workers", "0", "-o", str(tmp_path / "local")],
                           env=ENV, capture_output=True, text=True)
    assert local.returncode == 0, local.stderr
    rows = json.loads((tmp_path / "dask" / "flyer_plate_1d_compare.json").read_text())["variants"]
    assert [r["status"] for r in rows] == ["completed"] * 4
    assert {r["worker"] for r in rows} <= {a for _, a in workers.values()}
    assert len(started) == 4
    for k in range(4):
        name = f"flyer_plate_1d_{k}"
        ours, theirs = _gauges(tmp_path / "dask" / f"{name}.h5"), _gauges(tmp_path / "local" / f"{name}.h5")
        assert list(ours) == ["pmma/stress_xx", "pmma/time", "pmma/velocity_x"] and list(ours) == list(theirs)
        for key in ours:
            assert np.array_equal(ours[key], theirs[key]), f"{name} {key}"
        assert np.abs(ours["pmma/stress_xx"]).max() > 1e8  # the shock reached the gauge: the histories are not zeros
        # the files came home whole, the XDMF beside its HDF5, the worker's copies removed
        assert (tmp_path / "dask" / f"{name}.xdmf").read_text() == (tmp_path / "local" / f"{name}.xdmf").read_text()
    assert not list((tmp_path / "dask").glob("*.part"))
    assert not list((tmp_path / "cluster").glob("w*/sphdmg-variant-*"))


def test_a_worker_killed_in_a_task_loses_no_variant(tmp_path, warm_cache):
    out = tmp_path / "study"
    with dask_cluster(tmp_path / "cluster") as (address, workers), _watching(address) as watch:
        victim, victim_address = workers["w1"]
        study = subprocess.Popen([sys.executable, "-m", "sphdmg", "compare", DECK, *FOUR, *SHORT,
                                  "--scheduler", address, "-o", str(out), "--quiet"],
                                 env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            # the moment w1 starts a variant (a run of a second or more), w1 dies
            first = _wait_for(lambda: [m for m in _started(watch) if m["worker"] == victim_address], 120,
                              "a variant on w1")[0]
            victim.kill()
            stdout, stderr = study.communicate(timeout=300)
        finally:
            study.kill()
        started = _started(watch)
    assert study.returncode == 0, stderr
    rows = json.loads((out / "flyer_plate_1d_compare.json").read_text())["variants"]
    assert [r["status"] for r in rows] == ["completed"] * 4
    # the variant w1 died in was run again, on w2, and came home from there
    again = [m["worker"] for m in started if m["file"] == first["file"]]
    assert again[0] == victim_address and again[-1] == workers["w2"][1]
    assert rows[int(first["file"].split("_")[-1].split(".")[0])]["worker"] == workers["w2"][1]


def test_a_killed_clients_rerun_runs_only_what_was_not_finished(tmp_path, warm_cache):
    out = tmp_path / "study"
    command = [sys.executable, "-m", "sphdmg", "compare", DECK, *FOUR, *SHORT, "-o", str(out), "--quiet"]
    with dask_cluster(tmp_path / "cluster") as (address, _), _watching(address) as watch:
        client = subprocess.Popen([*command, "--scheduler", address], env=ENV, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        try:
            _wait_for(lambda: list(out.glob("*.study.json")), 120, "the first variant home")
        finally:
            client.kill()
            client.wait()
        finished = sorted(p.name.replace(".study.json", ".h5") for p in out.glob("*.study.json"))
        assert 1 <= len(finished) < 4
        written = {name: (out / name).stat().st_mtime_ns for name in finished}
        studies_before = {m["study"] for m in _started(watch)}
        rerun = subprocess.run([*command, "--scheduler", address], env=ENV, capture_output=True, text=True, timeout=300)
        runs = [m["file"] for m in _started(watch) if m["study"] not in studies_before]
    assert rerun.returncode == 0, rerun.stderr
    assert sorted(runs) == sorted({f"flyer_plate_1d_{k}.h5" for k in range(4)} - set(finished))
    assert {name: (out / name).stat().st_mtime_ns for name in finished} == written
    assert rerun.stdout.count("(same resolved deck), not run again") == len(finished)
    rows = json.loads((out / "flyer_plate_1d_compare.json").read_text())["variants"]
    assert [r["status"] for r in rows] == ["completed"] * 4


def _study(folder: Path, velocities) -> list:
    """The variants `compare DECK --vary bodies.flyer.velocity=[v],...` makes of the short
    flyer plate, writing under `folder`."""
    from sphdmg.deck.load import apply_overrides, parse_deck, read_deck_data

    folder.mkdir(parents=True, exist_ok=True)
    base = read_deck_data(DECK)
    variants = []
    for k, velocity in enumerate(velocities):
        data = apply_overrides(copy.deepcopy(base), [*SHORT[1::2], f"bodies.flyer.velocity=[{velocity}]"])
        deck = parse_deck(copy.deepcopy(data), DECK)
        variants.append(studies.Variant(k, f"v={velocity}", data, DECK, studies.deck_digest(deck),
                                        folder / f"flyer_plate_1d_{k}.h5"))
    return variants


def test_a_local_cluster_worker_killed_in_a_task_is_replaced_and_loses_no_variant(tmp_path, warm_cache):
    def numba_threads():
        import numba

        return numba.config.NUMBA_NUM_THREADS

    variants = _study(tmp_path / "cluster", [250, 300, 350, 400])
    started, finished, killed = [], {}, None
    with studies.engine(len(variants), workers=2, threads=1) as runner:
        client = runner.client
        pids = client.run(os.getpid)
        # a worker forked from here reads its own NUMBA_NUM_THREADS, not this process's
        assert set(client.run(numba_threads).values()) == {1}
        for event, variant, detail in runner.outcomes(variants, "kill"):
            if event == "started":
                started.append((variant.index, detail))
                if killed is None:  # the first variant started: its worker dies in it
                    killed = detail
                    os.kill(pids[killed], signal.SIGKILL)
            elif event == "finished":
                finished[variant.index] = detail
        client.wait_for_workers(2, timeout=60)
        replaced = client.run(os.getpid)
        assert set(client.run(numba_threads).values()) == {1}
    assert sorted(finished) == [0, 1, 2, 3]
    assert all(o.get("summary", {}).get("status") == "completed" for o in finished.values()), finished
    victim = next(k for k, worker in started if worker == killed)
    # its variant ran again on another worker; its nanny started a new worker in its place
    assert [worker for k, worker in started if k == victim][-1] != killed
    assert finished[victim]["worker"] != killed
    assert killed not in replaced and len(replaced) == 2
    local = _study(tmp_path / "local", [250, 300, 350, 400])
    assert all(e != "finished" or o.get("summary", {}).get("status") == "completed"
               for e, _, o in studies.InProcess(1).outcomes(local, "local"))
    for ours, theirs in zip(variants, local):
        a, b = _gauges(ours.path), _gauges(theirs.path)
        assert list(a) == list(b) and all(np.array_equal(a[key], b[key]) for key in a), ours.label
