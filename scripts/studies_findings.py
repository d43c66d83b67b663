"""What the shipped studies found, written from their reports' ``summary.json`` (issue 14: no typed numbers).

    python scripts/studies_findings.py                 # print the two sections
    python scripts/studies_findings.py --write-docs    # rewrite them in studies/README.md and README.md

studies/README.md gets, per shipped study (reports/studies/<name>/summary.json, written by
``nh-mujoco sweep-report``): its runs, statuses and sweep wall time (where the sweep recorded it), and per
case the success count and the boundary of every swept axis that is not an initial-state bin (the report's
headline, resolved or not, and the logistic fit's 50 % point); README.md gets one line per study.
``tests/test_studies_findings.py`` checks that both sections are what this script writes from the
committed summaries.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import check_docs  # noqa: E402  (scripts/check_docs.py: the generated-section writer)

ROOT = Path(__file__).resolve().parents[1]
REPORTS = ROOT / "reports" / "studies"
STUDIES_README = ROOT / "studies" / "README.md"
README = ROOT / "README.md"
DOC_COMMAND = "scripts/studies_findings.py --write-docs"
ORDER = ("friction", "latency_noise_unicycle", "ic_montecarlo_car", "servo_limits_car", "robustness_10k")
"""The shipped studies in the order the docs list them (any other report directory follows)."""


def summaries() -> dict[str, dict[str, Any]]:
    """``{study: summary.json}`` of every shipped report, in :data:`ORDER`."""
    found = {p.parent.name: json.loads(p.read_text()) for p in sorted(REPORTS.glob("*/summary.json"))}
    return {name: found[name] for name in sorted(found, key=lambda n: (ORDER + (n,)).index(n))}


def _swept(axis: str) -> bool:
    return not axis.startswith("q0")


def _successes(summary: dict[str, Any], case: str) -> tuple[int, int]:
    """(successes, runs) of ``case``, from its first swept axis's levels (each run is in one level)."""
    for b in summary["boundaries"]:
        if b["case"] == case:
            return sum(r["succeeded"] for r in b["rates"]), sum(r["n"] for r in b["rates"])
    return 0, 0


def _fit(summary: dict[str, Any], case: str, axis: str) -> str:
    for f in summary.get("logistic_fits", []):
        if f["case"] == case and f["axis"] == axis and f.get("ok"):
            return f"; logistic fit: {f['text'].split(', slope')[0]}"
    return ""


def _wall(summary: dict[str, Any]) -> str:
    """``, swept in 1153 s of wall time (0.94 runs/s)`` where the sweep recorded its time."""
    wall = summary.get("sweep_wall_time_s")
    if not wall:
        return ""
    return f", swept in {wall:.0f} s of wall time ({summary['n_rows'] / wall:.3g} runs/s)"


def study_section(name: str, s: dict[str, Any]) -> list[str]:
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items()))
    lines = [f"* **`{name}`** ([report](../reports/studies/{name}/report.md)): {s['n_runs']} runs "
             f"({statuses}){_wall(s)}."]
    cases = list(dict.fromkeys(b["case"] for b in s["boundaries"]))
    for case in cases:
        ok, n = _successes(s, case)
        lines.append(f"  * `{case}`: {ok}/{n} succeed.")
        for b in s["boundaries"] + s.get("conditional_boundaries", []):
            if b["case"] == case and _swept(b["axis"]) and _swept(b.get("condition") or "") and b["headline"]:
                where = f" (at {b['condition']})" if b.get("condition") else ""
                fit = "" if b.get("condition") else _fit(s, case, b["axis"])
                lines.append(f"    * `{b['axis']}`{where}: {b['headline']}{fit}")
    return lines


def findings_markdown(all_summaries: dict[str, dict[str, Any]]) -> str:
    """The section of studies/README.md."""
    lines = ["Success = `converged` or `practical` (each report's threshold: a level works when at least half "
             "of its runs succeed); a boundary is *resolved* only where the 95 % Wilson intervals of the two "
             "neighbouring levels separate, else the report says how many runs per level it would need. "
             "Initial-state bins are in the reports.", ""]
    for name, s in all_summaries.items():
        lines += study_section(name, s)
    return "\n".join(lines)


def _main_boundary(summary: dict[str, Any], case: str) -> str:
    """`` (works for friction ≥ 0.15, resolved)``: the case's first swept axis's headline, shortened."""
    for b in summary["boundaries"]:
        if b["case"] == case and _swept(b["axis"]) and b["headline"]:
            head = b["headline"]
            if not head.startswith("**"):                 # e.g. fails over the whole swept range 0.2 … 1
                return f" (`{b['axis']}`: {head.split(' (')[0]})"
            bold = head.split("**")[1]
            if b["axis"] not in bold:
                bold = f"`{b['axis']}`: {bold}"
            return f" ({bold})" if "not resolved" in bold else f" ({bold}, {'' if b['resolved'] else 'not '}resolved)"
    return ""


def readme_markdown(all_summaries: dict[str, dict[str, Any]]) -> str:
    """The one-line-per-study summary of README.md: each case's success count."""
    lines = []
    for name, s in all_summaries.items():
        cases = list(dict.fromkeys(b["case"] for b in s["boundaries"]))
        parts = [f"`{c}` {'/'.join(map(str, _successes(s, c)))}{_main_boundary(s, c)}" for c in cases]
        lines.append(f"* [`{name}`](reports/studies/{name}/report.md): {s['n_runs']} runs{_wall(s)}; "
                     f"success: {', '.join(parts)}.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write-docs", action="store_true", help="rewrite the sections in studies/README.md and README.md")
    args = ap.parse_args(argv)
    found = summaries()
    if args.write_docs:
        check_docs.write_section(STUDIES_README, DOC_COMMAND, findings_markdown(found))
        check_docs.write_section(README, DOC_COMMAND, readme_markdown(found))
    else:
        print(findings_markdown(found), "", readme_markdown(found), sep="\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
