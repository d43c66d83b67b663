"""Study reports: plots and a Markdown summary with the boundary where each law stops working.

    from nh_mujoco.studies.report import write_report
    write_report("results/friction", "reports/studies/friction")

Definitions (written into every report):

* **success**: status ``converged`` or ``practical`` (the verdicts of ``nh_mujoco.ideal``: the error
  ``|q - q*|`` <= ``tol`` over at least the final window, or <= ``practical_radius`` over the final
  window). Rows with status ``error`` (the run raised: e.g. an initial state the vehicle cannot
  realise) have no verdict; they are counted and listed, not in the rates.
* **levels of an axis**: its distinct values when it has at most :data:`MAX_DISCRETE` of them, else
  ``bins`` quantile bins (sampled parameters, initial-condition coordinates, ``q0_norm`` =
  ``|q0 - q*|``); text columns are categories (no order, no boundary).
* **works at a level**: the success rate of the level's runs (over every other axis) is >=
  ``threshold`` (default 0.5).
* **boundary**: between two neighbouring levels where *works* changes; reported with both levels, their
  rates and run counts (for bins: the edge between them) and an interpolated crossing of the threshold
  (linear in the axis, or in its logarithm when the levels are positive and span a factor >= 10) —
  an estimate between the two levels, not a measured value.  For the two heatmap axes the boundary
  along each is also given at every level of the other.

Files: ``report.md``, ``heatmap.png`` (success rate over two axes, one panel per case unless an axis is
``case``), ``vs_<axis>.png`` (final error and max position deviation against each axis: per case the
median, the interquartile band, the min-max range and every run, x for failures), ``deviations.png``
(distributions of the max position and heading deviations), ``summary.json`` (the numbers of the
Markdown, for machines) and, when the part files total less than 1 MB, ``results.parquet`` (every row).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import re
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from nh_mujoco import errors, results
from nh_mujoco.studies.execute import column_name
from nh_mujoco.studies.store import ResultStore

RESULTS_COPY_LIMIT = 1_000_000
"""The rows are copied into the report (``results.parquet``) when the part files total less [bytes]."""
SUCCESS = ("converged", "practical")
VERDICTS = ("converged", "practical", "not_converged", "singular", "diverged")
MAX_DISCRETE = 12


# --- levels of an axis ----------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Level:
    """One level of an axis: a value (discrete) or a bin [lo, hi] with ``value`` its median."""

    index: int
    label: str
    value: float | str
    lo: float | None = None
    hi: float | None = None


@dataclasses.dataclass(frozen=True)
class Levels:
    axis: str
    numeric: bool
    binned: bool
    levels: tuple[Level, ...]
    codes: pd.Series   # level index of every row (-1: no value)

    @property
    def log(self) -> bool:
        """Positive levels spanning a factor >= 10: logarithmic axis and interpolation."""
        if not self.numeric:
            return False
        vals = [lv.value for lv in self.levels]
        return min(vals) > 0 and max(vals) / min(vals) >= 10

    @property
    def symlog(self) -> float | None:
        """Levels 0 and positive ones spanning a factor >= 10: the smallest positive level (a symlog
        axis, linear below it), else None."""
        if not self.numeric:
            return None
        vals = [lv.value for lv in self.levels]
        pos = [v for v in vals if v > 0]
        if min(vals) == 0 and len(pos) >= 2 and max(pos) / min(pos) >= 10:
            return min(pos)
        return None


def _fmt(x: Any) -> str:
    if isinstance(x, (float, np.floating)):
        return f"{x:.4g}"
    return str(x)


def levels_of(df: pd.DataFrame, axis: str, bins: int) -> Levels:
    """The levels of column ``axis`` (see the module docstring) and each row's level."""
    col = df[axis]
    present = col.dropna()
    numeric = pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col)
    if not numeric:
        values = sorted(present.astype(str).unique())
        index = {v: i for i, v in enumerate(values)}
        codes = col.map(lambda v: index.get(str(v), -1) if pd.notna(v) else -1).astype(int)
        return Levels(axis, False, False, tuple(Level(i, v, v) for i, v in enumerate(values)), codes)
    distinct = np.unique(present.to_numpy(dtype=float))
    if len(distinct) <= MAX_DISCRETE:
        index = {float(v): i for i, v in enumerate(distinct)}
        codes = col.map(lambda v: index.get(float(v), -1) if pd.notna(v) else -1).astype(int)
        return Levels(axis, True, False, tuple(Level(i, _fmt(float(v)), float(v)) for i, v in enumerate(distinct)),
                      codes)
    edges = np.unique(np.quantile(present.to_numpy(dtype=float), np.linspace(0, 1, bins + 1)))
    inner = edges[1:-1]
    vals = col.to_numpy(dtype=float)
    codes = pd.Series(np.where(np.isfinite(vals), np.searchsorted(inner, vals, side="right"), -1), index=df.index)
    lv = []
    for i in range(len(edges) - 1):
        sel = present[(codes[present.index] == i)]
        med = float(np.median(sel)) if len(sel) else float(0.5 * (edges[i] + edges[i + 1]))
        lv.append(Level(i, f"[{edges[i]:.3g}, {edges[i + 1]:.3g}{']' if i == len(edges) - 2 else ')'}", med,
                        float(edges[i]), float(edges[i + 1])))
    return Levels(axis, True, True, tuple(lv), codes.astype(int))


