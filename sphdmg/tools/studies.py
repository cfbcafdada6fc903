"""The engine under `sphdmg compare` and `sphdmg sweep` (docs/architecture.md §6.1):
every variant of a study is one task, run on a Dask cluster or in this process.

- Dask (`dask.distributed`, imported only here and only when a study starts): by
  default a `LocalCluster` of worker processes sized to this machine
  (`cluster_size`), forked from this one on Linux (`_worker_start_method`), or the
  cluster whose scheduler `--scheduler ADDRESS` names. A
  task runs its variant in a folder of its worker's own and the files it wrote come
  home through Dask, never through a shared file system: returned with the task's
  result up to INLINE_BYTES in all, else pulled in CHUNK_BYTES pieces by tasks pinned
  to that worker, so that a result of any size crosses without being held whole in
  a worker's, the scheduler's or this client's memory. A worker that dies in a task
  is Dask's to retry on another (`distributed.scheduler.allowed-failures`, 3; past
  that the variant fails with KilledWorker); one that dies before its files are home
  has its variant run again, up to RESULT_TRIES times.
- In process (`--workers 0`, or Dask not installed): one variant after another.

Resume: beside each `DIR/<deck>_<k>.h5` goes `DIR/<deck>_<k>.study.json`, the
SHA-256 of the resolved deck that variant ran (validated, overrides applied, its
output file name left out) and its row of the table, written once its files are in
place. A variant whose record matches its resolved deck and whose HDF5 is whole is
not run again, so a study stopped half-way (Ctrl-C, a killed client) goes on where
it stopped when the same command is run again.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import shutil
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..deck.load import DeckError

INLINE_BYTES = 64 * 2**20  # a result's files, all together, up to this return with the task's result
CHUNK_BYTES = 16 * 2**20  # larger ones come home in pieces of this size
RESULT_TRIES = 3  # runs of a variant whose worker died before its files were home
EVENTS = "sphdmg-study"  # Dask event topic: a task logs one event each time it starts
POLL_SECONDS = 0.5  # the client's check of the tasks started, and of a worker that holds files still to fetch
RECORD_SUFFIX = ".study.json"


@dataclass
class Variant:
    index: int
    label: str
    data: dict  # the deck, overrides applied, as read: validated here, and again where it runs
    source: str  # the deck's file, for the messages of a deck that fails to validate
    digest: str  # deck_digest of its resolved deck
    path: Path  # its HDF5 under the study's directory

    @property
    def record(self) -> Path:
        return self.path.with_name(self.path.stem + RECORD_SUFFIX)


def deck_digest(deck) -> str:
    """SHA-256 of a resolved deck, less what names its output file (a study writes each
    variant to a name of its own) and the editor's `$schema`."""
    resolved = json.loads(deck.model_dump_json(by_alias=True))
    resolved.pop("$schema", None)
    resolved.get("output", {}).pop("file", None)
    text = json.dumps({"sphdmg": __version__, "deck": resolved}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def cluster_size(variants: int, cores: int, workers: int | None = None, threads: int | None = None) -> tuple[int, int]:
    """(workers, numba threads per variant) of the local cluster: a worker per variant up
    to one per core, and the cores shared out among the workers, so that workers x
    threads never exceeds the cores. `threads` (--threads) or `workers` (--workers)
    fixes one and the other follows; given both, both are kept."""
    if threads is None:
        workers = workers or max(1, min(variants, cores))
        return workers, max(1, cores // workers)
    return workers or max(1, min(variants, cores // threads)), threads


# ------------------------------------------------------------- where a variant runs


def run_variant(data: dict, source: str, file_name: str, threads: int | dict | None, inline_bytes: int | None,
                study: str) -> dict:
    """Run one variant where its task landed, in a folder of its own; return its
    metrics and its files: their bytes when they total at most `inline_bytes`, else
    their sizes and the folder that holds them (always the folder, in process:
    `inline_bytes` None). `threads` may be {host: threads} (`threads_per_host`). Any
    failure is the variant's, returned with its message: the study goes on."""
    from ..deck.load import parse_deck
    from ..solver import RunError, run

    worker = _current_worker()
    where = worker.address if worker is not None else "local"
    if worker is not None:
        worker.log_event(EVENTS, {"study": study, "file": file_name, "worker": where})
        if isinstance(threads, dict) or threads is None:
            from distributed.comm import get_address_host

            # a worker that joined after the study started shares its machine's cores among its own slots
            own = max(1, usable_cores() // max(1, int(getattr(worker, "nthreads", 1))))
            threads = (threads or {}).get(get_address_host(where), own)
    folder = Path(tempfile.mkdtemp(prefix="sphdmg-variant-", dir=worker.local_directory if worker else None))
    outcome: dict = {"worker": where}
    try:
        outcome["summary"] = run(parse_deck(data, source), output=folder / file_name, progress=False,
                                 threads=threads).summary
    except RunError as exc:
        outcome["error"] = str(exc)
    except DeckError as exc:  # a worker whose plugins differ from the client's
        outcome["error"] = f"on {where}: {exc}"
    except Exception as exc:  # a bug, or memory the machine lacks
        outcome["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    sizes = {p.name: p.stat().st_size for p in sorted(folder.iterdir()) if p.is_file()}
    if inline_bytes is not None and sum(sizes.values()) <= inline_bytes:
        outcome["files"] = {name: (folder / name).read_bytes() for name in sizes}
        shutil.rmtree(folder, ignore_errors=True)
    else:
        outcome["held"], outcome["folder"] = sizes, str(folder)
    return outcome


def read_chunk(path: str, offset: int, size: int) -> bytes:
    with open(path, "rb") as f:
        f.seek(offset)
        return f.read(size)


def remove_folder(path: str) -> None:
    shutil.rmtree(path, ignore_errors=True)


def _current_worker():
    try:
        from distributed import get_worker
    except ImportError:
        return None
    try:
        return get_worker()
    except ValueError:  # not inside a task
        return None


# ------------------------------------------------------------------------ engines


class _ResultLost(Exception):
    """The worker that held a variant's files left before they were home."""


def _place(parts: list[tuple[Path, Path]]) -> None:
    """Each `.part` onto its name (a rename: a file is whole or absent)."""
    for part, final in parts:
        os.replace(part, final)


class InProcess:
    """One variant after another, in this process."""

    def __init__(self, threads: int | None):
        self.threads = threads
        self.description = "in this process, one variant after another"

    def outcomes(self, variants: list[Variant], study: str):
        """("started", variant, worker) and ("finished", variant, outcome) events, the
        outcome's files already under the variant's directory."""
        for k, variant in enumerate(variants):
            yield "started", variant, "local"
            outcome = run_variant(variant.data, variant.source, variant.path.name, self.threads, None, study)
            folder = Path(outcome.pop("folder"))
            parts = []
            for name in outcome.pop("held"):
                part = variant.path.with_name(name + ".part")
                shutil.copyfile(folder / name, part)
                parts.append((part, variant.path.with_name(name)))
            shutil.rmtree(folder, ignore_errors=True)
            _place(parts)
            yield "finished", variant, outcome
            if outcome.get("summary", {}).get("status") == "interrupted":  # Ctrl-C stops the study, not only the run
                for rest in variants[k + 1:]:
                    yield "not run", rest, None
                return


class OnDask:
    """Each variant a task of a Dask cluster; the results come home through Dask."""

    def __init__(self, client, threads: int | None, description: str):
        self.client, self.threads, self.description = client, threads, description

    def _submit(self, variant: Variant, study: str):
        return self.client.submit(run_variant, variant.data, variant.source, variant.path.name, self.threads,
                                  INLINE_BYTES, study, key=f"sphdmg-{variant.path.stem}-{uuid.uuid4().hex[:12]}",
                                  pure=False)

    def outcomes(self, variants: list[Variant], study: str):
        from distributed import KilledWorker, wait

        pending = {self._submit(v, study): v for v in variants}
        by_file = {v.path.name: v for v in variants}
        tries = dict.fromkeys(by_file, 0)
        seen = set()
        try:
            while pending:
                for when, msg in self.client.get_events(EVENTS):
                    if isinstance(msg, dict) and msg.get("study") == study and (when, msg["file"]) not in seen:
                        seen.add((when, msg["file"]))
                        yield "started", by_file[msg["file"]], msg["worker"]
                for future in [f for f in pending if f.done()]:
                    variant = pending.pop(future)
                    if future.status == "finished":
                        outcome = future.result()
                        future.release()  # the worker may forget it: what it returned is here now
                        try:
                            self._bring_home(variant, outcome)
                        except _ResultLost as exc:
                            tries[variant.path.name] += 1
                            if tries[variant.path.name] < RESULT_TRIES:
                                pending[self._submit(variant, study)] = variant
                                continue
                            outcome = {"worker": outcome["worker"], "error": str(exc)}
                    else:
                        error = future.exception() if future.status == "error" else None
                        if isinstance(error, KilledWorker):
                            message = (f"the workers that ran it died, {error} (Dask gives a task up after "
                                       f"distributed.scheduler.allowed-failures workers died in it)")
                        else:
                            message = f"{type(error).__name__}: {error}" if error else f"Dask task {future.status}"
                        outcome = {"worker": "-", "error": " ".join(message.split())}
                    future.release()
                    yield "finished", variant, outcome
                yield "tick", None, None
                if pending:
                    try:  # wakes as soon as one is done
                        with self.client.as_current():
                            wait(list(pending), timeout=POLL_SECONDS, return_when="FIRST_COMPLETED")
                    except TimeoutError:
                        pass
        except KeyboardInterrupt:  # the variants under way are cancelled; the table covers what finished
            self.client.cancel(list(pending))
            for variant in pending.values():
                yield "not run", variant, None

    def _on(self, address: str, function, *args):
        """`function(*args)` on the worker at `address`, whose disk it reads."""
        future = self.client.submit(function, *args, workers=[address], allow_other_workers=False, pure=False)
        while not future.done():
            if address not in self.client.nthreads():
                future.cancel()
                raise _ResultLost(f"the worker {address} left before the variant's files were home")
            time.sleep(POLL_SECONDS / 5)
        if future.status != "finished":
            raise _ResultLost(f"reading the variant's files on {address}: {future.exception()}")
        return future.result()

    def _bring_home(self, variant: Variant, outcome: dict) -> None:
        parts = []
        try:
            if "files" in outcome:
                for name, data in outcome.pop("files").items():
                    part = variant.path.with_name(name + ".part")
                    parts.append((part, variant.path.with_name(name)))
                    part.write_bytes(data)
            else:
                address, folder = outcome["worker"], outcome.pop("folder")
                for name, size in outcome.pop("held").items():
                    part = variant.path.with_name(name + ".part")
                    parts.append((part, variant.path.with_name(name)))
                    with open(part, "wb") as f:
                        for offset in range(0, size, CHUNK_BYTES):
                            f.write(self._on(address, read_chunk, f"{folder}/{name}", offset, CHUNK_BYTES))
                self._on(address, remove_folder, folder)
        except BaseException:
            for part, _ in parts:
                part.unlink(missing_ok=True)
            raise
        _place(parts)


@contextlib.contextmanager
def engine(variants: int, scheduler: str | None = None, workers: int | None = None, threads: int | None = None):
    """Where the study runs: `workers` 0, or Dask not installed, in this process;
    `scheduler` that Dask cluster; neither, a local cluster of `cluster_size`."""
    if workers == 0:
        yield InProcess(threads)
        return
    try:
        from distributed import Client
    except ImportError:
        if scheduler:
            raise DeckError([("--scheduler", "needs dask.distributed, which is not installed: "
                                             "pip install 'dask[distributed]'")]) from None
        yield InProcess(threads)
        return
    if not scheduler:
        with local_cluster(variants, workers, threads) as (client, workers, threads):
            yield OnDask(client, threads, f"on a local Dask cluster of {workers} workers x {threads} numba thread(s)")
        return
    try:
        client = Client(scheduler, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise DeckError([("--scheduler", f"no Dask scheduler answered at '{scheduler}' "
                                         f"({' '.join(str(exc).split())})")]) from None
    try:
        if threads is None:
            threads = threads_per_host(client)
        slots = sum(client.nthreads().values())
        yield OnDask(client, threads, f"on the Dask cluster at {scheduler} ({slots} task slots)")
    finally:
        client.close()


@contextlib.contextmanager
def local_cluster(variants: int, workers: int | None = None, threads: int | None = None):
    """(client, workers, numba threads per variant) of a `LocalCluster` of `cluster_size`
    on this machine, closed on the way out."""
    import dask
    from distributed import Client, LocalCluster

    workers, threads = cluster_size(variants, usable_cores(), workers, threads)
    # for the cluster's whole life: a worker that dies is started again the same way
    with dask.config.set(dict(LOCAL_CLUSTER_CONFIG, **{"distributed.worker.multiprocessing-method":
                                                       _worker_start_method()})):
        # the workers' numba pools are capped at their share of the cores, whatever a deck asks
        # (a worker forked from here reads it again: dask_setup)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR,
                               env={"NUMBA_NUM_THREADS": str(threads)}, preload=[__name__])
        try:
            client = Client(cluster, set_as_default=False)
            try:
                yield client, workers, threads
            finally:
                client.close()
        finally:
            cluster.close()


# On a machine with no core to spare, Dask's own upkeep is taken from the variants: no sampling
# profiler in the workers, no work stealing between workers that each run one long task at a
# time, and the clocks of every server (the scheduler and the nannies in this process, each
# worker) ticking each second rather than each 20 ms, their system monitors each 5 s rather
# than 0.5 s, and the memory monitors each second rather than 0.1 s (docs/benchmarks.md).
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.scheduler.work-stealing": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def _worker_start_method() -> str:
    """How the local cluster starts a worker process: forked from this one on Linux, so that
    it begins with distributed, numpy, numba, h5py and the deck's modules imported (a
    spawned worker imports them all again); spawned on other systems, where a fork of a
    process with threads is not safe, and where numba's thread pool runs here already (a
    fork keeps none of its threads, and a pool that waits on them hangs). A method set
    in Dask's configuration other than its default, spawn, is kept."""
    import dask

    configured = dask.config.get("distributed.worker.multiprocessing-method", "spawn")
    if configured != "spawn":
        return configured
    parallel = sys.modules.get("numba.np.ufunc.parallel")
    if not sys.platform.startswith("linux") or getattr(parallel, "_is_initialized", False):
        return "spawn"
    return "fork"


def dask_setup(worker) -> None:
    """Dask's preload hook, run in each worker of the local cluster as it starts. A worker
    forked from the client has numba's configuration as it was read there; its own
    NUMBA_NUM_THREADS (the cluster's `env`) is read again, which numba allows until its
    thread pool starts."""
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.core.config.reload_config()


def threads_per_host(client) -> dict[str, int]:
    """{host: numba threads per variant} for the workers of a cluster: each machine's
    cores shared out among the task slots of all the workers on it, so that the
    variants running at once on one machine never ask more threads than its cores."""
    from distributed.comm import get_address_host

    cores = client.run(usable_cores)  # {worker address: cores of its machine}
    slots: dict[str, int] = {}
    host_cores: dict[str, int] = {}
    for address, nthreads in client.nthreads().items():
        host = get_address_host(address)
        slots[host] = slots.get(host, 0) + nthreads
        host_cores[host] = cores.get(address, 1)
    return {host: max(1, host_cores[host] // slots[host]) for host in slots}


# --------------------------------------------------------------------- the study


def recorded_row(variant: Variant) -> dict | None:
    """The row of a variant already complete under the study's directory, or None."""
    try:
        record = json.loads(variant.record.read_text())
        whole = variant.path.stat().st_size == record["h5_bytes"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    row = record.get("row") if isinstance(record, dict) else None
    if not (whole and record.get("deck_sha256") == variant.digest and isinstance(row, dict)
            and row.get("status") == "completed"):
        return None
    return {**row, "variant": variant.label, "file": str(variant.path), "reused": True}


# what a run's summary says of where a damaged body came apart (solver.cuts), when it did
SPALL_COLUMNS = ("first_cut_at", "first_cut_time", "broken_zone_min", "broken_zone_max")


def row_of(variant: Variant, outcome: dict) -> dict:
    row = {"variant": variant.label, "status": "failed", "file": str(variant.path), "worker": outcome["worker"]}
    summary = outcome.get("summary")
    if summary is None:
        row["message"] = outcome["error"]
        return row
    row.update(status=summary["status"], particles=summary["particles"], steps=summary["steps"],
               wall_time=summary["wall_time"], broken_bonds=summary.get("broken_bonds"),
               first_bond_failure=summary.get("first_bond_failure"))
    row.update({k: summary[k] for k in SPALL_COLUMNS if k in summary})
    if summary.get("message"):
        row["message"] = summary["message"]
    return row


def _write_record(variant: Variant, row: dict) -> None:
    part = variant.record.with_name(variant.record.name + ".part")
    part.write_text(json.dumps({"deck_sha256": variant.digest, "h5_bytes": variant.path.stat().st_size,
                                "row": row}, indent=1))
    os.replace(part, variant.record)


def run_study(variants: list[Variant], scheduler: str | None = None, workers: int | None = None,
              threads: int | None = None, progress: bool = True, say=print, stream=sys.stderr) -> list[dict]:
    """Every variant not already complete under its directory, on the `engine`; return
    the rows in the variants' order."""
    rows: dict[int, dict] = {}
    for variant in variants:
        row = recorded_row(variant)
        if row is not None:
            rows[variant.index] = row
            say(f"[{variant.index + 1}/{len(variants)}] {variant.label}: complete in {variant.path.parent} "
                f"(same resolved deck), not run again")
    todo = [v for v in variants if v.index not in rows]
    if todo:
        with engine(len(todo), scheduler, workers, threads) as runner:
            say(f"{len(todo)} variant(s) to run {runner.description}")
            bar = StudyProgress(len(variants), len(rows), stream=stream, enabled=progress)
            study = uuid.uuid4().hex
            for event, variant, detail in runner.outcomes(todo, study):
                if event == "started":
                    bar.started(variant.index)
                elif event == "finished":
                    row = row_of(variant, detail)
                    rows[variant.index] = row
                    if variant.path.is_file():  # a run that failed before its first write has none
                        _write_record(variant, row)
                    bar.finished(variant.index, failed=row["status"] != "completed")
                    text = (f"{row['status']} in {row['wall_time']:.1f} s" if "wall_time" in row
                            else f"failed: {row['message']}")
                    bar.print(f"[{variant.index + 1}/{len(variants)}] {variant.label} ({row['worker']}): {text}", say)
                elif event == "not run":
                    rows[variant.index] = {"variant": variant.label, "status": "not run", "file": str(variant.path)}
                bar.update()
            bar.close()
    return [rows[v.index] for v in variants]


class StudyProgress:
    """One line for the whole study: variants done, running and failed, and the time
    left at the pace of those finished so far; redrawn in place on a terminal, a line
    per finished variant in a log (the `say` lines)."""

    BAR_WIDTH = 24

    def __init__(self, total: int, skipped: int = 0, stream=sys.stderr, enabled: bool = True):
        from ..io.progress import _isatty

        self.total, self.skipped, self.stream = total, skipped, stream
        self.done, self.failed, self.running = skipped, 0, set()
        self.draw = enabled and _isatty(stream)
        self._start = time.monotonic()
        self._width = 0

    def started(self, key) -> None:
        self.running.add(key)

    def finished(self, key, failed: bool) -> None:
        self.running.discard(key)
        if failed:
            self.failed += 1
        else:
            self.done += 1

    def line(self, now: float | None = None) -> str:
        from ..io.progress import _clock

        elapsed = (time.monotonic() if now is None else now) - self._start
        finished = self.done + self.failed
        ran, left = finished - self.skipped, self.total - finished
        eta = _clock(elapsed / ran * left) if ran > 0 else "?"
        filled = int(finished / self.total * self.BAR_WIDTH) if self.total else self.BAR_WIDTH
        return (f"[{'#' * filled}{'.' * (self.BAR_WIDTH - filled)}] {self.done}/{self.total} done, "
                f"{len(self.running)} running, {self.failed} failed  elapsed {_clock(elapsed)}  ETA {eta}")

    def update(self) -> None:
        if self.draw:
            line = self.line()
            self.stream.write("\r" + line.ljust(self._width))
            self.stream.flush()
            self._width = len(line)

    def print(self, text: str, say) -> None:
        """`say(text)` on a line of its own, above the bar."""
        if self.draw and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0
        say(text)

    def close(self) -> None:
        if self.draw and self._width:
            self.update()
            self.stream.write("\n")
            self.stream.flush()
