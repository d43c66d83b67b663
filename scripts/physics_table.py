#!/usr/bin/env python
"""Every law of the truth table on the MuJoCo vehicles, against its ideal run: docs/physics_results.md.

    python scripts/physics_table.py [--out docs/physics_results.md] [--t-final 30] [--dt 0.01]

For each (law, IC) of ``nh_mujoco.thesis.cases()`` on the four vehicles the law runs on the ideal
kinematic model (``nh_mujoco.ideal.simulate``) and on MuJoCo through the servo layer at the default
``ServoLimits`` (``nh_mujoco.physics.runner.simulate_physics``), same horizon and control period.
Per row: both verdicts, the final error norm, the largest position deviation from the ideal run at
equal times, ``max_k |p_mujoco(t_k) - p_ideal(t_k)|`` (the measure of tests/test_physics_runner.py),
the *path gap* (largest distance from a MuJoCo position to the ideal path, which ignores timing),
the fraction of control periods each servo limit acted, and the largest wheel slip speed.  Every deviation
carries the span over which both runs exist (*compared until*), marked when it is under
:data:`SHORT_FRACTION` of the horizon; rows that end ``practical`` or ``converged`` are run again at
:data:`FINE_TIMESTEP` and their final errors printed to the digits both timesteps share
(:func:`converged_number`); every number of the mechanism notes and the summary is formatted from the
rows (:data:`NOTE_TEXT`, :func:`summary`), and the header names the MuJoCo and numpy versions.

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
from nh_mujoco.kinematics.base import wrap_angle
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.runs import versions
from nh_mujoco.servo import ServoLimits
from nh_mujoco.thesis import ICS, ThesisIC, cases
from nh_mujoco.thesis.converging import BASELINE_LAW, NOT_APPLICABLE, TIMESTEPS, baseline_ics, converged_change, judge
from nh_mujoco.thesis.converging import DT as CONVERGING_DT
from nh_mujoco.thesis.converging import HORIZON as CONVERGING_HORIZON
from nh_mujoco.thesis.converging import TOL as CONVERGING_TOL
from nh_mujoco.thesis.converging import WINDOW as CONVERGING_WINDOW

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
    out = dict(case=case, q0=q0, horizon=t_final)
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
    out["compared_until"] = float(ideal.t[j - 1])
    out["gap"] = path_gap(phys.q[:, :2], ideal.q[:, :2])
    if case.converging:
        by_ts = {}
        for ts in TIMESTEPS:
            r = phys if ts == PhysicsOptions().timestep else simulate_physics(
                case.make(), q0, options=opt, physics=PhysicsOptions(servo=case.servo, timestep=ts)).run(0)
            by_ts[ts] = (r, judge(case.vehicle, r.t, r.q, r.status, t_final))
        out["by_timestep"] = by_ts
        out["fine"] = by_ts[FINE_TIMESTEP][0]
    elif phys.status in DIGITS_CHECKED:
        out["fine"] = simulate_physics(case.make(), q0, options=opt,
                                       physics=PhysicsOptions(servo=case.servo, timestep=FINE_TIMESTEP)).run(0)
    return out


# --- digits that survive halving the timestep ------------------------------------------------------

FINE_TIMESTEP = TIMESTEPS[1]
"""The halved MuJoCo timestep [s] at which the rows of :data:`DIGITS_CHECKED` are run again."""
DIGITS_CHECKED = ("converged", "practical")
"""MuJoCo statuses whose final-error digits are checked against the halved timestep (where the digits matter)."""
SHORT_FRACTION = 0.1
"""A deviation compared over less than this fraction of the horizon is marked as such."""


MOST_DIGITS = 3
"""The most significant digits a final error is printed with."""
SPREAD_DIGITS = 2
"""Digits of a final error printed with its range over both timesteps (when not even its first digit survives)."""


def agreed_digits(a: float, b: float, most: int = MOST_DIGITS) -> int:
    """The most significant digits (<= ``most``) of ``a`` within half a unit of which ``b`` lies (0: none)."""
    if a == 0 or not (math.isfinite(a) and math.isfinite(b)):
        return most if a == b else 0
    lead = math.floor(math.log10(abs(a)))
    for n in range(most, 0, -1):
        if abs(a - b) <= 0.5 * 10.0 ** (lead - n + 1):
            return n
    return 0


def converged_number(a: float | None, b: float | None) -> str:
    """``a`` (default timestep) to the digits it shares with ``b`` (halved timestep), or, when not even the first
    survives, ``a`` to two digits with the range over both timesteps: ``0.025 (0.015–0.025)``."""
    if a is None or b is None or not math.isfinite(a):
        return _fmt(a)
    n = agreed_digits(a, b)
    if n:
        return format(a, f"#.{n}g").rstrip(".")
    d = f"#.{SPREAD_DIGITS}g"
    return f"{a:{d}} ({min(a, b):{d}}–{max(a, b):{d}})"


def metric_cell(res: dict, key: str) -> str:
    """A final-error cell of the main table: precision from the halved timestep where the row was run at it."""
    a = res["phys"].metrics[key]
    fine = res.get("fine")
    return converged_number(a, fine.metrics[key]) if fine is not None else _fmt(a)


def deviation_cell(res: dict) -> str:
    """``max ‖Δp(t)‖``, marked when both runs exist over less than :data:`SHORT_FRACTION` of the horizon."""
    horizon = res["case"].horizon(30.0) if res.get("horizon") is None else res["horizon"]
    until = res["compared_until"]
    text = _fmt(res["dev"])
    if until < SHORT_FRACTION * horizon:
        text += f" ({until:g} s of {horizon:g} s: < {100 * SHORT_FRACTION:g} %)"
    return text


# --- mechanisms: prose whose every number is measured from the rows it describes ---------------------

Results = list[dict]
"""The run rows of :func:`run_case` (each a dict with ``case`` and, when run, ``ideal`` / ``phys``)."""


def group(results: Results, vehicle: str, law: str, kind: str) -> Results:
    """The rows of one (vehicle, law, kind) that ran in MuJoCo, in table order."""
    key = (vehicle, law, kind)
    return [r for r in results if "phys" in r and (r["case"].vehicle, r["case"].law, r["case"].kind) == key]


def _column(run, name: str) -> np.ndarray:
    """A state or (commanded) input of ``run`` by name."""
    m = run.model
    return m.get(run.q, name) if name in m.state_names else run.u[:, m.input_names.index(name)]


def steering_name(run) -> str:
    """The (front) steering angle's state name: ``phi``, or the firetruck's ``phi0``."""
    return "phi" if "phi" in run.model.state_names else "phi0"


def peak(run, name: str) -> float:
    """``max |name|`` over a run (a state or a commanded input), NaN ignored."""
    return float(np.nanmax(np.abs(_column(run, name))))


def peak_rate(run, name: str) -> float:
    """``max |d name / dt|`` of a commanded input over a run (finite differences per control period)."""
    return float(np.nanmax(np.abs(np.diff(_column(run, name)) / np.diff(run.t))))


def final_window(run, name: str, frac: float = 0.2) -> np.ndarray:
    """``name`` over the final ``frac`` of the run (angles as they are: the goal is 0)."""
    sel = run.t >= run.t[-1] - frac * (run.t[-1] - run.t[0]) - 1e-12
    return _column(run, name)[sel]


def each(rows: Results, get: Callable[[dict], float], spec: str = ".2g") -> str:
    """One value per row, in table order: ``a / b / c``."""
    return " / ".join(_fmt(get(r), spec) for r in rows)


def spread(values: list[float], spec: str = ".2g") -> str:
    """``lo-hi`` of ``values`` (one number when both print alike)."""
    lo, hi = _fmt(min(values), spec), _fmt(max(values), spec)
    return lo if lo == hi else f"{lo}-{hi}"


def sat(r: dict, limit: str) -> float:
    return float(r["phys"].metrics["saturation_fraction"].get(limit, 0.0))


def switch_text(rows: Results) -> str:
    """When the MuJoCo runs switched from step 3 to step 4 (SSTSMC), or that they never did."""
    sw = [r["phys"].metrics.get("phase_switch_time") for r in rows]
    if all(s is None or not math.isfinite(s) for s in sw):
        return f"no switch in {_fmt(max(r['horizon'] for r in rows), 'g')} s"
    return "switch at " + " / ".join("never" if s is None or not math.isfinite(s) else f"{s:.3g} s" for s in sw)


def relay_amplitude(vehicle: str, limits: ServoLimits) -> float:
    """Amplitude ``k_return^2 / (2 a)`` of the relay oscillator ``x1'' = -a sign(x1)`` of SSTSMC's step 4."""
    return SSTSMC[vehicle].Gains().k_return ** 2 / (2.0 * x1_acceleration_limit(vehicle, limits))


