#!/usr/bin/env python
"""The truth table: every thesis law (and the baselines) from every initial condition the thesis prints.

Writes docs/thesis_results.md (vehicle, law, IC, status, final error, settling
time, the thesis's claim, and a reason where they differ).  Whatever the numbers
say is the result.

    python scripts/thesis_table.py [--out docs/thesis_results.md] [--t-final 30] [--dt 0.01]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from nh_mujoco.ideal import SimOptions, verdict_rule
from nh_mujoco.runs import versions
from nh_mujoco.thesis import BASELINES, CLAIMS, HORIZON, agrees, cases, mechanism, run_case
from nh_mujoco.thesis.sensitivity import ASSUMED, SensitivityRow, depends, sensitivity_rows


def _fmt(x, spec=".3g"):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def versions_text() -> str:
    """The versions that produced the table, read at generation time."""
    v = versions()
    return f"MuJoCo {v['mujoco']}, numpy {v['numpy']} (nh_mujoco {v['nh-mujoco']}, Python {v['python']})"


def assumed_text() -> str:
    """The defaults the table assumes where the thesis gives no value, read from the laws' gains."""
    parts = []
    for a in ASSUMED:
        vals = sorted({a.default(ic.vehicle) for law, ic in cases() if law == a.law})
        parts.append(f"{a.law} `{a.parameter}` = {', '.join(f'{v:g}' for v in vals)} ({a.source})")
    return "; ".join(parts)


