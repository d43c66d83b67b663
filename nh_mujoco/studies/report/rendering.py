"""Study report rendering: the plots (matplotlib, Agg) and the Markdown of an
:class:`~nh_mujoco.studies.report.analysis.Analysis`.
"""

from __future__ import annotations

import json
import re
import textwrap
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from nh_mujoco.runs.plotting import MAX_LOG_LABELS, readable_log_axes
from nh_mujoco.studies import stats
from nh_mujoco.studies.report.analysis import SUCCESS, VERDICTS, Analysis, Boundary, Levels, Rate, rates_of

RESULTS_COPY_LIMIT = 8_000_000
"""The rows are copied into the report (``results.parquet``) when the part files total less [bytes]
(8 MB: the 10,000 rows of studies/robustness_10k.toml are 3.3 MB, and they replay by run-id)."""
SHORT_COMPARISON = 0.1
"""A run whose MuJoCo and ideal runs both exist over less than this fraction of its horizon is counted as a
short comparison: its deviation says little."""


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
                    lo, hi = stats.wilson(k, n)
                    txt[j][i] = f"{k}/{n}\n[{lo:.2f}, {hi:.2f}]"
        im = ax.imshow(mat, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        for j in range(mat.shape[0]):
            for i in range(mat.shape[1]):
                if txt[j][i]:
                    ax.text(i, j, txt[j][i], ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(la.levels)), [lv.label for lv in la.levels], rotation=45, ha="right", fontsize=8)
        ax.set_yticks(range(len(lb.levels)), [lv.label for lv in lb.levels], fontsize=8)
        ax.set(xlabel=a, ylabel=b, title="success rate" + (f": {case}" if case else ""))
    fig.colorbar(im, ax=axs[0].tolist(), label="converged or practical (fraction of runs; cells: k/n [95 % Wilson])")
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
    """:func:`figure_vs_axis` written to ``path``."""
    _save(figure_vs_axis(an, axis), path)


def _save(fig: Any, path: Path) -> None:
    try:
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)


def figure_vs_axis(an: Analysis, axis: str) -> Any:
    """Against ``axis``, per case: the success rate with its 95 % Wilson intervals and the logistic fit
    (numeric axes), and the final-window maximum error (what success is judged on), the final error and the
    max position deviation (median, IQR, range, runs)."""
    df, lv = an.df, an.levels[axis]
    metrics = [("final_window_max_error", "final-window max ‖q − q*‖\n(success is judged on it)"),
               ("final_error_norm", "final ‖q − q*‖"),
               ("max_position_deviation", "max position deviation vs ideal [m]")]
    fig, axs = plt.subplots(2, 2, figsize=(12, 8.4))
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.08, top=0.92, wspace=0.22, hspace=0.3)
    flat = axs.ravel()
    _success_panel(flat[0], an, axis)
    for ax, (metric, label) in zip(flat[1:], metrics, strict=False):
        if metric not in df.columns:
            ax.set_visible(False)
            continue
        for c, case in enumerate(an.cases):
            _vs_case(ax, an, lv, metric, c, case)
        if metric in ("final_error_norm", "final_window_max_error"):
            _tolerance_lines(ax, df)
        _vs_style(ax, lv, axis, label)
    shown = [ax for ax in flat[1:] if ax.get_visible()]
    if shown:
        shown[0].legend(fontsize=7, loc="best")
    fig.suptitle("\n".join(textwrap.wrap(
        f"{an.study.get('name', '')}: against {axis} (top left: success rate, bars 95 % Wilson intervals, line "
        f"logistic fit with its 95 % band; others: o success, x failure; band 25-75 %, line median, bar min-max)",
        width=150)), fontsize=9)
    readable_log_axes(fig)
    if (lv.log or lv.symlog is not None) and not lv.binned and len(lv.levels) <= MAX_LOG_LABELS:
        for ax in flat:          # a few log-spaced levels: labelled at their values
            ax.set_xticks([float(x.value) for x in lv.levels], [f"{float(x.value):g}" for x in lv.levels])
    return fig