def steering_lag(r: dict) -> float:
    """``max |phi - phi_command|`` of a MuJoCo run [rad]: how far the steering position servo lags."""
    p = r["phys"]
    return float(np.nanmax(np.abs(p.model.get(p.q, "phi") - p.extra["phi_command"])))


def held_drift(r: dict) -> tuple[float, float]:
    """Largest position and heading change of a MuJoCo run after Aicardi's goal hold began [m, rad]."""
    p = r["phys"]
    held = p.t >= p.metrics["goal_reached_time"]
    if not held.any():
        return math.nan, math.nan
    xy = np.hypot(p.q[held, 0] - p.q[held, 0][0], p.q[held, 1] - p.q[held, 1][0])
    return float(np.max(xy)), float(np.ptp(p.model.get(p.q[held], "theta")))


def finals(rows: Results) -> list[float]:
    """The final error norms of the MuJoCo runs of ``rows``."""
    return [r["phys"].metrics["final_error_norm"] for r in rows]


def closest_approach(r: dict) -> float:
    """The smallest distance to the goal position of a MuJoCo run [m]."""
    return float(np.min(np.hypot(r["phys"].q[:, 0], r["phys"].q[:, 1])))


def heading_final_window(r: dict) -> float:
    """The largest heading error (wrapped) of a MuJoCo run over its final window [rad]."""
    return float(np.max(np.abs(wrap_angle(final_window(r["phys"], "theta")))))


