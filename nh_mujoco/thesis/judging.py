"""Whether a thesis claim holds: the verdicts of the truth table and of the figures, with their reasons.

A truth-table claim holds when its run is ``converged`` (:func:`agrees`).  A figure's claim
(:func:`judge`) holds when the run (or, for a claim on the control effort or on sigma, that
quantity's norm) is ``converged`` and, if the thesis gives a settling time, settles by then;
qualitative claims are *not applicable* and the figure's row gives a measured number instead
(:func:`figure_row`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from nh_mujoco.ideal import SimOptions, classify
from nh_mujoco.thesis.catalogue import DT, ERRATA_APPLIED, INPUT_QUANTITIES, VEHICLES, Figure
from nh_mujoco.thesis.notes import PHYSICS_NOTES, mechanism
from nh_mujoco.thesis.quantities import Series, quantity_series, side_name
from nh_mujoco.thesis.runs import CaseResult, Side

HOLDS, FAILS, NA = "holds", "does not hold", "not applicable"


def agrees(claim: str, status: str) -> bool:
    """A truth-table row agrees with its claim when the run converged (a row without a claim always does)."""
    return status == "converged" if claim else True


# --- measures of the plotted quantities --------------------------------------------------------------

def norm_of(series: list[Series]) -> tuple[np.ndarray, np.ndarray]:
    """``(t, |y(t)|)``: the Euclidean norm over the curves of one quantity."""
    y = np.stack([s.y for s in series], axis=1)
    return series[0].t, np.linalg.norm(y, axis=1)


def variation_rate(series: list[Series], frac: float, where: str) -> float:
    """Total variation of the plotted inputs per second over the first or final ``frac`` of the run
    (sum over inputs of sum |u[k+1] - u[k]|, divided by the window's length) [units/s]."""
    t = series[0].t
    if len(t) < 3:
        return math.nan
    span = t[-1] - t[0]
    sel = (t <= t[0] + frac * span + 1e-12) if where == "first" else (t >= t[-1] - frac * span - 1e-12)
    idx = np.flatnonzero(sel)
    if len(idx) < 2:
        return math.nan
    tv = sum(float(np.sum(np.abs(np.diff(s.y[idx])))) for s in series)
    return tv / max(float(t[idx[-1]] - t[idx[0]]), 1e-12)


# --- the verdict of one figure on one run -------------------------------------------------------------

def _quantity_verdict(fig: Figure, case: CaseResult, side: Side) -> tuple[str, float, str, str]:
    """``(status, settling time, what, detail)`` of the norm of the quantity the claim is about."""
    quantity = {"effort": fig.quantities[0], "sigma": "sigma"}[fig.judged]
    series, _, _ = quantity_series(fig, case, side, quantity)
    t, norm = norm_of(series)
    status, settle, wmax = classify(norm, t, dataclasses.replace(SimOptions(), t_final=case.t_final, dt=DT))
    what = {"effort": "|v|", "sigma": "|σ|"}[fig.judged]
    return status, settle, what, f"{what} is {status}: max {wmax:.3g} over the final 20 % (final {norm[-1]:.3g})"


def judge(fig: Figure, case: CaseResult, side: Side | None) -> tuple[str, str]:
    """``(holds | does not hold | not applicable, detail with the numbers)`` of the figure's claim on one run."""
    if side is None or side.run is None:
        return NA, ""
    if fig.judged == "none":
        return NA, "no claim" if fig.claim.startswith("no claim") else "qualitative claim"
    r = side.run
    if r.status in ("singular", "diverged"):
        return FAILS, f"the run stops {r.status} at t = {r.t_stop:.3g} s: {r.stop_reason}"
    if fig.judged == "run":
        status, settle = r.status, r.metrics["settling_time"]
        what, detail = "the state", r.stop_reason
    else:
        status, settle, what, detail = _quantity_verdict(fig, case, side)
    if status != "converged":
        return FAILS, f"{status}: {detail}" if fig.judged == "run" else detail
    if fig.claimed_settling is not None and settle > fig.claimed_settling + 1e-9:
        return FAILS, f"{what} settles at {settle:.2f} s, claimed {fig.claimed_settling:g} s"
    return HOLDS, f"{what} converged, settling {settle:.2f} s"


# --- the table row of one figure ---------------------------------------------------------------------

def side_summary(fig: Figure, case: CaseResult | None, side: Side | None) -> dict[str, Any]:
    """Status, final error, settling time, stop of one run (or why there is none), for the table."""
    if case is None:
        return dict(status="—", final_error=None, settling_time=None, t_stop=None, stop_reason="")
    if side is None:
        return dict(status="not run", final_error=None, settling_time=None, t_stop=None,
                    stop_reason=case.physics_absent)
    if side.run is None:
        return dict(status="not realisable" if side.backend == "mujoco" else "singular", final_error=None,
                    settling_time=None, t_stop=0.0, stop_reason=side.refused)
    r = side.run
    m = r.metrics
    return dict(status=r.status, final_error=m["final_error_norm"], settling_time=m["settling_time"],
                t_stop=r.t_stop, stop_reason=r.stop_reason, phase_switch_time=m.get("phase_switch_time"),
                saturation_fraction=m.get("saturation_fraction"))


def _physics_detail(case: CaseResult) -> str:
    """Servo saturation and (SSTSMC) the step 3 -> 4 switch of the MuJoCo run, measured."""
    side = case.physics
    if side is None or side.run is None:
        return ""
    m = side.run.metrics
    parts = []
    sat = {k: v for k, v in (m.get("saturation_fraction") or {}).items() if v > 0}
    if sat:
        parts.append("servo limits acting (fraction of periods): " + ", ".join(f"{k} {v:.2f}" for k, v in sat.items()))
    sw = m.get("phase_switch_time")
    if sw is not None and case.law == "sstsmc":
        ideal_sw = case.ideal.run.metrics.get("phase_switch_time") if case.ideal.run is not None else None
        parts.append("step 3 -> 4 switch: " + (f"{sw:.2f} s" if math.isfinite(sw) else "never")
                     + (f" (ideal {ideal_sw:.2f} s)" if ideal_sw is not None and math.isfinite(ideal_sw) else ""))
    return "; ".join(parts)


def _measured_inputs(fig: Figure, case: CaseResult) -> str:
    """For an input figure with a qualitative claim (or none): what the plotted inputs do, measured."""
    parts = []
    for side in (case.ideal, case.physics):
        if side is None or side.run is None or len(side.run.t) < 3:
            continue
        series, _, _ = quantity_series(fig, case, side, fig.quantities[0])
        t, norm = norm_of(series)
        fw = t >= t[-1] - 0.2 * (t[-1] - t[0]) - 1e-12
        parts.append(f"{side_name(side)}: input variation sum|Δu|/T {variation_rate(series, 0.2, 'first'):.3g}/s "
                     f"(first 20 %), {variation_rate(series, 0.2, 'final'):.3g}/s (final 20 %); "
                     f"max |input| over the final 20 % {float(np.nanmax(norm[fw])):.3g}")
    return "measured: " + "; ".join(parts) if parts else ""


def _run_fields(fig: Figure, case: CaseResult) -> dict[str, Any]:
    """What was run for a closed-loop figure: the IC as printed and as run, gains, ERRATA."""
    ic = fig.thesis_ic
    return dict(vehicle=fig.vehicle, law=fig.law, ic=ic.label, ic_printed=list(ic.printed), ic_form=ic.form,
                q0=case.ic.physical().tolist(), quantities=list(fig.quantities), t_final=case.t_final,
                gains_overrides=dict(fig.gains), thesis_gains=dict(fig.thesis_gains),
                judged=fig.judged, claimed_settling=fig.claimed_settling,
                errata_applied=[f"{i}: {d}" for i, d in ERRATA_APPLIED.get((fig.vehicle, fig.law), ())],
                see_errata=list(fig.see_errata), note=fig.note)


def _verdicts(fig: Figure, case: CaseResult) -> dict[str, str]:
    """The claim against the ideal run and against the MuJoCo run (not applicable where there is none)."""
    iv, idet = judge(fig, case, case.ideal)
    pv, pdet = judge(fig, case, case.physics)
    if case.physics is None:
        pv, pdet = NA, case.physics_absent
    elif case.physics.run is None:
        pv, pdet = NA, case.physics.refused
    return dict(ideal_vs_claim=iv, ideal_detail=idet, physics_vs_claim=pv, physics_detail=pdet)


def _ideal_reasons(fig: Figure, case: CaseResult, verdicts: dict[str, str]) -> list[str]:
    """Measured inputs, the figure's note, and why the ideal run fails the claim (with the mechanism)."""
    reasons = []
    plots_inputs = bool(set(fig.quantities) & INPUT_QUANTITIES)
    if fig.judged == "none" and plots_inputs:
        reasons.append(_measured_inputs(fig, case))
    if fig.note:
        reasons.append(fig.note)
    mech = mechanism(fig.vehicle, fig.law, fig.thesis_ic.label)
    r = case.ideal.run
    if r is None:
        reasons.append(f"ideal: {case.ideal.refused}")
    elif verdicts["ideal_vs_claim"] == FAILS:
        reasons.append(f"ideal: {verdicts['ideal_detail']}" + (f". {mech}" if mech else ""))
    elif fig.judged == "none" and not plots_inputs and r.status != "converged":
        reasons.append(f"ideal run: {r.status}: {r.stop_reason}" + (f". {mech}" if mech else ""))
    return reasons


def _physics_reason(fig: Figure, case: CaseResult, verdicts: dict[str, str]) -> str:
    """Why the MuJoCo run fails the claim or differs from the ideal one ("" when it does neither)."""
    if case.physics is None:
        return "ideal only: no MuJoCo model of this plant" if fig.vehicle not in VEHICLES else ""
    p = case.physics.run
    if p is None:
        return f"MuJoCo: {case.physics.refused}; the figure is ideal-only"
    fails = verdicts["physics_vs_claim"] == FAILS
    ideal_status = case.ideal.run.status if case.ideal.run is not None else ""
    if not fails and (fig.judged == "none" or p.status == ideal_status):
        return ""
    lead = f"MuJoCo: {verdicts['physics_detail']}" if fails else f"MuJoCo run: {p.status}: {p.stop_reason}"
    note = PHYSICS_NOTES.get((fig.vehicle, fig.law), "")
    detail = _physics_detail(case)
    return lead + (f". {note}" if note else "") + (f" ({detail})" if detail else "") + " [docs/physics_results.md]"


def figure_row(fig: Figure, case: CaseResult | None) -> dict[str, Any]:
    """The table row of one figure (plain values; see scripts/reproduce_thesis.py for the Markdown);
    ``case`` is None exactly for a figure that is not a closed-loop run."""
    row: dict[str, Any] = dict(number=fig.number, caption=fig.caption, closed_loop=fig.closed_loop,
                               png=fig.png, claim=fig.claim)
    if not fig.closed_loop:
        row.update(what=fig.what, ideal=side_summary(fig, None, None), physics=side_summary(fig, None, None),
                   ideal_vs_claim=NA, physics_vs_claim=NA, reason=f"{fig.what}: not a closed-loop figure")
        return row
    if case is None:
        raise ValueError(f"Fig. {fig.number} is a closed-loop figure: its row needs its case")
    row.update(_run_fields(fig, case))
    row["ideal"] = side_summary(fig, case, case.ideal)
    row["physics"] = side_summary(fig, case, case.physics)
    verdicts = _verdicts(fig, case)
    row.update(verdicts)
    reasons = _ideal_reasons(fig, case, verdicts) + [_physics_reason(fig, case, verdicts)]
    row["reason"] = ". ".join(s.rstrip(". ") for s in reasons if s)
    return row
