"""Study report analysis: the levels of each axis, success rates, and the boundaries where each law stops
working (pandas and numpy only; definitions in :mod:`nh_mujoco.studies.report`).

    from nh_mujoco.studies.report.analysis import analyse, load
    study, df = load("results/friction")
    an = analyse(df, study)
    an.boundary("car_homogeneous_tv", "friction").text()
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nh_mujoco import errors
from nh_mujoco.studies import stats
from nh_mujoco.studies.execute import column_name
from nh_mujoco.studies.store import ResultStore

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

    def numbers(self) -> list[float]:
        """The values of the levels of a numeric axis."""
        return [float(lv.value) for lv in self.levels]

    @property
    def log(self) -> bool:
        """Positive levels spanning a factor >= 10: logarithmic axis and interpolation."""
        if not self.numeric:
            return False
        vals = self.numbers()
        return min(vals) > 0 and max(vals) / min(vals) >= 10

    @property
    def symlog(self) -> float | None:
        """Levels 0 and positive ones spanning a factor >= 10: the smallest positive level (a symlog
        axis, linear below it), else None."""
        if not self.numeric:
            return None
        vals = self.numbers()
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
    binned = pd.Series(np.where(np.isfinite(vals), np.searchsorted(inner, vals, side="right"), -1), index=df.index)
    lv = []
    for i in range(len(edges) - 1):
        sel = present[(binned[present.index] == i)]
        med = float(np.median(sel)) if len(sel) else float(0.5 * (edges[i] + edges[i + 1]))
        lv.append(Level(i, f"[{edges[i]:.3g}, {edges[i + 1]:.3g}{']' if i == len(edges) - 2 else ')'}", med,
                        float(edges[i]), float(edges[i + 1])))
    return Levels(axis, True, True, tuple(lv), binned.astype(int))


# --- rates and boundaries --------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Rate:
    level: Level
    succeeded: int
    n: int

    @property
    def rate(self) -> float:
        return self.succeeded / self.n if self.n else math.nan

    @property
    def ci(self) -> tuple[float, float]:
        """The 95 % Wilson score interval of the rate."""
        return stats.wilson(self.succeeded, self.n)

    @property
    def low_n(self) -> bool:
        """Fewer than :data:`~nh_mujoco.studies.stats.LOW_N` runs (flagged in the report)."""
        return 0 < self.n < stats.LOW_N

    def text(self) -> str:
        """``k/n [lo, hi]`` (the rate and its 95 % interval)."""
        lo, hi = self.ci
        return f"{self.succeeded}/{self.n} [{lo:.2f}, {hi:.2f}]" if self.n else "—"

    def record(self) -> dict[str, Any]:
        return {"level": self.level.label, "value": self.level.value, "succeeded": self.succeeded, "n": self.n,
                "rate": self.rate if self.n else None, "ci95": list(self.ci) if self.n else None,
                "low_n": self.low_n}


@dataclasses.dataclass(frozen=True)
class Transition:
    """Where *works* changes between neighbouring levels ``lower`` and ``upper`` of an axis."""

    axis: str
    lower: Rate
    upper: Rate
    kind: str            # "fails_below" (works at upper, not at lower) or "fails_above"
    at: float            # the boundary value: the bin edge, or the midpoint (geometric for log axes)
    estimate: float      # interpolated threshold crossing

    @property
    def resolved(self) -> bool:
        """The 95 % Wilson intervals of the two levels separate."""
        return stats.separated((self.lower.succeeded, self.lower.n), (self.upper.succeeded, self.upper.n))

    @property
    def needed_n(self) -> int | None:
        """Runs per level at which the intervals of the two observed rates would separate (None: resolved,
        or equal rates)."""
        if self.resolved:
            return None
        return stats.runs_to_separate(self.lower.rate, self.upper.rate)

    def resolution(self) -> str:
        if self.resolved:
            return "resolved (the 95 % intervals separate)"
        n = self.needed_n
        need = (f"{n} runs per level would separate these two rates" if n is not None else
                f"not even {stats.MAX_RUNS} runs per level would separate these two rates")
        return f"**not resolved** (the 95 % intervals overlap; {need})"

    def text(self) -> str:
        lo, hi = self.lower, self.upper
        ok, bad = (hi, lo) if self.kind == "fails_below" else (lo, hi)
        side = "below" if self.kind == "fails_below" else "above"
        where = (f"between {self.axis} = {_fmt(lo.level.value)} and {_fmt(hi.level.value)}"
                 if lo.level.lo is None else f"at the bin edge {self.axis} = {_fmt(self.at)}")
        return (f"fails {side} {where} (threshold crossing ≈ {_fmt(self.estimate)}): success "
                f"{bad.text()} at {self.axis} {bad.level.label}, {ok.text()} at {ok.level.label}: "
                f"{self.resolution()}")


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
                return (f"works over the whole swept range {lo} … {hi} (lowest success {worst.text()} "
                        f"at {worst.level.label})")
            best = max(rs, key=lambda r: r.rate)
            return (f"fails over the whole swept range {lo} … {hi} (highest success {best.text()} "
                    f"at {best.level.label})")
        return f"{self.headline()}. Transitions: " + "; ".join(t.text() for t in self.transitions)

    @property
    def resolved(self) -> bool:
        """Every transition resolved (and there is one): the boundary is stated."""
        return bool(self.transitions) and all(t.resolved for t in self.transitions)

    def headline(self) -> str:
        """The range where the law works, read from the top or the bottom of the axis, stated only when every
        transition is resolved (else why not and the runs per level that would resolve it)."""
        text = self._range()
        if not text or self.resolved:
            return text
        bad = [t for t in self.transitions if not t.resolved]
        needs = [t.needed_n for t in bad]
        need = (f"{max(n for n in needs if n is not None)} runs per level would separate the observed rates"
                if any(n is not None for n in needs) else "")
        where = "; ".join(f"{t.lower.level.label} ({t.lower.text()}) vs {t.upper.level.label} ({t.upper.text()})"
                          for t in bad)
        return (f"**boundary not resolved**: the 95 % intervals of neighbouring levels overlap at {where}"
                + (f"; {need}" if need else "") + f" (the rates alone read: {text.replace('**', '')})")

    def _range(self) -> str:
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
                "headline": self.headline(), "resolved": self.resolved,
                "rates": [r.record() for r in self.rates],
                "transitions": [{"kind": t.kind, "lower": t.lower.level.value, "upper": t.upper.level.value,
                                 "lower_rate": t.lower.rate, "upper_rate": t.upper.rate,
                                 "lower_ci95": list(t.lower.ci), "upper_ci95": list(t.upper.ci), "at": t.at,
                                 "estimate": t.estimate, "resolved": t.resolved, "runs_per_level_needed": t.needed_n}
                                for t in self.transitions]}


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
            x0, x1 = float(a.level.value), float(b.level.value)
            use_log = (lv.log or lv.symlog is not None) and x0 > 0 and x1 > 0
            if lv.binned:
                assert b.level.lo is not None   # bins have edges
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
    zip_seen: set[Any] = set()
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


@dataclasses.dataclass(frozen=True)
class AxisFit:
    """The logistic fit of one case's success against one numeric axis (pooled over the other axes)."""

    case: str
    axis: str
    fit: stats.Fit

    def text(self) -> str:
        f = self.fit
        if not f.ok:
            return f"{f.reason}"
        scale = {"log": f"ln {self.axis}", "log1p": f"ln({self.axis} + {_fmt(f.offset)})"}.get(f.scale, self.axis)
        lo, hi = f.x50_ci
        weak = "" if f.slope_p < 0.05 else f" — the slope is not significant (p = {f.slope_p:.2g}): no trend resolved"
        return (f"50 % point {self.axis} ≈ {_fmt(f.x50)} (95 % CI {_fmt(lo)} … {_fmt(hi)}, delta method), "
                f"slope {f.b1:+.3g} per unit of {scale} (p = {f.slope_p:.2g}), {f.successes}/{f.n} runs{weak}")

    def record(self) -> dict[str, Any]:
        return {"case": self.case, "axis": self.axis, "text": self.text(), **self.fit.record()}


