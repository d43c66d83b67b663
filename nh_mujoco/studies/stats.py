"""Statistics of study reports: Wilson intervals of success rates, whether neighbouring levels separate
(and how many runs per level would separate them), a logistic fit of success against a numeric axis, and
the merging of identical runs.  Library formulas only (scipy, statsmodels); no matplotlib.

    from nh_mujoco.studies import stats
    stats.wilson(3, 10)                      # (0.1078, 0.6032): 95 % Wilson score interval
    stats.separated((0, 1), (1, 1))          # False: [0, 0.79] and [0.21, 1] overlap
    stats.runs_to_separate(0.0, 1.0)         # 4: at 0/4 and 4/4 the intervals separate
    fit = stats.logistic(x, y, log=True)     # fit.x50, fit.x50_ci, or fit.reason when there is no fit
    rows, merged = stats.dedupe(df)          # noise-free seed replicates counted once

Definitions:

* **interval** of a success rate k/n: the 95 % Wilson score interval
  (``scipy.stats.binomtest(k, n).proportion_ci(0.95, method="wilson")``).
* **separated**: the two intervals do not overlap (the upper bound of one below the lower bound of the
  other).
* **runs to separate** observed rates p1, p2: the smallest n such that the Wilson intervals of
  round(p1 n)/n and round(p2 n)/n separate (n runs at each level, the observed proportions kept).
* **logistic fit**: ``statsmodels`` Logit of success (0/1 per run) on x (the axis value, or its
  logarithm), P(success) = 1 / (1 + exp(-(b0 + b1 x))); its 50 % point x50 = -b0 / b1 with a 95 %
  interval by the delta method from the fit's covariance (in the fitted scale, then transformed back).
  No fit when every run succeeds, every run fails, or the runs are separated (a value of x below which
  every run fails and above which every run succeeds, or the reverse: the maximum-likelihood slope is
  infinite); the reason is returned instead.
* **identical runs**: rows that differ only in the noise seed while their noise is zero (every
  ``noise_std`` of the resolved config 0): the physics is deterministic, so they are one run counted
  several times, not replicates.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as sps

Z95 = float(sps.norm.ppf(0.975))
CONFIDENCE = 0.95
LOW_N = 20
"""Levels with fewer runs than this are flagged in the report (their intervals are wide)."""
MAX_RUNS = 100_000
""":func:`runs_to_separate` looks no further."""


# --- intervals ---------------------------------------------------------------------------------------------


def wilson(k: int, n: int) -> tuple[float, float]:
    """The 95 % Wilson score interval of k successes in n runs ((nan, nan) for n = 0)."""
    if n <= 0:
        return math.nan, math.nan
    ci = sps.binomtest(int(k), int(n)).proportion_ci(confidence_level=CONFIDENCE, method="wilson")
    return float(ci.low), float(ci.high)


def separated(a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether the Wilson intervals of ``a = (k, n)`` and ``b`` do not overlap."""
    (alo, ahi), (blo, bhi) = wilson(*a), wilson(*b)
    return ahi < blo or bhi < alo


def runs_to_separate(p1: float, p2: float, *, start: int = 1, limit: int = MAX_RUNS) -> int | None:
    """The smallest n >= ``start`` (runs per level) at which the Wilson intervals of the observed
    proportions ``p1`` and ``p2`` (round(p n) successes of n) separate; None if equal or beyond ``limit``."""
    if not (math.isfinite(p1) and math.isfinite(p2)) or p1 == p2:
        return None
    from statsmodels.stats.proportion import proportion_confint  # vectorised over n; same Wilson formula

    n = np.arange(max(1, start), limit + 1)
    k1, k2 = np.rint(p1 * n), np.rint(p2 * n)
    lo1, hi1 = proportion_confint(k1, n, alpha=1 - CONFIDENCE, method="wilson")
    lo2, hi2 = proportion_confint(k2, n, alpha=1 - CONFIDENCE, method="wilson")
    ok = (hi1 < lo2) | (hi2 < lo1)
    for i in np.flatnonzero(ok):       # confirm with the scipy interval (the one the report prints)
        m = int(n[i])
        if separated((int(k1[i]), m), (int(k2[i]), m)):
            return m
    return None


