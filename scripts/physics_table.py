#!/usr/bin/env python
"""Every law of the truth table on the MuJoCo vehicles, against its ideal run: docs/physics_results.md.

    python scripts/physics_table.py [--out docs/physics_results.md] [--t-final 30] [--dt 0.01]

For each (law, IC) of ``nh_mujoco.thesis.cases()`` on the four vehicles the law runs on the ideal
kinematic model (``nh_mujoco.ideal.simulate``) and on MuJoCo through the servo layer at the default
``ServoLimits`` (``nh_mujoco.physics.runner.simulate_physics``), same horizon and control period.
Per row: both verdicts, the final error norm, the largest position deviation from the ideal run at
equal times, ``max_k |p_mujoco(t_k) - p_ideal(t_k)|`` (the measure of tests/test_physics_runner.py),
the *path gap* (largest distance from a MuJoCo position to the ideal path, which ignores timing),
the fraction of control periods each servo limit acted, and the largest wheel slip speed.

Then three groups that are not the defaults, each marked as such in the table:

* ``remedy``: a remedy that is an explicit gain of the package, off by default (Aicardi's
  ``goal_tolerance``; SSTSMC's ``boundary_layer``, :func:`sstsmc_boundary_layer`);
* ``servo``: a law at non-default servo limits, to answer "is it the limit?" (not a proposal to
  change the defaults).

Whatever the numbers say is the result.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.base import Controller
from nh_mujoco.controllers.sstsmc import SSTSMC
from nh_mujoco.ideal import SimOptions, simulate, verdict_rule
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.servo import ServoLimits
from nh_mujoco.thesis import ICS, ThesisIC, cases
from nh_mujoco.thesis.converging import BASELINE_LAW, NOT_APPLICABLE, TIMESTEPS, baseline_ics, converged_change, judge
from nh_mujoco.thesis.converging import HORIZON as CONVERGING_HORIZON
from nh_mujoco.thesis.converging import TOL as CONVERGING_TOL

VEHICLES = ("unicycle", "car", "car_trailer", "firetruck")
GOAL_TOLERANCE = {"goal_tolerance": 1e-3, "heading_tolerance": 1e-3}
"""Aicardi's remedy as run here: a tenth of the ``converged`` tolerance 1e-2 (see AicardiGains)."""
FAST_STEERING = 30.0
"""Steering and tiller rate [rad/s] of the astolfi what-if rows: 10x the default 3 rad/s."""


# --- SSTSMC's boundary layer (gain boundary_layer, off by default) ----------------------------------

def x1_acceleration_limit(vehicle: str, limits: ServoLimits) -> float:
    """The servo limit on the second derivative of the chained x1: yaw acceleration for the unicycle
    (x1 = theta), the speed acceleration for the others (x1 = x, x' = cos(theta) v)."""
    return limits.yaw_acceleration if vehicle == "unicycle" else limits.acceleration


def sstsmc_boundary_layer(vehicle: str, width: float | None = None) -> Controller:
    """SSTSMC (thesis §6.3) with step 4 ``v1 = -k_return sat(x1 / width)`` instead of the relay
    ``v1 = -k_return sign(x1)`` (gain ``boundary_layer``; Slotine & Li 1991).

    Behind a servo acceleration limit ``a`` the relay is the undamped oscillator
    ``x1'' = -a sign(x1)`` with amplitude ``k_return^2 / (2 a)`` (0.25 m at the defaults).
    ``width = k_return^2 / a`` (default; 0.5 m for k_return = 1, a = 2 m/s^2) is the narrowest layer
    whose linear part ``v1 = -(k_return / width) x1`` never asks more than ``a``:
    ``|v1'| = (k_return / width) |v1| <= k_return^2 / width = a``.
    """
    g = SSTSMC[vehicle].Gains()
    w = g.k_return ** 2 / x1_acceleration_limit(vehicle, ServoLimits()) if width is None else width
    return make_controller("sstsmc", vehicle, gains={"boundary_layer": w})