def fit_axis(df: pd.DataFrame, lv: Levels, mask: pd.Series) -> stats.Fit:
    """Logistic fit of success against ``lv``'s axis over the rows of ``mask`` with a verdict (the row values;
    x = ln v for a log axis, ln(v + smallest positive level) for levels 0 and log-spaced positive ones)."""
    sel = mask & df["status"].isin(VERDICTS) & (lv.codes >= 0)
    v = df.loc[sel, lv.axis].to_numpy(dtype=float)
    y = df.loc[sel, "status"].isin(SUCCESS).to_numpy()
    if lv.log and (v > 0).all():
        return stats.logistic(v, y, scale="log")
    if lv.symlog is not None and (v >= 0).all():
        return stats.logistic(v, y, scale="log1p", offset=lv.symlog)
    return stats.logistic(v, y)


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
    fits: list[AxisFit] = dataclasses.field(default_factory=list)
    merged: int = 0          # rows merged as identical runs (noise-free seed replicates)
    n_rows: int = 0          # rows before merging

    def fit(self, case: str, axis: str) -> stats.Fit:
        for f in self.fits:
            if f.case == case and f.axis == axis:
                return f.fit
        raise KeyError((case, axis))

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
    n_rows = len(df)
    df, merged = stats.dedupe(df.reset_index(drop=True), axis_columns(study, df))
    df = df.reset_index(drop=True)
    axes = axis_columns(study, df)
    levels = {a: levels_of(df, a, bins) for a in axes}
    cases = list(dict.fromkeys(df["case"].tolist()))
    bounds = []
    for case in cases:
        in_case = df["case"] == case
        for a in axes:
            bounds.append(boundary(case, levels[a], rates_of(df, levels[a], in_case), threshold))
    chosen, note = heatmap_axes(tuple(heatmap) if heatmap else tuple(rep.get("heatmap") or ()), axes, len(cases))
    cond = []
    if chosen and "case" not in chosen:
        cond = _conditional(df, cases, levels, chosen, threshold)
    if chosen and "case" in chosen:
        levels["case"] = levels_of(df, "case", bins)
    fits = [AxisFit(case, a, fit_axis(df, levels[a], df["case"] == case))
            for case in cases for a in axes if levels[a].numeric]
    return Analysis(dict(study), df, axes, chosen, threshold, bins, levels, bounds, cond, note, fits, merged, n_rows)