# --- rates and boundaries --------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Rate:
    level: Level
    succeeded: int
    n: int

    @property
    def rate(self) -> float:
        return self.succeeded / self.n if self.n else math.nan


@dataclasses.dataclass(frozen=True)
class Transition:
    """Where *works* changes between neighbouring levels ``lower`` and ``upper`` of an axis."""

    axis: str
    lower: Rate
    upper: Rate
    kind: str            # "fails_below" (works at upper, not at lower) or "fails_above"
    at: float            # the boundary value: the bin edge, or the midpoint (geometric for log axes)
    estimate: float      # interpolated threshold crossing

    def text(self) -> str:
        lo, hi = self.lower, self.upper
        ok, bad = (hi, lo) if self.kind == "fails_below" else (lo, hi)
        side = "below" if self.kind == "fails_below" else "above"
        where = (f"between {self.axis} = {_fmt(lo.level.value)} and {_fmt(hi.level.value)}"
                 if lo.level.lo is None else f"at the bin edge {self.axis} = {_fmt(self.at)}")
        return (f"fails {side} {where} (threshold crossing ≈ {_fmt(self.estimate)}): success "
                f"{bad.succeeded}/{bad.n} at {self.axis} {bad.level.label}, {ok.succeeded}/{ok.n} at "
                f"{ok.level.label}")