# --- cases -----------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Case:
    """One row: ``make()`` builds a fresh controller (ideal and MuJoCo each get one)."""

    vehicle: str
    law: str
    ic: ThesisIC
    make: Callable[[], Controller]
    kind: str = "default"            # default | remedy | servo
    setting: str = ""                # what differs from the defaults
    servo: ServoLimits = dataclasses.field(default_factory=ServoLimits)
    t_final: float | None = None     # the row's horizon [s]; None: the table's (--t-final)
    converging: bool = False         # a baseline of the first section (also run at every TIMESTEPS)

    def horizon(self, default: float) -> float:
        return default if self.t_final is None else self.t_final


def default_cases() -> list[Case]:
    return [Case(ic.vehicle, law, ic, lambda law=law, v=ic.vehicle: make_controller(law, v))
            for law, ic in cases() if ic.vehicle in VEHICLES]


def baseline_cases() -> list[Case]:
    """Each vehicle's baseline that converges in MuJoCo at the defaults (nh_mujoco.thesis.converging), from
    its realisable thesis ICs, over its 60 s horizon: default rows of the main table and the first section."""
    return [Case(v, law, ic, lambda law=law, v=v: make_controller(law, v), t_final=CONVERGING_HORIZON, converging=True)
            for v, law in BASELINE_LAW.items() for ic in baseline_ics(v)]


def extra_cases() -> list[Case]:
    out = []
    for ic in ICS:
        v = ic.vehicle
        if v == "unicycle":
            out.append(Case(v, "aicardi", ic, lambda: make_controller("aicardi", "unicycle", gains=GOAL_TOLERANCE),
                            "remedy", "goal_tolerance = heading_tolerance = 1e-3, release_factor 2"))
    for ic in ICS:
        if ic.vehicle in VEHICLES:
            w = SSTSMC[ic.vehicle].Gains().k_return ** 2 / x1_acceleration_limit(ic.vehicle, ServoLimits())
            out.append(Case(ic.vehicle, "sstsmc", ic, lambda v=ic.vehicle: sstsmc_boundary_layer(v), "remedy",
                            f"step 4 v1 = -k sat(x1 / {w:g}) (boundary layer k^2/a)"))
    fast = ServoLimits(steer_rate=FAST_STEERING, tiller_rate=FAST_STEERING)
    for ic in ICS:
        if ic.vehicle in ("car", "car_trailer", "firetruck"):
            out.append(Case(ic.vehicle, "astolfi", ic, lambda v=ic.vehicle: make_controller("astolfi", v), "servo",
                            f"steer_rate = tiller_rate = {FAST_STEERING:g} rad/s", fast))
    for ic in ICS:
        if ic.vehicle == "unicycle":
            out.append(Case("unicycle", "sstsmc", ic, lambda: make_controller("sstsmc", "unicycle"), "servo",
                            "acceleration = 5 m/s^2", ServoLimits(acceleration=5.0)))
    return out


# --- measures ----------------------------------------------------------------------------------------

def path_gap(p: np.ndarray, ref: np.ndarray, chunk: int = 512) -> float:
    """Largest distance from a point of ``p`` (K, 2) to the nearest point of ``ref`` (M, 2)."""
    gap = 0.0
    for i in range(0, len(p), chunk):
        d = np.hypot(p[i:i + chunk, None, 0] - ref[None, :, 0], p[i:i + chunk, None, 1] - ref[None, :, 1])
        gap = max(gap, float(np.max(np.min(d, axis=1))))
    return gap


