"""Throughput of ``nh-mujoco sweep``, from one run: runs/s executed sequentially in this process, on a
Dask LocalCluster (1 and 2 workers, one run per task), and batched in the worker (runs of one structure
as one ``mujoco.batch``), and the overhead of Dask per run; and the cost of batching model values: a
sweep whose runs differ in friction x payload x noise seed (and q0) against one of the same size whose
runs differ only in q0, both as one batch, and the first one run by run (as before those axes batched);
and a sweep whose runs differ in every batchable axis kind against a q0-only sweep of its size, in this
process and on 2 workers, and against its raw-stepping limit (its runs' physics replayed by
``Batch.step`` alone with the recorded controls, on all CPUs).

    python scripts/bench_sweep.py                     # 16 runs of 5 s, car homogeneous_tv
    python scripts/bench_sweep.py --runs 32 --t-final 10
    python scripts/bench_sweep.py --no-dask           # the in-process modes only

Every mode runs the same study (``--runs`` initial states sampled in a chained box, no noise) into a
fresh results directory, with the ideal-reference cache cleared first (in this process and in every
worker), so each mode does the same work: the MuJoCo runs, their ideal references, the rows, the part
files.  Cluster start-up (processes, imports in the workers) is timed separately and excluded from the
rates; it is paid once per sweep.  The machine is shared: the script prints the load average too.
The every-axis sweep varies friction, payload, the speed limit, the gain k1, latency and the noise seed
(two levels each) over ``--every-ics`` initial states (default 4: 256 runs) and is compared with a
q0-only sweep of as many runs, both in batches of 64 rows. A sweep has costs that do not grow with its
runs (the study record, the part files and their compaction, the Dask round trips) and costs per task
(model compiles, settling, the ideal references of each batch); a sweep of 64 runs of 5 s cannot
amortise them (its every-axis / raw ratio was 0.41 on 2 workers where 256 runs give 0.76), so the
every-axis sweep is 256 runs by default, still a small study.
The model-value sweep is friction in {0.6, 1.0} x payload (chassis mass 25 / 40 kg with its centre of
mass) x 2 noise seeds x ``--runs / 8`` initial states, every run with noise on theta; the q0-only sweep
has the same noise, one friction, payload and seed, and as many initial states.  The default takes
~70 s here; while a mode runs, a progress line goes to stderr every 5 s (also when
stderr is not a terminal), from a thread that sleeps in between.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_docs  # noqa: E402  (scripts/check_docs.py: the generated-section writer)

STUDY = """
[study]
name = "bench"
[base]
vehicle = "car"
controller = "homogeneous_tv"
t_final = {t_final}
dt = 0.01
[initial]
coords = "chained"
sample = {{n = {n}, seed = 7, region = {{x1 = [-1.0, 1.0], x2 = [-0.5, 0.5], x3 = [-0.5, 0.5], x4 = [-1.0, 1.0]}}}}
"""
NOISE = "noise.theta = 0.005\n"
MODEL_VALUES = """seeds = {{count = 2, first = 1}}
""" + STUDY.replace("dt = 0.01\n", "dt = 0.01\n" + NOISE) + """
[grid]
friction = [0.6, 1.0]
[[zip]]
chassis_mass = [25.0, 40.0]
chassis_com = [[0.5, 0.0, 0.02], [0.45, 0.0, 0.05]]
"""
Q0_ONLY = STUDY.replace("dt = 0.01\n", "dt = 0.01\n" + NOISE)
EVERY_AXIS = """seeds = {{count = 2, first = 1}}
""" + STUDY.replace("dt = 0.01\n", "dt = 0.01\n" + NOISE) + """
[grid]
friction = [0.6, 1.0]
payload = [0.0, 10.0]
speed = [1.5, 2.0]
k1 = [0.8, 1.0]
latency = [0, 2]
"""
"""Every batchable axis kind at once: model values (friction, payload), a servo limit, a gain, the
latency and the noise seed: 2^6 = 64 settings x the initial states, one structure."""


@contextlib.contextmanager
def recording_batches(records: list[dict]):
    """While the block runs, every ``BatchEngine`` of the physics runner records into ``records``: its
    models, the full state before its first two steps (placed, settled) and every step's active rows,
    nstep and controls, so that :func:`replay` can step the same physics without the closed loop."""
    import numpy as np

    from nh_mujoco.physics import runner
    init, step = runner.BatchEngine.__init__, runner.BatchEngine.step

    def recording_init(engine, *args, **kwargs):
        init(engine, *args, **kwargs)
        engine._bench_record = {"model": engine.model, "models": list(engine.models), "n": engine.n,
                                "states": [], "calls": []}
        records.append(engine._bench_record)

    def recording_step(engine, active, nstep):
        rec = engine._bench_record
        if len(rec["calls"]) < 2:
            rec["states"].append(np.array(engine.batch.state))
        rec["calls"].append((np.array(active, dtype=bool), int(nstep), engine.get("ctrl")))
        step(engine, active, nstep)

    runner.BatchEngine.__init__, runner.BatchEngine.step = recording_init, recording_step
    try:
        yield
    finally:
        runner.BatchEngine.__init__, runner.BatchEngine.step = init, step


def replay(records: list[dict], threads: int = 0) -> float:
    """Wall time of stepping the recorded batches again with raw ``mujoco.batch.Batch.step`` (their
    own per-row models, the recorded controls and active rows; ``threads`` 0: all CPUs): the
    physics-only limit of the runs that recorded them."""
    import mujoco
    import mujoco.batch

    t0 = time.perf_counter()
    for rec in records:
        b = mujoco.batch.Batch(rec["model"], rec["n"], nthread=threads)
        if any(m is not rec["model"] for m in rec["models"]):
            b.set_models(rec["models"])
        ctrl = b.bind("ctrl")
        for j, (active, nstep, values) in enumerate(rec["calls"]):
            if j < 2:
                b.state[...] = rec["states"][j]
            ctrl[...] = values
            b.step(ids=active, nstep=nstep)
    return time.perf_counter() - t0


@contextlib.contextmanager
def ticking(label: str, every: float = 5.0):
    """While the block runs, print ``label`` and the time spent so far to stderr every ``every`` seconds."""
    stop, t0 = threading.Event(), time.perf_counter()

    def tick() -> None:
        while not stop.wait(every):
            print(f"  ... {label}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def _load() -> str:
    try:
        return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    except OSError:   # pragma: no cover
        return "load average unknown"


DOC = Path(__file__).resolve().parents[1] / "docs" / "physics_performance.md"
DOC_COMMAND = "scripts/bench_sweep.py --write-docs"
DOC_ROWS = (("sequential", "in this process, one run at a time"),
            ("sequential batch", "in this process, one batch of {n}"),
            ("every axis", "every axis kind (friction × payload × speed limit × gain × latency × noise seed), "
                           "{e} runs in batches of 64"),
            ("q0 only", "the same number of runs differing only in q0, in batches of 64"),
            ("every axis, dask", "every axis kind on 2 Dask workers ({size} runs per task)"),
            ("q0 only, dask", "q0 only on 2 Dask workers"),
            ("raw", "raw-stepping limit of the every-axis runs (their physics replayed by `Batch.step` on both CPUs)"))
"""The rows of docs/physics_performance.md's sweep table: (key of the measured rates, label)."""


