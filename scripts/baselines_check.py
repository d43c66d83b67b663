"""Does each vehicle's baseline reach `converged` in MuJoCo at the package defaults? (issue 11)

For each vehicle's baseline law (default gains, default servo limits, friction 1) this runs, in MuJoCo
at physics timesteps 0.002 and 0.001 over a 60 s horizon (control period 0.01 s):

* every thesis initial state of the vehicle (``nh_mujoco.thesis.catalogue.ICS``), and
* ``--samples`` (default 20) initial states drawn with a seeded generator (``--seed``, default 0)
  uniformly in the box: x, y in [-1.5, 1.5] m, every heading / hitch / steering angle in
  [-0.5, 0.5] rad (the goal, the chart centre, is the origin).

An initial state the law or MuJoCo refuses (in a singular set of the law's maps, or not realisable by
the MJCF vehicle: steering beyond a servo's ctrlrange, parts colliding) is listed as ``refused`` with
the reason, and counted; it is never dropped silently.

Verdict over the final window (last 20 % of the horizon): ``converged`` when the position error
hypot(x, y) <= 0.01 m AND every angle error (wrapped; headings, hitch angles and steering angles)
<= 0.01 rad at every sample of the window; otherwise the runner's status if it stopped (``diverged``,
``singular``) or ``not_converged``.  Settling time: the first time from which both errors stay within
0.01 to the end.  The converged fraction per vehicle counts the sampled ICs (refused ones count as
not converged).

    python scripts/baselines_check.py              # the full check (a few minutes on one core)
    python scripts/baselines_check.py --quick      # 10 s horizon, 3 samples, timestep 0.002 only
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal.sim import SimOptions
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.thesis import converging
from nh_mujoco.thesis.catalogue import ICS

BASELINES: dict[str, str] = dict(converging.BASELINE_LAW)
"""Vehicle -> its baseline law (registry name)."""
TOL = converging.TOL
BOX_POS = 1.5
BOX_ANGLE = 0.5

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_docs  # noqa: E402  (scripts/check_docs.py: the generated-section writer)

DOC = Path(__file__).resolve().parents[1] / "docs" / "baselines.md"
DOC_COMMAND = "scripts/baselines_check.py --write-docs"


def sample_box(vehicle: str, n: int, seed: int) -> np.ndarray:
    """``n`` states (n, dim) uniform in the documented box around the goal (positions +-1.5, angles +-0.5)."""
    m = get_model(vehicle)
    rng = np.random.default_rng([seed, m.n])
    q = np.zeros((n, m.n))
    for name in m.state_names:
        half = BOX_POS if name in ("x", "y") else BOX_ANGLE
        q[:, m.index(name)] = rng.uniform(-half, half, n)
    return q


@dataclasses.dataclass
class Case:
    label: str
    q0: np.ndarray
    refused: str = ""
    verdict: str = ""
    pos_err: float = float("nan")
    ang_err: float = float("nan")
    settling: float = float("nan")


def screen(law: str, vehicle: str, cases: list[Case], timestep: float) -> None:
    """Mark the cases the law or MuJoCo refuses (one control period each, in MuJoCo)."""
    opt = SimOptions(t_final=0.01, dt=0.01)
    for c in cases:
        try:
            simulate_physics(make_controller(law, vehicle), c.q0, options=opt,
                             physics=PhysicsOptions(timestep=timestep, threads=1))
        except errors.NhMujocoError as exc:
            c.refused = str(exc)


def judge(vehicle: str, t: np.ndarray, q: np.ndarray, status: str, t_final: float) -> tuple[str, float, float, float]:
    """(verdict, max position error, max angle error over the final window, settling time) of one run
    (:func:`nh_mujoco.thesis.converging.judge`, the one definition the tables and pins use)."""
    j = converging.judge(vehicle, t, q, status, t_final)
    return j.verdict, j.position_error, j.angle_error, j.settling_time


def run_vehicle(vehicle: str, timestep: float, t_final: float, samples: int, seed: int,
                thesis: bool = True) -> list[Case]:
    law = BASELINES[vehicle]
    cases = [Case(ic.label, ic.physical()) for ic in ICS if ic.vehicle == vehicle] if thesis else []
    cases += [Case(f"box #{i}", q) for i, q in enumerate(sample_box(vehicle, samples, seed))]
    screen(law, vehicle, cases, timestep)
    live = [c for c in cases if not c.refused]
    if live:
        res = simulate_physics(make_controller(law, vehicle), np.array([c.q0 for c in live]),
                               options=SimOptions(t_final=t_final, dt=0.01),
                               physics=PhysicsOptions(timestep=timestep, threads=1))
        for i, c in enumerate(live):
            c.verdict, c.pos_err, c.ang_err, c.settling = judge(vehicle, res.t, res.q[i], str(res.status[i]), t_final)
    return cases


def fmt(x: float) -> str:
    return "—" if not np.isfinite(x) else f"{x:.3g}"


def _e1(x: float) -> str:
    """2.8e-3 (one decimal, the exponent without its leading zero)."""
    mantissa, exp = f"{x:.1e}".split("e")
    return f"{mantissa}e{int(exp)}"


def markdown_final_window(cases: dict[str, list[Any]]) -> str:
    """docs/baselines.md: the largest final-window errors and the settling range of the converged runs per
    vehicle (``cases``: every run of the vehicle, both timesteps; ``verdict``, ``pos_err``, ``ang_err``,
    ``settling`` as :func:`judge` gives them)."""
    ok = {v: [c for c in cs if c.verdict == "converged"] for v, cs in cases.items()}
    errors = []
    for v in cases:
        worst = max(c.pos_err for c in ok[v])
        errors.append(f"{v} <= {_e1(worst)}" + (" (the tolerance)" if v == "unicycle" else " m"))
    chained = [c.ang_err for v in cases if v != "unicycle" for c in ok[v]]
    settle = [f"{v} {min(c.settling for c in ok[v]):.0f}-{max(c.settling for c in ok[v]):.0f} s" for v in cases]
    text = (f"Final-window errors of the converged runs (seed 0, both timesteps): {'; '.join(errors)}; every angle "
            f"<= {_e1(max(chained))} rad on the chained vehicles (the hold centres the steering). Settling: "
            f"{', '.join(settle)}.")
    return textwrap.fill(text, 104, break_on_hyphens=False) + "\n"


def main(argv: Any = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="10 s horizon, 3 samples, timestep 0.002 only")
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--horizon", type=float, default=60.0)
    ap.add_argument("--vehicles", nargs="*", default=list(BASELINES))
    ap.add_argument("--timesteps", nargs="*", type=float, default=[0.002, 0.001])
    ap.add_argument("--write-docs", action="store_true", help="rewrite the final-window section of docs/baselines.md")
    a = ap.parse_args(argv)
    if a.write_docs and (a.quick or a.samples != 20 or a.seed != 0 or a.horizon != 60.0
                         or a.vehicles != list(BASELINES) or a.timesteps != [0.002, 0.001]):
        ap.error("--write-docs writes the default measurement: no other option")
    every: dict[str, list[Any]] = {v: [] for v in a.vehicles}
    if a.quick:
        a.samples, a.horizon, a.timesteps = 3, 10.0, [0.002]
    print(f"Horizon {a.horizon:g} s, dt 0.01 s, friction 1, default servo limits; final window: last 20 %; "
          f"converged: position error <= {TOL} m and every angle error <= {TOL} rad there. "
          f"Box: x, y in +-{BOX_POS} m, angles in +-{BOX_ANGLE} rad, seed {a.seed}.\n")
    print("| vehicle | law | timestep | IC | q0 | verdict | final-window max pos. error [m] | "
          "final-window max angle error [rad] | settling [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    summary = []
    for vehicle in a.vehicles:
        for ts in a.timesteps:
            t0 = time.time()
            cases = run_vehicle(vehicle, ts, a.horizon, a.samples, a.seed)
            every[vehicle] += [c for c in cases if not c.refused]
            for c in cases:
                q0 = "[" + ", ".join(f"{v:.3g}" for v in c.q0) + "]"
                if c.refused:
                    print(f"| {vehicle} | {BASELINES[vehicle]} | {ts:g} | {c.label} | {q0} | refused: {c.refused} "
                          "| — | — | — |")
                else:
                    print(f"| {vehicle} | {BASELINES[vehicle]} | {ts:g} | {c.label} | {q0} | {c.verdict} | "
                          f"{fmt(c.pos_err)} | {fmt(c.ang_err)} | {fmt(c.settling)} |")
            box = [c for c in cases if c.label.startswith("box")]
            thesis = [c for c in cases if not c.label.startswith("box")]
            n_ok = sum(c.verdict == "converged" for c in box)
            summary.append((vehicle, ts, n_ok, len(box), sum(bool(c.refused) for c in box),
                            sum(c.verdict == "converged" for c in thesis),
                            sum(not c.refused for c in thesis), len(thesis), time.time() - t0))
    print("\n| vehicle | law | timestep | box ICs converged | box ICs refused | realisable thesis ICs converged "
          "| wall [s] |")
    print("|---|---|---|---|---|---|---|")
    for vehicle, ts, n_ok, n_box, n_ref, th_ok, th_live, th_all, wall in summary:
        print(f"| {vehicle} | {BASELINES[vehicle]} | {ts:g} | {n_ok}/{n_box} ({n_ok / max(n_box, 1):.0%}) | {n_ref} "
              f"| {th_ok}/{th_live} (of {th_all}) | {wall:.0f} |")
    if a.write_docs:
        check_docs.write_section(DOC, DOC_COMMAND, markdown_final_window(every))
    return 0


if __name__ == "__main__":
    sys.exit(main())