def run_case(case: Case, t_final: float = 30.0, dt: float = 0.01) -> dict:
    """Ideal and MuJoCo runs of ``case`` (over its own horizon if it has one); a q0 that either refuses is a
    row with the reason.  A ``converging`` case also runs in MuJoCo at every timestep of ``TIMESTEPS``
    (``res["by_timestep"]``: timestep -> (run, Judged), the first section)."""
    t_final = case.horizon(t_final)
    opt = SimOptions(t_final=t_final, dt=dt)
    q0 = case.ic.physical()
    out = dict(case=case, q0=q0)
    try:
        ideal = simulate(case.make(), q0, options=opt).run(0)
    except errors.SingularStateError as exc:
        return dict(out, refused=f"singular at t=0: {exc}")
    out["ideal"] = ideal
    try:
        phys = simulate_physics(case.make(), q0, options=opt, physics=PhysicsOptions(servo=case.servo)).run(0)
    except errors.BadParameterError as exc:
        return dict(out, refused=f"refused by MuJoCo: {exc}")
    out["phys"] = phys
    j = min(len(ideal.t), len(phys.t))
    out["dev"] = float(np.max(np.hypot(*(ideal.q[:j, :2] - phys.q[:j, :2]).T)))
    out["gap"] = path_gap(phys.q[:, :2], ideal.q[:, :2])
    if case.converging:
        by_ts = {}
        for ts in TIMESTEPS:
            r = phys if ts == PhysicsOptions().timestep else simulate_physics(
                case.make(), q0, options=opt, physics=PhysicsOptions(servo=case.servo, timestep=ts)).run(0)
            by_ts[ts] = (r, judge(case.vehicle, r.t, r.q, r.status, t_final))
        out["by_timestep"] = by_ts
    return out


# --- mechanisms (measured; the numbers are in the table and in tests/test_physics_coverage.py) --------

NOTES: dict[tuple[str, str, str], str] = {
    ("unicycle", "aicardi_stop", "default"): (
        "the baseline (first section, docs/baselines.md): Aicardi far from the goal, a turn in place inside "
        "e <= 1e-3 m, then u = 0; final error ~1.4e-3 in the norm, each of position and heading <= 1e-3"),
    ("car", "homogeneous_tv_stop", "default"): (
        "the baseline (first section, docs/baselines.md): homogeneous_tv with an input bound and a goal hold "
        "that catches a pass of x through 0"),
    ("car_trailer", "homogeneous_tv_stop", "default"): "the baseline (first section): as the car, chain one longer",
    ("firetruck", "homogeneous_tv_stop", "default"): "the baseline (first section): as the car, on both chains",
    ("unicycle", "aismc", "default"): "as in the ideal model: cos(theta) = 0 in u2 = y / cos(theta) (5.24)",
    ("unicycle", "sstsmc", "default"): (
        "step 3 asks |v| up to 2.7-8 m/s with |dv/dt| up to 7-11 m/s^2 (ideal run); the speed and "
        "acceleration limits hold v back while the chain frame spins at 1 rad/s, the chain never "
        "reaches switch_tol (no switch in 30 s) and the robot spirals out at 2 m/s"),
    ("unicycle", "aicardi", "default"): (
        "the polar law is singular at e = 0: a lateral displacement d turns alpha = atan2(-y, -x) - theta "
        "by d / e. Fig. 5.4: at e = 4.5e-5 m (t = 11.4 s) the lateral displacement per period grows from "
        "1e-11 m to 3.5e-7 m within 0.2 s (omega alternating +-0.4 rad/s), alpha jumps by O(1) and "
        "omega = k alpha spins the robot in place; afterwards e < 7.1e-4 m over the final window while "
        "the heading error reaches pi (3.14)"),
    ("unicycle", "astolfi", "default"): (
        "the sigma-process divides the chain by x1 = theta -> 0; the ideal run already asks v = 10-23 m/s; "
        "speed-saturated, y cannot follow and v = -K xi grows to 1e10-1e14 m/s: the robot leaves at 2 m/s"),
    ("car", "aismc", "default"): "as in the ideal model (y' = y tan(theta): s -> 0 does not give x -> 0)",
    ("car", "sstsmc", "default"): (
        "step 4 relay v1 = -k sign(x1) behind the 2 m/s^2 acceleration limit: the oscillator "
        "x1'' = -a sign(x1), amplitude k^2 / (2a) = 0.25 m"),
    ("car", "astolfi", "default"): (
        "the ideal run needs |phi| up to 1.08 / 1.43 rad (> steer_range 1.0; 1.43 > the servos' "
        "ctrlrange 1.25) and phi_rate 24 / 32 rad/s (> 3): at the steering limits the sigma-process "
        "blows up (phi_rate asked 1e11-1e12 rad/s), the car stops ~1 m off"),
    ("car", "homogeneous_tv", "default"): (
        "practical, not converged: from Figs 6.7 the error stays 0.007-0.029 through 60 s while the ideal "
        "run decays to 2e-4 (a floor, not analysed further); from Fig. 6.9 the ideal run asks v up to "
        "6.5 m/s (speed limit: 30 % of periods), hence 4.9 m of deviation at equal times"),
    ("car_trailer", "aismc", "default"): "as in the ideal model",
    ("car_trailer", "sstsmc", "default"): "step 4 relay behind the acceleration limit, as the car",
    ("car_trailer", "astolfi", "default"): (
        "the ideal run needs |phi| up to 1.30 rad and phi_rate 105 rad/s; at the steering limits the "
        "chained state leaves the chart (hitch angle) within 3 s"),
    ("firetruck", "sstsmc", "default"): "step 4 relay behind the acceleration limit, as the car",
    ("firetruck", "astolfi", "default"): (
        "steering and tiller at their rate and range limits (82 % / 74 % of periods); the sigma-process "
        "blows up (phi0_rate asked 1e15 rad/s)"),
    ("unicycle", "aicardi", "remedy"): (
        "holds v = omega = 0 from t = 9.1 / 10.2 / 13.1 s; drift after the hold < 4e-6 m and 3e-6 rad "
        "(creep), far inside the release band (2e-3). The deviation from the ideal run is the pure law's: "
        "the ideal run asks v up to 1.3 / 3.7 / 4.6 m/s and omega up to 7.9 rad/s (limits 2 m/s, 4 rad/s)"),
    ("unicycle", "sstsmc", "remedy"): "does not help: step 3 already fails (see the default row)",
    ("car", "sstsmc", "remedy"): (
        "the relay limit cycle is gone; what remains is the chain residual frozen at the switch"),
    ("car_trailer", "sstsmc", "remedy"): "as the car",
    ("firetruck", "sstsmc", "remedy"): "as the car",
    ("car", "astolfi", "servo"): (
        "10x the rate does not help: the range limit and the sigma-process remain, and the steering "
        "position servo no longer follows (max |phi - phi_command| 0.47 rad, 0.016 at 3 rad/s)"),
    ("car_trailer", "astolfi", "servo"): "as the car",
    ("firetruck", "astolfi", "servo"): "as the car",
    ("unicycle", "sstsmc", "servo"): (
        "at 5 m/s^2 (near the torque limit 5.5) Fig. 5.4 (ideal peak |v| 2.7 m/s) becomes practical; "
        "Figs 6.2 / 6.4 (ideal peak |v| 4.3 / 8.0 m/s > the 2 m/s limit) do not: speed and acceleration "
        "limits together break step 3"),
}


