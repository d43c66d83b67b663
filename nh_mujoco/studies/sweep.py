"""Run a study: skip the run-ids already in the results, execute the rest in chunks on Dask (or in this
process), and write one Parquet part per chunk as soon as it finishes.

    from nh_mujoco.studies import spec, sweep
    summary = sweep.run_sweep(spec.load_study("studies/friction.toml"), "results/friction", workers=2)

Execution (``dask.distributed``): a ``LocalCluster(n_workers=N, threads_per_worker=1)`` by default
(N = the machine's cores), or an existing cluster (``scheduler="tcp://HOST:PORT"``; its workers must
have nh_mujoco installed, they import it to run the chunks) — the same code path: one
``client.submit(execute_chunk, ..., retries=2)`` per chunk, results taken with ``as_completed``.
``workers=0`` runs the chunks in this process, one after the other (no Dask; for debugging and the
benchmark).  Only this process writes: workers return rows, so the results need no shared file system.

Scale: a study of more than :data:`RUN_LIMIT` runs is refused unless ``allow_large=True``
(``--allow-large``).  The runs are streamed: the sweep checks them in one pass (run-ids, duplicates,
the digest ``study.json`` records), then generates the pending ones again, :data:`WINDOW` at a time,
with the initial states innermost (``Study.iter_runs(order="batch")``), and keeps at most
:data:`IN_FLIGHT` chunks per worker submitted: memory does not grow with the study.

Chunks: within a window, runs of one structure (:meth:`nh_mujoco.runs.RunConfig.structure_key`: they
may differ in initial state, friction, MJCF and payload parameters, seed and noise, servo limits,
latency and gains) are grouped and chunked together, so a worker runs them as one ``mujoco.batch``;
the other runs are ordered
so that runs sharing an ideal reference are neighbours (a worker computes it once) and chunked in that
order.  The chunk size (``chunk_size``, default ``clamp(ceil(pending / (4 workers)), 1, 32)``; batchable
runs at least :data:`MIN_BATCH` together) trades part-file count and batch efficiency against load
balance; it never changes a row (see :mod:`nh_mujoco.studies.execute`).

Compaction: when a sweep leaves every run of the study with a row, its part files are merged into one
(:meth:`~nh_mujoco.studies.store.ResultStore.compact`: no row lost or doubled whenever it is killed).

Resume, retries, failures: a run-id already in the results is skipped (``resume=True``), so an
interrupted sweep resumed writes each missing run exactly once; a study file extended with new runs
resumes with those (a study whose runs no longer include every row of the results is refused).  A
run that raises is a row with status ``error`` (a result, not retried on resume).  A task that fails
for infrastructure reasons is retried twice by Dask (``retries=2``), and a task whose worker dies is
rescheduled by the scheduler on another worker (``distributed.scheduler.allowed-failures``, default
3 deaths); if it still fails its runs get no row — they stay pending for ``--resume`` and the sweep
reports them and exits 1.
One sweep at a time may write a results directory (lock file).
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import datetime
import itertools
import logging
import math
import os
import shutil
import signal
import sys
import threading
import time
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from nh_mujoco import errors
from nh_mujoco.progress import Progress
from nh_mujoco.runs import files as run_files
from nh_mujoco.studies import execute
from nh_mujoco.studies.execute import execute_chunk, law_sources
from nh_mujoco.studies.expand import RunSpec, Study, batch_key, ideal_key
from nh_mujoco.studies.store import LOCK_FILE, ResultStore

MAX_AUTO_CHUNK = 32
MIN_BATCH = 4
"""Batchable runs are chunked at least this many together (if there are as many)."""
RUN_LIMIT = 1_000_000
"""A sweep refuses a study of more runs unless ``allow_large`` (``--allow-large``)."""
WINDOW = 8192
"""Pending runs chunked together (batch groups and ideal-reference order are formed within a window)."""
IN_FLIGHT = 4
"""Chunks submitted to Dask and not yet finished, per worker (the next are submitted as these finish)."""


@dataclasses.dataclass
class SweepSummary:
    """What a sweep did."""

    study: str
    out: Path
    total: int                 # runs of the study
    already_done: int          # skipped: their run-id was in the results
    submitted: int             # runs this sweep tried
    written: int               # rows written by this sweep
    statuses: dict[str, int]   # of the rows written by this sweep
    failed: list[str]          # infrastructure failures (chunks without rows), one message each
    interrupted: bool
    elapsed: float
    compacted: int = 0         # part files merged into one at the end (0: none)

    @property
    def remaining(self) -> int:
        return self.total - self.already_done - self.written


def default_workers() -> int:
    """The machine's cores available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # pragma: no cover (not Linux)
        return os.cpu_count() or 1


WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.system-monitor.gil.enabled": False}
"""Dask settings of the local cluster: the workers' statistical profiler samples every thread's stack
every 10 ms, which slows this pure-Python closed loop (measured by ``scripts/bench_sweep.py``); for an
existing cluster, set them in its Dask configuration."""


def local_cluster(n_workers: int) -> Any:
    """``LocalCluster(n_workers, threads_per_worker=1)`` (processes) with :data:`WORKER_CONFIG`.

    The nanny and worker processes are started with SIGINT ignored (inherited across their exec): Ctrl-C
    on the terminal reaches the whole process group, and only this process should handle it (it
    stops the sweep and closes the cluster) -- else every worker prints a KeyboardInterrupt traceback."""
    import signal
    import threading

    import dask
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        with dask.config.set(WORKER_CONFIG):
            cluster = _distributed().LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                                  dashboard_address=":0", silence_logs=logging.ERROR)
        # the scheduler runs in this process and hooks a callback into Python's garbage collector (GC
        # pause warnings); a Ctrl-C that lands inside it is swallowed ("Exception ignored"): unhook it
        import distributed.gc
        distributed.gc.disable_gc_diagnosis(force=True)
        return cluster
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


def auto_chunk_size(pending: int, workers: int) -> int:
    return max(1, min(MAX_AUTO_CHUNK, math.ceil(pending / (4 * max(workers, 1)))))


def check_size(study: Study, allow_large: bool = False) -> None:
    """BadParameterError (one line) for a study of more than :data:`RUN_LIMIT` runs, unless ``allow_large``."""
    if study.n_runs > RUN_LIMIT and not allow_large:
        raise errors.BadParameterError(
            f"{study.path or study.name}: the study expands to {study.n_runs} runs, more than the limit of "
            f"{RUN_LIMIT} runs: pass --allow-large to sweep it (or shrink its axes)")


def make_chunks(runs: list[RunSpec], size: int, batch: bool = True,
                min_batch: int = 1) -> list[list[RunSpec]]:
    """Chunks of ``size`` runs (batchable groups, same :func:`~nh_mujoco.studies.expand.batch_key`: of
    ``max(size, min_batch)``), each group chunked on its own; the rest ordered by ideal reference, then
    by run index."""
    groups: collections.OrderedDict[str, list[RunSpec]] = collections.OrderedDict()
    rest: list[RunSpec] = []
    for r in runs:
        key = batch_key(r.config) if batch else None
        if key is None:
            rest.append(r)
        else:
            groups.setdefault(key, []).append(r)
    chunks: list[list[RunSpec]] = []
    for g in groups.values():
        if len(g) == 1:
            rest.append(g[0])
            continue
        step = max(size, min(len(g), min_batch))   # a batch of a few runs is much cheaper than singles
        chunks.extend(g[i:i + step] for i in range(0, len(g), step))
    rest.sort(key=lambda r: (ideal_key(r.config), r.index))
    chunks.extend(rest[i:i + size] for i in range(0, len(rest), size))
    return chunks


def stream_chunks(runs: Iterable[RunSpec], size: int, batch: bool = True, min_batch: int = 1,
                  window: int = WINDOW) -> Iterator[list[RunSpec]]:
    """:func:`make_chunks` of each ``window`` consecutive runs of ``runs`` (a stream), one chunk at a time."""
    it = iter(runs)
    while True:
        block = list(itertools.islice(it, window))
        if not block:
            return
        yield from make_chunks(block, size, batch, min_batch)


