"""The study engine of `sphdmg compare` and `sphdmg sweep` (sphdmg.tools.studies):
how the local cluster is sized, what a resolved deck's digest covers, the study's
progress line, resume by that digest, failures that stop nothing, and the exact
errors of bad engine options. The runs on a real `dask scheduler` are in
tests/test_studies_dask.py."""

import json
import subprocess
import sys

import pytest

from conftest import EXAMPLES, example
from sphdmg import cli
from sphdmg.deck.load import DeckError, parse_deck
from sphdmg.tools import studies

DECK = str(EXAMPLES / "flyer_plate_1d.json")
# the flyer plate at twice the spacing, until the shock has crossed into the PMMA: about 1 s a run
SHORT = ["--set", "time.end=2.5 us", "--set", "bodies.flyer.spacing=100 um", "--set", "bodies.target.spacing=100 um",
         "--set", "bodies.window.spacing=100 um"]


def test_the_local_cluster_never_asks_more_threads_than_the_cores():
    # a worker per variant up to one per core, and the cores shared out among them
    assert studies.cluster_size(variants=8, cores=2) == (2, 1)
    assert studies.cluster_size(variants=4, cores=16) == (4, 4)
    assert studies.cluster_size(variants=1, cores=2) == (1, 2)
    assert studies.cluster_size(variants=3, cores=8) == (3, 2)
    # --threads fixes the threads, and the workers follow; --workers the other way round
    assert studies.cluster_size(variants=8, cores=8, threads=3) == (2, 3)
    assert studies.cluster_size(variants=8, cores=2, threads=4) == (1, 4)
    assert studies.cluster_size(variants=8, cores=8, workers=2) == (2, 4)
    for variants in range(1, 12):
        for cores in range(1, 20):
            workers, threads = studies.cluster_size(variants, cores)
            assert workers * threads <= cores and workers <= variants


def test_on_a_cluster_each_machine_shares_its_cores_among_all_its_task_slots():
    class Cluster:  # two workers of 2 task slots on a 16-core machine a, one of 1 slot on an 8-core machine b
        def run(self, function):
            return {"tcp://10.0.0.1:4001": 16, "tcp://10.0.0.1:4002": 16, "tcp://10.0.0.2:4001": 8}

        def nthreads(self):
            return {"tcp://10.0.0.1:4001": 2, "tcp://10.0.0.1:4002": 2, "tcp://10.0.0.2:4001": 1}

    assert studies.threads_per_host(Cluster()) == {"10.0.0.1": 4, "10.0.0.2": 8}


def test_the_local_cluster_forks_its_workers_on_linux_unless_numbas_threads_run_here(monkeypatch):
    import types

    import dask

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setitem(sys.modules, "numba.np.ufunc.parallel", types.SimpleNamespace(_is_initialized=False))
    assert studies._worker_start_method() == "fork"
    # a fork keeps none of the pool's threads
    monkeypatch.setitem(sys.modules, "numba.np.ufunc.parallel", types.SimpleNamespace(_is_initialized=True))
    assert studies._worker_start_method() == "spawn"
    monkeypatch.setitem(sys.modules, "numba.np.ufunc.parallel", types.SimpleNamespace(_is_initialized=False))
    monkeypatch.setattr(sys, "platform", "darwin")
    assert studies._worker_start_method() == "spawn"
    # a method the user configured is theirs
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        assert studies._worker_start_method() == "forkserver"


def test_the_digest_is_of_the_resolved_deck_less_its_output_file():
    data = example("flyer_plate_1d.json")
    digest = studies.deck_digest(parse_deck(data))
    renamed = dict(data, output={**data["output"], "file": "elsewhere.h5"})
    assert studies.deck_digest(parse_deck(renamed)) == digest
    # the same value in other units is the same resolved deck
    in_seconds = dict(data, time={**data["time"], "end": 8e-6})
    assert studies.deck_digest(parse_deck(in_seconds)) == digest
    faster = json.loads(json.dumps(data))
    faster["bodies"]["flyer"]["velocity"] = ["305 m/s"]
    assert studies.deck_digest(parse_deck(faster)) != digest