SUMMARY = """
## Mechanisms and remedies

- **At the package defaults every vehicle has a law that converges: its baseline** (first section;
  `aicardi_stop`, `homogeneous_tv_stop`, derived in docs/baselines.md, rows marked `[60 s]`). Of the
  other laws, only the car's `homogeneous_tv` reaches practical at the defaults (from both thesis
  ICs); everything else fails in MuJoCo for the mechanisms in the table; the numbers are pinned in
  tests/test_physics_coverage.py and tests/test_physics_runner.py.
- **Unicycle: Aicardi's goal tolerance** (gain of the package, off by default). The published polar law
  is singular at e = 0; in MuJoCo it reaches e ~ 5e-5 m and then spins in place (heading error up to
  pi). With `goal_tolerance = heading_tolerance = 1e-3` (hysteresis, release at 2x) it holds
  v = omega = 0 inside the tolerance and is `converged` from all three thesis ICs (final error
  1.0-1.4e-3, the price of the tolerance: the ideal published law reaches 1e-12).
- **Car, car_trailer, firetruck: SSTSMC with a boundary layer in step 4** (gain `boundary_layer` of
  the package, default 0 = the printed relay): step 4's relay `v1 = -k_return sign(x1)` behind
  the acceleration limit a is the oscillator x1'' = -a sign(x1), amplitude k^2/(2a) = 0.25 m.
  `v1 = -k_return clip(x1 / w, -1, 1)` with w = k_return^2 / a = 0.5 m (the narrowest layer whose linear
  part never asks more than a) removes the limit cycle: `practical` on car (0.040, 0.059), car_trailer
  (testbed ICs: 0.072, 0.043) and firetruck (Fig. 6.12: 0.045).
- **Astolfi at 30 rad/s of steering rate** (10x the default): still `not_converged` on car (1.01, 1.38),
  car_trailer (2.18, 2.45) and firetruck (1.11). The ideal runs need |phi| up to 1.08-1.43 rad, beyond
  the steering range 1.0 (and 1.43 beyond the servos' ctrlrange 1.25), so the rate is not the only
  limit; and the model's steering position servo does not follow 30 rad/s (max |phi - phi_command|
  0.47 rad against 0.016 at 3 rad/s): lock to lock in 0.07 s is not plausible for this vehicle either.
- **Firetruck, Fig. 6.14**: its q0 needs the tiller at -1.283 rad, beyond the tiller servo's ctrlrange
  (1.25): the IC cannot be realised in MuJoCo, whatever the law.
- **Unicycle SSTSMC**: fails in step 3 (speed and acceleration limits); the boundary layer does not help.
"""


