"""The report directory: :func:`write_report` (plots, ``report.md``, ``summary.json`` and the rows),
written atomically.
"""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from nh_mujoco import errors
from nh_mujoco.runs import files as run_files
from nh_mujoco.studies import stats
from nh_mujoco.studies.report.analysis import Analysis, analyse, load, missing_runs, rates_of
from nh_mujoco.studies.report.rendering import (
    RESULTS_COPY_LIMIT,
    markdown,
    plot_deviations,
    plot_heatmap,
    plot_vs_axis,
    results_note,
    safe_name,
    sweep_wall_time,
)
from nh_mujoco.studies.store import ResultStore


def write_report(results_dir: str | Path, out: str | Path, *, heatmap: Sequence[str] | None = None,
                 threshold: float | None = None, bins: int | None = None, force: bool = False,
                 command: str | None = None) -> tuple[Path, Analysis]:
    """Write the report of ``results_dir`` into directory ``out`` (atomically; ``force`` replaces it)."""
    final = run_files.check_out(out, force=force)
    study, df = load(results_dir)
    res, rep = Path(results_dir).resolve(), final.resolve()
    if rep == res or res in rep.parents or rep in res.parents:
        raise errors.OutputError(f"--out {str(out)!r} would replace or sit inside the results {str(results_dir)!r} "
                                 f"(or contain them): choose a report directory outside it")
    missing = missing_runs(study, df)
    if missing:
        print(f"nh-mujoco: warning: the sweep is incomplete: {missing} of {len(study['run_ids'])} runs have no row "
              f"(resume it with --resume); the report covers the {len(df)} that do", file=sys.stderr)
    an = analyse(df, study, heatmap=heatmap, threshold=threshold, bins=bins)
    commands = _commands(study, results_dir, out, command)
    final, tmp = run_files.prepare_out(final, force=force)
    try:
        images = _plots(an, tmp)
        copied, size = _copy_rows(ResultStore(results_dir), tmp)
        text = markdown(an, commands=commands, images=images, results_note=results_note(copied, size))
        (tmp / "report.md").write_text(_banners(text, an, missing))
        files = ["report.md", "summary.json"] + [n for _, n in images] + (["results.parquet"] if copied else [])
        summary = _summary(an, commands, missing, files)
        (tmp / "summary.json").write_text(json.dumps(run_files.to_jsonable(summary), indent=1, allow_nan=False) + "\n")
        return run_files.commit_out(final, tmp), an
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _commands(study: Mapping[str, Any], results_dir: str | Path, out: str | Path, command: str | None) -> list[str]:
    """The commands that regenerate the results and the report (and the same through ``python -m``)."""
    sweep_cmd = study.get("command") or f"nh-mujoco sweep {study.get('path')} --out {results_dir}"
    report_cmd = command or f"nh-mujoco sweep-report {results_dir} --out {out}"
    return [sweep_cmd, report_cmd, "# the same without the nh-mujoco entry point:",
            "# python -m nh_mujoco.studies " + sweep_cmd.removeprefix("nh-mujoco "),
            "# python -m nh_mujoco.studies " + report_cmd.removeprefix("nh-mujoco ")]


def _plots(an: Analysis, tmp: Path) -> list[tuple[str, str]]:
    """Write the plots into ``tmp``; their (title, file name)."""
    images = []
    if an.heatmap:
        plot_heatmap(an, tmp / "heatmap.png")
        images.append((f"Success rate over `{an.heatmap[0]}` × `{an.heatmap[1]}`", "heatmap.png"))
    for axis in an.axes:
        name = f"vs_{safe_name(axis)}.png"
        plot_vs_axis(an, axis, tmp / name)
        images.append((f"Success rate (95 % intervals{', logistic fit' if an.levels[axis].numeric else ''}), "
                       f"final-window max error, final error and max deviation against `{axis}`", name))
    plot_deviations(an, tmp / "deviations.png")
    images.append(("Distribution of the deviations", "deviations.png"))
    return images


def _copy_rows(store: ResultStore, tmp: Path) -> tuple[bool, int]:
    """Copy the rows to ``tmp/results.parquet`` when the part files total less than the limit:
    (copied, their size)."""
    size = sum(f.stat().st_size for f in store.part_files())
    copied = size < RESULTS_COPY_LIMIT
    if copied:
        pq.write_table(store.read_table(), tmp / "results.parquet", compression="zstd")
    return copied, size


def _banners(text: str, an: Analysis, missing: int) -> str:
    """``text`` with a banner under its title for rows of several versions and for an incomplete sweep."""
    df = an.df
    n_versions = int(df["versions_json"].nunique()) if "versions_json" in df.columns else 1
    if n_versions > 1:
        head, rest = text.split("\n", 1)
        text = (f"{head}\n\n**The rows come from {n_versions} different sets of versions** (a sweep resumed "
                f"after an upgrade?); `versions_json` of each row in the results names them.\n{rest}")
        print(f"nh-mujoco: warning: the rows come from {n_versions} different sets of versions", file=sys.stderr)
    if missing:
        head, rest = text.split("\n", 1)
        text = (f"{head}\n\n**INCOMPLETE: {missing} of {len(an.study['run_ids'])} runs of this study have no row** "
                f"(an interrupted sweep; `nh-mujoco sweep ... --resume` runs them). Boundaries below are "
                f"of the {len(df)} runs that finished and may move.\n{rest}")
    return text


def _summary(an: Analysis, commands: Sequence[str], missing: int, files: list[str]) -> dict[str, Any]:
    """What ``summary.json`` holds: the numbers of the Markdown."""
    df = an.df
    return {"study": an.study.get("name"), "commands": list(commands[:2]), "threshold": an.threshold,
            "missing_runs": missing,
            "axes": an.axes, "heatmap": list(an.heatmap) if an.heatmap else None,
            "n_runs": int(len(df)), "n_rows": an.n_rows, "merged_identical_rows": an.merged,
            "statuses": {k: int(v) for k, v in df["status"].value_counts().items()},
            "confidence": stats.CONFIDENCE, "interval": "wilson", "low_n": stats.LOW_N,
            "levels": {a: [{"level": r.level.label, "value": r.level.value, "n": r.n, "low_n": r.low_n}
                           for r in rates_of(df, an.levels[a])] for a in an.axes},
            "boundaries": [b.record() for b in an.boundaries],
            "conditional_boundaries": [b.record() for b in an.conditional],
            "logistic_fits": [f.record() for f in an.fits],
            "sweep_wall_time_s": sweep_wall_time(an.study),
            "files": files}
