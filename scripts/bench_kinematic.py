#!/usr/bin/env python
"""Per-run cost of a vectorised batch against sequential runs, one law per vehicle.

    python scripts/bench_kinematic.py                  # N = 100 runs of 2.5 s: 0.5-1.5 min
    python scripts/bench_kinematic.py --full           # the README's N = 1000 runs of 5 s: 10-30 min
    python scripts/bench_kinematic.py [--n N] [--t-final T] [--dt 0.01]

Both sides are timed in this one process, one after the other, so the ratio
(sequential per-run / batched per-run) is what to read; absolute times depend on
the machine and its load. The ratio grows with N (the batch's fixed cost per step
is shared by more runs): the default N = 100 gives a smaller ratio than --full.
A progress line goes to stderr every few seconds while the sequential runs go.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import simulate
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import get_chained
from nh_mujoco.progress import Ticker

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_docs  # noqa: E402  (scripts/check_docs.py: the generated-section writer)

README = Path(__file__).resolve().parents[1] / "README.md"
DOC_COMMAND = "scripts/bench_kinematic.py --full --write-docs"

# one law per vehicle, and the chained-coordinate box the initial conditions are drawn from
CASES = (
    ("unicycle", "aicardi", None),
    ("car", "astolfi", 0.5),
    ("car_trailer", "astolfi", 0.3),
    ("firetruck", "sstsmc", 0.3),
)
DEFAULT = {"n": 100, "t_final": 2.5}   # 30 s on an idle 2-core machine, 1.5 min on a busy one
FULL = {"n": 1000, "t_final": 5.0}     # the README's numbers



def initial_conditions(vehicle: str, box, n: int, rng) -> np.ndarray:
    m = get_model(vehicle)
    if box is None:
        return rng.uniform(-1.0, 1.0, (n, m.n))
    cf = get_chained(vehicle)
    x = rng.uniform(-box, box, (n, cf.n))
    x[:, 0] = rng.choice([-1.0, 1.0], n) * rng.uniform(0.2, box + 0.2, n)   # keep x1 away from 0
    return cf.from_chained(x, m.params())


def markdown_summary(rows: list[tuple[str, str, float, bool]]) -> str:
    """README.md's sentence on this benchmark: the range of (sequential / batched) per-run cost over the
    vehicles, and whether every batch equals its single runs (``rows``: vehicle, law, ratio, same)."""
    ratios = [r for _, _, r, _ in rows]
    same = "bit-identical" if all(s for *_, s in rows) else "NOT bit-identical"
    return f"batched {min(ratios):.0f}–{max(ratios):.0f}× cheaper per run than sequential, {same}.\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None,
                    help=f"runs per vehicle (default {DEFAULT['n']}, --full {FULL['n']})")
    ap.add_argument("--t-final", type=float, default=None,
                    help=f"horizon [s] (default {DEFAULT['t_final']:g}, --full {FULL['t_final']:g})")
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--full", action="store_true", help="the README's long version: N = 1000 runs of 5 s")
    ap.add_argument("--write-docs", action="store_true", help="rewrite the README's sentence (with --full)")
    a = ap.parse_args(argv)
    if a.write_docs and not (a.full and a.n is None and a.t_final is None and a.dt == 0.01):
        ap.error("--write-docs writes the --full measurement: --full without --n, --t-final, --dt")
    sizes = FULL if a.full else DEFAULT
    a.n = sizes["n"] if a.n is None else a.n
    a.t_final = sizes["t_final"] if a.t_final is None else a.t_final
    tick = Ticker()
    rng = np.random.default_rng(0)
    print(f"N = {a.n} runs, t_final = {a.t_final:g} s, dt = {a.dt:g} s "
          f"({int(round(a.t_final / a.dt))} control periods, RK4 x4 substeps)")
    rows = []
    print(f"{'vehicle':12s} {'law':10s} {'batch ms/run':>13s} {'sequential ms/run':>18s} {'ratio':>7s}  same?")
    for vehicle, law, box in CASES:
        q0 = initial_conditions(vehicle, box, a.n, rng)
        tick(f"{vehicle} {law}: batch of {a.n}")
        t = time.perf_counter()
        batch = simulate(make_controller(law, vehicle), q0, t_final=a.t_final, dt=a.dt)
        t_batch = time.perf_counter() - t
        t = time.perf_counter()
        same = True
        for i in range(a.n):
            single = simulate(make_controller(law, vehicle), q0[i], t_final=a.t_final, dt=a.dt).run(0)
            same &= bool(np.array_equal(single.q, batch.run(i).q))
            tick(f"{vehicle} {law}: sequential run {i + 1}/{a.n}")
        t_seq = time.perf_counter() - t
        print(f"{vehicle:12s} {law:10s} {1e3 * t_batch / a.n:13.3f} {1e3 * t_seq / a.n:18.3f} "
              f"{t_seq / t_batch:7.1f}  {'bit-identical' if same else 'DIFFERENT'}")
        rows.append((vehicle, law, t_seq / t_batch, same))
    if a.write_docs:
        check_docs.write_section(README, DOC_COMMAND, markdown_summary(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