def _aicardi_stop_note(rows: Results) -> str:
    g = make_controller("aicardi_stop", "unicycle").gains
    return ("the baseline (first section, docs/baselines.md): Aicardi far from the goal, a turn in place inside "
            f"e <= {g.goal_tolerance:g} m, then u = 0; final error {spread(finals(rows))} "
            "in the norm")


def _unicycle_sstsmc_note(rows: Results) -> str:
    lim = ServoLimits()
    return (f"step 3 asks |v| up to {spread([peak(r['ideal'], 'v') for r in rows])} m/s with |dv/dt| up to "
            f"{spread([peak_rate(r['ideal'], 'v') for r in rows])} m/s^2 (ideal run); the speed and acceleration "
            f"limits ({lim.speed:g} m/s, {lim.acceleration:g} m/s^2) hold v back while the chain frame turns at the "
            f"law's unit rate, the chain reaches switch_tol late or never ({switch_text(rows)}) and the robot "
            "spirals out at the speed limit")


def _unicycle_aicardi_note(rows: Results) -> str:
    e = [closest_approach(r) for r in rows]
    e_fw = [float(np.max(np.hypot(final_window(r["phys"], "x"), final_window(r["phys"], "y")))) for r in rows]
    th = [heading_final_window(r) for r in rows]
    return ("the polar law is singular at e = 0: a lateral displacement d turns alpha = atan2(-y, -x) - theta by "
            f"d / e. Closest approach e = {' / '.join(f'{v:.2g}' for v in e)} m; there alpha jumps by O(1) and "
            "omega = k alpha spins the robot in place (the onset is pinned in tests/test_physics_coverage.py); "
            f"over the final window e <= {' / '.join(f'{v:.2g}' for v in e_fw)} m while the heading error reaches "
            f"{' / '.join(f'{v:.3g}' for v in th)} rad")


def _unicycle_astolfi_note(rows: Results) -> str:
    return ("the sigma-process divides the chain by x1 = theta -> 0; the ideal run already asks "
            f"v = {spread([peak(r['ideal'], 'v') for r in rows])} m/s; speed-saturated, y cannot follow and v = -K xi "
            f"grows to {spread([peak(r['phys'], 'v') for r in rows], '.0e')} m/s (commanded): the robot leaves at "
            f"{ServoLimits().speed:g} m/s")


def _relay_note(rows: Results) -> str:
    v = rows[0]["case"].vehicle
    lim = ServoLimits()
    return (f"step 4 relay v1 = -k sign(x1) behind the {x1_acceleration_limit(v, lim):g} m/s^2 acceleration limit: the "
            f"oscillator x1'' = -a sign(x1), amplitude k^2 / (2a) = {relay_amplitude(v, lim):g} m")


def _car_astolfi_note(rows: Results) -> str:
    lim = ServoLimits()
    return (f"the ideal run needs |phi| up to {each(rows, lambda r: peak(r['ideal'], 'phi'), '.3g')} rad "
            f"(> steer_range {lim.steer_range:g}) and phi_rate {each(rows, lambda r: peak(r['ideal'], 'phi_rate'))} "
            "rad/s "
            f"(> {lim.steer_rate:g}): at the steering limits the sigma-process blows up (phi_rate asked "
            f"{spread([peak(r['phys'], 'phi_rate') for r in rows], '.0e')} rad/s), the car stops "
            f"{spread([r['phys'].metrics['final_error_norm'] for r in rows])} off")


