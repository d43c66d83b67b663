#!/usr/bin/env python
"""Cost of the MuJoCo closed loop against raw MuJoCo stepping of the same model and steps.

    python scripts/bench_physics.py                  # all four vehicles, N = 64, 5 s, 5 repeats: 1-2 min
    python scripts/bench_physics.py --full           # 10 s runs, as in docs/physics_performance.md: 2-4 min
    python scripts/bench_physics.py [--t-final 10] [--n 64] [--repeats 5] [--vehicles car ...]

For each case (one law per vehicle; the first, car + homogeneous_tv from the thesis IC of Figs 6.7,
is the headline) and both engines:

* single: ``simulate_physics`` of one run (``engine="loop"``, one MjData, ``mj_step(m, d, nstep=k)``
  per control period) against a raw loop over the same model that writes the same ``ctrl`` and calls
  ``mj_step`` with the same ``nstep`` the same number of times (settling steps included);
* batch: ``simulate_physics`` of N runs (``engine="batch"``, ``mujoco.batch.Batch`` on all CPUs) with
  the law vectorised over the batch, against raw ``Batch.step`` of N rows with the same controls,
  active rows and steps.

The raw controls are recorded from a closed-loop run, so the raw side replays the very same
trajectory (checked bit for bit: "same" column) and does the same physics work; it only drops the
controller, the servo layer, the state reading and the checks. Both sides run in this one process,
interleaved (closed, raw, raw, closed, ...), ``--repeats`` times. The ratios are medians over the
repeats of each repeat's closed / raw (its two sides run back to back: this VM's speed drifts by tens
of per cent over a minute, which a ratio of the two sides' separate medians would take in); the times
in the table are medians. The closed-loop time is the whole call (settling and result assembly
included; the model comes from ``build_model``'s cache after the warm-up run).

Goals (the studies-at-scale issue, §2): single <= 6 (wall, and its idle-machine estimate); batch of 64
<= 1.10 in wall time (and its idle-machine estimate) and <= 1.15 in CPU time. On 2 cores the batch's
physics keeps both busy, so with P the runner's Python CPU per period the wall ratio is
1 + 2 P / (raw CPU per period) when P runs serially with the physics, and at best 1 + 2 P_half / (raw CPU)
when the Python work of one half of the batch overlaps the stepping of the other, P_half being that work
for half the rows -- most of P, as numpy's cost per call does not shrink with the rows (and the CPU ratio
grows by 2 P_half - P). Where a goal is missed, the script prints where the
closed-loop time goes, from one instrumented run per engine: each stage of the runner is wrapped by a
timer (exclusive times; the wrappers cost ~0.3 us per call), and the rest of the runner's loop body
(checks and bookkeeping) is the remainder.

The default horizon is 5 s; ``--full`` runs the 10 s of docs/physics_performance.md (the fixed costs,
settling and result assembly, weigh twice as much at 5 s). A progress line goes to stderr every few
seconds.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import gc
import os
import platform
import statistics
import sys
import textwrap
import time
from pathlib import Path
from typing import Callable

import mujoco
import mujoco.batch
import numpy as np

from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import SimOptions
from nh_mujoco.ideal.ledger import RunLedger
from nh_mujoco.physics import runner
from nh_mujoco.physics import state as state_mod
from nh_mujoco.progress import Ticker
from nh_mujoco.servo import servos as servo_mod
from nh_mujoco.thesis import ICS

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import check_docs  # noqa: E402  (scripts/check_docs.py: the generated-section writer)

GOAL_SINGLE, GOAL_BATCH, GOAL_BATCH_CPU = 6.0, 1.10, 1.15
T_FINAL, T_FINAL_FULL = 5.0, 10.0   # default horizon [s] (1-2 min in all), --full (2-4 min)



TICK = Ticker()


@dataclasses.dataclass(frozen=True)
class Case:
    vehicle: str
    law: str
    ic_label: str

    def q0(self) -> np.ndarray:
        return next(c for c in ICS if c.vehicle == self.vehicle and c.label.startswith(self.ic_label)).physical()

    def batch_q0(self, n: int) -> np.ndarray:
        """n initial states around the thesis IC (seeded, +-0.02 in every state), all realisable."""
        rng = np.random.default_rng(0)
        return self.q0() + rng.uniform(-0.02, 0.02, (n, len(self.q0())))


# one law per vehicle whose physics run stays bounded over 10 s (tests/test_physics_runner.py)
CASES = (
    Case("car", "homogeneous_tv", "Figs 6.7"),
    Case("unicycle", "aicardi", "Fig. 5.4"),
    Case("car_trailer", "sstsmc", "testbed IC 1"),
    Case("firetruck", "astolfi", "Fig. 6.12"),
)

# --- instrumentation -----------------------------------------------------------------------------

STAGES = {
    "controller (ctrl.step)": (),
    "servo (Servo.command)": ((servo_mod.Servo, "command"),),
    "state read and checks (VehicleState.read, kernels.after_period)": (
        (state_mod.VehicleState, "read"), (state_mod.VehicleState, "wheel_speeds"),
        (state_mod.VehicleState, "uprightness"), (runner, "after_period")),
    "contact sensors (WheelContacts.read)": ((state_mod.WheelContacts, "read"),),
    "engine get/set/warnings (copies to/from MuJoCo)": tuple(
        (cls, name) for cls in (runner.LoopEngine, runner.BatchEngine)
        for name in ("get", "view", "set", "warnings", "set_time")),
    "singular-set check (RunLedger.mark_singular)": ((RunLedger, "mark_singular"),),
    "physics (engine.step: mj_step / Batch.step)": ((runner.LoopEngine, "step"), (runner.BatchEngine, "step")),
    "setup (build_model, readers, servo, engine, settle)": (
        (runner, "build_model"), (runner, "settle"), (runner, "servo_plant"), (runner, "make_servo"),
        (runner, "make_engine"), (state_mod.VehicleState, "__init__"), (state_mod.WheelContacts, "__init__")),
    "result assembly (assemble_result, PhysicsLoop.outputs)": (
        (runner, "assemble_result"), (runner.PhysicsLoop, "outputs")),
}
LOOP_BODY = "runner loop body (checks, np.where bookkeeping, history)"


class Timers:
    """Exclusive wall and CPU time per stage: a stack of running timers, children's time subtracted.

    CPU time is the process's (``time.process_time``: all threads, so Batch.step on two threads
    counts twice); it is what a busy neighbour on the machine does not inflate."""

    def __init__(self):
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._stack: list[list[float]] = []

    def wrap(self, stage: str, fn: Callable) -> Callable:
        perf, proc = time.perf_counter, time.process_time

        def timed(*args, **kwargs):
            self._stack.append([0.0, 0.0])
            t0, c0 = perf(), proc()
            try:
                return fn(*args, **kwargs)
            finally:
                wall, cpu = perf() - t0, proc() - c0
                child = self._stack.pop()
                self.wall[stage] = self.wall.get(stage, 0.0) + wall - child[0]
                self.cpu[stage] = self.cpu.get(stage, 0.0) + cpu - child[1]
                self.calls[stage] = self.calls.get(stage, 0) + 1
                if self._stack:
                    self._stack[-1][0] += wall
                    self._stack[-1][1] += cpu
        return timed


@contextlib.contextmanager
def instrumented(timers: Timers, ctrl, record: dict | None = None):
    """Wrap the runner's stages (restored on exit); ``record`` collects what each engine.step saw."""
    saved = []
    for stage, targets in STAGES.items():
        for owner, name in targets:
            original = getattr(owner, name)
            saved.append((owner, name, original))
            fn = original
            if record is not None and name == "step" and owner in (runner.LoopEngine, runner.BatchEngine):
                fn = _recording_step(original, record)
            setattr(owner, name, timers.wrap(stage, fn))
    ctrl.step = timers.wrap("controller (ctrl.step)", ctrl.step)
    try:
        yield
    finally:
        for owner, name, original in reversed(saved):
            setattr(owner, name, original)
        del ctrl.step