def sensitivity_section(rows: list[SensitivityRow]) -> list[str]:
    """The section "Sensitivity to values the thesis does not give": a row per (case, parameter, value)."""
    lines = [
        "## Sensitivity to values the thesis does not give",
        "",
        f"The verdicts above assume the package's defaults where the thesis gives no value ({assumed_text()}). "
        "Each case of those laws whose q0 lies in the law's chart is run again (ideal model, same settings) with "
        "one of these values changed; the default is marked *(default)*. `stopped at` is the end of the run "
        "(the horizon, or where it went singular or diverged).",
        "",
    ]
    keys = list(dict.fromkeys((r.vehicle, r.law, r.ic, r.parameter) for r in rows))
    dep = [k for k in keys if depends(rows, *k)]
    lines.append("Verdicts that change over the range: " + ("; ".join(
        f"{law} {ic} ({v}), `{par}`: " + ", ".join(f"{r.value:g} {r.status}" for r in rows
                                                   if (r.vehicle, r.law, r.ic, r.parameter) == (v, law, ic, par))
        for v, law, ic, par in dep) or "none") + ".")
    fails = {(r.vehicle, r.law, r.ic) for r in rows if r.is_default and r.status != "converged"}
    turned = [r for r in rows if CLAIMS.get((r.law, r.ic)) and r.status == "converged" and not r.is_default
              and (r.vehicle, r.law, r.ic) in fails]
    lines += ["", "Claims of the truth table that fail at the default but would hold (`converged`) at another value "
              "of the range: " + (
        "; ".join(f"{r.ic} ({r.vehicle}) at `{r.parameter}` = {r.value:g}" for r in turned) or "none") + "."]
    lines += ["", "| vehicle | law | IC | parameter | value | status | final ‖q−q*‖ | stopped at [s] |",
              "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        value = f"{r.value:g}" + (" *(default)*" if r.is_default else "")
        lines.append(f"| {r.vehicle} | {r.law} | {r.ic} | `{r.parameter}` | {value} | {r.status} | "
                     f"{_fmt(r.final_error)} | {r.t_stop:.3g} |")
    return lines


def dependence(rows: list[SensitivityRow], vehicle: str, law: str, ic: str) -> str:
    """For a main-table row: the assumed values its status depends on (over the sensitivity section's range)."""
    pars = [p for p in dict.fromkeys(r.parameter for r in rows if (r.vehicle, r.law, r.ic) == (vehicle, law, ic))
            if depends(rows, vehicle, law, ic, p)]
    if not pars:
        return ""
    return ("the status depends on the assumed " + ", ".join(f"`{p}`" for p in pars)
            + " (last section: sensitivity to values the thesis does not give)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/thesis_results.md")
    ap.add_argument("--t-final", type=float, default=30.0, help="horizon of the vehicle runs [s]")
    ap.add_argument("--dt", type=float, default=0.01, help="control period [s]")
    a = ap.parse_args(argv)
    rows = []
    t0 = time.perf_counter()
    for law, ic in cases():
        res = run_case(law, ic, a.t_final, a.dt)
        claim = CLAIMS.get((law, ic.label), "")
        rows.append((law, ic, res, claim))
        print(f"{ic.vehicle:12s} {law:22s} {ic.label:40s} {res['status']:14s} "
              f"err={_fmt(res['err'])} settle={_fmt(res['settle'])}", file=sys.stderr)
    seconds = time.perf_counter() - t0
    so = SimOptions()
    sens = sensitivity_rows(a.t_final)
    lines = [
        "# The thesis's laws, run: the truth table",
        "",
        f"Generated by `python scripts/thesis_table.py` (do not edit by hand) with {versions_text()}. Ideal "
        f"kinematic model, sampled-data loop: control period dt = {a.dt:g} s (zero-order hold), plant by RK4 "
        f"({so.substeps} substeps); vehicle horizon "
        f"{a.t_final:g} s (plants: {', '.join(f'{k} {v:g} s' for k, v in HORIZON.items())}). "
        f"Status: {verdict_rule()}; `singular` = the state entered the singular set of a map the law uses (or "
        f"started in it); `diverged` = non-finite or beyond {so.blowup:g}. Thesis ICs are "
        "converted from the form the thesis prints them in (its own state order, or chained coordinates) by "
        "`nh_mujoco/thesis/catalogue.py`. Gains are the thesis's (with docs/ERRATA.md applied); defaults the "
        "thesis does not give are listed in `nh-mujoco list`, and the verdicts' dependence on them is the last "
        "section.",
        "",
        "| vehicle | law | IC (as printed) | q0 (x, y, θ, …) | status | final ‖q−q*‖ | settling [s] | "
        "thesis claim | agrees | reason / mechanism |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for law, ic, res, claim in rows:
        kind = " (baseline)" if law in BASELINES else ""
        ok = agrees(claim, res["status"])
        mech = mechanism(ic.vehicle, law, ic.label)
        reason = res["reason"] if (not ok or res["status"] != "converged") else ""
        started_singular = res["status"] == "singular" and res["err"] is None
        if mech and not started_singular and (not ok or res["status"] != "converged"):
            reason = f"{reason}. {mech}" if reason else mech
        dep = dependence(sens, ic.vehicle, law, ic.label)
        if dep:
            reason = f"{reason}. {dep}" if reason else dep
        q0 = "—" if res["q0"] is None else "(" + ", ".join(f"{v:.3g}" for v in res["q0"]) + ")"
        printed = f"{ic.label}: ({', '.join(f'{v:g}' for v in ic.printed)})"
        lines.append(
            f"| {ic.vehicle} | {law}{kind} | {printed} | {q0} | {res['status']} | {_fmt(res['err'])} | "
            f"{_fmt(res['settle'], '.2f')} | {claim or '—'} | {'yes' if ok else '**no**'} | "
            f"{reason.replace('|', chr(92) + '|')} |")
    n_claims = sum(1 for _, _, _, c in rows if c)
    n_ok = sum(1 for _, _, r, c in rows if c and agrees(c, r["status"]))
    lines += ["", f"{n_ok} of {n_claims} thesis claims hold in the ideal model "
                  f"({len(rows)} runs, {seconds:.0f} s)."]
    lines += ["", *sensitivity_section(sens), "",
              f"({len(sens)} sensitivity runs; total {time.perf_counter() - t0:.0f} s.)"]
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