def _success_panel(ax: Any, an: Analysis, axis: str) -> None:
    """Success rate per level and case with its Wilson interval, and the logistic curve of each fit."""
    df, lv = an.df, an.levels[axis]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    n_cases = len(an.cases)
    for c, case in enumerate(an.cases):
        color = colors[c % len(colors)]
        rs = [r for r in rates_of(df, lv, df["case"] == case) if r.n]
        if not rs:
            continue
        shift = 0.0 if lv.numeric else (c - (n_cases - 1) / 2) * 0.08
        xs = np.array([(float(r.level.value) if lv.numeric else float(r.level.index)) + shift for r in rs])
        p = np.array([r.rate for r in rs])
        ci = np.array([r.ci for r in rs])
        ax.errorbar(xs, p, yerr=[p - ci[:, 0], ci[:, 1] - p], fmt="o", ms=4, color=color, capsize=3, lw=1,
                    label=f"{case}")
        if lv.numeric:
            fit = an.fit(case, axis)
            if fit.ok:
                grid = _grid(lv, df.loc[df["case"] == case, axis])
                mid, lo, hi = fit.predict(grid)
                ax.plot(grid, mid, "-", color=color, lw=1.4, label=f"{case}: logistic, 50 % at {fit.x50:.3g}")
                ax.fill_between(grid, lo, hi, color=color, alpha=0.15, lw=0)
    ax.axhline(an.threshold, color="k", ls=":", lw=0.8)
    _vs_style(ax, lv, axis, "success rate (converged or practical)")
    ax.set_yscale("linear")
    ax.set_ylim(-0.04, 1.04)
    ax.legend(fontsize=6, loc="best")


def _grid(lv: Levels, values: pd.Series) -> np.ndarray:
    v = values.dropna().to_numpy(dtype=float)
    lo, hi = float(v.min()), float(v.max())
    if lv.log and lo > 0:
        return np.geomspace(lo, hi, 200)
    if lv.symlog is not None and lo >= 0:
        return np.concatenate([np.linspace(lo, lv.symlog, 20), np.geomspace(lv.symlog, hi, 180)])
    return np.linspace(lo, hi, 200)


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
    """:func:`figure_deviations` written to ``path``."""
    _save(figure_deviations(an), path)


def figure_deviations(an: Analysis) -> Any:
    """Histograms (log-spaced bins) of the max position and heading deviations, per case."""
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
    readable_log_axes(fig)
    return fig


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
    lines = (_md_head(an, commands) + _md_cases(an) + _md_boundaries(an) + _md_fits(an) + _md_levels(an)
             + _md_errors(an))
    lines += ["## Plots", ""]
    if an.heatmap_note:
        lines += [f"(No heatmap: {an.heatmap_note}.)", ""]
    for title, name in images:
        lines += [f"{title}", "", f"![{title}]({name})", ""]
    st = an.study
    vers = st.get("versions", {})
    lines += ["## Provenance", "",
              f"Study file `{st.get('path')}` ({st.get('n_runs')} runs, results created {st.get('created', '?')}"
              f"{_md_wall_time(st)}); "
              f"versions: " + ", ".join(f"{k} {v}" for k, v in vers.items()) + ". Every row of the results holds its "
              "full config (`config_json`, hashed into `run_id`; `resolved_json` with every default). "
              + results_note, ""]
    return "\n".join(lines)


def _md_wall_time(study: Mapping[str, Any]) -> str:
    """``, swept in N s of wall time (workers ...)`` from the sessions that recorded it, else ""."""
    wall = sweep_wall_time(study)
    if wall is None:
        return ""
    workers = sorted({str(s["workers"]) if s.get("workers") is not None else str(s.get("scheduler") or "default")
                      for s in study.get("sessions", [])})
    return f", swept in {wall:.0f} s of wall time ({len(study['sessions'])} session(s), workers {', '.join(workers)})"


def sweep_wall_time(study: Mapping[str, Any]) -> float | None:
    """The study's sweep wall time [s]: the sum over its sessions, when every session recorded it."""
    sessions = study.get("sessions") or []
    if not sessions or any("elapsed_s" not in s for s in sessions):
        return None
    return float(sum(s["elapsed_s"] for s in sessions))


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
                         f"every level (where the noise is zero they are the same run, counted once)")
    for keys in groups.values():
        if len(keys) > 1:
            notes.append(f"`{keys[0]}` stands for its zip group ({', '.join(f'`{k}`' for k in keys)} move together)")
    if an.merged:
        notes.append(f"{an.merged} of the {an.n_rows} rows are identical runs merged into others: they differ "
                     f"only in the noise seed while the noise is zero (the same physics), so each such set is "
                     f"counted once, not as replicates")
    notes.append(f"every rate carries its 95 % Wilson score interval [lo, hi]; a boundary is stated only where "
                 f"the intervals of the two neighbouring levels separate, else it is *not resolved* and the "
                 f"runs per level that would separate the two observed rates are given; levels with fewer than "
                 f"{stats.LOW_N} runs are marked †")
    return lines + [f"**{n} runs** ({n - n_err} with a verdict, {n_err} raised an error), "
                    f"{len(an.cases)} case(s), axes: {', '.join(f'`{a}`' for a in an.axes) or 'none'}. "
                    f"Success = `converged` or `practical`; a level *works* when at least "
                    f"{an.threshold:.0%} of its runs succeed. Deviation = the MuJoCo run against the ideal sampled "
                    f"run of the same law at the same dt (reference point, over the time both last: the Cases "
                    f"table gives that span, *compared until*)."
                    + "".join(f" Note: {x}." for x in notes), ""]


