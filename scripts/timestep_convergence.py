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

Converged rows (issue 11): the baselines that converge in MuJoCo at the defaults
(``nh_mujoco.thesis.converging``: ``aicardi_stop``, ``homogeneous_tv_stop``) from every realisable thesis
IC of each vehicle, 60 s. For every row whose run is ``converged`` at the timesteps compared (position
error <= 0.01 m and every angle error <= 0.01 rad over the final window, from the trajectory), the
script also reports per timestep the final-window largest position error, largest angle error and the
settling time, with the criterion: each changes by <= 10 % or by <= 1e-3 absolute (errors near zero)
when the timestep halves (:func:`nh_mujoco.thesis.converging.converged_change`). Rows not converged
(the four pinned cases above) report the same numbers without that criterion: their residual is not
converged in the timestep (the car's ``homogeneous_tv``: tests/test_timestep_convergence.py).

The models' contact time constant (solref 0.005) must stay >= 2 * timestep (the runner refuses
otherwise); 0.0005 is well inside.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys
import time
from pathlib import Path

import numpy as np

from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import RunResult, SimOptions, simulate
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.thesis import ICS
from nh_mujoco.thesis.converging import BASELINE_LAW, Judged, baseline_ics, converged_change, judge
from nh_mujoco.thesis.converging import HORIZON as BASELINE_HORIZON

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import check_docs  # noqa: E402  (scripts/check_docs.py: the generated-section writer)

DOC = ROOT / "docs" / "physics_performance.md"
DOC_COMMANDS = ("scripts/timestep_convergence.py --no-baselines --write-docs",
                "scripts/timestep_convergence.py --write-docs")
"""The two sections of docs/physics_performance.md §2 (pinned cases; converged rows) the script writes."""

DT = 0.01
RESIDUAL = ("position_error", "angle_error", "settling_time")
"""The numbers of a converged row that must be converged in the timestep (<= 10 % or <= 1e-3 absolute)."""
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
BASELINE_CASES: tuple[Case, ...] = tuple(
    Case(v, law, ic.label, BASELINE_HORIZON, "the vehicle's baseline that converges in MuJoCo at the defaults "
         "(docs/baselines.md), from a realisable thesis IC, 60 s")
    for v, law in BASELINE_LAW.items() for ic in baseline_ics(v))
"""The converged rows: each vehicle's baseline from each realisable thesis (or testbed) IC."""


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
    judged: list[Judged] = dataclasses.field(default_factory=list)   # issue-11 verdict and errors, per timestep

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

    @property
    def converged(self) -> bool:
        """Every run of the row ``converged`` (position and every angle within 0.01 over the final window)."""
        return all(j.verdict == "converged" for j in self.judged)

    def residual_changes(self, i: int) -> dict[str, bool]:
        """Per number of :data:`RESIDUAL`: converged in the timestep from run i-1 to run i (<= 10 % or <= 1e-3)."""
        a, b = self.judged[i - 1], self.judged[i]
        return {k: converged_change(getattr(a, k), getattr(b, k)) for k in RESIDUAL}

    @property
    def residual_passed(self) -> bool:
        """The residual criterion on the first halving; only asked of a converged row (True otherwise)."""
        return not self.converged or all(self.residual_changes(1).values())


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
        out.judged.append(judge(case.vehicle, r.t, r.q, r.status, case.t_final))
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


def _num(x: float, spec: str) -> str:
    return "nan" if x != x else format(x, spec)


def format_residual_table(results: list[CaseResult]) -> str:
    """Per row and timestep: the issue-11 verdict, final-window max position / angle error, settling time,
    and for a converged row whether each is converged in the timestep (<= 10 % or <= 1e-3 per halving)."""
    hs = results[0].timesteps
    head = ["case", "verdict per h", "pos err per h [m]", "angle err per h [rad]", "settling per h [s]"] \
        + [f"criterion {hs[i - 1]:g}->{hs[i]:g}" for i in range(1, len(hs))]
    rows = [head]
    for r in results:
        crit = []
        for i in range(1, len(hs)):
            if not r.converged:
                crit.append("— (not converged)")
            else:
                ch = r.residual_changes(i)
                crit.append("ok" if all(ch.values()) else "FAIL " + ",".join(k for k, v in ch.items() if not v))
        rows.append([r.case.name, "/".join(j.verdict for j in r.judged),
                     "/".join(_num(j.position_error, ".3e") for j in r.judged),
                     "/".join(_num(j.angle_error, ".3e") for j in r.judged),
                     "/".join(_num(j.settling_time, ".2f") for j in r.judged)] + crit)
    widths = [max(len(row[c]) for row in rows) for c in range(len(head))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=False)) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _e(x: float) -> str:
    """1.60e-2 (two decimals, the exponent without its leading zero)."""
    mantissa, exp = f"{x:.2e}".split("e")
    return f"{mantissa}e{int(exp)}"


def _short(label: str) -> str:
    """An IC label as the doc's tables give it: "Figs 6.7/6.16/6.17, chained" -> "Figs 6.7"."""
    return re.split(r"[,/(]", label)[0].strip()