def _homogeneous_tv_note(rows: Results) -> str:
    first, second = rows[0], rows[-1]
    return (f"{first['phys'].status} / {second['phys'].status}: from {first['case'].ic.label} the ideal run ends at "
            f"{_fmt(first['ideal'].metrics['final_error_norm'], '.1g')} while MuJoCo's final-window max is "
            f"{_fmt(first['phys'].metrics['final_window_max_error'], '.2g')} (a floor, not analysed further); "
            f"from {second['case'].ic.label} the ideal run asks v up to "
            f"{peak(second['ideal'], 'v'):.2g} m/s (speed limit: {100 * sat(second, 'speed'):.0f} % of periods), "
            f"hence {second['dev']:.2g} m of deviation at equal times")


def finished(rows: Results) -> Results:
    """The rows whose ideal run lasted the horizon (not singular or diverged): their peaks are the law's asks."""
    return [r for r in rows if r["ideal"].status not in ("singular", "diverged")] or rows


def _trailer_astolfi_note(rows: Results) -> str:
    ok = finished(rows)
    stops = [r["phys"].t_stop for r in rows if r["phys"].status == "singular"]
    leave = f"; at the steering limits the chained state leaves the chart at t = {spread(stops)} s" if stops else ""
    return (f"the ideal run from {', '.join(r['case'].ic.label for r in ok)} needs |phi| up to "
            f"{spread([peak(r['ideal'], 'phi') for r in ok], '.3g')} rad and phi_rate "
            f"{spread([peak(r['ideal'], 'phi_rate') for r in ok], '.3g')} rad/s{leave}")


def _firetruck_astolfi_note(rows: Results) -> str:
    return ("steering and tiller at their rate and range limits (steer_rate "
            f"{each(rows, lambda r: 100 * sat(r, 'steer_rate'), '.0f')} %, "
            f"tiller_rate {each(rows, lambda r: 100 * sat(r, 'tiller_rate'), '.0f')} % of periods); the sigma-process "
            f"blows up (phi0_rate asked {spread([peak(r['phys'], 'phi0_rate') for r in rows], '.0e')} rad/s)")


def _aicardi_remedy_note(rows: Results) -> str:
    g = make_controller("aicardi", "unicycle", gains=GOAL_TOLERANCE).gains
    lim = ServoLimits()
    drift = [held_drift(r) for r in rows] + [(0.0, 0.0)]
    return (f"holds v = omega = 0 from t = {each(rows, lambda r: r['phys'].metrics['goal_reached_time'], '.3g')} s; "
            f"drift after the hold <= {np.nanmax([d[0] for d in drift]):.1g} m and "
            f"{np.nanmax([d[1] for d in drift]):.1g} rad (creep), far "
            f"inside the release band ({g.release_factor * g.goal_tolerance:g}). The deviation from the ideal run is "
            "the "
            f"pure law's: the ideal run asks v up to {each(rows, lambda r: peak(r['ideal'], 'v'))} m/s and omega up to "
            f"{max(peak(r['ideal'], 'omega') for r in rows):.2g} rad/s (limits {lim.speed:g} m/s, "
            f"{lim.yaw_rate:g} rad/s)")


def _astolfi_fast_note(rows: Results, results: Results) -> str:
    slow = group(results, "car", "astolfi", "default")
    return (f"{FAST_STEERING / ServoLimits().steer_rate:g}x the rate does not help: the range limit and the "
            "sigma-process "
            "remain, and the steering position servo no longer follows (max |phi - phi_command| "
            f"{spread([steering_lag(r) for r in rows])} rad, {spread([steering_lag(r) for r in slow])} at "
            f"{ServoLimits().steer_rate:g} rad/s)")


def _unicycle_sstsmc_servo_note(rows: Results) -> str:
    ok = [r for r in rows if r["phys"].status in ("converged", "practical")]
    bad = [r for r in rows if r not in ok]
    a = rows[0]["case"].servo.acceleration

    def named(rs: Results) -> str:
        return ", ".join(f"{r['case'].ic.label} (ideal peak |v| {peak(r['ideal'], 'v'):.2g} m/s)" for r in rs) or "none"
    return (f"at {a:g} m/s^2: {named(ok)} reach{'es' if len(ok) == 1 else ''} practical or better; {named(bad)} "
            f"do not (speed limit {ServoLimits().speed:g} m/s): speed and acceleration limits together break step 3")