# --- logistic fit -------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Fit:
    """A logistic fit of success against an axis (``reason`` set and no numbers when there is no fit).

    ``scale``: "linear", "log" (x = ln v) or "log1p" (x = ln(v + offset), for levels 0 and positive
    ones spanning a factor >= 10)."""

    n: int
    successes: int
    scale: str
    offset: float = 0.0
    b0: float = math.nan
    b1: float = math.nan
    cov: tuple[tuple[float, float], tuple[float, float]] | None = None
    slope_p: float = math.nan
    x50: float = math.nan
    x50_ci: tuple[float, float] = (math.nan, math.nan)
    reason: str = ""

    @property
    def ok(self) -> bool:
        return not self.reason

    def to_scale(self, v: Any) -> Any:
        v = np.asarray(v, dtype=float)
        if self.scale == "log":
            return np.log(v)
        if self.scale == "log1p":
            return np.log(v + self.offset)
        return v

    def from_scale(self, x: Any) -> Any:
        x = np.asarray(x, dtype=float)
        if self.scale == "log":
            return np.exp(x)
        if self.scale == "log1p":
            return np.exp(x) - self.offset
        return x

    def predict(self, v: Any) -> tuple[Any, Any, Any]:
        """P(success) at axis values ``v`` and its pointwise 95 % band (delta method on the linear predictor)."""
        if not self.ok or self.cov is None:
            nan = np.full(np.shape(v), math.nan)
            return nan, nan, nan
        x = self.to_scale(v)
        eta = self.b0 + self.b1 * x
        c = np.asarray(self.cov)
        se = np.sqrt(c[0, 0] + 2 * x * c[0, 1] + x * x * c[1, 1])
        return sps.logistic.cdf(eta), sps.logistic.cdf(eta - Z95 * se), sps.logistic.cdf(eta + Z95 * se)

    def record(self) -> dict[str, Any]:
        return {"n": self.n, "successes": self.successes, "scale": self.scale, "offset": self.offset,
                "ok": self.ok, "reason": self.reason, "b0": self.b0, "b1": self.b1, "slope_p": self.slope_p,
                "x50": self.x50, "x50_ci": list(self.x50_ci),
                "cov": [list(r) for r in self.cov] if self.cov is not None else None}


def separation(x: np.ndarray, y: np.ndarray) -> str:
    """"" or why the maximum-likelihood fit does not exist (complete or quasi-complete separation)."""
    xs, xf = x[y == 1], x[y == 0]
    if xf.max() <= xs.min():
        return "separated: every run fails at or below the lowest success and succeeds above it"
    if xs.max() <= xf.min():
        return "separated: every run succeeds at or below the lowest failure and fails above it"
    return ""


