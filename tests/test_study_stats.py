"""Statistics of study reports (nh_mujoco.studies.stats and their use in nh_mujoco.studies.report)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

from nh_mujoco.studies import report, stats

STUDY = {"axes": [{"key": "friction", "kind": "grid"}], "cases": [], "report": {}}


def table(counts: dict[float, tuple[int, int]], case: str = "A") -> pd.DataFrame:
    """Rows with ``k`` successes of ``n`` at each friction level."""
    rows = []
    for f, (k, n) in counts.items():
        for i in range(n):
            rows.append({"run_id": f"{case}{f}-{i}", "case": case, "friction": f,
                         "status": "converged" if i < k else "not_converged", "vehicle": "car", "controller": "law"})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("k,n", [(0, 1), (1, 1), (0, 10), (10, 10), (3, 10), (7, 13), (50, 200)])
def test_wilson_is_scipy_s_interval(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert stats.wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)
    # the closed form, as an independent check (z = 1.96)
    z, p = 1.959963984540054, k / n
    mid = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert stats.wilson(k, n) == pytest.approx((max(mid - half, 0.0), min(mid + half, 1.0)), abs=1e-9)


def test_wilson_values_and_runs_to_separate():
    assert stats.wilson(0, 1)[1] == pytest.approx(0.7934, abs=1e-4)
    assert stats.wilson(0, 5)[0] == 0.0 and stats.wilson(5, 5)[1] == 1.0
    assert all(np.isnan(stats.wilson(0, 0)))               # no runs: no interval
    # 0/n against n/n: upper z^2/(n+z^2) < lower n/(n+z^2) iff n > z^2 = 3.84
    assert stats.runs_to_separate(0.0, 1.0) == 4
    assert not stats.separated((0, 3), (3, 3)) and stats.separated((0, 4), (4, 4))
    n = stats.runs_to_separate(0.3, 0.7)
    assert n is not None and stats.separated((round(0.3 * n), n), (round(0.7 * n), n))
    assert all(not stats.separated((round(0.3 * m), m), (round(0.7 * m), m)) for m in range(1, n))
    assert stats.runs_to_separate(0.5, 0.5) is None


def test_boundary_resolved_where_the_intervals_separate():
    df = table({0.1: (0, 20), 0.2: (1, 20), 0.3: (19, 20), 0.5: (20, 20)})
    an = report.analyse(df, STUDY)
    b = an.boundary("A", "friction")
    (t,) = b.transitions
    assert (t.lower.level.value, t.upper.level.value) == (0.2, 0.3)
    assert t.lower.ci[1] < t.upper.ci[0] and t.resolved and t.needed_n is None and b.resolved
    assert b.headline().startswith("**works for friction ≥ 0.3**") and "not resolved" not in b.text()
    assert "1/20 [0.01, 0.24]" in b.text() and "19/20 [0.76, 0.99]" in b.text()


def test_boundary_not_resolved_names_the_runs_that_would_separate():
    df = table({0.1: (0, 2), 0.2: (1, 3), 0.3: (2, 3), 0.5: (3, 3)})
    an = report.analyse(df, STUDY)
    b = an.boundary("A", "friction")
    (t,) = b.transitions
    assert (t.lower.level.value, t.upper.level.value) == (0.2, 0.3) and not t.resolved and not b.resolved
    n = t.needed_n
    assert n is not None and n > 3
    p1, p2 = 1 / 3, 2 / 3
    assert stats.separated((round(p1 * n), n), (round(p2 * n), n))                 # n separates them
    assert not stats.separated((round(p1 * (n - 1)), n - 1), (round(p2 * (n - 1)), n - 1))
    assert b.headline().startswith("**boundary not resolved**")
    assert f"{n} runs per level would separate" in b.headline() and "works for" not in b.headline().split("(the")[0]
    rec = b.record()["transitions"][0]
    assert rec["resolved"] is False and rec["runs_per_level_needed"] == n


def test_logistic_50_percent_point_of_a_known_curve():
    rng = np.random.default_rng(7)
    x = 10 ** rng.uniform(-2, 0, 2000)                     # log-spaced friction levels
    levels = np.geomspace(0.01, 1.0, 9)
    x = levels[np.argmin(np.abs(np.log(x[:, None]) - np.log(levels[None, :])), axis=1)]
    true50, slope = 0.1, 2.5                               # P = logistic(slope * ln(x / true50))
    y = rng.uniform(size=x.size) < 1 / (1 + np.exp(-slope * np.log(x / true50)))
    df = pd.DataFrame({"run_id": [f"r{i}" for i in range(x.size)], "case": "A", "friction": x,
                       "status": np.where(y, "practical", "diverged")})
    an = report.analyse(df, STUDY)
    fit = an.fit("A", "friction")
    assert fit.ok and fit.scale == "log"
    lo, hi = fit.x50_ci
    assert lo < true50 < hi and lo < fit.x50 < hi
    assert abs(np.log(fit.x50 / true50)) < 0.1 and hi / lo < 1.5
    assert fit.b1 == pytest.approx(slope, rel=0.15)
    p, plo, phi = fit.predict(np.array([fit.x50]))
    assert p[0] == pytest.approx(0.5) and plo[0] < 0.5 < phi[0]


def test_logistic_without_a_fit_says_why():
    assert stats.logistic([1, 2, 3], [1, 1, 1]).reason == "no fit: every run succeeds (3/3)"
    assert stats.logistic([1, 2, 3], [0, 0, 0]).reason == "no fit: every run fails (0/3)"
    sep = stats.logistic([1, 1, 2, 3, 3], [0, 0, 0, 1, 1])
    assert not sep.ok and "separated" in sep.reason
    quasi = stats.logistic([1, 2, 2, 3], [0, 0, 1, 1])           # quasi-complete: overlap at one value only
    assert not quasi.ok and "separated" in quasi.reason
    md = report.markdown(report.analyse(table({0.1: (0, 4), 0.3: (4, 4)}), STUDY), commands=[], images=[])
    assert "`friction`: no fit (separated" in md


def test_dedupe_merges_noise_free_seed_replicates_only():
    def resolved(seed: int, noise: float, lat: int) -> str:
        return json.dumps({"seed": seed, "physics": {"seed": seed, "latency": lat,
                                                     "noise_std": {"x": noise, "theta": noise}}})

    rows = []
    for lat in (0, 2):
        for noise in (0.0, 0.01):
            for seed in (0, 1, 2):
                rows.append({"run_id": f"r{lat}{noise}{seed}", "case": "A", "latency": lat, "noise.theta": noise,
                             "seed": seed, "status": "converged" if seed == 0 or noise else "not_converged",
                             "resolved_json": resolved(seed, noise, lat), "vehicle": "car", "controller": "law"})
    df = pd.DataFrame(rows)
    kept, merged = stats.dedupe(df)
    assert merged == 4 and len(kept) == 8                      # 2 latencies x 2 extra seeds at noise 0
    assert (kept[kept["noise.theta"] == 0]["seed"] == 0).all() and len(kept[kept["noise.theta"] > 0]) == 6
    # without resolved_json: the axis columns except the seed, when no noise column is > 0
    kept2, merged2 = stats.dedupe(df.drop(columns="resolved_json"), ["latency", "noise.theta"])
    assert merged2 == 4 and sorted(kept2["run_id"]) == sorted(kept["run_id"])
    study = {"axes": [{"key": "latency", "kind": "grid"}, {"key": "noise.theta", "kind": "grid"},
                      {"key": "seed", "kind": "seeds", "values": [0, 1, 2]}], "cases": [], "report": {}}
    an = report.analyse(df, study)
    assert (an.merged, an.n_rows, len(an.df)) == (4, 12, 8)
    assert an.boundary("A", "latency").rates[0].n == 4         # 1 noise-free run + 3 noisy ones
    assert "4 of the 12 rows are identical runs merged" in report.markdown(an, commands=[], images=[])


def test_levels_with_fewer_than_20_runs_are_flagged():
    df = table({0.1: (3, 19), 0.3: (15, 20)})
    an = report.analyse(df, STUDY)
    r19, r20 = an.boundary("A", "friction").rates
    assert r19.low_n and not r20.low_n
    md = report.markdown(an, commands=[], images=[])
    assert "| 0.1 | 19 † | 3/19 [0.06, 0.38] † |" in md
    assert "| 0.3 | 20 | 15/20 [0.53, 0.89] |" in md