def prepare_out(study: Study, out: str | os.PathLike[str], *, resume: bool) -> ResultStore:
    """Check ``out`` for this study (typed OutputError naming the problem) and return its store.

    With ``resume``, ``out`` must hold results of this study (the same run digest) or of one this study
    extends: every row's run-id must be a run of ``study`` (checked by a pass over its runs)."""
    root = run_files.check_path_name(out, "--out")
    if root.exists() and not root.is_dir():
        raise errors.OutputError(f"--out {str(root)!r} exists and is not a directory")
    store = ResultStore(root)
    existing = store.read_study()
    if existing is None:
        if root.is_dir() and any(root.iterdir()):
            raise errors.OutputError(f"--out {str(root)!r} is not empty and holds no sweep results ({'study.json'} "
                                     f"missing); choose an empty or new directory")
    else:
        if not resume:
            done = len(store.run_ids(skip_unreadable=True))
            raise errors.OutputError(f"--out {str(root)!r} already holds results of study {existing.get('name')!r} "
                                     f"({done} of {existing.get('n_runs')} runs); pass --resume to continue it, or "
                                     f"choose another --out")
        digest = study.check()
        same = (existing.get("run_ids_sha256") == digest.sha256 and existing.get("n_runs") == digest.n_runs)
        if not same:
            foreign = set(store.run_ids(skip_unreadable=True))   # the unreadable: set aside under the lock
            rows = len(foreign)
            if digest.run_ids is not None:
                foreign.difference_update(digest.run_ids)
            else:
                for r in study.iter_runs(order="batch"):
                    foreign.discard(r.run_id)
            if foreign:
                raise errors.OutputError(
                    f"--out {str(root)!r} holds results of a different study expansion ({existing.get('name')!r}: "
                    f"{len(foreign)} of its {rows} row(s) are not runs of {study.path}, which expands to "
                    f"{study.n_runs} runs); --resume needs the same study (or one extended with new runs): "
                    f"restore the file or choose another --out")
    anc = root.absolute()
    while not anc.exists():
        anc = anc.parent
    if not os.access(anc, os.W_OK | os.X_OK):
        raise errors.OutputError(f"--out {str(root)!r} cannot be written: {str(anc)!r} is not writable")
    return store


def run_sweep(study: Study, out: str | os.PathLike[str], *, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, chunk_size: int | None = None,
              batch: bool = True, max_runs: int | None = None, progress: bool = True,
              command: str | None = None, allow_large: bool = False, compact: bool = True) -> SweepSummary:
    """Run the pending runs of ``study`` into the results directory ``out``.

    ``workers``: LocalCluster size (default: the machine's cores; 0: in this process, no Dask);
    ``scheduler``: address of an existing Dask scheduler instead (``workers`` must then be None);
    ``resume``: continue the results in ``out`` (else ``out`` must be new or empty);
    ``chunk_size``: runs per task (default: automatic); ``batch``: MuJoCo batches for runs that differ
    only in q0; ``max_runs``: run at most this many pending runs, then stop (the rest stays pending);
    ``progress``: tqdm bar on stderr (done / total, rate, ETA); ``command``: recorded in study.json;
    ``allow_large``: accept a study of more than :data:`RUN_LIMIT` runs; ``compact``: merge the part
    files into one when every run has a row.  Every run is checked (one pass) before any runs.
    """
    if scheduler is not None and workers is not None:
        raise errors.BadParameterError("give --workers (a local cluster) or --scheduler (an existing one), not both")
    for name, val, low in (("workers", workers, 0), ("chunk_size", chunk_size, 1), ("max_runs", max_runs, 1)):
        if val is not None and not (isinstance(val, int) and not isinstance(val, bool) and val >= low):
            raise errors.BadParameterError(f"{name} must be an integer >= {low}, got {val!r}")
    t_start = time.perf_counter()
    check_size(study, allow_large)
    study.check()
    store = prepare_out(study, out, resume=resume)
    created = _create(store.root)
    lock = store.lock()
    try:
        lock.acquire()
    except BaseException:
        if created:
            _remove_if_empty(store.root)     # another sweep took it between our mkdir and our lock: its own
        raise
    try:
        return _sweep(study, store, t_start, workers=workers, scheduler=scheduler, chunk_size=chunk_size,
                      batch=batch, max_runs=max_runs, progress=progress, command=command, compact=compact)
    except BaseException:
        if created and not store.part_files():   # e.g. no scheduler at that address: leave nothing behind
            for p in store.root.iterdir():        # under our lock: nothing of another sweep's is here
                if p.is_dir():
                    shutil.rmtree(p, ignore_errors=True)
                elif p.name != LOCK_FILE:
                    p.unlink(missing_ok=True)
            lock.release()
            _remove_if_empty(store.root)
        raise
    finally:
        lock.release()


def _create(root: Path) -> bool:
    """Create the results directory; True when this call created it (two sweeps that passed
    :func:`prepare_out` at once: only one creates it, and only the creator may remove it)."""
    root.parent.mkdir(parents=True, exist_ok=True)
    try:
        root.mkdir()
    except FileExistsError:
        return False
    except OSError as exc:
        raise errors.OutputError(f"--out {str(root)!r} cannot be created: {exc.strerror or exc}") from None
    return True


def _remove_if_empty(root: Path) -> None:
    try:
        root.rmdir()
    except OSError:
        pass