def logistic(values: Sequence[float] | np.ndarray, success: Sequence[bool] | np.ndarray, *,
             scale: str = "linear", offset: float = 0.0) -> Fit:
    """Fit P(success) = logistic(b0 + b1 x) over runs (``values``: the axis value of each run; see
    :class:`Fit` for ``scale``); no exception for data without a fit (``Fit.reason``)."""
    v = np.asarray(values, dtype=float)
    y = np.asarray(success, dtype=bool).astype(float)
    keep = np.isfinite(v)
    v, y = v[keep], y[keep]
    n, k = int(len(y)), int(y.sum())
    base = Fit(n, k, scale, offset)
    if n == 0:
        return dataclasses.replace(base, reason="no run with a value")
    if k == n:
        return dataclasses.replace(base, reason=f"no fit: every run succeeds ({k}/{n})")
    if k == 0:
        return dataclasses.replace(base, reason=f"no fit: every run fails (0/{n})")
    x = base.to_scale(v)
    if np.unique(x).size < 2:
        return dataclasses.replace(base, reason="no fit: one value of the axis only")
    sep = separation(x, y)
    if sep:
        return dataclasses.replace(base, reason=f"no fit ({sep})")
    import statsmodels.api as sm
    from statsmodels.tools.sm_exceptions import ConvergenceWarning, PerfectSeparationWarning

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", PerfectSeparationWarning)
            warnings.simplefilter("error", ConvergenceWarning)
            warnings.simplefilter("ignore", RuntimeWarning)
            res = sm.Logit(y, sm.add_constant(x, has_constant="add")).fit(disp=0, maxiter=200)
    except (PerfectSeparationWarning, ConvergenceWarning, np.linalg.LinAlgError) as exc:
        return dataclasses.replace(base, reason=f"no fit: {type(exc).__name__}")
    b0, b1 = (float(p) for p in res.params)
    cov = np.asarray(res.cov_params(), dtype=float)
    if not (res.mle_retvals.get("converged", True) and np.all(np.isfinite(cov)) and b1 != 0):
        return dataclasses.replace(base, reason="no fit: the likelihood maximisation did not converge")
    grad = np.array([-1.0 / b1, b0 / b1 ** 2])
    x50 = -b0 / b1
    se = float(math.sqrt(max(float(grad @ cov @ grad), 0.0)))
    lo, hi = base.from_scale(x50 - Z95 * se), base.from_scale(x50 + Z95 * se)
    return dataclasses.replace(base, b0=b0, b1=b1, cov=((cov[0, 0], cov[0, 1]), (cov[1, 0], cov[1, 1])),
                               slope_p=float(res.pvalues[1]), x50=float(base.from_scale(x50)),
                               x50_ci=(float(lo), float(hi)))


# --- identical runs ------------------------------------------------------------------------------------------


def _identity(text: Any) -> str | None:
    """The resolved config without its seeds when its noise is zero (else None: the seed matters)."""
    if not isinstance(text, str) or not text:
        return None
    cfg = json.loads(text)
    phys = cfg.get("physics") or {}
    if any(float(v) != 0 for v in (phys.get("noise_std") or {}).values()):
        return None
    cfg.pop("seed", None)
    phys.pop("seed", None)
    return json.dumps(cfg, sort_keys=True)


def dedupe(df: pd.DataFrame, axes: Sequence[str] = ()) -> tuple[pd.DataFrame, int]:
    """``df`` with identical runs counted once (the first row of each set is kept) and how many rows were
    merged.  Identity: the case and the resolved config (``resolved_json``) without ``seed`` and
    ``physics.seed`` when every ``physics.noise_std`` is 0; rows without a resolved config: the case and
    the ``axes`` columns when the row has a ``seed`` and every ``noise.*`` column is 0 or missing."""
    if "seed" not in df.columns and "resolved_json" not in df.columns:
        return df, 0
    keys: list[str | None] = []
    noise_cols = [c for c in df.columns if c.startswith("noise.")]
    others = [a for a in axes if a != "seed" and a in df.columns]
    texts = df["resolved_json"] if "resolved_json" in df.columns else pd.Series(None, index=df.index, dtype=object)
    for i in range(len(df)):
        text = texts.iloc[i]
        ident = _identity(text)
        if ident is None and not (isinstance(text, str) and text) and "seed" in df.columns:
            noise = [df[c].iloc[i] for c in noise_cols]
            if all(pd.isna(x) or float(x) == 0 for x in noise):
                ident = json.dumps([str(df[c].iloc[i]) for c in others])
        keys.append(None if ident is None else f"{df['case'].iloc[i]}\n{ident}")
    key = pd.Series(keys, index=df.index)
    dup = key.notna() & key.duplicated(keep="first")
    return df[~dup], int(dup.sum())