# --- table --------------------------------------------------------------------------------------------

def _fmt(x, spec=".3g"):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _cell(s: str) -> str:
    return s.replace("|", "\\|")


def row(res: dict) -> str:
    c: Case = res["case"]
    label = f"{c.ic.label}"
    law = c.law if c.kind == "default" else f"{c.law} [{c.kind}: {c.setting}]"
    if c.t_final is not None:
        law = f"{law} [{c.t_final:g} s]"
    if "phys" not in res:
        ideal = res.get("ideal")
        istat = f"{ideal.status} {_fmt(ideal.metrics['final_error_norm'])}" if ideal is not None else "—"
        return (f"| {c.vehicle} | {law} | {label} | {istat} | — | — | — | — | — | — | — | — | "
                f"{_cell(res['refused'])} |")
    i, p = res["ideal"], res["phys"]
    m = p.metrics
    sat = ", ".join(f"{k} {v:.2f}" for k, v in m["saturation_fraction"].items() if v > 0) or "none"
    slip = max(m["max_slip_speed"].values())
    note = NOTES.get((c.vehicle, c.law, c.kind), "")
    if p.status in ("singular", "diverged"):
        note = f"{p.stop_reason}. {note}" if note else p.stop_reason
    return (f"| {c.vehicle} | {law} | {label} | {i.status} {_fmt(i.metrics['final_error_norm'])} | "
            f"**{p.status}** | {_fmt(m['final_error_norm'])} | {_fmt(m['final_window_max_error'])} | "
            f"{_fmt(m['settling_time'], '.2f')} | {_fmt(res['dev'])} | {_fmt(res['gap'])} | {sat} | "
            f"{_fmt(slip)} | {_cell(note)} |")


HEADER = ("| vehicle | law [setting] | IC | ideal: status, final ‖q−q*‖ | MuJoCo status | final ‖q−q*‖ | "
          "final-window max | settling [s] | max ‖Δp(t)‖ vs ideal [m] | path gap [m] | "
          "saturation (fraction of periods) | max slip [m/s] | mechanism |")


def coverage(results: list[dict]) -> list[str]:
    """Per vehicle: the rows reaching converged / practical in MuJoCo, by kind."""
    lines = []
    for v in VEHICLES:
        hits = {}
        for r in results:
            c = r["case"]
            if c.vehicle == v and "phys" in r and r["phys"].status in ("converged", "practical"):
                hits.setdefault(c.kind, []).append(
                    f"{c.law} from {c.ic.label} ({r['phys'].status}, {_fmt(r['phys'].metrics['final_error_norm'])})")
        parts = [f"{kind}: " + "; ".join(h) for kind, h in hits.items()] or ["none"]
        lines.append(f"- **{v}** — " + " — ".join(parts))
    return lines


