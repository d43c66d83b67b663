#!/usr/bin/env python
"""The thesis reproduced: every closed-loop figure of chapters 3-6, ideal and MuJoCo, against its claim.

    python scripts/reproduce_thesis.py [--out reports/thesis] [--figures 3.5,6.7] [--t-final 5] [--no-physics]

For every figure of ``nh_mujoco.thesis.FIGURES`` (3.2, 3.5-3.13, 4.1-4.12, 5.4-5.9, 6.2-6.19)
it runs the figure's law from the thesis's initial condition with the thesis's gains (docs/ERRATA.md
applied) in the ideal kinematic model and, for the vehicles, in MuJoCo (physics and servo limits at
their defaults); each distinct run once.  It writes into ``--out``: one PNG per closed-loop figure
(``fig_3_2.png``, ...), ``README.md`` (one row per figure: the claim, both results, whether the claim
holds, the reason, the figure) and ``results.json`` (all rows, the full configuration of every run,
versions).  Outputs are deterministic; the directory is replaced only when the run has finished.
Whatever the numbers say is the result.

Bad input (an unknown figure number, a bad --t-final) exits with code 2 and one line.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path

from nh_mujoco import errors
from nh_mujoco.ideal import SimOptions, verdict_rule
from nh_mujoco.physics.runner import PhysicsOptions
from nh_mujoco.runs import to_plain, versions
from nh_mujoco.runs.files import commit_out, prepare_out, to_jsonable
from nh_mujoco.thesis import (
    CLAIMS,
    DT,
    FAILS,
    FIG_DPI,
    FIG_SIZE_PX,
    HOLDS,
    HORIZON,
    NA,
    VEHICLE_HORIZON,
    CaseCache,
    caption_text,
    figure_row,
    plot_figure,
    select,
)

GENERATOR = "scripts/reproduce_thesis.py"
DEFAULT_OUT = "reports/thesis"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        self.exit(2, f"reproduce_thesis: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=DEFAULT_OUT, help=f"output directory (default {DEFAULT_OUT})")
    ap.add_argument("--figures", default="all",
                    help="comma list of thesis figure numbers, e.g. 3.5,6.7 (default: all)")
    ap.add_argument("--t-final", default=None,
                    help="horizon of every run [s], overriding the figures' own (for a reduced run)")
    ap.add_argument("--no-physics", action="store_true", help="skip the MuJoCo runs")
    return ap


def _t_final(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        val = float(text)
    except ValueError:
        raise errors.BadParameterError(f"--t-final must be a number of seconds, got {text!r}") from None
    SimOptions(t_final=val, dt=DT).validate()   # > 0, finite, a multiple of dt
    return val


def check_out_is_ours(out: Path) -> None:
    """The output directory is replaced at the end: refuse one that holds something else."""
    if out.exists() and out.is_dir() and any(out.iterdir()):
        res = out / "results.json"
        try:
            ours = json.loads(res.read_text()).get("generator") == GENERATOR
        except (OSError, ValueError):
            ours = False
        if not ours:
            raise errors.OutputError(f"--out {str(out)!r} exists, is not empty and is not an output of {GENERATOR}; "
                                     f"choose another directory")


# --- README ---------------------------------------------------------------------------------------------

def _fmt(x, spec=".3g") -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def _cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def _verdict(v: str) -> str:
    return f"**{v}**" if v == FAILS else v


HEADER = ("| Fig. | thesis shows | run | thesis claim | ideal status | ideal final ‖q−q*‖ | ideal settling [s] | "
          "MuJoCo status | MuJoCo final ‖q−q*‖ | MuJoCo settling [s] | ideal vs claim | MuJoCo vs claim | "
          "reason | figure |")


def table_row(row: dict) -> str:
    i, p = row["ideal"], row["physics"]
    if row["closed_loop"]:
        run = f"{row['law']} on {row['vehicle']}, IC {row['ic']}: ({', '.join(f'{v:g}' for v in row['ic_printed'])})"
        shows = f"{row['caption']} [{', '.join(row['quantities'])}]"
        img = f"![Fig. {row['number']}]({row['png']})"
    else:
        run, shows, img = "—", f"{row['caption']} (not a closed-loop figure)", "—"
    cells = [row["number"], shows, run, row["claim"] or "—",
             i["status"], _fmt(i["final_error"]), _fmt(i["settling_time"], ".2f"),
             p["status"], _fmt(p["final_error"]), _fmt(p["settling_time"], ".2f"),
             _verdict(row["ideal_vs_claim"]), _verdict(row["physics_vs_claim"]), row["reason"], img]
    return "| " + " | ".join(_cell(c) for c in cells) + " |"


def per_run_claims(rows: list[dict]) -> dict:
    """The claims of nh_mujoco.thesis.CLAIMS, one per (law, IC) as docs/thesis_results.md counts them,
    for the runs of these rows: a claim holds when the run is ``converged``."""
    seen: dict[tuple[str, str], dict] = {}
    for r in rows:
        if r["closed_loop"] and (r["law"], r["ic"]) in CLAIMS:
            seen.setdefault((r["law"], r["ic"]), r)
    phys = [r for r in seen.values() if r["physics"]["status"] not in ("not run", "not realisable", "—")]
    return dict(claims=len(seen), hold_ideal=sum(r["ideal"]["status"] == "converged" for r in seen.values()),
                physics_runs=len(phys), hold_physics=sum(r["physics"]["status"] == "converged" for r in phys))


def summary(rows: list[dict]) -> dict:
    closed = [r for r in rows if r["closed_loop"]]
    judged_i = [r for r in closed if r["ideal_vs_claim"] != NA]
    judged_p = [r for r in closed if r["physics_vs_claim"] != NA]
    return dict(
        figures=len(rows), closed_loop=len(closed), not_closed_loop=len(rows) - len(closed),
        claims_judged_ideal=len(judged_i), claims_hold_ideal=sum(r["ideal_vs_claim"] == HOLDS for r in judged_i),
        holding_ideal=[r["number"] for r in judged_i if r["ideal_vs_claim"] == HOLDS],
        claims_judged_physics=len(judged_p), claims_hold_physics=sum(r["physics_vs_claim"] == HOLDS for r in judged_p),
        holding_physics=[r["number"] for r in judged_p if r["physics_vs_claim"] == HOLDS],
        physics_not_realisable=[r["number"] for r in closed if r["physics"]["status"] == "not realisable"],
        not_applicable_claims=[r["number"] for r in closed if r["ideal_vs_claim"] == NA],
        per_run=per_run_claims(rows),
    )


def versions_text(vers: dict[str, str]) -> str:
    """The versions that produced the report (``results.json``'s ``versions``, read at generation time)."""
    return f"MuJoCo {vers['mujoco']}, numpy {vers['numpy']} (nh_mujoco {vers['nh-mujoco']}, Python {vers['python']})"


def statuses_text() -> str:
    """The status definitions, with the thresholds of ``SimOptions`` formatted, not typed."""
    return (f"Statuses as docs/thesis_results.md: {verdict_rule()}; `singular` = entered the singular set of a map "
            f"the law uses; `diverged` = beyond {SimOptions().blowup:g}.")


def render_readme(rows: list[dict], captions: dict[str, str], config: dict, summ: dict,
                  vers: dict[str, str]) -> str:
    plants = ", ".join(f"{k} {v:g} s" for k, v in config["plant_horizons"].items())
    t_note = (f"every run over {config['t_final_override']:g} s (--t-final: a reduced run, not the thesis's horizons)"
              if config["t_final_override"] is not None
              else f"horizons: vehicles {config['vehicle_horizon']:g} s, plants {plants}")
    lines = [
        "# The thesis reproduced: chapters 3-6, every closed-loop figure",
        "",
        f"Generated by `python {GENERATOR}` with {versions_text(vers)} (do not edit by hand; `results.json` "
        "holds every row, the full "
        f"configuration of every run and the versions). Each figure is regenerated from the thesis's own initial "
        f"condition and gains (`nh_mujoco/thesis/catalogue.py`: the figures and their ICs), with the "
        f"law as implemented in `nh_mujoco.controllers`, i.e. with docs/ERRATA.md applied (each figure's caption "
        f"below names the items its law corrects). Ideal kinematic model: sampled-data loop, dt = {DT:g} s, RK4. "
        f"Vehicle figures overlay the MuJoCo run (`backend=\"mujoco\"`: MJCF vehicle through the velocity-servo "
        f"layer, physics and servo limits at their defaults; dashed) on the ideal one (solid). {t_note}. "
        f"{statuses_text()} A claim *holds* when the run (or, "
        f"for a claim on the control effort or on σ, that quantity's norm) is `converged` and, if the thesis "
        f"gives a settling time, settles by then; qualitative claims (chattering, smoothness) are *not "
        f"applicable* and the row gives a measured number instead. Where a run stops (singular, diverged) the "
        f"figure ends with it, marked by a vertical line and the reason.",
        "",
        "## Summary",
        "",
        f"- {summ['figures']} figure numbers: {summ['closed_loop']} closed-loop figures, "
        f"{summ['not_closed_loop']} that are not (schematics).",
        f"- **Ideal model: {summ['claims_hold_ideal']} of {summ['claims_judged_ideal']} judged claims hold** "
        f"(Figs {', '.join(summ['holding_ideal']) or 'none'}).",
        f"- **MuJoCo: {summ['claims_hold_physics']} of {summ['claims_judged_physics']} judged claims hold** "
        f"(Figs {', '.join(summ['holding_physics']) or 'none'}); chapters 3 and 4 are plants without a MuJoCo model "
        f"(ideal only); the IC of Figs {', '.join(summ['physics_not_realisable']) or 'none'} cannot be realised in "
        f"MuJoCo.",
        f"- Not judged (qualitative claim, no claim, or the figure's gain k is undefined): Figs "
        f"{', '.join(summ['not_applicable_claims']) or 'none'}.",
        f"- Counted per run as docs/thesis_results.md counts them (one claim per law and IC, "
        f"`nh_mujoco.thesis.CLAIMS`): {summ['per_run']['hold_ideal']} of {summ['per_run']['claims']} hold in "
        f"the ideal model, {summ['per_run']['hold_physics']} of {summ['per_run']['physics_runs']} of those with a "
        f"MuJoCo run in MuJoCo. Run by run: docs/thesis_results.md (ideal) and docs/physics_results.md (MuJoCo).",
        "",
        "## Figures",
        "",
        HEADER,
        "|" + "---|" * 14,
        *[table_row(r) for r in rows],
        "",
        "## Captions",
        "",
    ]
    for r in rows:
        if r["closed_loop"]:
            lines += [f"**Fig. {r['number']}** ([{r['png']}]({r['png']})). {captions[r['number']]}", ""]
        else:
            lines += [f"**Fig. {r['number']}**: {r['caption']}: {r['what']}; not a closed-loop figure.", ""]
    return "\n".join(lines).rstrip() + "\n"


# --- main -----------------------------------------------------------------------------------------------

def run(out: Path, figures: list, t_final: float | None, physics: bool, log=print) -> dict:
    """Run, plot and tabulate ``figures`` into ``out`` (atomically); returns the results.json content."""
    final, tmp = prepare_out(out, force=True)
    try:
        cache = CaseCache(physics=physics, t_final=t_final, log=log)
        rows, captions = [], {}
        for fig in figures:
            if not fig.closed_loop:
                rows.append(figure_row(fig, None))
                log(f"Fig. {fig.number:5s} not a closed-loop figure ({fig.caption})")
                continue
            case = cache.get(fig)
            plot = plot_figure(fig, case, tmp / fig.png)
            row = figure_row(fig, case)
            row["plot_notes"] = plot["notes"]
            rows.append(row)
            captions[fig.number] = caption_text(fig, case)
            row["caption_full"] = captions[fig.number]
            log(f"Fig. {fig.number:5s} {fig.png:14s} ideal {row['ideal']['status']:13s} {row['ideal_vs_claim']:14s} "
                f"MuJoCo {row['physics']['status']:14s} {row['physics_vs_claim']}")
        config = {
            "out": str(out), "figures": [f.number for f in figures], "t_final_override": t_final, "dt": DT,
            "physics": physics, "vehicle_horizon": VEHICLE_HORIZON, "plant_horizons": dict(HORIZON),
            "sim_options": to_plain(SimOptions(dt=DT)),
            "physics_options": to_plain(PhysicsOptions()) if physics else None,
            "png": {"dpi": FIG_DPI, "size_px": list(FIG_SIZE_PX)},
        }
        runs = {}
        for case in cache.cases.values():
            name = f"{case.vehicle}/{case.law}/{case.ic.label}/t{case.t_final:g}"
            runs[name] = {
                "ideal": case.ideal.record if case.ideal.run is not None else {"refused": case.ideal.refused},
                "physics": (None if case.physics is None else
                            case.physics.record if case.physics.run is not None else {"refused": case.physics.refused}),
                "physics_absent": case.physics_absent,
                "figures": [r["number"] for r in rows if r.get("vehicle") == case.vehicle and r.get("law") == case.law
                            and r.get("ic") == case.ic.label],
            }
        summ = summary(rows)
        result = {"generator": GENERATOR, "config": config, "summary": summ, "rows": rows, "runs": runs,
                  "versions": versions()}
        (tmp / "README.md").write_text(render_readme(rows, captions, config, summ, result["versions"]))
        (tmp / "results.json").write_text(json.dumps(to_jsonable(result), indent=1, allow_nan=False) + "\n")
        commit_out(final, tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return result


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    t0 = time.perf_counter()
    try:
        figures = select(args.figures)
        t_final = _t_final(args.t_final)
        out = Path(args.out)
        check_out_is_ours(out)
        result = run(out, figures, t_final, not args.no_physics,
                     log=lambda msg: print(msg, file=sys.stderr, flush=True))
    except errors.NhMujocoError as exc:
        print(f"reproduce_thesis: error: {str(exc).replace(chr(10), ' ')}", file=sys.stderr)
        return 2
    s = result["summary"]
    print(f"wrote {args.out}: {s['figures']} figures ({s['closed_loop']} closed-loop), claims holding: ideal "
          f"{s['claims_hold_ideal']} of {s['claims_judged_ideal']}, MuJoCo {s['claims_hold_physics']} of "
          f"{s['claims_judged_physics']}; {len(result['runs'])} distinct runs; total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