@dataclasses.dataclass(frozen=True)
class Boundary:
    """The boundary of one case along one axis (``condition``: the other heatmap axis's level, or "")."""

    case: str
    axis: str
    condition: str
    rates: tuple[Rate, ...]
    transitions: tuple[Transition, ...]
    threshold: float
    ordered: bool

    def text(self) -> str:
        rs = [r for r in self.rates if r.n]
        if not rs:
            return "no run with a verdict"
        if not self.ordered:
            return "; ".join(f"{r.level.label}: {r.succeeded}/{r.n}" for r in rs) + " (categories: no boundary)"
        lo, hi = rs[0].level.label, rs[-1].level.label
        if len(rs) == 1:
            return f"one level only ({self.axis} {lo}): success {rs[0].succeeded}/{rs[0].n}"
        if not self.transitions:
            if all(r.rate >= self.threshold for r in rs):
                worst = min(rs, key=lambda r: r.rate)
                return (f"works over the whole swept range {lo} … {hi} (lowest success {worst.succeeded}/{worst.n} "
                        f"at {worst.level.label})")
            best = max(rs, key=lambda r: r.rate)
            return (f"fails over the whole swept range {lo} … {hi} (highest success {best.succeeded}/{best.n} "
                    f"at {best.level.label})")
        return f"{self.headline()}. Transitions: " + "; ".join(t.text() for t in self.transitions)

    def headline(self) -> str:
        """The range where the law works, read from the top or the bottom of the axis."""
        rs = [r for r in self.rates if r.n]
        works = [r.rate >= self.threshold for r in rs]
        if not self.ordered or len(rs) < 2 or all(works) or not any(works):
            return ""

        def cnt(r: Rate) -> str:
            return f"{r.succeeded}/{r.n}"

        def span(seq: list[Rate]) -> str:
            return f"{sum(r.succeeded for r in seq)}/{sum(r.n for r in seq)} runs"

        if works[-1]:     # works at the top: from where on does it work everywhere?
            i = len(rs) - 1
            while i > 0 and works[i - 1]:
                i -= 1
            works_at = (f"**works only at the top level, {self.axis} = {rs[i].level.label}** ({cnt(rs[i])})"
                        if i == len(rs) - 1 else
                        f"**works for {self.axis} ≥ {rs[i].level.label}** (every level from there up: "
                        f"{span(rs[i:])} succeed)")
            text = f"{works_at}, fails at {rs[i - 1].level.label} ({cnt(rs[i - 1])})"
            again = [r.level.label for r, w in zip(rs[:i - 1], works[:i - 1], strict=False) if w]
        elif works[0]:
            i = 0
            while i < len(rs) - 1 and works[i + 1]:
                i += 1
            works_at = (f"**works only at the bottom level, {self.axis} = {rs[0].level.label}** ({cnt(rs[0])})"
                        if i == 0 else
                        f"**works for {self.axis} ≤ {rs[i].level.label}** (every level from there down: "
                        f"{span(rs[:i + 1])} succeed)")
            text = f"{works_at}, fails at {rs[i + 1].level.label} ({cnt(rs[i + 1])})"
            again = [r.level.label for r, w in zip(rs[i + 2:], works[i + 2:], strict=False) if w]
        else:
            band = [r.level.label for r, w in zip(rs, works, strict=False) if w]
            return f"**works only at {self.axis} in {', '.join(band)}**, fails at both ends"
        if again:
            text += f"; not monotone: it also works at {', '.join(again)}"
        return text

    def record(self) -> dict[str, Any]:
        return {"case": self.case, "axis": self.axis, "condition": self.condition, "text": self.text(),
                "headline": self.headline(),
                "rates": [{"level": r.level.label, "value": r.level.value, "succeeded": r.succeeded, "n": r.n}
                          for r in self.rates],
                "transitions": [{"kind": t.kind, "lower": t.lower.level.value, "upper": t.upper.level.value,
                                 "lower_rate": t.lower.rate, "upper_rate": t.upper.rate, "at": t.at,
                                 "estimate": t.estimate} for t in self.transitions]}


def rates_of(df: pd.DataFrame, lv: Levels, mask: pd.Series | None = None) -> tuple[Rate, ...]:
    """Success counts per level over the rows with a verdict (``mask``: a further row selection)."""
    ok = df["status"].isin(VERDICTS)
    if mask is not None:
        ok &= mask
    succ = df["status"].isin(SUCCESS)
    out = []
    for level in lv.levels:
        sel = ok & (lv.codes == level.index)
        out.append(Rate(level, int((sel & succ).sum()), int(sel.sum())))
    return tuple(out)


def boundary(case: str, lv: Levels, rates: Sequence[Rate], threshold: float, condition: str = "") -> Boundary:
    """Transitions of *works* between neighbouring levels with runs."""
    rs = [r for r in rates if r.n]
    trans = []
    if lv.numeric:
        for a, b in itertools.pairwise(rs):
            wa, wb = a.rate >= threshold, b.rate >= threshold
            if wa == wb:
                continue
            x0, x1 = a.level.value, b.level.value
            use_log = (lv.log or lv.symlog is not None) and x0 > 0 and x1 > 0
            if lv.binned:
                at = float(b.level.lo)
            elif use_log:
                at = math.sqrt(x0 * x1)
            else:
                at = 0.5 * (x0 + x1)
            if use_log:
                x0, x1 = math.log(x0), math.log(x1)
            frac = (threshold - a.rate) / (b.rate - a.rate)
            est = x0 + frac * (x1 - x0)
            trans.append(Transition(lv.axis, a, b, "fails_below" if wb else "fails_above", at,
                                    math.exp(est) if use_log else est))
    return Boundary(case, lv.axis, condition, tuple(rates), tuple(trans), threshold, lv.numeric)