def compared_span(d: pd.DataFrame) -> str:
    """The span over which a case's deviations were measured: the median ``compared_until`` and how many runs
    were compared over less than :data:`SHORT_COMPARISON` of their horizon (``30 (2 of 160 < 10 %)``)."""
    if "compared_until" not in d.columns or not len(d):
        return "—"
    until = pd.to_numeric(d["compared_until"], errors="coerce")
    short = int((until < SHORT_COMPARISON * pd.to_numeric(d["t_final"], errors="coerce")).sum()) \
        if "t_final" in d.columns else 0
    return f"{_med(until)} ({short} of {len(d)} < {SHORT_COMPARISON:.0%})"


def _md_cases(an: Analysis) -> list[str]:
    """One table row per case: run counts per status, success, medians."""
    df = an.df
    lines = ["## Cases", "",
             "| case | vehicle | law | runs | " + " | ".join(VERDICTS) + " | error | success | median final ‖q−q*‖ | "
             "median max position dev. [m] | compared until: median [s] (runs < "
             f"{SHORT_COMPARISON:.0%} of the horizon) | median saturation (any limit) | median max slip [m/s] |",
             "|---|---|---|---|" + "---|" * len(VERDICTS) + "---|---|---|---|---|---|---|"]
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
                     f"{med['max_position_deviation']} | {compared_span(d.loc[verdict])} | {med['saturation_any']} | "
                     f"{med['slip_max']} |")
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


def _md_fits(an: Analysis) -> list[str]:
    """The logistic fit of each case against each numeric axis."""
    if not an.fits:
        return []
    lines = ["## Logistic fit against each numeric axis", "",
             "P(success) = 1 / (1 + exp(−(b0 + b1 x))) fitted to every run of the case (pooled over the other "
             "axes; `statsmodels` Logit; x the axis value, or its logarithm where the levels are log-spaced); the "
             "50 % point is −b0/b1 with a 95 % interval by the delta method. A smooth estimate, not a measured "
             "value; no fit where every run succeeds, every run fails or the runs are separated by the axis.", ""]
    for f in an.fits:
        lo, hi = an.df[f.axis].min(), an.df[f.axis].max()
        out = ""
        if f.fit.ok and not (lo <= f.fit.x50_ci[0] and f.fit.x50_ci[1] <= hi):
            out = f" (the interval reaches outside the swept range {lo:.4g} … {hi:.4g})"
        lines.append(f"- **{f.case}**, `{f.axis}`: {f.text()}{out}")
    return lines + [""]


def _cell(r: Rate) -> str:
    return (r.text() + (" †" if r.low_n else "")) if r.n else "—"


def _md_levels(an: Analysis) -> list[str]:
    """Per axis: a table of successes per level and case (with intervals), and the runs per level."""
    df = an.df
    lines = ["## Success per level", "",
             f"Cells: successes/runs [95 % Wilson interval]; † fewer than {stats.LOW_N} runs. *runs*: the runs "
             f"with a verdict at the level, all cases (pooled over the other axes).", ""]
    for axis in an.axes:
        lv = an.levels[axis]
        lines += [f"`{axis}`" + (" (quantile bins)" if lv.binned else ""), "",
                  f"| {axis} | runs | " + " | ".join(an.cases) + " |", "|---|---|" + "---|" * len(an.cases)]
        rates = {c: rates_of(df, lv, df["case"] == c) for c in an.cases}
        total = rates_of(df, lv)
        for i, level in enumerate(lv.levels):
            cells = [_cell(rates[c][i]) for c in an.cases]
            lines.append(f"| {level.label} | {total[i].n}{' †' if total[i].low_n else ''} | " + " | ".join(cells)
                         + " |")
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
