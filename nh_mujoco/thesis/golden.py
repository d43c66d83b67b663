"""Regression pins of the ideal-vs-physics comparison: cases, the pinned metrics and their tolerances.

``tests/golden/<case>.json`` holds, per case, the metrics of :func:`flatten` and a tolerance per metric
(:func:`tolerance`); ``tests/test_golden.py`` recomputes and checks them (:func:`check`) and
``scripts/update_golden.py`` regenerates them and prints the diff.

Cases: every vehicle with each law that stabilises it in the ideal model (docs/thesis_results.md:
the baselines), from the truth table's initial condition, at the models' nominal friction.  The
regular set runs 15 s (the test file stays well under 120 s on one core); the slow set repeats the
cases at the truth table's 30 s horizon (``homogeneous_tv`` settles only at 22 s in the ideal model).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from nh_mujoco.comparison.fileformat import VS_FIRST
from nh_mujoco.thesis.catalogue import ICS

if TYPE_CHECKING:
    from nh_mujoco.comparison.compare import Comparison

DT = 0.01


@dataclasses.dataclass(frozen=True)
class GoldenCase:
    vehicle: str
    law: str
    ic_label: str
    t_final: float = 15.0
    slow: bool = False

    @property
    def name(self) -> str:
        return f"{self.vehicle}__{self.law}__t{self.t_final:g}"

    @property
    def q0(self) -> np.ndarray:
        for ic in ICS:
            if ic.vehicle == self.vehicle and ic.label == self.ic_label:
                q0 = ic.physical()
                assert q0 is not None, f"thesis IC {self.ic_label!r} of {self.vehicle} has no physical state"
                return q0
        raise KeyError(f"no thesis IC {self.ic_label!r} for {self.vehicle}")

    def record(self) -> dict[str, Any]:
        return {"vehicle": self.vehicle, "law": self.law, "ic_label": self.ic_label, "q0": self.q0.tolist(),
                "t_final": self.t_final, "dt": DT, "friction": None, "slow": self.slow}

    def run(self) -> Comparison:
        from nh_mujoco.comparison import compare
        return compare(self.vehicle, self.law, q0=self.q0, t_final=self.t_final, dt=DT)


_BASE = (
    ("unicycle", "aicardi", "Fig. 6.2, chained"),
    ("unicycle", "astolfi", "Fig. 6.2, chained"),
    ("car", "astolfi", "Figs 6.7/6.16/6.17, chained"),
    ("car", "homogeneous_tv", "Figs 6.7/6.16/6.17, chained"),
    ("car_trailer", "astolfi", "testbed IC 1 (not in thesis)"),
    ("firetruck", "astolfi", "Fig. 6.12, chained"),
)
CASES: tuple[GoldenCase, ...] = (tuple(GoldenCase(v, law, ic) for v, law, ic in _BASE)
                                 + tuple(GoldenCase(v, law, ic, t_final=30.0, slow=True) for v, law, ic in _BASE))

# --- what is pinned ------------------------------------------------------------------------------

DEVIATIONS = ("max_position_deviation", "rms_position_deviation", "max_heading_deviation", "max_state_deviation")


def flatten(c: Comparison) -> dict[str, Any]:
    """The pinned metrics of comparison ``c`` as ``{dotted name: value}`` (str, float or None for NaN)."""
    out: dict[str, Any] = {}
    m = c.metrics
    for key in ("status", "final_error_norm", "settling_time", "t_stop"):
        for stage, val in m[key].items():
            out[f"{key}.{stage}"] = val
    for row in c.budget:
        if row["vs_previous"] is None:
            continue
        for dev in DEVIATIONS:
            out[f"budget.{row['key']}.vs_previous.{dev}"] = row["vs_previous"][dev]
        out[f"budget.{row['key']}.{VS_FIRST}.max_position_deviation"] = row[VS_FIRST]["max_position_deviation"]
    for key, val in m["physics_vs_ideal"].items():
        out[f"physics_vs_ideal.{key}"] = val
    for limit, val in m["saturation_fraction"].items():
        out[f"saturation_fraction.{limit}"] = val
    for limit, val in m["servo_limited_fraction_ideal"].items():
        out[f"servo_limited_fraction_ideal.{limit}"] = val
    for key in ("max", "rms"):
        for wheel, val in m["slip"][key].items():
            out[f"slip.{key}.{wheel}"] = val
    out["slip.max_over_wheels"] = m["slip"]["max_over_wheels"]
    out["slip.rms_max_over_wheels"] = m["slip"]["rms_max_over_wheels"]
    out["max_normal_force_over_weight"] = m["max_normal_force_over_weight"]
    for name, val in m["lag_tau"].items():
        out[f"lag_tau.{name}"] = val
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


# --- tolerances ----------------------------------------------------------------------------------
# |new - old| <= max(REL * |old|, abs floor of the metric's kind).  On one machine every number here
# is reproduced bit for bit (numpy ideal loops, MuJoCo single-threaded and deterministic), so the
# tolerances are not for noise but for what counts as a change:
#  - REL = 2 %: a gain or servo limit changed by 2 % moves several pinned metrics by more (checked on
#    unicycle/aicardi: gain k 3.0 -> 3.06 moves 10 metrics beyond these tolerances, from the ideal
#    final errors to the physics heading deviation; speed limit 2.0 -> 1.96 m/s moves 6, acceleration
#    limit 2.0 -> 1.96 m/s^2 moves 3); a different BLAS/libm or CPU, whose last-bit differences a
#    converging loop damps, is meant to move them less.
#  - abs floors, for values near 0 where a relative test means nothing:
#    ideal-only stages (ideal_fine .. actuator_lag) lengths/angles 1e-9 (m, rad): their float noise (RK4 at
#      h = dt/4, solve_ivp at rtol 1e-10, libm last bits) is < 1e-11 here, and a converged final error of
#      ~1e-6 m stays pinned;
#    anything with the physics run (mujoco) 1e-4 (m, rad): contact creep (~1e-5 m/s) and the settled initial
#      state (within 2e-4 of q0) are this size;
#    times 2 dt = 0.02 s: settling and stop times live on the control grid, one sample either side;
#    saturation fractions 0.002: three control periods in 1500;
#    slip 1e-4 m/s; normal force over weight 0.01; lag tau 1e-5 s (a hundredth of a millisecond).
REL = 0.02


def tolerance(name: str) -> dict[str, float] | None:
    """``{"rel", "abs"}`` for metric ``name`` of :func:`flatten`; None: must be equal (statuses)."""
    if name.startswith("status."):
        return None
    if name.startswith(("settling_time.", "t_stop.")) or name.endswith("compared_until"):
        return {"rel": REL, "abs": 2 * DT}
    if "fraction" in name:
        return {"rel": REL, "abs": 0.002}
    if name.startswith("slip."):
        return {"rel": REL, "abs": 1e-4}
    if name == "max_normal_force_over_weight":
        return {"rel": REL, "abs": 0.01}
    if name.startswith("lag_tau."):
        return {"rel": REL, "abs": 1e-5}
    physical = (name.startswith("physics_vs_ideal.") or name.endswith(".mujoco")
                or name.startswith("budget.mujoco."))
    return {"rel": REL, "abs": 1e-4 if physical else 1e-9}


def document(case: GoldenCase, c: Comparison) -> dict[str, Any]:
    """The golden file content of ``case`` from its comparison ``c``."""
    from nh_mujoco.runs import versions
    metrics = flatten(c)
    return {"case": case.record(), "generated_with": versions(),
            "note": "regenerate with scripts/update_golden.py; tolerances: nh_mujoco/thesis/golden.py",
            "metrics": metrics, "tolerances": {k: tolerance(k) for k in metrics}}


def check(golden: dict[str, Any], metrics: dict[str, Any], case_name: str = "") -> list[str]:
    """Messages for each pinned metric that moved beyond its tolerance (or appeared, or vanished)."""
    msgs = []
    tol = golden["tolerances"]
    old_all = golden["metrics"]
    prefix = f"{case_name}: " if case_name else ""
    for name in sorted(set(old_all) | set(metrics)):
        if name not in metrics:
            msgs.append(f"{prefix}metric {name!r} is gone (was {old_all[name]!r})")
            continue
        if name not in old_all:
            msgs.append(f"{prefix}metric {name!r} is new ({metrics[name]!r}); regenerate with scripts/update_golden.py")
            continue
        old, new = old_all[name], metrics[name]
        t = tol.get(name)
        if t is None or old is None or new is None or isinstance(old, str) or isinstance(new, str):
            if old != new:
                msgs.append(f"{prefix}metric {name!r} changed from {old!r} to {new!r} (must be equal)")
            continue
        bound = max(t["rel"] * abs(old), t["abs"])
        if not abs(new - old) <= bound:
            msgs.append(f"{prefix}metric {name!r} changed from {old:.6g} to {new:.6g} (|change| {abs(new - old):.3g} "
                        f"> tolerance {bound:.3g} = max(rel {t['rel']:g} x |old|, abs {t['abs']:g}))")
    return msgs


# --- the converged cases (issue 11): only quantities converged in the timestep --------------------
# Each vehicle's baseline that converges in MuJoCo at the defaults (nh_mujoco.thesis.converging), from
# each realisable thesis IC, 60 s; one pin per case, written at the models' timestep 0.002 and checked
# against the run at 0.002 (regular test) and at 0.001 (slow test: the same pin). Pinned: the
# issue-11 verdict and the runner's status (equal), the final-window largest position error, largest
# angle error and the settling time, each with the timestep criterion of scripts/timestep_convergence.py
# as tolerance (max(10 %, 1e-3 absolute)): the numbers that halving the timestep leaves within it
# (measured 0.002 -> 0.001 -> 0.0005, docs/physics_performance.md §2), so a pin does not move with the
# timestep, only with a change of the law, the servo or the contact. Raw trajectories, deviations from
# the ideal run at equal times and saturation fractions are not pinned here: they are not converged in
# the timestep at this level (tests/test_timestep_convergence.py).

CONVERGED_DIR = "converged"
"""Sub-directory of tests/golden/ holding the converged pins."""
CONVERGED_REL = 0.10
CONVERGED_ABS = 1e-3
CONVERGED_METRICS = ("position_error", "angle_error", "settling_time")


@dataclasses.dataclass(frozen=True)
class ConvergedCase:
    vehicle: str
    law: str
    ic_label: str
    timestep: float = 0.002                          # the timestep the pin is written at
    checked_at: tuple[float, ...] = (0.002, 0.001)  # the timesteps whose runs must match the one pin

    @property
    def t_final(self) -> float:
        from nh_mujoco.thesis.converging import HORIZON
        return HORIZON

    @property
    def name(self) -> str:
        ic = "".join(ch if ch.isalnum() else "_" for ch in self.ic_label.split(",")[0].split(" (")[0])
        ic = "_".join(part for part in ic.split("_") if part)
        return f"{self.vehicle}__{self.law}__{ic}__t{self.t_final:g}"

    @property
    def q0(self) -> np.ndarray:
        return GoldenCase(self.vehicle, self.law, self.ic_label).q0

    def record(self) -> dict[str, Any]:
        return {"vehicle": self.vehicle, "law": self.law, "ic_label": self.ic_label, "q0": self.q0.tolist(),
                "t_final": self.t_final, "dt": DT, "timestep": self.timestep, "checked_at": list(self.checked_at),
                "friction": None}

    def run(self, timestep: float | None = None) -> dict[str, Any]:
        """The pinned metrics of one MuJoCo run of the case (default gains, servo limits, friction) at
        ``timestep`` (default: the pin's)."""
        from nh_mujoco.controllers import make_controller
        from nh_mujoco.ideal import SimOptions
        from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
        from nh_mujoco.thesis.converging import judge
        r = simulate_physics(make_controller(self.law, self.vehicle), self.q0,
                             options=SimOptions(t_final=self.t_final, dt=DT),
                             physics=PhysicsOptions(timestep=self.timestep if timestep is None else timestep)).run(0)
        j = judge(self.vehicle, r.t, r.q, r.status, self.t_final)
        out = {"verdict": j.verdict, "status": str(r.status),
               "position_error": j.position_error, "angle_error": j.angle_error, "settling_time": j.settling_time}
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


def _converged_cases() -> tuple[ConvergedCase, ...]:
    from nh_mujoco.thesis.converging import BASELINE_LAW, TIMESTEPS, baseline_ics
    return tuple(ConvergedCase(v, law, ic.label, TIMESTEPS[0], tuple(TIMESTEPS))
                 for v, law in BASELINE_LAW.items() for ic in baseline_ics(v))


CONVERGED_CASES: tuple[ConvergedCase, ...] = _converged_cases()


def converged_tolerance(name: str) -> dict[str, float] | None:
    """The tolerance of a converged pin: None (equal) for the verdict and status, else the timestep criterion."""
    return None if name in ("verdict", "status") else {"rel": CONVERGED_REL, "abs": CONVERGED_ABS}


def converged_document(case: ConvergedCase, metrics: dict[str, Any]) -> dict[str, Any]:
    """The golden file content of a converged ``case`` from its metrics (:meth:`ConvergedCase.run`)."""
    from nh_mujoco.runs import versions
    return {"case": case.record(), "generated_with": versions(),
            "note": ("regenerate with scripts/update_golden.py; tolerances: nh_mujoco/thesis/golden.py "
                     "(converged cases: the timestep criterion, max(10 %, 1e-3))"),
            "metrics": metrics, "tolerances": {k: converged_tolerance(k) for k in metrics}}
