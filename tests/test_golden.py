"""Regression pins: the ideal-vs-physics comparison metrics of every vehicle with each law that
stabilises it in the ideal model (nh_mujoco.thesis.golden), recomputed and checked against
tests/golden/*.json.  A failure names the metric and says from what to what; if the change is
intended, regenerate with ``python scripts/update_golden.py`` (``--slow`` for the 30 s cases) and
commit the diff it prints.

The converged pins (issue 11, tests/golden/converged/): each vehicle's baseline that converges in MuJoCo
at the defaults, from each realisable thesis IC, 60 s: the verdict, the final-window errors and the
settling time, within the timestep criterion max(10 %, 1e-3). One pin per case, written at timestep
0.002; the run at 0.001 must match the same pin (slow): the pinned numbers are converged in the timestep.
The first IC of each vehicle at 0.002 is in the default suite, the rest are slow.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from nh_mujoco.kinematics import VEHICLES
from nh_mujoco.runs.files import to_jsonable
from nh_mujoco.thesis.golden import (
    CASES,
    CONVERGED_CASES,
    CONVERGED_DIR,
    check,
    converged_tolerance,
    flatten,
    tolerance,
)

GOLDEN_DIR = Path(__file__).parent / "golden"


def load(case) -> dict:
    path = GOLDEN_DIR / f"{case.name}.json"
    if not path.exists():
        pytest.fail(f"no golden file {path.name}: run scripts/update_golden.py{' --slow' if case.slow else ''}")
    return json.loads(path.read_text())


SLOW_15S = ("unicycle__astolfi__t15", "car__astolfi__t15")
"""15 s cases that run with the slow suite (each vehicle keeps one case in the default suite)."""


@pytest.mark.parametrize("case", [pytest.param(c, id=c.name,
                                               marks=[pytest.mark.slow] if c.slow or c.name in SLOW_15S else [])
                                  for c in CASES])
def test_comparison_metrics_match_golden(case):
    golden = load(case)
    assert golden["case"] == to_jsonable(case.record()), "golden file is for another case definition"
    msgs = check(golden, to_jsonable(flatten(case.run())), case.name)
    assert not msgs, "\n".join(msgs)


def load_converged(case) -> dict:
    path = GOLDEN_DIR / CONVERGED_DIR / f"{case.name}.json"
    if not path.exists():
        pytest.fail(f"no golden file {CONVERGED_DIR}/{path.name}: run scripts/update_golden.py --converged")
    return json.loads(path.read_text())


def _converged_params():
    seen: set[str] = set()
    out = []
    for c in CONVERGED_CASES:
        for ts in c.checked_at:
            fast = ts == c.timestep and c.vehicle == "unicycle" and c.vehicle not in seen   # the rest: slow (60 s runs)
            if fast:
                seen.add(c.vehicle)
            out.append(pytest.param(c, ts, id=f"{c.name}@{ts:g}", marks=[] if fast else [pytest.mark.slow]))
    return out


@pytest.mark.parametrize(("case", "timestep"), _converged_params())
def test_converged_baselines_match_their_pin(case, timestep):
    golden = load_converged(case)
    assert golden["case"] == to_jsonable(case.record()), "golden file is for another case definition"
    metrics = to_jsonable(case.run(timestep))
    assert metrics["verdict"] == "converged" and metrics["status"] == "converged", metrics
    assert metrics["position_error"] <= 0.01 and metrics["angle_error"] <= 0.01, metrics
    msgs = check(golden, metrics, f"{case.name} @ timestep {timestep:g}")
    assert not msgs, "\n".join(msgs)


def test_converged_pins_cover_every_vehicle_and_pin_only_converged_quantities():
    assert {c.vehicle for c in CONVERGED_CASES} == set(VEHICLES)
    files = sorted(p.stem for p in (GOLDEN_DIR / CONVERGED_DIR).glob("*.json"))
    assert files == sorted(c.name for c in CONVERGED_CASES)
    for case in CONVERGED_CASES:
        golden = load_converged(case)
        assert set(golden["metrics"]) == {"verdict", "status", "position_error", "angle_error", "settling_time"}
        assert golden["metrics"]["verdict"] == "converged"
        assert golden["tolerances"] == {k: converged_tolerance(k) for k in golden["metrics"]}
        assert golden["tolerances"]["settling_time"] == {"rel": 0.10, "abs": 1e-3}


def test_cases_cover_every_vehicle_and_have_files():
    assert {c.vehicle for c in CASES if not c.slow} == set(VEHICLES)
    assert sorted(p.stem for p in GOLDEN_DIR.glob("*.json")) == sorted(c.name for c in CASES)


def test_golden_laws_stabilise_the_ideal_model():
    """The premise of the case list: in the ideal sampled loop (stage ideal) every law converges at the
    truth table's 30 s horizon.  At 15 s all but homogeneous_tv have (it settles at 22 s)."""
    for case in CASES:
        status = load(case)["metrics"]["status.ideal"]
        if case.slow or case.law != "homogeneous_tv":
            assert status == "converged", (case.name, status)
        else:
            assert status == "not_converged", (case.name, status)


def test_tolerances_are_the_documented_rules():
    for case in CASES:
        golden = load(case)
        assert golden["tolerances"] == {k: tolerance(k) for k in golden["metrics"]}, case.name


def test_check_names_the_metric_and_the_change():
    """The check can fail: a moved number, a changed status, a vanished and a new metric."""
    golden = load(CASES[0])
    new = copy.deepcopy(golden["metrics"])
    assert check(golden, new) == []
    new["budget.mujoco.vs_previous.max_position_deviation"] *= 1.03
    new["status.mujoco"] = "diverged"
    del new["lag_tau.v"]
    new["extra.metric"] = 1.0
    msgs = check(golden, new, "case")
    old_dev = golden["metrics"]["budget.mujoco.vs_previous.max_position_deviation"]
    assert any("'budget.mujoco.vs_previous.max_position_deviation' changed from " + f"{old_dev:.6g} to "
               + f"{old_dev * 1.03:.6g}" in m for m in msgs), msgs
    assert any(f"'status.mujoco' changed from {golden['metrics']['status.mujoco']!r} to 'diverged'" in m for m in msgs)
    assert any("'lag_tau.v' is gone" in m for m in msgs) and any("'extra.metric' is new" in m for m in msgs)
    assert all(m.startswith("case: ") for m in msgs) and len(msgs) == 4
    # within tolerance: 1 % on a metric with a 2 % tolerance passes
    ok = copy.deepcopy(golden["metrics"])
    ok["budget.mujoco.vs_previous.max_position_deviation"] *= 1.01
    assert check(golden, ok) == []