NOTE_TEXT: dict[tuple[str, str, str], Callable[[Results], str]] = {
    ("unicycle", "aicardi_stop", "default"): _aicardi_stop_note,
    ("car", "homogeneous_tv_stop", "default"): lambda rows: (
        "the baseline (first section, docs/baselines.md): homogeneous_tv with an input bound and a goal hold "
        "that catches a pass of x through 0"),
    ("car_trailer", "homogeneous_tv_stop", "default"): lambda rows: (
        "the baseline (first section): as the car, chain one longer"),
    ("firetruck", "homogeneous_tv_stop", "default"): lambda rows: (
        "the baseline (first section): as the car, on both chains"),
    ("unicycle", "aismc", "default"): lambda rows: (
        "as in the ideal model: cos(theta) = 0 in u2 = y / cos(theta) (5.24)"),
    ("unicycle", "sstsmc", "default"): _unicycle_sstsmc_note,
    ("unicycle", "aicardi", "default"): _unicycle_aicardi_note,
    ("unicycle", "astolfi", "default"): _unicycle_astolfi_note,
    ("car", "aismc", "default"): lambda rows: "as in the ideal model (y' = y tan(theta): s -> 0 does not give x -> 0)",
    ("car", "sstsmc", "default"): _relay_note,
    ("car", "astolfi", "default"): _car_astolfi_note,
    ("car", "homogeneous_tv", "default"): _homogeneous_tv_note,
    ("car_trailer", "aismc", "default"): lambda rows: "as in the ideal model",
    ("car_trailer", "sstsmc", "default"): lambda rows: _relay_note(rows) + ", as the car",
    ("car_trailer", "astolfi", "default"): _trailer_astolfi_note,
    ("firetruck", "sstsmc", "default"): lambda rows: _relay_note(rows) + ", as the car",
    ("firetruck", "astolfi", "default"): _firetruck_astolfi_note,
    ("unicycle", "aicardi", "remedy"): _aicardi_remedy_note,
    ("unicycle", "sstsmc", "remedy"): lambda rows: "does not help: step 3 already fails (see the default row)",
    ("car", "sstsmc", "remedy"): lambda rows: (
        "the relay limit cycle is gone; what remains is the chain residual frozen at the switch"),
    ("car_trailer", "sstsmc", "remedy"): lambda rows: "as the car",
    ("firetruck", "sstsmc", "remedy"): lambda rows: "as the car",
    ("unicycle", "sstsmc", "servo"): _unicycle_sstsmc_servo_note,
}
"""The mechanism of each (vehicle, law, kind), a function of that group's rows: every number measured."""

NOTE_WITH_ALL: dict[tuple[str, str, str], Callable[[Results, Results], str]] = {
    ("car", "astolfi", "servo"): _astolfi_fast_note,
    ("car_trailer", "astolfi", "servo"): lambda rows, results: "as the car",
    ("firetruck", "astolfi", "servo"): lambda rows, results: "as the car",
}
"""Mechanisms that compare a group with another group's rows (all rows passed too)."""


def notes(results: Results) -> dict[tuple[str, str, str], str]:
    """The mechanism text of every (vehicle, law, kind) that has MuJoCo rows."""
    out = {}
    for key, fn in NOTE_TEXT.items():
        rows = group(results, *key)
        if rows:
            out[key] = fn(rows)
    for key, fn2 in NOTE_WITH_ALL.items():
        rows = group(results, *key)
        if rows:
            out[key] = fn2(rows, results)
    return out


def final_of(results: Results, vehicle: str, law: str, kind: str) -> str:
    """The final errors of a group's MuJoCo rows as their cells print them, in table order: ``a, b``."""
    return ", ".join(metric_cell(r, "final_error_norm") for r in group(results, vehicle, law, kind))


def ic_needs(results: Results, vehicle: str, ic_label_start: str, state: str) -> float:
    """The value of ``state`` in the q0 of a thesis IC (e.g. the tiller angle Fig. 6.14 needs), from its ideal row."""
    r = next(r for r in results if r["case"].vehicle == vehicle and r["case"].ic.label.startswith(ic_label_start)
             and "ideal" in r)
    return float(r["ideal"].model.get(r["q0"], state))