def markdown_rates(rates: dict[str, float], ratios: tuple[float, float, float], *, n: int, e: int, size: int,
                   t_final: float) -> str:
    """The sweep section of docs/physics_performance.md: the rates [runs/s] and the ratios (every-axis /
    q0-only in this process and on 2 workers, every-axis on 2 workers / raw) against their goals
    (``--write-docs`` writes it)."""
    out = [f"{n} runs of {t_final:g} s, car homogeneous_tv:", "", "| mode | rate [runs/s] |", "|---|---|"]
    out += [f"| {label.format(n=n, e=e, size=size)} | {rates[key]:#.3g} |" for key, label in DOC_ROWS]
    here, dask, raw = ratios

    def met(x: float, goal: float) -> str:
        return "met" if x >= goal else "not met"
    text = (f"Every-axis rate / q0-only rate: **{here:.3f}** in this process and **{dask:.3f}** on 2 workers (goal "
            f"≥ 0.8: {met(min(here, dask), 0.8)}). Every-axis rate on 2 workers / its raw-stepping limit: "
            f"**{raw:.3f}** (goal ≥ 0.6: {met(raw, 0.6)}).")
    return "\n".join(out) + "\n\n" + textwrap.fill(text, 104, break_on_hyphens=False) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=16, help="runs of the study (default 16)")
    ap.add_argument("--t-final", type=float, default=5.0, help="horizon of each run [s] (default 5)")
    ap.add_argument("--every-ics", type=int, default=4,
                    help="initial states of the every-axis sweep: 64 settings each (default 4: 256 runs)")
    ap.add_argument("--no-dask", action="store_true", help="only the in-process modes (no LocalCluster)")
    ap.add_argument("--profiler", action="store_true", help="keep Dask's default worker profiler (10 ms stack "
                                                            "sampling), which the sweep turns off")
    ap.add_argument("--write-docs", action="store_true",
                    help="rewrite the sweep section of docs/physics_performance.md (needs Dask)")
    args = ap.parse_args()
    if args.write_docs and args.no_dask:
        ap.error("--write-docs needs the Dask rows: drop --no-dask")
    rates: dict[str, float] = {}
    ratios = [0.0, 0.0, 0.0]
    every_size = 0

    from distributed import Client, LocalCluster

    from nh_mujoco.studies import execute, spec, sweep

    study = spec.parse_study(STUDY.format(t_final=args.t_final, n=args.runs), source_name="bench.toml")
    n = len(study.runs)
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    results: dict[str, float] = {}
    print(f"{n} runs of car homogeneous_tv, {args.t_final:g} s at dt = 0.01; {os.cpu_count()} CPUs; {_load()}")

    def timed(label: str, the_study=study, **kw) -> float:
        execute.clear_cache()
        m = len(the_study.runs)
        print(f"  {label} ...", file=sys.stderr, flush=True)
        with ticking(label):
            t0 = time.perf_counter()
            res = sweep.run_sweep(the_study, tmp / label, progress=False, **kw)
            dt = time.perf_counter() - t0
        assert res.written == m and not res.failed, res
        results[label] = dt
        print(f"  {label:42s} {dt:8.2f} s   {m / dt:7.2f} runs/s   {1e3 * dt / m:8.1f} ms/run")
        return dt

    # warm this process (imports, first compile) so that the sequential rows are steady state
    execute.execute_chunk([study.runs[0].payload("warm")])
    print("in this process (no Dask):")
    seq = timed("sequential, one run at a time", workers=0, chunk_size=1, batch=False)
    seq_b = timed("sequential, one batch of all runs", workers=0, chunk_size=n, batch=True)

    ics = max(1, args.runs // 8)
    mixed = spec.parse_study(MODEL_VALUES.format(t_final=args.t_final, n=ics), source_name="bench_values.toml")
    same = spec.parse_study(Q0_ONLY.format(t_final=args.t_final, n=len(mixed.runs)), source_name="bench_q0.toml")
    m = len(mixed.runs)
    groups = {sweep.batch_key(r.config) for r in mixed.runs}
    print(f"model values: {m} runs = friction 2 x payload 2 x noise seed 2 x {ics} initial states (noise on "
          f"theta), {len(groups)} structure; against {len(same.runs)} runs that differ only in q0 (same noise):")
    t_same = timed("q0 only, one batch", same, workers=0, chunk_size=m, batch=True)
    t_mixed = timed("friction x payload x seed x q0, one batch", mixed, workers=0, chunk_size=m, batch=True)
    t_alone = timed("friction x payload x seed x q0, run by run", mixed, workers=0, chunk_size=1, batch=False)
    print(f"  model-value batch rate / q0-only batch rate = {t_same / t_mixed:.3f}; batching the model-value "
          f"sweep: {t_alone / t_mixed:.2f} x its run-by-run rate")
    every = spec.parse_study(EVERY_AXIS.format(t_final=args.t_final, n=args.every_ics),
                             source_name="bench_every.toml")
    e = len(every.runs)
    same_e = spec.parse_study(Q0_ONLY.format(t_final=args.t_final, n=e), source_name="bench_q0_every.toml")
    print(f"every axis kind: {e} runs = friction 2 x payload 2 x speed limit 2 x gain k1 2 x latency 2 x noise "
          f"seed 2 x {args.every_ics} initial state(s), "
          f"{len({sweep.batch_key(r.config) for r in every.runs})} structure; against {e} runs differing in q0:")
    t_same_e = timed("q0 only, one batch (64 rows at most)", same_e, workers=0, chunk_size=64, batch=True)
    t_every = timed("every axis kind, one batch (64 rows at most)", every, workers=0, chunk_size=64, batch=True)
    print(f"  every-axis batch rate / q0-only batch rate = {t_same_e / t_every:.3f} (goal >= 0.8)")
    records: list[dict] = []
    with recording_batches(records):
        sweep.run_sweep(every, tmp / "every-axis, recorded", progress=False, workers=0, chunk_size=64, batch=True)
    t_raw = min(replay(records) for _ in range(3))
    ratios[0] = t_same_e / t_every
    rates.update({"sequential": n / seq, "sequential batch": n / seq_b, "every axis": e / t_every,
                  "q0 only": e / t_same_e, "raw": e / t_raw})
    print(f"  raw-stepping limit of the every-axis runs (their physics replayed with Batch.step on all "
          f"{os.cpu_count()} CPUs, {len(records)} batch(es)): {t_raw:.2f} s, {e / t_raw:.2f} runs/s")
    if args.no_dask:
        print(_load())
        return

    for workers in (1, 2):
        print(f"  starting a Dask LocalCluster with {workers} worker(s) ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        cluster = sweep.local_cluster(workers) if not args.profiler else LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")
        client = Client(cluster)
        client.wait_for_workers(workers)
        client.run(execute.execute_chunk, [study.runs[0].payload("warm")])   # imports, first compile
        start = time.perf_counter() - t0
        print(f"Dask LocalCluster, {workers} worker(s){' with the profiler on' if args.profiler else ''} "
              f"(start-up and warm-up {start:.1f} s, not in the rates):")

        def dask(label: str, the_study=study, client=client, address=cluster.scheduler_address, **kw) -> float:
            client.run(execute.clear_cache)
            return timed(label, the_study, scheduler=address, **kw)

        d1 = dask(f"{workers}w: one run per task", chunk_size=1, batch=False)
        if workers == 1:
            t0 = time.perf_counter()
            futs = [client.submit(int, i, pure=False) for i in range(200)]
            client.gather(futs)
            noop = (time.perf_counter() - t0) / 200
            print(f"  Dask overhead per run: {d1 / seq:.3f} x the sequential time "
                  f"({1e3 * (d1 - seq) / n:+.1f} ms per run); a no-op task round trip costs {1e3 * noop:.1f} ms")
        else:
            size = -(-n // workers)
            db = dask(f"{workers}w: batched in worker ({size} per task)", chunk_size=size, batch=True)
            print(f"  speed-up over sequential: {seq / d1:.2f} x one run per task, {seq / db:.2f} x batched "
                  f"(sequential batched: {seq / seq_b:.2f} x)")
            size_e = -(-e // workers)
            dq = dask(f"{workers}w: q0 only ({size_e} per task)", same_e, chunk_size=size_e, batch=True)
            de = dask(f"{workers}w: every axis kind ({size_e} per task)", every, chunk_size=size_e, batch=True)
            print(f"  on {workers} workers: every-axis rate / q0-only rate = {dq / de:.3f} (goal >= 0.8); "
                  f"every-axis rate / its raw-stepping limit = {t_raw / de:.3f} (goal >= 0.6)")
            rates.update({"every axis, dask": e / de, "q0 only, dask": e / dq})
            every_size = size_e
            ratios[1:] = [dq / de, t_raw / de]
        client.close()
        cluster.close()
    print(_load())
    if args.write_docs:
        body = markdown_rates(rates, (ratios[0], ratios[1], ratios[2]), n=n, e=e, size=every_size,
                              t_final=args.t_final)
        check_docs.write_section(DOC, DOC_COMMAND, body)


if __name__ == "__main__":
    main()
