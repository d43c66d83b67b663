"""Study report rendering: the plots (matplotlib, Agg) and the Markdown of an
:class:`~nh_mujoco.studies.report.analysis.Analysis`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from nh_mujoco.studies.report.analysis import SUCCESS, VERDICTS, Analysis, Boundary, Levels, rates_of

RESULTS_COPY_LIMIT = 1_000_000
"""The rows are copied into the report (``results.parquet``) when the part files total less [bytes]."""


# --- plots -------------------------------------------------------------------------------------------------


def safe_name(name: str) -> str:
    """``name`` usable as a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def plot_heatmap(an: Analysis, path: Path) -> None:
    """Success rate over the two heatmap axes (one panel per case unless an axis is ``case``)."""
    assert an.heatmap is not None
    a, b = an.heatmap
    df = an.df
    verdict = df["status"].isin(VERDICTS)
    succ = df["status"].isin(SUCCESS)
    panels = [None] if "case" in (a, b) else an.cases
    fig, axs = plt.subplots(1, len(panels), figsize=(max(4.8, 1.0 + 0.9 * len(an.levels[a].levels)) * len(panels),
                                                     max(3.6, 1.4 + 0.45 * len(an.levels[b].levels))),
                            squeeze=False, layout="constrained")
    for ax, case in zip(axs[0], panels, strict=False):
        la, lb = an.levels[a], an.levels[b]
        mat = np.full((len(lb.levels), len(la.levels)), np.nan)
        txt = [["" for _ in la.levels] for _ in lb.levels]
        base = verdict if case is None else verdict & (df["case"] == case)
        for j, ya in enumerate(lb.levels):
            for i, xa in enumerate(la.levels):
                sel = base & (la.codes == xa.index) & (lb.codes == ya.index)
                n = int(sel.sum())
                if n:
                    k = int((sel & succ).sum())
                    mat[j, i] = k / n
                    txt[j][i] = f"{k}/{n}"
        im = ax.imshow(mat, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        for j in range(mat.shape[0]):
            for i in range(mat.shape[1]):
                if txt[j][i]:
                    ax.text(i, j, txt[j][i], ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(la.levels)), [lv.label for lv in la.levels], rotation=45, ha="right", fontsize=8)
        ax.set_yticks(range(len(lb.levels)), [lv.label for lv in lb.levels], fontsize=8)
        ax.set(xlabel=a, ylabel=b, title="success rate" + (f": {case}" if case else ""))
    fig.colorbar(im, ax=axs[0].tolist(), label="converged or practical (fraction of runs)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _tolerances(df: pd.DataFrame) -> tuple[float, float]:
    tol, rad = 0.01, 0.1
    for text in df.get("resolved_json", pd.Series(dtype=str)).dropna():
        if text:
            opt = json.loads(text).get("options", {})
            return float(opt.get("tol", tol)), float(opt.get("practical_radius", rad))
    return tol, rad


def plot_vs_axis(an: Analysis, axis: str, path: Path) -> None:
    """Final error and max position deviation against ``axis``, per case (median, IQR, range, runs)."""
    df, lv = an.df, an.levels[axis]
    metrics = [("final_error_norm", "final ‖q − q*‖"),
               ("max_position_deviation", "max position deviation vs ideal [m]")]
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.5))
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.14, top=0.9, wspace=0.22)
    for ax, (metric, label) in zip(axs, metrics, strict=False):
        if metric not in df.columns:
            ax.set_visible(False)
            continue
        for c, case in enumerate(an.cases):
            _vs_case(ax, an, lv, metric, c, case)
        if metric == "final_error_norm":
            _tolerance_lines(ax, df)
        _vs_style(ax, lv, axis, label)
    axs[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{an.study.get('name', '')}: against {axis} (o success, x failure; band 25-75 %, line "
                 f"median, bar min-max)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _vs_case(ax: Any, an: Analysis, lv: Levels, metric: str, c: int, case: str) -> None:
    """Case number ``c``'s runs (o success, x failure) and its per-level percentiles of ``metric``."""
    df = an.df
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    color = colors[c % len(colors)]
    verdict = df["status"].isin(VERDICTS)
    succ = df["status"].isin(SUCCESS)
    xs_of = {lev.index: (float(lev.value) if lv.numeric else float(lev.index)) for lev in lv.levels}
    n_cases = len(an.cases)
    sel_case = verdict & (df["case"] == case) & (lv.codes >= 0)
    vals = df.loc[sel_case, metric].to_numpy(dtype=float)
    xs = np.array([xs_of[i] for i in lv.codes[sel_case]], dtype=float)
    if not lv.numeric:
        xs = xs + (c - (n_cases - 1) / 2) * 0.08
    floor = 1e-6
    vals_plot = np.maximum(vals, floor)
    ok = succ[sel_case].to_numpy()
    ax.scatter(xs[ok], vals_plot[ok], s=12, color=color, alpha=0.45, marker="o")
    ax.scatter(xs[~ok], vals_plot[~ok], s=18, color=color, alpha=0.7, marker="x")
    stats = []
    for lev in lv.levels:
        v = df.loc[sel_case & (lv.codes == lev.index), metric].to_numpy(dtype=float)
        v = v[np.isfinite(v)]
        if len(v):
            x = xs_of[lev.index] + (0 if lv.numeric else (c - (n_cases - 1) / 2) * 0.08)
            stats.append((x, *np.maximum(np.percentile(v, [0, 25, 50, 75, 100]), floor)))
    if stats:
        st = np.array(stats)
        ax.plot(st[:, 0], st[:, 3], "-", color=color, lw=1.8, label=f"{case} (median)")
        ax.fill_between(st[:, 0], st[:, 2], st[:, 4], color=color, alpha=0.18, lw=0)
        ax.vlines(st[:, 0], st[:, 1], st[:, 5], color=color, lw=0.8, alpha=0.6)


def _tolerance_lines(ax: Any, df: pd.DataFrame) -> None:
    tol, rad = _tolerances(df)
    ax.axhline(tol, color="k", ls=":", lw=0.8)
    ax.axhline(rad, color="k", ls="--", lw=0.8)
    ax.text(0.005, tol, f"tol {tol:g}", va="bottom", fontsize=7, transform=ax.get_yaxis_transform())
    ax.text(0.005, rad, f"practical {rad:g}", va="bottom", fontsize=7, transform=ax.get_yaxis_transform())


def _vs_style(ax: Any, lv: Levels, axis: str, label: str) -> None:
    ax.set_yscale("log")
    if lv.log:
        ax.set_xscale("log")
    elif lv.symlog is not None:
        ax.set_xscale("symlog", linthresh=lv.symlog)
        ax.set_xlim(-0.5 * lv.symlog, 1.5 * max(lv.numbers()))
    if not lv.numeric:
        ax.set_xticks(range(len(lv.levels)), [x.label for x in lv.levels], rotation=30, ha="right", fontsize=8)
    ax.set(xlabel=axis + (" (bin medians)" if lv.binned else ""), ylabel=label)
    ax.grid(True, alpha=0.25)


def plot_deviations(an: Analysis, path: Path) -> None:
    df = an.df[an.df["status"].isin(VERDICTS)]
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2))
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.9, wspace=0.2)
    metrics = [("max_position_deviation", "max position deviation vs ideal [m]"),
               ("max_heading_deviation", "max heading deviation vs ideal [rad]")]
    for ax, (metric, label) in zip(axs, metrics, strict=False):
        if metric not in df.columns or df[metric].dropna().empty:
            ax.set_visible(False)
            continue
        v = np.maximum(df[metric].to_numpy(dtype=float), 1e-6)
        edges = np.logspace(np.log10(v.min()) - 0.05, np.log10(v.max()) + 0.05, 30)
        for case in an.cases:
            w = np.maximum(df.loc[df["case"] == case, metric].to_numpy(dtype=float), 1e-6)
            ax.hist(w, bins=edges, histtype="step", lw=1.6, label=f"{case} (n={len(w)}, median {np.median(w):.3g})")
        ax.set_xscale("log")
        ax.set(xlabel=label, ylabel="runs")
        ax.legend(fontsize=7)
    fig.suptitle(f"{an.study.get('name', '')}: distribution of the deviation from the ideal sampled run", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- Markdown ----------------------------------------------------------------------------------------------


def _med(s: pd.Series) -> str:
    v = s.dropna().to_numpy(dtype=float)
    return f"{np.median(v):.3g}" if len(v) else "—"


def results_note(copied: bool, size: int) -> str:
    if copied:
        return (f"The rows are in `results.parquet` next to this file ({size / 1e3:.0f} kB of part files; "
                f"`pandas.read_parquet`), one per run with its full config.")
    return (f"The rows ({size / 1e6:.1f} MB of part files) are not copied here (limit "
            f"{RESULTS_COPY_LIMIT / 1e6:.0f} MB): regenerate them with the first command.")


def markdown(an: Analysis, *, commands: Sequence[str], images: Sequence[tuple[str, str]],
             results_note: str = "") -> str:
    """The text of ``report.md``."""
    lines = _md_head(an, commands) + _md_cases(an) + _md_boundaries(an) + _md_levels(an) + _md_errors(an)
    lines += ["## Plots", ""]
    if an.heatmap_note:
        lines += [f"(No heatmap: {an.heatmap_note}.)", ""]
    for title, name in images:
        lines += [f"{title}", "", f"![{title}]({name})", ""]
    st = an.study
    vers = st.get("versions", {})
    lines += ["## Provenance", "",
              f"Study file `{st.get('path')}` ({st.get('n_runs')} runs, results created {st.get('created', '?')}); "
              f"versions: " + ", ".join(f"{k} {v}" for k, v in vers.items()) + ". Every row of the results holds its "
              "full config (`config_json`, hashed into `run_id`; `resolved_json` with every default). "
              + results_note, ""]
    return "\n".join(lines)


def _md_head(an: Analysis, commands: Sequence[str]) -> list[str]:
    """Title, description, the commands and the run counts (with notes on zip groups and seeds)."""
    df, st = an.df, an.study
    lines = [f"# Study `{st.get('name', '?')}`", ""]
    if st.get("description"):
        lines += [st["description"].strip(), ""]
    lines += ["Regenerate (results, then this report):", "", "```bash", *commands, "```", ""]
    n, n_err = len(df), int((df["status"] == "error").sum())
    notes = []
    groups: dict[Any, list[str]] = {}
    for ax in st.get("axes", []):
        if ax["kind"] == "zip":
            groups.setdefault(ax.get("group"), []).append(ax["key"])
        if ax["kind"] == "seeds":
            notes.append(f"seeds {', '.join(str(v) for v in ax.get('values', []))} are replicates, pooled in "
                         f"every level")
    for keys in groups.values():
        if len(keys) > 1:
            notes.append(f"`{keys[0]}` stands for its zip group ({', '.join(f'`{k}`' for k in keys)} move together)")
    return lines + [f"**{n} runs** ({n - n_err} with a verdict, {n_err} raised an error), "
                    f"{len(an.cases)} case(s), axes: {', '.join(f'`{a}`' for a in an.axes) or 'none'}. "
                    f"Success = `converged` or `practical`; a level *works* when at least "
                    f"{an.threshold:.0%} of its runs succeed. Deviation = the MuJoCo run against the ideal sampled "
                    f"run of the same law at the same dt (reference point, over the time both last)."
                    + "".join(f" Note: {x}." for x in notes), ""]


def _md_cases(an: Analysis) -> list[str]:
    """One table row per case: run counts per status, success, medians."""
    df = an.df
    lines = ["## Cases", "",
             "| case | vehicle | law | runs | " + " | ".join(VERDICTS) + " | error | success | median final ‖q−q*‖ | "
             "median max position dev. [m] | median saturation (any limit) | median max slip [m/s] |",
             "|---|---|---|---|" + "---|" * len(VERDICTS) + "---|---|---|---|---|---|"]
    for case in an.cases:
        d = df[df["case"] == case]
        counts = d["status"].value_counts()
        verdict = d["status"].isin(VERDICTS)
        k, m = int(d["status"].isin(SUCCESS).sum()), int(verdict.sum())
        cells = [str(int(counts.get(s, 0))) for s in VERDICTS]
        med = {col: _med(d.loc[verdict, col]) if col in d.columns else "—"
               for col in ("final_error_norm", "max_position_deviation", "saturation_any", "slip_max")}
        lines.append(f"| {case} | {d['vehicle'].iloc[0]} | {d['controller'].iloc[0]} | {len(d)} | " + " | ".join(cells)
                     + f" | {int(counts.get('error', 0))} | {k}/{m} | {med['final_error_norm']} | "
                     f"{med['max_position_deviation']} | {med['saturation_any']} | {med['slip_max']} |")
    lines.append("")
    return lines


def _md_per_case(an: Analysis, bounds: Sequence[Boundary], item: Callable[[Boundary], str]) -> list[str]:
    out: list[str] = []
    for case in an.cases:
        out += [f"**{case}**", ""] + [item(bd) for bd in bounds if bd.case == case] + [""]
    return out


def _md_boundaries(an: Analysis) -> list[str]:
    lines = ["## Where each law stops working", ""]
    lines += _md_per_case(an, an.boundaries, lambda bd: f"- `{bd.axis}`: {bd.text()}")
    if an.conditional and an.heatmap:
        a, b = an.heatmap
        lines += [f"### Along each heatmap axis at every level of the other (`{a}` × `{b}`)", ""]
        lines += _md_per_case(an, an.conditional, lambda bd: f"- `{bd.axis}` at {bd.condition}: {bd.text()}")
    return lines


def _md_levels(an: Analysis) -> list[str]:
    """Per axis: a table of successes per level and case."""
    df = an.df
    lines = ["## Success per level", ""]
    for axis in an.axes:
        lv = an.levels[axis]
        lines += [f"`{axis}`" + (" (quantile bins)" if lv.binned else ""), "",
                  f"| {axis} | " + " | ".join(an.cases) + " |", "|---|" + "---|" * len(an.cases)]
        rates = {c: rates_of(df, lv, df["case"] == c) for c in an.cases}
        for i, level in enumerate(lv.levels):
            cells = []
            for c in an.cases:
                r = rates[c][i]
                cells.append(f"{r.succeeded}/{r.n}" if r.n else "—")
            lines.append(f"| {level.label} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _md_errors(an: Analysis) -> list[str]:
    err = an.df[an.df["status"] == "error"]
    if not len(err):
        return []
    lines = ["## Runs that raised", ""]
    for msg, cnt in err["error"].value_counts().head(10).items():
        lines.append(f"- {cnt} × {msg}")
    lines.append("")
    return lines