def summary(results: Results) -> str:
    """The closing section: every number from the rows."""
    lim = ServoLimits()
    w = {v: SSTSMC[v].Gains().k_return ** 2 / x1_acceleration_limit(v, lim) for v in ("car",)}
    aic = group(results, "unicycle", "aicardi", "default")
    rem = group(results, "unicycle", "aicardi", "remedy")
    fast = [r for v in ("car", "car_trailer", "firetruck") for r in group(results, v, "astolfi", "servo")]
    fast_bad = all(r["phys"].status not in ("converged", "practical") for r in fast)
    slow = [r for v in ("car", "car_trailer", "firetruck") for r in group(results, v, "astolfi", "default")]
    tiller = ic_needs(results, "firetruck", "Fig. 6.14", "phi1")
    g_tol = make_controller("aicardi", "unicycle", gains=GOAL_TOLERANCE).gains
    lines = [
        "## Mechanisms and remedies",
        "",
        "Every number below is measured from the rows above (scripts/physics_table.py formats it from them).",
        "",
        "- **At the package defaults every vehicle has a law that converges: its baseline** (first section; "
        "`aicardi_stop`, `homogeneous_tv_stop`, derived in docs/baselines.md, rows marked "
        f"`[{CONVERGING_HORIZON:g} s]`). Of the other "
        "laws at the defaults, the ones that reach practical or better in MuJoCo are: "
        + (", ".join(sorted({f"{r['case'].vehicle} `{r['case'].law}`" for r in results if "phys" in r
                             and r["case"].kind == "default" and not r["case"].converging
                             and r["phys"].status in ("converged", "practical")})) or "none")
        + "; everything else fails in MuJoCo for the mechanisms in the table; the numbers are pinned in "
        "tests/test_physics_coverage.py and tests/test_physics_runner.py.",
        "- **Unicycle: Aicardi's goal tolerance** (gain of the package, off by default). The published polar law is "
        f"singular at e = 0; in MuJoCo it reaches e = {spread([closest_approach(r) for r in aic])} m "
        f"and then spins in place (heading error up to {max(heading_final_window(r) for r in aic):.3g} rad). "
        f"With `goal_tolerance = heading_tolerance = {g_tol.goal_tolerance:g}` (hysteresis, release at "
        f"{g_tol.release_factor:g}x) it holds v = omega = 0 inside the tolerance and ends "
        + "/".join(sorted({r["phys"].status for r in rem})) + f" from all {len(rem)} thesis ICs (final error "
        f"{', '.join(metric_cell(r, 'final_error_norm') for r in rem)}, the price of the tolerance: the ideal "
        f"published law reaches {spread([r['ideal'].metrics['final_error_norm'] for r in aic], '.0e')}).",
        "- **Car, car_trailer, firetruck: SSTSMC with a boundary layer in step 4** (gain `boundary_layer` of the "
        "package, default 0 = the printed relay): step 4's relay `v1 = -k_return sign(x1)` behind the acceleration "
        f"limit a is the oscillator x1'' = -a sign(x1), amplitude k^2/(2a) = {relay_amplitude('car', lim):g} m. "
        f"`v1 = -k_return clip(x1 / w, -1, 1)` with w = k_return^2 / a = {w['car']:g} m (the narrowest layer whose "
        "linear part never asks more than a) gives: "
        + "; ".join(f"{v} {'/'.join(sorted({r['phys'].status for r in group(results, v, 'sstsmc', 'remedy')}))} "
                    f"({final_of(results, v, 'sstsmc', 'remedy')})" for v in ("car", "car_trailer", "firetruck")
                    if group(results, v, "sstsmc", "remedy")) + ".",
        f"- **Astolfi at {FAST_STEERING:g} rad/s of steering rate** ({FAST_STEERING / lim.steer_rate:g}x the default): "
        + ("still " if fast_bad else "") + "; ".join(
            f"{v} " + ", ".join(f"{r['phys'].status} {metric_cell(r, 'final_error_norm')}"
                                f" (final-window max {metric_cell(r, 'final_window_max_error')})"
                                for r in group(results, v, "astolfi", "servo"))
            for v in ("car", "car_trailer", "firetruck") if group(results, v, "astolfi", "servo"))
        + ". The ideal runs need |phi| up to "
        f"{spread([peak(r['ideal'], steering_name(r['ideal'])) for r in finished(slow)], '.3g')} rad against the "
        f"steering range {lim.steer_range:g}, so the rate is not the only limit; and the model's steering position "
        "servo "
        f"does not follow {FAST_STEERING:g} rad/s (max |phi - phi_command| "
        f"{spread([steering_lag(r) for r in group(results, 'car', 'astolfi', 'servo')])} rad against "
        f"{spread([steering_lag(r) for r in group(results, 'car', 'astolfi', 'default')])} at "
        f"{lim.steer_rate:g} rad/s): "
        f"lock to lock in {2 * lim.steer_range / FAST_STEERING:.2g} s is not plausible for this vehicle either.",
        f"- **Firetruck, Fig. 6.14**: its q0 needs the tiller at {tiller:.4g} rad, beyond the tiller servo's ctrlrange "
        "(the row's refusal): the IC cannot be realised in MuJoCo, whatever the law.",
        "- **Unicycle SSTSMC**: fails in step 3 (speed and acceleration limits; "
        + ", ".join(f"{r['phys'].status}" for r in group(results, "unicycle", "sstsmc", "default"))
        + "); the boundary layer does not help ("
        + ", ".join(f"{r['phys'].status}" for r in group(results, "unicycle", "sstsmc", "remedy")) + ").",
    ]
    return "\n".join(lines)