def markdown_table(results: list[CaseResult]) -> str:
    """docs/physics_performance.md §2: the pinned cases' deviations per timestep and the verdict."""
    hs = results[0].timesteps
    head = (["case (law, IC, horizon)", "ideal"] + [f"dev {h:g}" for h in hs]
            + [f"change {hs[i - 1]:g}→{hs[i]:g}" for i in range(1, len(hs))]
            + [f"max\\|p{f'{hs[i]:g}'.lstrip('0')}−p{f'{hs[i - 1]:g}'.lstrip('0')}\\|" for i in range(1, len(hs))]
            + ["status (all h)", "final error per h"])
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in results:
        status = r.status[0] if len(set(r.status)) == 1 else " / ".join(r.status)
        out.append("| " + " | ".join(
            [f"{r.case.vehicle} {r.case.law}, {_short(r.case.ic_label)}, {r.case.t_final:g} s", r.ideal_status]
            + [f"{d:.4f}" for d in r.dev] + [f"{100 * r.rel_change(i):.2f} %" for i in range(1, len(hs))]
            + [_e(e) for e in r.step_error[1:]] + [status, " / ".join(format(e, "#.3g") for e in r.final_error)])
            + " |")
    failed = [r for r in results if not r.passed]
    worst = [max(100 * r.rel_change(i) for r in results) for i in range(1, len(hs))]
    verdict = (f"**Verdict: {'PASS' if not failed else 'FAIL'}.** Halving the timestep changes dev by at most "
               f"{worst[0]:.2f} %" + (f", and the second halving by at most {worst[1]:.2f} %" if len(worst) > 1 else "")
               + ".")
    return "\n".join(out) + "\n\n" + verdict + "\n"


def markdown_residual_table(results: list[CaseResult], indent: str = "   ") -> str:
    """docs/physics_performance.md §2, item 4: the converged rows' final-window errors and settling time per
    timestep, the criterion per halving, and the residual verdict."""
    rows = [r for r in results if r.converged]
    hs = results[0].timesteps
    out = ["| case | position error [m] | angle error [rad] | settling [s] | criterion |", "|---|---|---|---|---|"]
    for r in rows:
        crit = ", ".join("ok" if all(r.residual_changes(i).values()) else
                         "FAIL " + " ".join(k for k, v in r.residual_changes(i).items() if not v)
                         for i in range(1, len(hs)))
        out.append(f"| {r.case.vehicle} {r.case.law}, {_short(r.case.ic_label)} | "
                   + " | ".join(" / ".join(_e(getattr(j, k)) for j in r.judged) for k in RESIDUAL[:2])
                   + f" | {' / '.join(f'{j.settling_time:.2f}' for j in r.judged)} | {crit} |")
    failed = [r for r in rows if not r.residual_passed]
    out += ["", f"**Residual verdict: {'PASS' if not failed else 'FAIL'}, {len(rows) - len(failed)}/{len(rows)}.**"]
    return "\n".join(indent + line if line else "" for line in out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timesteps", type=float, nargs="+", default=list(TIMESTEPS),
                    help="physics timesteps, largest first (default: 0.002 0.001 0.0005)")
    ap.add_argument("--case", nargs="*", default=None, help="vehicles to run (default: all pinned cases)")
    ap.add_argument("--no-baselines", action="store_true", help="skip the converged rows (the 60 s baselines)")
    ap.add_argument("--write-docs", action="store_true",
                    help="rewrite the measured sections of docs/physics_performance.md §2 (default timesteps, all "
                         "cases; with --no-baselines only the pinned cases' table)")
    a = ap.parse_args(argv)
    if a.write_docs and (a.case is not None or a.timesteps != list(TIMESTEPS)):
        ap.error("--write-docs writes the default measurement: all cases at the default timesteps")
    if len(a.timesteps) < 2 or sorted(a.timesteps, reverse=True) != a.timesteps:
        ap.error("give at least two timesteps, largest first")
    pool = CASES if a.no_baselines else CASES + BASELINE_CASES
    cases = [c for c in pool if a.case is None or c.vehicle in a.case]
    print(f"dt = {DT:g} s, timesteps {', '.join(f'{h:g}' for h in a.timesteps)} s; dev = max |p_mujoco - p_ideal| [m]")
    results = []
    for c in cases:
        results.append(run_case(c, tuple(a.timesteps)))
    print(format_table(results))
    for c in cases:
        print(f"  {c.name}: {c.why}")
    print("\nfinal window (last 20 %) and settling, per timestep (issue 11: position <= 0.01 m and every angle "
          "<= 0.01 rad; criterion on a converged row: each number changes by <= 10 % or <= 1e-3 per halving)")
    print(format_residual_table(results))
    converged = [r for r in results if r.converged]
    res_failed = [r for r in converged if not r.residual_passed]
    print(f"residual verdict: {'PASS' if not res_failed else 'FAIL'} -- {len(converged) - len(res_failed)}/"
          f"{len(converged)} converged rows keep position error, angle error and settling time within 10 % "
          f"or 1e-3 from {a.timesteps[0]:g} to {a.timesteps[1]:g}"
          + ("" if not res_failed else f"; over it: {', '.join(r.case.name for r in res_failed)}"))
    failed = [r for r in results if not r.passed]
    worst = max(results, key=lambda r: r.rel_change(1))
    print(f"verdict: {'PASS' if not failed else 'FAIL'} -- halving the timestep "
          f"{a.timesteps[0]:g} -> {a.timesteps[1]:g} "
          f"changes dev by at most {100 * worst.rel_change(1):.2f} % ({worst.case.name}); "
          f"criterion < {100 * TOLERANCE:g} %"
          + ("" if not failed else f"; over it: {', '.join(r.case.name for r in failed)}"))
    if a.write_docs:
        pinned = [r for r in results if r.case in CASES]
        check_docs.write_section(DOC, DOC_COMMANDS[0], markdown_table(pinned))
        if not a.no_baselines:
            check_docs.write_section(DOC, DOC_COMMANDS[1], markdown_residual_table(results))
    return 1 if (failed or res_failed) else 0


if __name__ == "__main__":
    sys.exit(main())