# --- the analysis ----------------------------------------------------------------------------------------


def axis_columns(study: Mapping[str, Any], df: pd.DataFrame) -> list[str]:
    """The report's axes: the study's swept keys (columns; one per zip group, its first key; not the
    seeds, which are replicates pooled in every level), and for initial-condition sets ``ic_label``
    (listed points) or ``q0_norm`` and the coordinates (grid or sample); only those with > 1 value."""
    cols: list[str] = []
    zip_seen: set = set()
    for ax in study.get("axes", []):
        if ax["kind"] == "seeds":       # replicates, not a condition: pooled in every level
            continue
        if ax["kind"] == "zip":         # keys of a zip group move together: the first stands for the group
            if ax.get("group") in zip_seen:
                continue
            zip_seen.add(ax.get("group"))
        if ax["kind"] == "initial":
            kinds = {c.get("ic_kind") for c in study.get("cases", [])}
            if kinds & {"points"}:
                cols.append("ic_label")
            if kinds & {"grid", "sample"}:
                cols.append("q0_norm")
                coords = sorted(c for c in df.columns if c.startswith("q0_chained.")) or \
                    [c for c in df.columns if c.startswith("q0.")]
                cols.extend(coords)
        else:
            cols.append(column_name(ax["key"]))
    out = []
    for c in cols:
        if c in df.columns and c not in out and df[c].dropna().astype(str).nunique() > 1:
            out.append(c)
    return out


@dataclasses.dataclass
class Analysis:
    study: dict[str, Any]
    df: pd.DataFrame
    axes: list[str]
    heatmap: tuple[str, str] | None
    threshold: float
    bins: int
    levels: dict[str, Levels]
    boundaries: list[Boundary]
    conditional: list[Boundary]
    heatmap_note: str = ""

    @property
    def cases(self) -> list[str]:
        return list(dict.fromkeys(self.df["case"].tolist()))

    def boundary(self, case: str, axis: str, condition: str = "") -> Boundary:
        for b in self.boundaries + self.conditional:
            if b.case == case and b.axis == axis and b.condition == condition:
                return b
        raise KeyError((case, axis, condition))


def analyse(df: pd.DataFrame, study: Mapping[str, Any], *, heatmap: Sequence[str] | None = None,
            threshold: float | None = None, bins: int | None = None) -> Analysis:
    """Rates and boundaries of a results table (rows as :mod:`nh_mujoco.studies.execute` writes them)."""
    rep = study.get("report", {})
    threshold = float(rep.get("threshold", 0.5) if threshold is None else threshold)
    bins = int(rep.get("bins", 6) if bins is None else bins)
    if not 0 < threshold <= 1:
        raise errors.BadParameterError(f"--threshold must be in (0, 1], got {threshold!r}")
    if bins < 2:
        raise errors.BadParameterError(f"--bins must be >= 2, got {bins!r}")
    for col in ("run_id", "case", "status"):
        if col not in df.columns:
            raise errors.BadParameterError(f"the results have no column {col!r}: not rows of a sweep")
    df = df.reset_index(drop=True)
    axes = axis_columns(study, df)
    levels = {a: levels_of(df, a, bins) for a in axes}
    cases = list(dict.fromkeys(df["case"].tolist()))
    bounds = []
    for case in cases:
        in_case = df["case"] == case
        for a in axes:
            bounds.append(boundary(case, levels[a], rates_of(df, levels[a], in_case), threshold))
    # heatmap axes
    chosen = tuple(heatmap) if heatmap else tuple(rep.get("heatmap") or ())
    allowed = axes + ["case"]
    note = ""
    if chosen:
        if len(chosen) != 2 or chosen[0] == chosen[1]:
            raise errors.BadParameterError(f"--heatmap takes two different axes, got {','.join(chosen)!r}")
        for a in chosen:
            if a not in allowed:
                raise errors.unknown_name("heatmap axis (a swept axis with more than one value, or case)", a, allowed)
    elif len(axes) >= 2:
        chosen = (axes[0], axes[1])
    elif len(axes) == 1 and len(cases) > 1:
        chosen = (axes[0], "case")
    else:
        chosen = None
        note = "one swept axis and one case: no two axes for a heatmap"
    cond = []
    if chosen and "case" not in chosen:
        a, b = chosen
        for case in cases:
            in_case = df["case"] == case
            for x, y in ((a, b), (b, a)):
                for lev in levels[y].levels:
                    mask = in_case & (levels[y].codes == lev.index)
                    if mask.any():
                        cond.append(boundary(case, levels[x], rates_of(df, levels[x], mask), threshold,
                                             condition=f"{y} = {lev.label}"))
    if chosen and "case" in chosen:
        levels["case"] = levels_of(df, "case", bins)
    return Analysis(dict(study), df, axes, chosen, threshold, bins, levels, bounds, cond, note)


