#!/usr/bin/env python
"""Per-run cost of a vectorised batch against sequential runs, one law per vehicle.

    python scripts/bench_kinematic.py [--n 1000] [--t-final 5] [--dt 0.01]

Both sides are timed in this one process, one after the other, so the ratio
(sequential per-run / batched per-run) is what to read; absolute times depend on
the machine and its load.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import simulate
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import get_chained

# one law per vehicle, and the chained-coordinate box the initial conditions are drawn from
CASES = (
    ("unicycle", "aicardi", None),
    ("car", "astolfi", 0.5),
    ("car_trailer", "astolfi", 0.3),
    ("firetruck", "sstsmc", 0.3),
)


def initial_conditions(vehicle: str, box, n: int, rng) -> np.ndarray:
    m = get_model(vehicle)
    if box is None:
        return rng.uniform(-1.0, 1.0, (n, m.n))
    cf = get_chained(vehicle)
    x = rng.uniform(-box, box, (n, cf.n))
    x[:, 0] = rng.choice([-1.0, 1.0], n) * rng.uniform(0.2, box + 0.2, n)   # keep x1 away from 0
    return cf.from_chained(x, m.params())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--t-final", type=float, default=5.0)
    ap.add_argument("--dt", type=float, default=0.01)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"N = {a.n} runs, t_final = {a.t_final:g} s, dt = {a.dt:g} s "
          f"({int(round(a.t_final / a.dt))} control periods, RK4 x4 substeps)")
    print(f"{'vehicle':12s} {'law':10s} {'batch ms/run':>13s} {'sequential ms/run':>18s} {'ratio':>7s}  same?")
    for vehicle, law, box in CASES:
        q0 = initial_conditions(vehicle, box, a.n, rng)
        t = time.perf_counter()
        batch = simulate(make_controller(law, vehicle), q0, t_final=a.t_final, dt=a.dt)
        t_batch = time.perf_counter() - t
        t = time.perf_counter()
        same = True
        for i in range(a.n):
            single = simulate(make_controller(law, vehicle), q0[i], t_final=a.t_final, dt=a.dt).run(0)
            same &= bool(np.array_equal(single.q, batch.run(i).q))
        t_seq = time.perf_counter() - t
        print(f"{vehicle:12s} {law:10s} {1e3 * t_batch / a.n:13.3f} {1e3 * t_seq / a.n:18.3f} "
              f"{t_seq / t_batch:7.1f}  {'bit-identical' if same else 'DIFFERENT'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