# --- table --------------------------------------------------------------------------------------------

def _fmt(x, spec=".3g"):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def _cell(s: str) -> str:
    return s.replace("|", "\\|")


def row(res: dict, note_of: dict[tuple[str, str, str], str]) -> str:
    c: Case = res["case"]
    label = f"{c.ic.label}"
    law = c.law if c.kind == "default" else f"{c.law} [{c.kind}: {c.setting}]"
    if c.t_final is not None:
        law = f"{law} [{c.t_final:g} s]"
    if "phys" not in res:
        ideal = res.get("ideal")
        istat = f"{ideal.status} {_fmt(ideal.metrics['final_error_norm'])}" if ideal is not None else "—"
        return (f"| {c.vehicle} | {law} | {label} | {istat} | — | — | — | — | — | — | — | — | — | "
                f"{_cell(res['refused'])} |")
    i, p = res["ideal"], res["phys"]
    m = p.metrics
    sat = ", ".join(f"{k} {v:.2f}" for k, v in m["saturation_fraction"].items() if v > 0) or "none"
    slip = max(m["max_slip_speed"].values())
    note = note_of.get((c.vehicle, c.law, c.kind), "")
    if p.status in ("singular", "diverged"):
        note = f"{p.stop_reason}. {note}" if note else p.stop_reason
    return (f"| {c.vehicle} | {law} | {label} | {i.status} {_fmt(i.metrics['final_error_norm'])} | "
            f"**{p.status}** | {metric_cell(res, 'final_error_norm')} | {metric_cell(res, 'final_window_max_error')} | "
            f"{_fmt(m['settling_time'], '.2f')} | {deviation_cell(res)} | {res['compared_until']:g} | "
            f"{_fmt(res['gap'])} | {sat} | {_fmt(slip)} | {_cell(note)} |")


HEADER = ("| vehicle | law [setting] | IC | ideal: status, final ‖q−q*‖ | MuJoCo status | final ‖q−q*‖ | "
          "final-window max | settling [s] | max ‖Δp(t)‖ vs ideal [m] | compared until [s] | path gap [m] | "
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
                    f"{c.law} from {c.ic.label} ({r['phys'].status}, {metric_cell(r, 'final_error_norm')})")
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


@dataclasses.dataclass(frozen=True)
class ChangeBound:
    """The timestep criterion of :func:`converged_change` (its default arguments, read, not typed)."""

    rel: float
    floor: float

    @classmethod
    def of_default(cls) -> "ChangeBound":
        import inspect
        params = inspect.signature(converged_change).parameters
        return cls(float(params["rel"].default), float(params["floor"].default))