# --- plots -------------------------------------------------------------------------------------------------


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def plot_heatmap(an: Analysis, path: Path) -> None:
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
    metrics = [("final_error_norm", "final ‖q − q*‖"), ("max_position_deviation", "max position deviation vs ideal [m]")]
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.5))
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.14, top=0.9, wspace=0.22)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    verdict = df["status"].isin(VERDICTS)
    succ = df["status"].isin(SUCCESS)
    xs_of = {lev.index: (lev.value if lv.numeric else lev.index) for lev in lv.levels}
    n_cases = len(an.cases)
    for ax, (metric, label) in zip(axs, metrics, strict=False):
        if metric not in df.columns:
            ax.set_visible(False)
            continue
        for c, case in enumerate(an.cases):
            color = colors[c % len(colors)]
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
        if metric == "final_error_norm":
            tol, rad = _tolerances(df)
            ax.axhline(tol, color="k", ls=":", lw=0.8)
            ax.axhline(rad, color="k", ls="--", lw=0.8)
            ax.text(0.005, tol, f"tol {tol:g}", va="bottom", fontsize=7, transform=ax.get_yaxis_transform())
            ax.text(0.005, rad, f"practical {rad:g}", va="bottom", fontsize=7, transform=ax.get_yaxis_transform())
        ax.set_yscale("log")
        if lv.log:
            ax.set_xscale("log")
        elif lv.symlog is not None:
            ax.set_xscale("symlog", linthresh=lv.symlog)
            ax.set_xlim(-0.5 * lv.symlog, 1.5 * max(x.value for x in lv.levels))
        if not lv.numeric:
            ax.set_xticks(range(len(lv.levels)), [x.label for x in lv.levels], rotation=30, ha="right", fontsize=8)
        ax.set(xlabel=axis + (" (bin medians)" if lv.binned else ""), ylabel=label)
        ax.grid(True, alpha=0.25)
    axs[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{an.study.get('name', '')}: against {axis} (o success, x failure; band 25-75 %, line "
                 f"median, bar min-max)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_deviations(an: Analysis, path: Path) -> None:
    df = an.df[an.df["status"].isin(VERDICTS)]
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.2))
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.13, top=0.9, wspace=0.2)
    for ax, (metric, label) in zip(axs, [("max_position_deviation", "max position deviation vs ideal [m]"),
                                         ("max_heading_deviation", "max heading deviation vs ideal [rad]")], strict=False):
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


def _results_note(copied: bool, size: int) -> str:
    if copied:
        return (f"The rows are in `results.parquet` next to this file ({size / 1e3:.0f} kB of part files; "
                f"`pandas.read_parquet`), one per run with its full config.")
    return (f"The rows ({size / 1e6:.1f} MB of part files) are not copied here (limit "
            f"{RESULTS_COPY_LIMIT / 1e6:.0f} MB): regenerate them with the first command.")