def _sweep(study: Study, store: ResultStore, t_start: float, *, workers: int | None, scheduler: str | None,
           chunk_size: int | None, batch: bool, max_runs: int | None, progress: bool,
           command: str | None, compact: bool) -> SweepSummary:
    store.clean_tmp()
    for part, dest, why in store.set_aside_unreadable():
        print(f"nh-mujoco: warning: part file {str(part)!r} cannot be read ({why}): moved to {str(dest)!r}; "
              f"its runs are run again", file=sys.stderr)
    store.finish_compaction()
    record = study.record()
    previous = store.read_study() or {}
    now = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    record.update({"versions": execute.versions(), "command": previous.get("command") or command,
                   "created": previous.get("created", now),
                   "sessions": previous.get("sessions", []) + [{"started": now, "command": command,
                                                                "workers": workers, "scheduler": scheduler}]})
    store.write_study(record)
    dup = store.duplicates()
    if dup:
        raise errors.OutputError(f"--out {str(store.root)!r} holds run-id(s) twice: "
                                 f"{', '.join(sorted(dup)[:5])}: not a dataset this sweep wrote; "
                                 f"use another --out")
    done = set(store.run_ids())    # prepare_out: each is a run of the study
    already = len(done)
    n_pending = study.n_runs - already
    if max_runs is not None:
        n_pending = min(n_pending, max_runs)
    pending = itertools.islice((r for r in study.iter_runs(order="batch") if r.run_id not in done), n_pending)
    summary = SweepSummary(study.name, store.root, study.n_runs, already, n_pending, 0,
                           collections.Counter(), [], False, 0.0)
    if n_pending:
        _execute(study, store, pending, n_pending, summary, workers=workers, scheduler=scheduler,
                 chunk_size=chunk_size, batch=batch, progress=progress)
    del done
    if compact and summary.remaining == 0 and not summary.failed and not summary.interrupted:
        try:
            summary.compacted = store.compact()
        except OSError as exc:     # e.g. disk full: the parts stay as they are (every row once)
            print(f"nh-mujoco: warning: the part files of {str(store.root)!r} were not merged: {exc}",
                  file=sys.stderr)
    summary.statuses = dict(summary.statuses)
    summary.elapsed = time.perf_counter() - t_start
    _record_session_end(store, summary)
    return summary


def _record_session_end(store: ResultStore, summary: SweepSummary) -> None:
    """This session's wall time [s] and the runs it wrote, in the study record's last session (what the
    report states as the study's wall time); a study record that cannot be written is left as it was."""
    record = store.read_study()
    if not record or not record.get("sessions"):
        return
    record["sessions"][-1].update({"elapsed_s": round(summary.elapsed, 1), "runs_written": summary.written,
                                   "interrupted": bool(summary.interrupted)})
    try:
        store.write_study(record)
    except OSError as exc:
        print(f"nh-mujoco: warning: the session's wall time was not recorded in {str(store.root)!r}: {exc}",
              file=sys.stderr)


def _bar(study: Study, summary: SweepSummary, progress: bool) -> Progress:
    """Done / total, rate and ETA on stderr: a bar on a terminal, a line every few seconds elsewhere."""
    return Progress(summary.total, study.name, "run", enabled=progress, initial=summary.already_done)


def _record(store: ResultStore, rows: list[dict[str, Any]], summary: SweepSummary, bar: Any) -> None:
    store.write_part(rows)
    summary.written += len(rows)
    summary.statuses.update(r["status"] for r in rows)
    bar.update(len(rows))


def _execute(study: Study, store: ResultStore, pending: Iterable[RunSpec], n_pending: int, summary: SweepSummary,
             *, workers: int | None, scheduler: str | None, chunk_size: int | None, batch: bool,
             progress: bool) -> None:
    if workers == 0:
        _execute_here(study, store, pending, n_pending, summary, chunk_size=chunk_size, batch=batch,
                      progress=progress)
        return
    connected = _connect(workers, scheduler, summary)
    if connected is not None:
        client, cluster, n_workers = connected
        _execute_dask(study, store, pending, n_pending, summary, client, cluster, n_workers,
                      chunk_size=chunk_size, batch=batch, progress=progress)


@contextlib.contextmanager
def _sigint_noted() -> Iterator[threading.Event]:
    """While the block runs, SIGINT also sets the yielded event, then raises KeyboardInterrupt as
    Python's own handler does: an interrupt that Python swallows (one raised inside a garbage-collector
    callback or a ``__del__`` is only printed, "Exception ignored") still stops the sweep at its next
    chunk. Outside the main thread (no signal handlers there) the event is never set."""
    noted = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield noted
        return

    def handler(signum: int, frame: Any) -> None:
        noted.set()
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield noted
    finally:
        signal.signal(signal.SIGINT, previous)