def _recording_step(step, record: dict):
    """engine.step that records (active, nstep, ctrl) of every call and the full state before the
    first two calls (the placed and the settled state) and after the last."""
    def recorded(engine, active, nstep):
        calls = record.setdefault("calls", [])
        if len(calls) < 2:
            record.setdefault("states", []).append(full_state(engine))
        calls.append((np.array(active, dtype=bool), int(nstep), engine.get("ctrl")))
        step(engine, active, nstep)
        record["final_qpos"] = engine.get("qpos")
    return recorded


def full_state(engine) -> np.ndarray:
    if isinstance(engine, runner.BatchEngine):
        return np.array(engine.batch.state)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    out = np.empty((engine.n, mujoco.mj_stateSize(engine.model, spec)))
    for i, d in enumerate(engine.datas):
        mujoco.mj_getState(engine.model, d, out[i], spec)
    return out


# --- the two sides ---------------------------------------------------------------------------------


def closed_loop(case: Case, q0: np.ndarray, opt: SimOptions, phy: runner.PhysicsOptions):
    return runner.simulate_physics(make_controller(case.law, case.vehicle), q0, options=opt, physics=phy)


def raw_single(model: mujoco.MjModel, record: dict) -> np.ndarray:
    """Replay the recorded controls with ``mj_step`` on one MjData; returns the final qpos (1, nq)."""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    d = mujoco.MjData(model)
    calls, states = record["calls"], record["states"]
    for j, (_, nstep, ctrl) in enumerate(calls):
        if j < 2:
            mujoco.mj_setState(model, d, states[j][0], spec)
        d.ctrl[:] = ctrl[0]
        mujoco.mj_step(model, d, nstep=nstep)
    return d.qpos[None].copy()