def converging_section(results: list[dict], box: dict | None, box_seed: int = 0) -> list[str]:
    """The first section: per vehicle its baseline, from every realisable thesis IC, at every timestep of
    TIMESTEPS, judged from the trajectories (nh_mujoco.thesis.converging.judge)."""
    ts_names = " / ".join(f"{ts:g}" for ts in TIMESTEPS)
    change = ChangeBound.of_default()
    rows = [r for r in results if r["case"].converging]
    lines = [
        "## What converges in MuJoCo at the defaults",
        "",
        f"Per vehicle its baseline (docs/baselines.md) at default gains, the default `ServoLimits`, the model's "
        f"ground friction, horizon {CONVERGING_HORIZON:g} s, dt = {CONVERGING_DT:g} s, at MuJoCo timesteps "
        f"{ts_names} s (cells: one value per timestep, in that order). `converged` here: position error "
        f"hypot(x, y) <= {CONVERGING_TOL:g} m **and** "
        f"every angle error (wrapped; headings, hitch and steering angles) <= {CONVERGING_TOL:g} rad at every "
        f"sample of the final window (last {100 * CONVERGING_WINDOW:g} %), both computed from the trajectory "
        "(`nh_mujoco.thesis.converging.judge`); settling: the first time from which both stay within the "
        f"bound. Timestep criterion (scripts/timestep_convergence.py): {TIMESTEPS[0]:g} -> {TIMESTEPS[1]:g} "
        f"changes each number by <= {100 * change.rel:g} % or <= {change.floor:g} absolute.",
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
        bc = _load_baselines_check()
        lines += ["", f"Box: x, y uniform in +-{bc.BOX_POS:g} m, every heading, hitch and steering angle in "
                  f"+-{bc.BOX_ANGLE:g} rad around the goal (scripts/baselines_check.py, which lists every box IC)."]
    else:
        lines += ["", "(Sampled box ICs not run this time: `--no-box`; see scripts/baselines_check.py.)"]
    return lines


def versions_text() -> str:
    """The versions that produced a table, read at generation time: ``MuJoCo 4.1.0, numpy 2.4.6``."""
    v = versions()
    return f"MuJoCo {v['mujoco']}, numpy {v['numpy']} (nh_mujoco {v['nh-mujoco']}, Python {v['python']})"


def limits_text(lim: ServoLimits) -> str:
    return (f"speed {lim.speed:g} m/s, acceleration {lim.acceleration:g} m/s^2, yaw rate {lim.yaw_rate:g} rad/s, yaw "
            f"acceleration {lim.yaw_acceleration:g} rad/s^2, steering range {lim.steer_range:g} rad and rate "
            f"{lim.steer_rate:g} rad/s, tiller {lim.tiller_range:g} rad and {lim.tiller_rate:g} rad/s")


def main_table_text(t_final: float, dt: float) -> str:
    """The header paragraphs of the main table: settings, measures, the precision rule, the compared span."""
    po = PhysicsOptions()
    friction = "the model's ground friction" if po.friction is None else f"ground friction {po.friction:g}"
    return "\n".join([
        f"Horizon {t_final:g} s, control period dt = {dt:g} s (rows marked `[{CONVERGING_HORIZON:g} s]`: a "
        f"{CONVERGING_HORIZON:g} s horizon, the baselines of the first section); MuJoCo timestep {po.timestep:g} s "
        f"({po.integrator}), {friction}, no noise, no latency; the servo layer at the default `ServoLimits` "
        f"({limits_text(ServoLimits())}) unless the law column says otherwise. Verdicts as docs/thesis_results.md "
        f"({verdict_rule()}). ICs from `nh_mujoco/thesis/catalogue.py`; the car_trailer's only thesis "
        "IC (Fig. 5.8) lies outside every chained-form domain, so its rows use the two testbed ICs (not in the "
        "thesis). max ‖Δp(t)‖: largest distance between the MuJoCo and the ideal (x, y) at equal times, over the "
        "time both runs exist (*compared until*: a run that stops early, singular or diverged, ends the comparison); "
        f"a deviation compared over less than {100 * SHORT_FRACTION:g} % of the horizon is marked `(T s of H s: < "
        f"{100 * SHORT_FRACTION:g} %)`. Path gap: largest distance from a MuJoCo position to the ideal path (timing "
        "removed). Saturation: fraction of control periods in which a servo limit acted.",
        "",
        "**Digits.** The final errors of MuJoCo runs move by up to tens of per cent when the physics timestep is "
        f"halved (docs/physics_performance.md). Every row whose MuJoCo status is {' or '.join(DIGITS_CHECKED)} is run "
        f"again at timestep {FINE_TIMESTEP:g} s, and its *final ‖q−q*‖* and *final-window max* are printed to the "
        f"significant digits (at most {MOST_DIGITS}) within half a unit of which the {FINE_TIMESTEP:g} s value lies; "
        f"when not even the first digit survives, the {po.timestep:g} s value to {SPREAD_DIGITS} digits with the "
        f"range over both timesteps in parentheses, e.g. `{converged_number(0.025, 0.015)}`. Other rows (not "
        f"converging: the digits do not carry a verdict) are printed to {MOST_DIGITS} digits at one timestep.",
        "",
        "Rows marked `[remedy: …]` use a gain of the package that is off by default; `[servo: …]` non-default servo "
        "limits (a diagnosis, not a proposal to change the defaults).",
    ])


def render(results: list[dict], t_final: float, dt: float, seconds: float, box: dict | None = None,
           box_seed: int = 0) -> str:
    """The Markdown of docs/physics_results.md."""
    note_of = notes(results)
    lines = [
        "# The laws in MuJoCo: physics against the ideal model",
        "",
        f"Generated by `python scripts/physics_table.py` (do not edit by hand) with {versions_text()}.",
        "",
        *converging_section(results, box, box_seed),
        "",
        "## Every law in MuJoCo against its ideal run",
        "",
        main_table_text(t_final, dt),
        "",
        HEADER,
        "|" + "---|" * 14,
        *[row(r, note_of) for r in results],
        "",
        "## Which vehicle has a law that reaches `converged` or `practical` in MuJoCo",
        "",
        *coverage(results),
        "",
        summary(results),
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