def _load_baselines_check():
    """scripts/baselines_check.py (the sampled-box check), loaded by path: a script, not a module."""
    import importlib.util
    path = Path(__file__).resolve().parent / "baselines_check.py"
    spec = importlib.util.spec_from_file_location("baselines_check", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def box_check(samples: int = 20, seed: int = 0) -> dict[tuple[str, float], tuple[int, int, int]]:
    """(vehicle, timestep) -> (converged, sampled, refused) of the baseline from ``samples`` ICs of the box of
    scripts/baselines_check.py (positions +-1.5 m, angles +-0.5 rad, seed ``seed``), 60 s, batched."""
    bc = _load_baselines_check()
    out = {}
    for v in BASELINE_LAW:
        for ts in TIMESTEPS:
            cs = bc.run_vehicle(v, ts, CONVERGING_HORIZON, samples, seed, thesis=False)
            out[(v, ts)] = (sum(c.verdict == "converged" for c in cs), len(cs), sum(bool(c.refused) for c in cs))
    return out


def _ts_cells(by_ts: dict, get, spec: str) -> list[str]:
    return [_fmt(get(by_ts[ts][1]), spec) for ts in TIMESTEPS]


def converging_section(results: list[dict], box: dict | None, box_seed: int = 0) -> list[str]:
    """The first section: per vehicle its baseline, from every realisable thesis IC, at every timestep of
    TIMESTEPS, judged from the trajectories (nh_mujoco.thesis.converging.judge)."""
    ts_names = " / ".join(f"{ts:g}" for ts in TIMESTEPS)
    rows = [r for r in results if r["case"].converging]
    lines = [
        "## What converges in MuJoCo at the defaults",
        "",
        f"Per vehicle its baseline (docs/baselines.md) at default gains, the default `ServoLimits`, friction 1, "
        f"horizon {CONVERGING_HORIZON:g} s, dt = 0.01 s, at MuJoCo timesteps {ts_names} s (cells: one value per "
        f"timestep, in that order). `converged` here: position error hypot(x, y) <= {CONVERGING_TOL:g} m **and** "
        f"every angle error (wrapped; headings, hitch and steering angles) <= {CONVERGING_TOL:g} rad at every "
        "sample of the final window (last 20 %), both computed from the trajectory "
        "(`nh_mujoco.thesis.converging.judge`); settling: the first time from which both stay within the "
        f"bound. Timestep criterion (scripts/timestep_convergence.py): {TIMESTEPS[0]:g} -> {TIMESTEPS[1]:g} "
        "changes each number by <= 10 % or <= 1e-3 absolute.",
        "",
        "| vehicle | law | IC | status | final-window max position error [m] | final-window max angle error [rad] | "
        "settling [s] | converged in the timestep |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        c: Case = r["case"]
        if "by_timestep" not in r:
            lines.append(f"| {c.vehicle} | `{c.law}` | {c.ic.label} | refused: {_cell(r['refused'])} | — | — | — | — |")
            continue
        by = r["by_timestep"]
        js = [by[ts][1] for ts in TIMESTEPS]
        ok = all(converged_change(getattr(js[0], k), getattr(js[1], k))
                 for k in ("position_error", "angle_error", "settling_time"))
        lines.append(
            f"| {c.vehicle} | `{c.law}` | {c.ic.label} | " + " / ".join(f"**{j.verdict}**" for j in js) + " | "
            + " / ".join(_ts_cells(by, lambda j: j.position_error, ".2e")) + " | "
            + " / ".join(_ts_cells(by, lambda j: j.angle_error, ".2e")) + " | "
            + " / ".join(_ts_cells(by, lambda j: j.settling_time, ".2f")) + f" | {'yes' if ok else 'no'} |")
    lines += ["", "Per vehicle:", ""]
    for v, law in BASELINE_LAW.items():
        vr = [r for r in rows if r["case"].vehicle == v]
        n_ok = {ts: sum("by_timestep" in r and r["by_timestep"][ts][1].verdict == "converged" for r in vr)
                for ts in TIMESTEPS}
        th = ", ".join(f"{n_ok[ts]}/{len(vr)} at {ts:g}" for ts in TIMESTEPS)
        na = "; ".join(f"{lab}: {why}" for (vv, lab), why in NOT_APPLICABLE.items() if vv == v)
        cell = f"* {v}, `{law}`: realisable thesis ICs converged {th}"
        if box is not None:
            cell += "; sampled box ICs (seed " + str(box_seed) + ") converged " + ", ".join(
                f"{box[(v, ts)][0]}/{box[(v, ts)][1]} at {ts:g}" + (f" ({box[(v, ts)][2]} refused)" if box[(v, ts)][2]
                                                                    else "") for ts in TIMESTEPS)
        cell += f". Not applicable: {_cell(na)}." if na else "."
        lines.append(cell)
    if box is not None:
        lines += ["", "Box: x, y uniform in +-1.5 m, every heading, hitch and steering angle in +-0.5 rad around the "
                  "goal (scripts/baselines_check.py, which lists every box IC)."]
    else:
        lines += ["", "(Sampled box ICs not run this time: `--no-box`; see scripts/baselines_check.py.)"]
    return lines


def render(results: list[dict], t_final: float, dt: float, seconds: float, box: dict | None = None,
           box_seed: int = 0) -> str:
    """The Markdown of docs/physics_results.md."""
    lines = [
        "# The laws in MuJoCo: physics against the ideal model",
        "",
        "Generated by `python scripts/physics_table.py` (do not edit by hand).",
        "",
        *converging_section(results, box, box_seed),
        "",
        "## Every law in MuJoCo against its ideal run",
        "",
        f"Horizon {t_final:g} s, control period dt = {dt:g} s (rows marked `[60 s]`: a 60 s horizon, the "
        "baselines of the first section); MuJoCo timestep 0.002 s (implicitfast), friction 1.0, no noise, "
        "no latency; the servo layer at the default `ServoLimits` (speed 2 m/s, acceleration 2 m/s^2, yaw "
        "rate 4 rad/s, yaw acceleration 8 rad/s^2, steering range 1.0 rad and rate 3 rad/s, tiller 1.15 rad "
        "and 3 rad/s) unless the law column says otherwise. Verdicts as docs/thesis_results.md "
        f"({verdict_rule()}). "
        "ICs from `nh_mujoco/thesis/catalogue.py`; the car_trailer's only thesis IC (Fig. 5.8) lies "
        "outside every chained-form domain, so its rows use the two testbed ICs (not in the thesis). "
        "max ‖Δp(t)‖: largest distance between the MuJoCo and the ideal (x, y) at equal times; path gap: "
        "largest distance from a MuJoCo position to the ideal path (timing removed). Saturation: fraction "
        "of control periods in which a servo limit acted.",
        "",
        "Rows marked `[remedy: …]` use a gain of the package that is off by default; `[servo: …]` "
        "non-default servo limits (a diagnosis, not a proposal to change the defaults).",
        "",
        HEADER,
        "|" + "---|" * 13,
        *[row(r) for r in results],
        "",
        "## Which vehicle has a law that reaches `converged` or `practical` in MuJoCo",
        "",
        *coverage(results),
        "",
        SUMMARY.strip(),
        "",
        f"({len(results)} cases, {seconds:.0f} s.)",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/physics_results.md")
    ap.add_argument("--t-final", type=float, default=30.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--no-box", action="store_true", help="skip the sampled box ICs of the first section")
    ap.add_argument("--box-seed", type=int, default=0)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    results = []
    for case in default_cases() + baseline_cases() + extra_cases():
        results.append(run_case(case, a.t_final, a.dt))
        st = results[-1]["phys"].status if "phys" in results[-1] else "refused"
        print(f"{case.vehicle:12s} {case.law:15s} {case.kind:9s} {case.ic.label[:30]:30s} {st}", file=sys.stderr)
    box = None if a.no_box else box_check(seed=a.box_seed)
    text = render(results, a.t_final, a.dt, time.perf_counter() - t0, box, a.box_seed)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text)
    print(f"wrote {a.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
