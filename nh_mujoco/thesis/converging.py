"""The laws that converge in MuJoCo at the package defaults (issue 11): which, from where, and how judged.

Per vehicle one baseline (docs/baselines.md): ``aicardi_stop`` on the unicycle, ``homogeneous_tv_stop``
on car, car_trailer and firetruck, at default gains, default ``ServoLimits`` and friction 1, over a
60 s horizon at dt = 0.01 s, from every thesis IC of the vehicle that the law and MuJoCo accept (the
car_trailer's from its two testbed ICs: its thesis IC lies outside the chained chart).

``converged`` here means what issue 11 asks: position error hypot(x, y) <= 0.01 m *and* every angle
error (wrapped; headings, hitch angles, steering angles) <= 0.01 rad at every sample of the final
window (the last 20 % of the horizon). Both errors are reported separately, computed from the
trajectory; the runner's own verdict (nh_mujoco.ideal.sim.verdict_error) judges the same two parts
against the same bound and adds ``practical`` (both within 0.1 over the final window). Used by
scripts/physics_table.py (first section of docs/physics_results.md), scripts/timestep_convergence.py
and the converged golden pins (nh_mujoco/thesis/golden.py).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from nh_mujoco.kinematics import get_model
from nh_mujoco.thesis.catalogue import ICS, ThesisIC

BASELINE_LAW: dict[str, str] = {
    "unicycle": "aicardi_stop",
    "car": "homogeneous_tv_stop",
    "car_trailer": "homogeneous_tv_stop",
    "firetruck": "homogeneous_tv_stop",
}
"""Vehicle -> its baseline that converges in MuJoCo at the defaults (registry name)."""
HORIZON = 60.0
"""Horizon of the baseline runs [s] (issue 11: converged within 60 s)."""
DT = 0.01
TOL = 0.01
"""Bound on the position error [m] and on every angle error [rad] over the final window."""
WINDOW = 0.2
"""The final window: the last 20 % of the horizon."""
TIMESTEPS = (0.002, 0.001)
"""The physics timesteps the baselines are checked at (the models' timestep and its half)."""

NOT_APPLICABLE: dict[tuple[str, str], str] = {
    ("car", "Fig. 5.6, (psi, x, y, theta)"): (
        "theta = 3 rad is outside the chained chart (|theta| < pi/2), and phi = -2 is beyond the steering "
        "servos (MuJoCo refuses it too)"),
    ("car_trailer", "Fig. 5.8, (x, y, phi, theta, theta1)"): (
        "theta = -2, theta1 = 2 are outside the chained chart (realisable in MuJoCo; no chained law applies)"),
    ("firetruck", "Fig. 6.14, chained"): (
        "needs the tiller at -1.283 rad, beyond its servo's ctrlrange 1.25 (not realisable)"),
}
"""Thesis ICs of the vehicles that no baseline can start from, with the reason (docs/baselines.md)."""


def baseline_ics(vehicle: str) -> tuple[ThesisIC, ...]:
    """The vehicle's thesis (or testbed) ICs its baseline runs from: every IC but :data:`NOT_APPLICABLE`."""
    return tuple(ic for ic in ICS if ic.vehicle == vehicle and (vehicle, ic.label) not in NOT_APPLICABLE)


@dataclasses.dataclass(frozen=True)
class Judged:
    """The issue-11 verdict of one run and the numbers behind it."""

    verdict: str                 # converged | not_converged | the runner's diverged / singular
    position_error: float        # largest hypot(x, y) over the final window [m]
    angle_error: float           # largest |angle error| over the final window and every angle [rad]
    final_position_error: float  # at the last sample [m]
    final_angle_error: float     # at the last sample [rad]
    settling_time: float         # first time from which both errors stay <= TOL to the end (NaN: never)


def error_series(vehicle: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position error, largest angle error) per sample of the trajectory ``q`` (K, n)."""
    m = get_model(vehicle)
    e = m.state_error(np.asarray(q, dtype=float))
    pos = np.hypot(m.get(e, "x"), m.get(e, "y"))
    ang = np.zeros(len(pos))
    for name in tuple(m.angle_states) + tuple(m.steering_states):
        ang = np.maximum(ang, np.abs(m.get(e, name)))
    return pos, ang


def judge(vehicle: str, t: np.ndarray, q: np.ndarray, status: str, t_final: float) -> Judged:
    """The issue-11 verdict of one run (``status``: the runner's, kept when it stopped the run)."""
    pos, ang = error_series(vehicle, q)
    w = t >= (1.0 - WINDOW) * t_final - 1e-9
    stopped = status in ("diverged", "singular") or t[-1] < t_final - 1e-9
    pmax = float(pos[w].max()) if w.any() else math.nan
    amax = float(ang[w].max()) if w.any() else math.nan
    bad = (pos > TOL) | (ang > TOL)
    settling = math.nan
    if not bad[-1] and not stopped:
        idx = np.flatnonzero(bad)
        settling = float(t[idx[-1] + 1]) if len(idx) else 0.0
    if status in ("diverged", "singular"):
        verdict = status
    else:
        verdict = "converged" if (not stopped and pmax <= TOL and amax <= TOL) else "not_converged"
    return Judged(verdict, pmax, amax, float(pos[-1]), float(ang[-1]), settling)


def converged_change(a: float, b: float, rel: float = 0.10, floor: float = 1e-3) -> bool:
    """The timestep criterion of issue 11: ``b`` differs from ``a`` by <= ``rel`` of ``a``, or by <= ``floor``
    absolute (for values near zero)."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return False
    return abs(b - a) <= max(rel * abs(a), floor)