def markdown(an: Analysis, *, commands: Sequence[str], images: Sequence[tuple[str, str]],
             results_note: str = "") -> str:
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
    lines += [f"**{n} runs** ({n - n_err} with a verdict, {n_err} raised an error), "
              f"{len(an.cases)} case(s), axes: {', '.join(f'`{a}`' for a in an.axes) or 'none'}. "
              f"Success = `converged` or `practical`; a level *works* when at least "
              f"{an.threshold:.0%} of its runs succeed. Deviation = the MuJoCo run against the ideal sampled run "
              f"of the same law at the same dt (reference point, over the time both last)."
              + "".join(f" Note: {x}." for x in notes), ""]
    # per case
    lines += ["## Cases", "", "| case | vehicle | law | runs | " + " | ".join(VERDICTS) + " | error | success | "
              "median final ‖q−q*‖ | median max position dev. [m] | median saturation (any limit) | median max slip [m/s] |",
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
    # boundaries
    def per_case(bounds, item) -> list[str]:
        out = []
        for case in an.cases:
            out += [f"**{case}**", ""] + [item(bd) for bd in bounds if bd.case == case] + [""]
        return out

    lines += ["## Where each law stops working", ""]
    lines += per_case(an.boundaries, lambda bd: f"- `{bd.axis}`: {bd.text()}")
    if an.conditional:
        a, b = an.heatmap
        lines += [f"### Along each heatmap axis at every level of the other (`{a}` × `{b}`)", ""]
        lines += per_case(an.conditional, lambda bd: f"- `{bd.axis}` at {bd.condition}: {bd.text()}")
    # per-level tables
    lines += ["## Success per level", ""]
    for axis in an.axes:
        lv = an.levels[axis]
        lines += [f"`{axis}`" + (" (quantile bins)" if lv.binned else ""), "",
                  f"| {axis} | " + " | ".join(an.cases) + " |", "|---|" + "---|" * len(an.cases)]
        per_case = {c: rates_of(df, lv, df["case"] == c) for c in an.cases}
        for i, level in enumerate(lv.levels):
            cells = []
            for c in an.cases:
                r = per_case[c][i]
                cells.append(f"{r.succeeded}/{r.n}" if r.n else "—")
            lines.append(f"| {level.label} | " + " | ".join(cells) + " |")
        lines.append("")
    # errors
    err = df[df["status"] == "error"]
    if len(err):
        lines += ["## Runs that raised", ""]
        for msg, cnt in err["error"].value_counts().head(10).items():
            lines.append(f"- {cnt} × {msg}")
        lines.append("")
    lines += ["## Plots", ""]
    if an.heatmap_note:
        lines += [f"(No heatmap: {an.heatmap_note}.)", ""]
    for title, name in images:
        lines += [f"{title}", "", f"![{title}]({name})", ""]
    vers = st.get("versions", {})
    lines += ["## Provenance", "",
              f"Study file `{st.get('path')}` ({st.get('n_runs')} runs, results created {st.get('created', '?')}); "
              f"versions: " + ", ".join(f"{k} {v}" for k, v in vers.items()) + ". Every row of the results holds its "
              "full config (`config_json`, hashed into `run_id`; `resolved_json` with every default). "
              + results_note, ""]
    return "\n".join(lines)


# --- entry point -------------------------------------------------------------------------------------------


def load(results_dir: str | Path) -> tuple[dict[str, Any], pd.DataFrame]:
    """``(study.json, rows)`` of a results directory; typed errors if it is not one or is inconsistent."""
    store = ResultStore(results_dir)
    if not store.root.is_dir():
        raise errors.BadParameterError(f"results directory {str(store.root)!r} not found")
    study = store.read_study()
    if study is None:
        raise errors.BadParameterError(f"{str(store.root)!r} holds no study.json: not the --out of a sweep")
    dup = store.duplicates()
    if dup:
        raise errors.BadParameterError(f"{str(store.root)!r} holds run-id(s) more than once ({', '.join(sorted(dup)[:5])}): "
                                       f"two sweeps wrote into it at once? Re-run the study into a new directory")
    df = store.read()
    if df.empty:
        raise errors.BadParameterError(f"{str(store.root)!r} holds no rows yet: run the sweep first")
    if "run_index" in df.columns:     # the study's order, whatever order the runs finished in
        df = df.sort_values("run_index", kind="stable").reset_index(drop=True)
    return study, df


def missing_runs(study: Mapping[str, Any], df: pd.DataFrame) -> int:
    """Runs of the study (study.json ``run_ids``) that have no row yet (an interrupted sweep)."""
    expected = set(study.get("run_ids") or [])
    return len(expected - set(df["run_id"])) if expected else 0


def write_report(results_dir: str | Path, out: str | Path, *, heatmap: Sequence[str] | None = None,
                 threshold: float | None = None, bins: int | None = None, force: bool = False,
                 command: str | None = None) -> tuple[Path, Analysis]:
    """Write the report of ``results_dir`` into directory ``out`` (atomically; ``force`` replaces it)."""
    final = results.check_out(out, force=force)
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
    sweep_cmd = study.get("command") or f"nh-mujoco sweep {study.get('path')} --out {results_dir}"
    report_cmd = command or f"nh-mujoco sweep-report {results_dir} --out {out}"
    commands = [sweep_cmd, report_cmd, "# the same without the nh-mujoco entry point:",
                "# python -m nh_mujoco.studies " + sweep_cmd.removeprefix("nh-mujoco "),
                "# python -m nh_mujoco.studies " + report_cmd.removeprefix("nh-mujoco ")]
    final, tmp = results.prepare_out(final, force=force)
    try:
        images = []
        if an.heatmap:
            plot_heatmap(an, tmp / "heatmap.png")
            images.append((f"Success rate over `{an.heatmap[0]}` × `{an.heatmap[1]}`", "heatmap.png"))
        for axis in an.axes:
            name = f"vs_{_safe(axis)}.png"
            plot_vs_axis(an, axis, tmp / name)
            images.append((f"Final error and max deviation against `{axis}`", name))
        plot_deviations(an, tmp / "deviations.png")
        images.append(("Distribution of the deviations", "deviations.png"))
        store = ResultStore(results_dir)
        size = sum(f.stat().st_size for f in store.part_files())
        copied = size < RESULTS_COPY_LIMIT
        if copied:
            pq.write_table(store.read_table(), tmp / "results.parquet", compression="zstd")
        text = markdown(an, commands=commands, images=images, results_note=_results_note(copied, size))
        n_versions = int(df["versions_json"].nunique()) if "versions_json" in df.columns else 1
        if n_versions > 1:
            head, rest = text.split("\n", 1)
            text = (f"{head}\n\n**The rows come from {n_versions} different sets of versions** (a sweep resumed "
                    f"after an upgrade?); `versions_json` of each row in the results names them.\n{rest}")
            print(f"nh-mujoco: warning: the rows come from {n_versions} different sets of versions", file=sys.stderr)
        if missing:
            head, rest = text.split("\n", 1)
            text = (f"{head}\n\n**INCOMPLETE: {missing} of {len(study['run_ids'])} runs of this study have no row** "
                    f"(an interrupted sweep; `nh-mujoco sweep ... --resume` runs them). Boundaries below are "
                    f"of the {len(df)} runs that finished and may move.\n{rest}")
        (tmp / "report.md").write_text(text)
        summary = {"study": study.get("name"), "commands": commands[:2], "threshold": an.threshold,
                   "missing_runs": missing,
                   "axes": an.axes, "heatmap": list(an.heatmap) if an.heatmap else None,
                   "n_runs": int(len(df)), "statuses": {k: int(v) for k, v in df["status"].value_counts().items()},
                   "boundaries": [b.record() for b in an.boundaries],
                   "conditional_boundaries": [b.record() for b in an.conditional],
                   "files": ["report.md", "summary.json"] + [n for _, n in images]
                   + (["results.parquet"] if copied else [])}
        (tmp / "summary.json").write_text(json.dumps(results.to_jsonable(summary), indent=1, allow_nan=False) + "\n")
        return results.commit_out(final, tmp), an
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
