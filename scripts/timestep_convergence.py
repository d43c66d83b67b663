#!/usr/bin/env python
"""Timestep convergence of the MuJoCo closed loop: does halving the physics timestep change the result?

    python scripts/timestep_convergence.py [--timesteps 0.002 0.001 0.0005] [--case car ...]

For each pinned case (one law per vehicle, from docs/thesis_results.md and the physics runs in
tests/test_physics_runner.py) the law runs on the ideal kinematic model and on MuJoCo at each physics
timestep, with the control period fixed at dt = 0.01 s (so the physics steps per period double when
the timestep halves). The measure is the one the physics tests use: the largest distance between the
ideal and the physical position (x, y) over the common rows,

    dev(h) = max_k |p_mujoco,h(t_k) - p_ideal(t_k)|.

Criterion: |dev(h/2) - dev(h)| / dev(h) < 5 % for h = 0.002 -> 0.001 (the models' timestep and its
half). Also printed: the direct timestep error max_k |p_h/2(t_k) - p_h(t_k)| between the physics runs
(the part of dev that belongs to the integrator rather than to the servo limits and contact), the
status, and the final error norm at each timestep, which measures the residual near the goal and is
far more sensitive than dev (see docs/physics_performance.md).

The models' contact time constant (solref 0.005) must stay >= 2 * timestep (the runner refuses
otherwise); 0.0005 is well inside.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import RunResult, SimOptions, simulate
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.thesis import ICS

DT = 0.01
TOLERANCE = 0.05
"""Largest relative change of dev allowed when the timestep halves from 0.002 to 0.001."""
TIMESTEPS = (0.002, 0.001, 0.0005)


@dataclasses.dataclass(frozen=True)
class Case:
    """One pinned run: ``law`` on ``vehicle`` from the thesis (or testbed) IC whose label starts with
    ``ic_label``, over ``t_final`` seconds (chosen so that the physics run stays bounded)."""

    vehicle: str
    law: str
    ic_label: str
    t_final: float
    why: str

    @property
    def name(self) -> str:
        return f"{self.vehicle} {self.law} {self.ic_label} {self.t_final:g}s"

    def q0(self) -> np.ndarray:
        return next(c for c in ICS if c.vehicle == self.vehicle and c.label.startswith(self.ic_label)).physical()


CASES: tuple[Case, ...] = (
    Case("car", "homogeneous_tv", "Figs 6.7", 30.0,
         "the one law that is practical in MuJoCo (tests/test_physics_runner.py), full 30 s horizon"),
    Case("unicycle", "aicardi", "Fig. 5.4", 8.0,
         "first 8 s, before the robot is at the goal and starts to spin on the contact creep"),
    Case("car_trailer", "astolfi", "testbed IC 1", 2.5,
         "first 2.5 s: at ~3.0 s the saturated steering reaches cos(phi) = 0 (singular) at every timestep"),
    Case("firetruck", "astolfi", "Fig. 6.12", 10.0,
         "bounded (not_converged, final error ~1) over 10 s with the steering rate saturated ~45 % of the time"),
)


def position_deviation(a: RunResult, b: RunResult) -> float:
    """max_k |(x, y)_a(t_k) - (x, y)_b(t_k)| over the rows both runs have (same dt, same t_k)."""
    j = min(len(a.t), len(b.t))
    return float(np.max(np.hypot(*(a.q[:j, :2] - b.q[:j, :2]).T)))


@dataclasses.dataclass
class CaseResult:
    case: Case
    timesteps: tuple[float, ...]
    dev: list[float]                 # deviation from the ideal run, per timestep
    step_error: list[float]          # max |p_h - p_previous h| between successive timesteps (NaN for the first)
    status: list[str]
    t_stop: list[float]
    final_error: list[float]
    seconds: list[float]
    ideal: RunResult = dataclasses.field(repr=False)
    runs: list[RunResult] = dataclasses.field(repr=False, default_factory=list)   # MuJoCo run per timestep

    @property
    def ideal_status(self) -> str:
        return self.ideal.status

    def rel_change(self, i: int) -> float:
        """|dev[i] - dev[i-1]| / dev[i-1]."""
        return abs(self.dev[i] - self.dev[i - 1]) / self.dev[i - 1]

    @property
    def passed(self) -> bool:
        """The criterion on the first halving (0.002 -> 0.001)."""
        return self.rel_change(1) < TOLERANCE


def run_case(case: Case, timesteps=TIMESTEPS[:2]) -> CaseResult:
    """The ideal run and one MuJoCo run per physics timestep (dt fixed at :data:`DT`)."""
    opt = SimOptions(t_final=case.t_final, dt=DT)
    q0 = case.q0()
    ideal = simulate(make_controller(case.law, case.vehicle), q0, options=opt).run(0)
    out = CaseResult(case, tuple(timesteps), [], [], [], [], [], [], ideal)
    previous = None
    for h in timesteps:
        t0 = time.perf_counter()
        r = simulate_physics(make_controller(case.law, case.vehicle), q0, options=opt,
                             physics=PhysicsOptions(timestep=h)).run(0)
        out.seconds.append(time.perf_counter() - t0)
        out.dev.append(position_deviation(r, ideal))
        out.step_error.append(float("nan") if previous is None else position_deviation(r, previous))
        out.status.append(r.status)
        out.t_stop.append(float(r.t_stop))
        out.final_error.append(float(r.metrics["final_error_norm"]))
        out.runs.append(r)
        previous = r
    return out


def format_table(results: list[CaseResult]) -> str:
    hs = results[0].timesteps
    head = ["case", "ideal"] + [f"dev@{h:g}" for h in hs] \
        + [f"change {hs[i - 1]:g}->{hs[i]:g}" for i in range(1, len(hs))] \
        + [f"|p{hs[i]:g}-p{hs[i - 1]:g}|" for i in range(1, len(hs))] + ["status per h", "final err per h", "s"]
    rows = [head]
    for r in results:
        rows.append([r.case.name, r.ideal_status] + [f"{d:.4f}" for d in r.dev]
                    + [f"{100 * r.rel_change(i):.2f} %" for i in range(1, len(hs))]
                    + [f"{e:.2e}" for e in r.step_error[1:]]
                    + ["/".join(f"{s}@{t:g}" if t < r.case.t_final else s
                                for s, t in zip(r.status, r.t_stop, strict=False)),
                       "/".join(f"{e:.3g}" for e in r.final_error), f"{sum(r.seconds):.1f}"])
    widths = [max(len(row[c]) for row in rows) for c in range(len(head))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=False)) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=float, nargs="+", default=list(TIMESTEPS),
                    help="physics timesteps, largest first (default: 0.002 0.001 0.0005)")
    ap.add_argument("--case", nargs="*", default=None, help="vehicles to run (default: all pinned cases)")
    a = ap.parse_args(argv)
    if len(a.timesteps) < 2 or sorted(a.timesteps, reverse=True) != a.timesteps:
        ap.error("give at least two timesteps, largest first")
    cases = [c for c in CASES if a.case is None or c.vehicle in a.case]
    print(f"dt = {DT:g} s, timesteps {', '.join(f'{h:g}' for h in a.timesteps)} s; dev = max |p_mujoco - p_ideal| [m]")
    results = []
    for c in cases:
        results.append(run_case(c, tuple(a.timesteps)))
    print(format_table(results))
    for c in cases:
        print(f"  {c.name}: {c.why}")
    failed = [r for r in results if not r.passed]
    worst = max(results, key=lambda r: r.rel_change(1))
    print(f"verdict: {'PASS' if not failed else 'FAIL'} -- halving the timestep "
          f"{a.timesteps[0]:g} -> {a.timesteps[1]:g} "
          f"changes dev by at most {100 * worst.rel_change(1):.2f} % ({worst.case.name}); "
          f"criterion < {100 * TOLERANCE:g} %"
          + ("" if not failed else f"; over it: {', '.join(r.case.name for r in failed)}"))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