def raw_batch(model: mujoco.MjModel, record: dict, n: int, threads: int, gap: float = 0.0) -> tuple[np.ndarray, float]:
    """Replay the recorded controls with ``Batch.step`` on n rows (same active rows), spinning ``gap``
    seconds after each call; returns the final qpos (n, nq) and the time spent in ``Batch.step``."""
    b = mujoco.batch.Batch(model, n, nthread=threads)
    ctrl_view = b.bind("ctrl")
    calls, states = record["calls"], record["states"]
    stepping, clock = 0.0, time.perf_counter
    for j, (active, nstep, ctrl) in enumerate(calls):
        if j < 2:
            b.state[...] = states[j]
        ctrl_view[...] = ctrl
        t0 = clock()
        b.step(ids=active, nstep=nstep)
        t1 = clock()
        stepping += t1 - t0
        while clock() - t1 < gap:
            pass
    return np.array(b.bind("qpos")), stepping


def step_after_work(model: mujoco.MjModel, record: dict, n: int, threads: int, gap: float,
                    repeats: int) -> list[float]:
    """Per repeat, how much longer [µs per period] ``Batch.step`` takes when each call follows ``gap``
    seconds of spinning on the calling thread (as the closed loop's own work precedes it) than in
    back-to-back calls; the two replays of a repeat run back to back, in alternating order."""
    out = []
    for rep in range(repeats):
        order = (False, True) if rep % 2 == 0 else (True, False)
        t = {spin: raw_batch(model, record, n, threads, gap if spin else 0.0)[1] for spin in order}
        out.append(1e6 * (t[True] - t[False]) / len(record["calls"]))
    return out


def timed(fn: Callable, *args) -> tuple[float, float]:
    """(wall time, CPU time of this process: all threads) of ``fn(*args)``."""
    gc.collect()
    c0, t0 = time.process_time(), time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0, time.process_time() - c0