def heatmap_axes(chosen: tuple[str, ...], axes: list[str], n_cases: int) -> tuple[tuple[str, str] | None, str]:
    """The two heatmap axes (``chosen``, checked, else the first two axes, else the axis and ``case``) and,
    when there are none, why."""
    allowed = axes + ["case"]
    if chosen:
        if len(chosen) != 2 or chosen[0] == chosen[1]:
            raise errors.BadParameterError(f"--heatmap takes two different axes, got {','.join(chosen)!r}")
        for a in chosen:
            if a not in allowed:
                raise errors.unknown_name("heatmap axis (a swept axis with more than one value, or case)", a, allowed)
        return (chosen[0], chosen[1]), ""
    if len(axes) >= 2:
        return (axes[0], axes[1]), ""
    if len(axes) == 1 and n_cases > 1:
        return (axes[0], "case"), ""
    return None, "one swept axis and one case: no two axes for a heatmap"


def _conditional(df: pd.DataFrame, cases: list[str], levels: Mapping[str, Levels], chosen: tuple[str, str],
                 threshold: float) -> list[Boundary]:
    """The boundary along each heatmap axis at every level of the other, per case."""
    a, b = chosen
    cond = []
    for case in cases:
        in_case = df["case"] == case
        for x, y in ((a, b), (b, a)):
            for lev in levels[y].levels:
                mask = in_case & (levels[y].codes == lev.index)
                if mask.any():
                    cond.append(boundary(case, levels[x], rates_of(df, levels[x], mask), threshold,
                                         condition=f"{y} = {lev.label}"))
    return cond


# --- reading a results directory ----------------------------------------------------------------------


def load(results_dir: str | Path) -> tuple[dict[str, Any], pd.DataFrame]:
    """``(study.json, rows)`` of a results directory; typed errors if it is not one or is inconsistent."""
    from nh_mujoco.runs.files import check_path_name
    store = ResultStore(check_path_name(results_dir, "results directory"))
    if store.root.exists() and not store.root.is_dir():
        raise errors.BadParameterError(f"results directory {str(store.root)!r} is not a directory (give the --out "
                                       f"of a sweep)")
    if not store.root.is_dir():
        raise errors.BadParameterError(f"results directory {str(store.root)!r} not found")
    study = store.read_study()
    if study is None:
        raise errors.BadParameterError(f"{str(store.root)!r} holds no study.json: not the --out of a sweep")
    dup = store.duplicates()
    if dup:
        raise errors.BadParameterError(f"{str(store.root)!r} holds run-id(s) more than once "
                                       f"({', '.join(sorted(dup)[:5])}): two sweeps wrote into it at once? "
                                       f"Re-run the study into a new directory")
    df = store.read()
    if df.empty:
        raise errors.BadParameterError(f"{str(store.root)!r} holds no rows yet: run the sweep first")
    if "run_index" in df.columns:     # the study's order, whatever order the runs finished in
        df = df.sort_values("run_index", kind="stable").reset_index(drop=True)
    return study, df


def missing_runs(study: Mapping[str, Any], df: pd.DataFrame) -> int:
    """Runs of the study that have no row yet (an interrupted sweep): by run-id where study.json lists
    them, else (a study too large to list them) by count (``n_runs``)."""
    expected = set(study.get("run_ids") or [])
    if expected:
        return len(expected - set(df["run_id"]))
    return max(int(study.get("n_runs", 0)) - int(df["run_id"].nunique()), 0)