def _execute_here(study: Study, store: ResultStore, pending: Iterable[RunSpec], n_pending: int,
                  summary: SweepSummary, *, chunk_size: int | None, batch: bool, progress: bool) -> None:
    """Run the chunks one after the other in this process (``workers=0``)."""
    size = chunk_size or auto_chunk_size(n_pending, 1)
    chunks = stream_chunks(pending, size, batch, 1 if chunk_size else MIN_BATCH)
    bar = _bar(study, summary, progress)
    try:
        with _sigint_noted() as noted:
            for chunk in chunks:
                rows = execute_chunk([r.payload(study.name) for r in chunk], batch)
                _record(store, rows, summary, bar)
                if noted.is_set():
                    raise KeyboardInterrupt
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        bar.close()


def _distributed() -> Any:
    """The ``distributed`` module (imported when a sweep uses Dask; its API is untyped)."""
    import distributed
    return distributed


def _connect(workers: int | None, scheduler: str | None, summary: SweepSummary) -> tuple[Any, Any, int] | None:
    """``(client, cluster, workers)``: a client of ``scheduler`` (cluster None) or of a new local cluster;
    None when interrupted while starting (``summary.interrupted`` is set)."""
    dd = _distributed()
    cluster = None
    try:
        if scheduler is not None:
            try:
                client = dd.Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as exc:   # ValueError: an unknown address scheme
                raise errors.BadParameterError(f"--scheduler {scheduler!r}: cannot connect: {exc} "
                                               f"(expected an address such as tcp://HOST:8786)") from None
            return client, None, max(len(client.scheduler_info().get("workers", {})), 1)
        n_workers = default_workers() if workers is None else workers
        cluster = local_cluster(n_workers)
        return dd.Client(cluster), cluster, n_workers
    except KeyboardInterrupt:
        if cluster is not None:
            cluster.close()
        summary.interrupted = True
        return None
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise


def _collect(fut: Any, in_flight: dict[str, tuple[Any, list[RunSpec]]], store: ResultStore,
             summary: SweepSummary, bar: Any) -> None:
    """Write the rows of the finished chunk ``fut`` (or note its failure) and forget it."""
    _, chunk = in_flight.pop(fut.key)
    try:
        rows = fut.result()
    except Exception as exc:   # the task failed after its retries, or its workers kept dying
        summary.failed.append(f"{len(chunk)} run(s) ({chunk[0].run_id}, ...): "
                              f"{' '.join(f'{type(exc).__name__}: {exc}'.split())}")
        return
    finally:
        fut.release()
    _record(store, rows, summary, bar)


def _execute_dask(study: Study, store: ResultStore, pending: Iterable[RunSpec], n_pending: int,
                  summary: SweepSummary, client: Any, cluster: Any, n_workers: int, *, chunk_size: int | None,
                  batch: bool, progress: bool) -> None:
    """Submit the chunks to ``client`` (at most :data:`IN_FLIGHT` per worker at a time) and write their
    rows as they finish; closes the client (and the cluster)."""
    size = chunk_size or auto_chunk_size(n_pending, n_workers)
    chunks = stream_chunks(pending, size, batch, 1 if chunk_size else MIN_BATCH)
    token = uuid.uuid4().hex[:8]
    bar = _bar(study, summary, progress)
    in_flight: dict[str, tuple[Any, list[RunSpec]]] = {}
    numbers = itertools.count()
    done = _distributed().as_completed()

    sources = law_sources(c["controller"] for c in study.cases)   # the workers run the study's law files
    from nh_mujoco.physics.robots import robot_bundles
    robots = robot_bundles(c.get("robot") for c in study.cases)    # and its robots, by content

    def submit() -> None:
        chunk = next(chunks, None)
        if chunk is not None:
            fut = client.submit(execute_chunk, [r.payload(study.name) for r in chunk], batch, sources, robots,
                                key=f"nh-sweep-{study.name}-{token}-{next(numbers):06d}", retries=2, pure=False)
            in_flight[fut.key] = (fut, chunk)
            done.add(fut)

    try:
        with _sigint_noted() as noted:
            for _ in range(IN_FLIGHT * max(n_workers, 1)):
                submit()
            for fut in done:
                submit()
                _collect(fut, in_flight, store, summary, bar)
                if noted.is_set():
                    raise KeyboardInterrupt
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        bar.close()
        try:
            client.cancel([f for f, _ in in_flight.values() if not f.done()])
        except Exception:
            pass
        client.close()
        if cluster is not None:
            cluster.close()