@dataclasses.dataclass
class Row:
    case: Case
    engine: str
    n: int
    periods: int
    steps: int
    closed: list[float]          # wall times [s]
    raw: list[float]
    closed_cpu: list[float]      # CPU times [s] (all threads)
    raw_cpu: list[float]
    same: bool
    threads: int                 # threads stepping the physics (1 for the loop engine)
    timers: Timers
    instrumented_total: tuple[float, float]      # (wall, CPU) of the instrumented run
    stubbed: list[float]         # wall times [s] of the closed loop with the physics step a no-op
    step_penalty: list[float] = dataclasses.field(default_factory=list)   # step_after_work [µs/period]

    @property
    def python_share(self) -> float:
        """The closed loop's work besides the physics (timed with the physics step a no-op: the law, the
        servo layer, the reads, checks and records, settling and result assembly) over the raw replay's
        time, both medians: the wall ratio's excess over 1 if the physics inside the loop ran as fast as
        the replay's. It does not depend on the speed of the physics threads, which this VM's noise moves."""
        return statistics.median(self.stubbed) / statistics.median(self.raw)

    @property
    def ratio(self) -> float:
        """Median over the repeats of closed / raw wall time of the same repeat (the two sides of a repeat
        run back to back, so a drift of the machine's speed between repeats cancels)."""
        return statistics.median(self.repeat_ratios)

    @property
    def repeat_ratios(self) -> list[float]:
        """closed / raw wall time of every repeat, in the order they ran (their spread is the machine's noise)."""
        return [c / r for c, r in zip(self.closed, self.raw, strict=True)]

    @property
    def cpu_ratio(self) -> float:
        return statistics.median(c / r for c, r in zip(self.closed_cpu, self.raw_cpu, strict=True))

    @property
    def idle_estimate(self) -> float:
        """Wall ratio expected on an idle machine, from the CPU times: the raw side's physics spread
        over ``threads`` CPUs (wall = CPU / threads), the closed loop adding its extra CPU time
        serially on the main thread (the workers wait meanwhile); median over the repeats."""
        return statistics.median(1.0 + self.threads * (c - r) / r
                                 for c, r in zip(self.closed_cpu, self.raw_cpu, strict=True))

    @property
    def goal(self) -> float:
        return GOAL_SINGLE if self.engine == "loop" else GOAL_BATCH

    @property
    def cpu_goal(self) -> float:
        """The CPU-time goal (the loop's is its wall goal: one thread)."""
        return GOAL_SINGLE if self.engine == "loop" else GOAL_BATCH_CPU

    @property
    def missed(self) -> bool:
        return max(self.ratio, self.idle_estimate) > self.goal or self.cpu_ratio > self.cpu_goal


def bench_case(case: Case, engine: str, n: int, opt: SimOptions, repeats: int, threads: int,
               gap_test: bool = False) -> Row:
    phy = runner.PhysicsOptions(engine=engine, threads=threads if engine == "batch" else 0)
    q0 = case.q0() if n == 1 else case.batch_q0(n)
    # one instrumented run: the breakdown and the controls the raw side replays
    label = f"{case.vehicle} {case.law} {engine} N={n}"
    # a short run first: numba loads (or, on a cold cache, compiles) the kernels of this engine's array
    # layouts at their first call, which is not a cost per period
    runner.simulate_physics(make_controller(case.law, case.vehicle), q0, options=dataclasses.replace(opt, t_final=0.05),
                            physics=phy)
    TICK(f"{label}: instrumented run")
    timers, record = Timers(), {}
    ctrl = make_controller(case.law, case.vehicle)
    t0, c0 = time.perf_counter(), time.process_time()
    with instrumented(timers, ctrl, record):
        runner.simulate_physics(ctrl, q0, options=opt, physics=phy)
    instrumented_total = (time.perf_counter() - t0, time.process_time() - c0)
    model = runner.build_model(case.vehicle, phy, ctrl.model_params)
    raw = (lambda: raw_single(model, record)) if engine == "loop" else (lambda: raw_batch(model, record, n, threads)[0])
    same = bool(np.array_equal(raw(), record["final_qpos"]))
    closed_t, raw_t, closed_cpu, raw_cpu = [], [], [], []
    for rep in range(repeats):
        order = ("closed", "raw") if rep % 2 == 0 else ("raw", "closed")
        for side in order:
            TICK(f"{label}: repeat {rep + 1}/{repeats}, {side}")
            if side == "closed":
                wall, cpu = timed(closed_loop, case, q0, opt, phy)
                closed_t.append(wall)
                closed_cpu.append(cpu)
            else:
                wall, cpu = timed(raw)
                raw_t.append(wall)
                raw_cpu.append(cpu)
    TICK(f"{label}: the closed loop with the physics stubbed")
    stubbed = [stubbed_physics(case, q0, opt, phy) for _ in range(repeats)]
    steps = sum(int(nstep) * int(np.count_nonzero(active)) for active, nstep, _ in record["calls"])
    used = 1 if engine == "loop" else min(threads or os.cpu_count() or 1, os.cpu_count() or 1, n)
    penalty = []
    if gap_test and engine == "batch":
        TICK(f"{label}: Batch.step after the loop's own work, and back to back")
        gap = statistics.median(stubbed) / len(record["calls"])
        penalty = step_after_work(model, record, n, threads, gap, repeats)
    return Row(case, engine, n, len(record["calls"]) - 1, steps, closed_t, raw_t, closed_cpu, raw_cpu, same, used,
               timers, instrumented_total, stubbed, penalty)