def test_the_progress_line_counts_done_running_failed_and_paces_the_rest():
    bar = studies.StudyProgress(total=8, skipped=2, enabled=False)
    bar.started(3)
    bar.started(4)
    bar.finished(3, failed=False)
    bar.finished(4, failed=True)
    bar.started(5)
    # two variants ran in 40 s, four are left: 80 s more at that pace; the two skipped count as done
    line = bar.line(now=bar._start + 40.0)
    assert line.endswith("3/8 done, 1 running, 1 failed  elapsed 0:00:40  ETA 0:01:20")
    assert line.startswith("[" + "#" * 12 + "." * 12 + "]")
    assert studies.StudyProgress(total=3).line().endswith("ETA ?")


def test_without_dask_the_study_runs_in_process_and_a_scheduler_is_refused(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed raises ImportError
    with studies.engine(4) as runner:
        assert isinstance(runner, studies.InProcess)
    with pytest.raises(DeckError) as err:
        with studies.engine(4, scheduler="tcp://127.0.0.1:8786"):
            pass
    assert str(err.value) == ("invalid deck:\n  --scheduler: needs dask.distributed, which is not installed: "
                              "pip install 'dask[distributed]'")


def test_bad_engine_options_exit_2_naming_them(tmp_path, capsys):
    args = ["compare", DECK, "--vary", "time.cfl=0.3", "-o", str(tmp_path)]
    with pytest.raises(SystemExit) as code:
        cli.main([*args, "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"])
    assert code.value.code == 2
    assert capsys.readouterr().err.strip().endswith(
        "error: argument --scheduler: not allowed with argument --workers")
    with pytest.raises(SystemExit):
        cli.main([*args, "--workers", "-1"])
    assert capsys.readouterr().err.strip().endswith(
        "error: argument --workers: expected 0 or a positive integer, got '-1'")
    with pytest.raises(SystemExit):
        cli.main([*args, "--threads", "0"])
    assert capsys.readouterr().err.strip().endswith(
        "error: argument --threads: expected a positive integer, got '0'")


def test_an_invalid_variant_refuses_the_study_before_it_reaches_a_cluster(tmp_path, capsys):
    # nothing listens at port 1: the deck's error comes first, without a wait for a scheduler
    code = cli.main(["compare", DECK, "--vary", "bodies.flyer.spacing=100 um,-1", "--scheduler", "tcp://127.0.0.1:1",
                     "-o", str(tmp_path), "--quiet"])
    assert code == 2
    assert capsys.readouterr().err.strip() == ("invalid deck " + DECK + " (variant bodies.flyer.spacing=-1):\n"
                                               "  bodies.flyer.spacing: must be greater than 0, got -1")
    assert not list(tmp_path.iterdir())


def test_a_scheduler_that_does_not_answer_exits_2(tmp_path, capsys):
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code = cli.main(["compare", DECK, "--vary", "time.cfl=0.3", "--scheduler", "tcp://127.0.0.1:1",
                         "-o", str(tmp_path), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("invalid deck:\n  --scheduler: no Dask scheduler answered at 'tcp://127.0.0.1:1' (")
    assert not list(tmp_path.glob("*.h5"))


def _count_runs(monkeypatch) -> list[str]:
    ran = []
    real = studies.run_variant

    def counted(data, source, file_name, *args):
        ran.append(file_name)
        return real(data, source, file_name, *args)

    monkeypatch.setattr(studies, "run_variant", counted)
    return ran


@pytest.mark.validation  # runs the variants
def test_a_rerun_runs_only_the_variants_not_complete_with_the_same_deck(tmp_path, monkeypatch, capsys):
    ran = _count_runs(monkeypatch)
    command = ["compare", DECK, "--vary", "bodies.flyer.velocity=[250],[300],[350]", *SHORT, "--workers", "0",
               "-o", str(tmp_path), "--quiet"]
    assert cli.main(command) == 0
    assert sorted(ran) == ["flyer_plate_1d_0.h5", "flyer_plate_1d_1.h5", "flyer_plate_1d_2.h5"]
    first = json.loads((tmp_path / "flyer_plate_1d_compare.json").read_text())["variants"]
    written = {p.name: p.stat().st_mtime_ns for p in tmp_path.glob("*.h5")}
    ran.clear()
    assert cli.main(command) == 0
    assert ran == []
    assert {p.name: p.stat().st_mtime_ns for p in tmp_path.glob("*.h5")} == written
    again = json.loads((tmp_path / "flyer_plate_1d_compare.json").read_text())["variants"]
    assert [r["gauge_distance"] for r in again] == [r["gauge_distance"] for r in first]
    assert all(r["reused"] for r in again)
    # a variant whose record is gone, and one whose HDF5 is not whole, run again; the third does not
    (tmp_path / "flyer_plate_1d_0.study.json").unlink()
    with open(tmp_path / "flyer_plate_1d_2.h5", "r+b") as f:
        f.truncate(1000)
    # a record of another deck is not this variant's
    record = json.loads((tmp_path / "flyer_plate_1d_1.study.json").read_text())
    record["deck_sha256"] = "0" * 64
    (tmp_path / "flyer_plate_1d_1.study.json").write_text(json.dumps(record))
    ran.clear()
    capsys.readouterr()
    assert cli.main(command) == 0
    assert sorted(ran) == ["flyer_plate_1d_0.h5", "flyer_plate_1d_1.h5", "flyer_plate_1d_2.h5"]
    ran.clear()
    (tmp_path / "flyer_plate_1d_1.study.json").unlink()
    assert cli.main(command) == 0
    assert ran == ["flyer_plate_1d_1.h5"]
    assert "[1/3] bodies.flyer.velocity=[250]: complete in" in capsys.readouterr().out
    again = json.loads((tmp_path / "flyer_plate_1d_compare.json").read_text())["variants"]
    assert [r["gauge_distance"] for r in again] == [r["gauge_distance"] for r in first]


@pytest.mark.validation  # runs the variants on a local Dask cluster
def test_a_variant_that_fails_at_run_time_is_listed_and_the_others_complete(tmp_path, capsys):
    code = cli.main(["compare", DECK, "--vary", "guards.max_steps=10,1000000,20", *SHORT, "--workers", "2",
                     "-o", str(tmp_path), "--quiet"])
    assert code == 1
    out, err = capsys.readouterr()
    assert err.strip().endswith("2 of 3 variants failed")
    rows = json.loads((tmp_path / "flyer_plate_1d_compare.json").read_text())["variants"]
    assert [r["status"] for r in rows] == ["failed", "completed", "failed"]
    assert rows[0]["message"].startswith("the run would take about 4")
    assert rows[0]["message"] in out  # printed below the table
    assert rows[1]["steps"] > 400 and rows[1]["gauge_distance"] == 0.0  # the first with a history is the reference
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in rows)
    lines = (tmp_path / "flyer_plate_1d_compare.csv").read_text().splitlines()
    assert lines[0] == ("variant,status,worker,particles,broken_bonds,first_bond_failure,steps,wall_time,"
                        "gauge_distance,message,file")
    assert lines[2].startswith(f"guards.max_steps=1000000,completed,{rows[1]['worker']},270,")
    # the failed ones are not complete: the same command runs them again, not the other
    assert not studies.recorded_row(studies.Variant(0, "", {}, DECK, "", tmp_path / "flyer_plate_1d_0.h5"))


@pytest.mark.validation  # a fresh interpreter
def test_the_command_line_does_not_import_dask():
    out = subprocess.run([sys.executable, "-c", "import sys, sphdmg.cli; "
                          "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