def stubbed_physics(case: Case, q0: np.ndarray, opt: SimOptions, phy: runner.PhysicsOptions) -> float:
    """Wall time of the closed loop with ``engine.step`` a no-op (the vehicles stay where they settled):
    every other part of the loop does its usual work on arrays of the usual sizes."""
    saved = runner.LoopEngine.step, runner.BatchEngine.step
    runner.LoopEngine.step = runner.BatchEngine.step = lambda self, active, nstep: None   # type: ignore[method-assign]
    try:
        return timed(closed_loop, case, q0, opt, phy)[0]
    finally:
        runner.LoopEngine.step, runner.BatchEngine.step = saved


# --- output ----------------------------------------------------------------------------------------


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return (f"{cpu}, {os.cpu_count()} CPUs; Python {platform.python_version()}, mujoco {mujoco.__version__}, "
            f"numpy {np.__version__}")


class Load:
    """CPU time used by *other* processes on this machine meanwhile (from /proc/stat), in CPUs: the
    benchmark shares the machine, and a busy neighbour slows the threaded batch side most."""

    def __init__(self):
        self._t, self._busy, self._own = time.perf_counter(), self._machine_busy(), self._own_cpu()

    @staticmethod
    def _machine_busy() -> float | None:
        try:
            with open("/proc/stat") as f:
                v = [int(x) for x in f.readline().split()[1:]]
        except (OSError, ValueError):
            return None
        return (sum(v[:8]) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")   # all but idle and iowait [s]

    @staticmethod
    def _own_cpu() -> float:
        t = os.times()
        return t.user + t.system

    def others(self) -> float | None:
        busy = self._machine_busy()
        if busy is None or self._busy is None:
            return None
        return max(0.0, (busy - self._busy) - (self._own_cpu() - self._own)) / (time.perf_counter() - self._t)


def print_repeats(rows: list[Row]) -> None:
    """Each row's closed / raw wall ratio of every repeat, in the order they ran (their spread is the
    machine's noise)."""
    for r in rows:
        ratios = ", ".join(f"{x:.2f}" for x in r.repeat_ratios)
        print(f"  {r.case.vehicle} {r.engine} N={r.n}: wall ratio per repeat {ratios}")
        if r.step_penalty:
            gap = 1e6 * statistics.median(r.stubbed) / r.periods
            print(f"  {r.case.vehicle} {r.engine} N={r.n}: Batch.step after {gap:.0f} us of spinning (the loop's work "
                  f"besides the physics) takes {statistics.median(r.step_penalty):.0f} us more per period than back "
                  f"to back (per repeat {', '.join(f'{x:.0f}' for x in r.step_penalty)})")


def print_rows(rows: list[Row]) -> None:
    print(f"{'vehicle':12s} {'law':15s} {'engine':6s} {'N':>3s} {'periods':>7s} {'sim-steps':>9s} "
          f"{'closed s':>9s} {'raw s':>8s} {'ratio':>6s} {'goal':>5s}  met?  same?  {'cpu ratio':>9s} "
          f"{'idle est.':>9s}  us/period closed/raw/besides physics")
    for r in rows:
        c, w, b = statistics.median(r.closed), statistics.median(r.raw), statistics.median(r.stubbed)
        print(f"{r.case.vehicle:12s} {r.case.law:15s} {r.engine:6s} {r.n:3d} {r.periods:7d} {r.steps:9d} "
              f"{c:9.3f} {w:8.3f} {r.ratio:6.2f} {r.goal:5.2f}  {'NO ' if r.missed else 'yes':3s}   "
              f"{'yes' if r.same else 'NO ':3s}   {r.cpu_ratio:9.2f} {r.idle_estimate:9.2f}  "
              f"{1e6 * c / r.periods:7.0f} / {1e6 * w / r.periods:.0f} / {1e6 * b / r.periods:.0f}")


DOC = ROOT / "docs" / "physics_performance.md"
DOC_COMMAND = "scripts/bench_physics.py --full --write-docs"


def _range(values: list[float], fmt: str) -> str:
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return lo if lo == hi else f"{lo}–{hi}"


def markdown_rows(rows: list[Row], others: float | None,
                  command: str = "python scripts/bench_physics.py --full") -> str:
    """The section of docs/physics_performance.md §1 this run measured: the command and the neighbours'
    load, the table (medians), and the verdict against the goals (``--write-docs`` writes it)."""
    load = f" (others used {others:.2f} CPUs meanwhile)" if others is not None else ""
    out = [f"`{command}`{load}:", "",
           "| vehicle | law | engine | N | closed s | raw s | wall ratio | wall ratio per repeat | CPU ratio | "
           "idle est. | besides physics / raw | goal |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        goal = f"{r.goal:g}" if r.engine == "loop" else f"{r.goal:.2f} wall, {r.cpu_goal:.2f} CPU"
        out.append(f"| {r.case.vehicle} | {r.case.law} | {r.engine} | {r.n} | {statistics.median(r.closed):.3f} | "
                   f"{statistics.median(r.raw):.3f} | {r.ratio:.2f} | {_range(r.repeat_ratios, '.2f')} | "
                   f"{r.cpu_ratio:.2f} | {r.idle_estimate:.2f} | {r.python_share:.3f} | {goal} |")
    single = [r for r in rows if r.engine == "loop"]
    batch = [r for r in rows if r.engine != "loop"]
    verdict = "the goals are met" if not any(r.missed for r in rows) else "the goals are not met"
    parts = [f"**Verdict: {verdict}.**"]
    if single:
        parts.append(f"Single runs: {_range([r.ratio for r in single], '.1f')} against ≤ {single[0].goal:g}.")
    if batch:
        cpu_met = [r.case.vehicle for r in batch if r.cpu_ratio <= r.cpu_goal]
        names = cpu_met[0] if len(cpu_met) == 1 else f"{', '.join(cpu_met[:-1])} and {cpu_met[-1]}" if cpu_met else ""
        which = ("met by no row" if not cpu_met else "met by every row" if len(cpu_met) == len(batch)
                 else f"met by the {names} row{'s' if len(cpu_met) > 1 else ''} only")
        ns = sorted({r.n for r in batch})
        parts.append(f"Batches of {', '.join(map(str, ns))}: {_range([r.ratio for r in batch], '.2f')} wall against "
                     f"≤ {batch[0].goal:.2f}, CPU {_range([r.cpu_ratio for r in batch], '.2f')} against "
                     f"≤ {batch[0].cpu_goal:.2f} ({which}); single repeats "
                     f"{_range([x for r in batch for x in r.repeat_ratios], '.2f')} wall.")
    return "\n".join(out) + "\n\n" + textwrap.fill(" ".join(parts), 104, break_on_hyphens=False) + "\n"


BREAKDOWN_COMMAND = "scripts/bench_physics.py --full --write-docs (breakdown)"
DOC_STAGES = (
    ("physics (`mj_step` / `Batch.step`)", ("physics (engine.step: mj_step / Batch.step)",)),
    ("servo (`Servo.command`)", ("servo (Servo.command)",)),
    ("controller (`ctrl.step`)", ("controller (ctrl.step)",)),
    ("runner loop body", (LOOP_BODY,)),
    ("state read and checks (`VehicleState.read`, `after_period`)",
     ("state read and checks (VehicleState.read, kernels.after_period)",)),
    ("contact sensors (`WheelContacts.read`)", ("contact sensors (WheelContacts.read)",)),
    ("singular-set check (`mark_singular`)", ("singular-set check (RunLedger.mark_singular)",)),
    ("engine get/set/warnings", ("engine get/set/warnings (copies to/from MuJoCo)",)),
    ("setup and result assembly, per period", ("setup (build_model, readers, servo, engine, settle)",
                                               "result assembly (assemble_result, PhysicsLoop.outputs)")),
)
"""The rows of docs/physics_performance.md's "where the time goes" table: (label, the timers' stages summed)."""


def _per_period(r: Row, cpu: bool) -> dict[str, float]:
    """µs per period of every stage of the instrumented run (CPU or wall), the loop body as the rest."""
    times = dict(r.timers.cpu if cpu else r.timers.wall)
    times[LOOP_BODY] = r.instrumented_total[1 if cpu else 0] - sum(times.values())
    return {k: 1e6 * v / r.periods for k, v in times.items()}


def markdown_breakdown(loop: Row, batch: Row) -> str:
    """The "where the time goes" table of docs/physics_performance.md: per stage, CPU µs per period of the
    single run and wall µs per period of the batch, the physics row with the raw replay's."""
    a, b = _per_period(loop, cpu=True), _per_period(batch, cpu=False)
    raw = (1e6 * statistics.median(loop.raw_cpu) / loop.periods, 1e6 * statistics.median(batch.raw) / batch.periods)
    rows = []
    for label, stages in DOC_STAGES:
        if not any(s in a or s in b for s in stages):
            continue
        x, y = sum(a.get(s, 0.0) for s in stages), sum(b.get(s, 0.0) for s in stages)
        rows.append((label, x, y))
    physics, rest = rows[0], sorted(rows[1:], key=lambda row: -row[1])
    out = [f"| stage | N = {loop.n}, CPU µs/period | N = {batch.n}, wall µs/period |", "|---|---|---|",
           f"| {physics[0]} | {physics[1]:.0f} (raw replay: {raw[0]:.0f}) | "
           f"{physics[2]:.0f} (raw replay: {raw[1]:.0f}) |"]
    out += [f"| {label} | {x:.0f} | {y:.0f} |" for label, x, y in rest]
    return "\n".join(out) + "\n"


def print_breakdown(r: Row) -> None:
    """Per-stage times of the instrumented run. Loop engine: wall and CPU (one thread, so they agree on
    an idle machine; CPU is immune to a busy neighbour). Batch engine: wall only -- the CPU of
    Batch.step's worker threads is booked to the process late, i.e. partly to the stage after it."""
    wall, cpu = dict(r.timers.wall), dict(r.timers.cpu)
    wall[LOOP_BODY] = r.instrumented_total[0] - sum(wall.values())
    cpu[LOOP_BODY] = r.instrumented_total[1] - sum(cpu.values())
    per = 1e6 / r.periods
    loop = r.engine == "loop"
    print(f"\nwhere the closed-loop time goes: {r.case.vehicle} {r.case.law}, engine {r.engine}, N = {r.n} "
          f"(one instrumented run: {r.instrumented_total[0]:.3f} s wall, {r.instrumented_total[1]:.3f} s CPU, "
          f"{r.periods} periods)")
    print(f"  {'stage':58s} {'wall us/period':>14s} {'share':>6s}"
          + (f" {'CPU us/period':>13s} {'share':>6s}" if loop else "") + f" {'calls':>6s}")
    key = cpu if loop else wall
    for stage in sorted(key, key=lambda k: -key[k]):
        line = f"  {stage:58s} {wall[stage] * per:14.1f} {100 * wall[stage] / r.instrumented_total[0]:5.1f}%"
        if loop:
            line += f" {cpu[stage] * per:13.1f} {100 * cpu[stage] / r.instrumented_total[1]:5.1f}%"
        print(line + f" {r.timers.calls.get(stage, 0):6d}")
    phys_key = "physics (engine.step: mj_step / Batch.step)"
    t, raw = (cpu, r.raw_cpu) if loop else (wall, r.raw)
    phys, ctl = t.get(phys_key, 0.0), t.get("controller (ctrl.step)", 0.0)
    print(f"  floor with zero runner overhead (physics + controller only): {(phys + ctl) / phys:.2f}; "
          f"physics inside the closed loop / raw median ({'CPU' if loop else 'wall'}): "
          f"{phys / statistics.median(raw):.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-final", type=float, default=None,
                    help=f"horizon [s] (default {T_FINAL:g}, --full {T_FINAL_FULL:g})")
    ap.add_argument("--full", action="store_true",
                    help=f"the long version of docs/physics_performance.md: {T_FINAL_FULL:g} s runs")
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--n", type=int, nargs="+", default=[64], help="runs in the batch (several: one row each)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=0, help="Batch threads (0: all CPUs)")
    ap.add_argument("--vehicles", nargs="*", default=None, help="cases to run (default: all; the first is car)")
    ap.add_argument("--no-batch", action="store_true", help="single runs only")
    ap.add_argument("--write-docs", action="store_true",
                    help="rewrite the measured section of docs/physics_performance.md §1 (with --full)")
    a = ap.parse_args(argv)
    if a.write_docs and not a.full:
        ap.error("--write-docs writes the --full measurement: add --full")
    if a.t_final is None:
        a.t_final = T_FINAL_FULL if a.full else T_FINAL
    opt = SimOptions(t_final=a.t_final, dt=a.dt)
    cases = [c for c in CASES if a.vehicles is None or c.vehicle in a.vehicles]
    print(machine())
    print(f"t_final = {a.t_final:g} s, dt = {a.dt:g} s, timestep {runner.PhysicsOptions().timestep:g} s, "
          f"batch N = {', '.join(map(str, a.n))}, Batch threads = {a.threads or os.cpu_count()}, "
          f"{a.repeats} repeats (medians)")
    rows = []
    load = Load()
    for c in cases:
        rows.append(bench_case(c, "loop", 1, opt, a.repeats, a.threads))
        if not a.no_batch:
            for n in a.n:
                rows.append(bench_case(c, "batch", n, opt, a.repeats, a.threads, gap_test=c == cases[0]))
    others = load.others()
    print()
    print_rows(rows)
    print_repeats(rows)
    if others is not None:
        print(f"other processes kept {others:.2f} of {os.cpu_count()} CPUs busy meanwhile"
              + (" (wall-time ratios of the batch rows are inflated by the contention; the CPU ratio is not)"
                 if others > 0.2 else ""))
    print("columns: ratio = median over the repeats of wall closed / wall raw (the goal's measure); cpu ratio = the "
          "same with process CPU time (all threads); idle est. = 1 + threads * (CPU closed - CPU raw) / CPU raw, the "
          "wall ratio of an idle machine when the runner's Python work is serial and the physics parallel; same = the "
          "raw replay ends bit-identical to the closed loop; besides physics = the closed loop timed with the physics "
          "step a no-op (law, servo layer, reads, checks, records, settling, assembly)")
    missed = [r for r in rows if r.missed]
    head = [r for r in rows if r.case == cases[0]]

    def met(x: float, goal: float) -> str:
        return "met" if x <= goal else "NOT met"
    print("\nverdict: " + "; ".join(
        f"{r.engine} N={r.n} ({r.case.vehicle} {r.case.law}) wall ratio {r.ratio:.2f} vs goal {r.goal:g}: "
        f"{met(r.ratio, r.goal)}, idle-machine estimate {r.idle_estimate:.2f}: {met(r.idle_estimate, r.goal)}, "
        f"CPU ratio {r.cpu_ratio:.2f} vs {r.cpu_goal:g}: {met(r.cpu_ratio, r.cpu_goal)}"
        for r in head)
          + (f"; {len(missed)} of {len(rows)} rows miss their goal by one measure or both" if missed
             else "; every row meets its goal by both measures"))
    for r in head:
        if r.missed:
            print_breakdown(r)
    if a.write_docs:
        check_docs.write_section(DOC, DOC_COMMAND, markdown_rows(rows, others))
        loop = next((r for r in head if r.engine == "loop"), None)
        batch = next((r for r in head if r.engine == "batch"), None)
        if loop is not None and batch is not None:
            check_docs.write_section(DOC, BREAKDOWN_COMMAND, markdown_breakdown(loop, batch))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
