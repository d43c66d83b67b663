"""Timestep convergence of the MuJoCo closed loop (scripts/timestep_convergence.py).

Halving the physics timestep 0.002 -> 0.001 at a fixed control period dt = 0.01 (the physics steps per
period double) must change the largest position deviation from the ideal run by < 5 % in every pinned
case (one law per vehicle). Measured (docs/physics_performance.md): 0.2 - 0.8 %, because that
deviation is set by the servo limits (acceleration, steering rate), which do not depend on the timestep.
The trajectories themselves converge to first order while the wheels roll (driven-wheel creep ~ h), but
not once the wheels slide (car_trailer at full steering lock), and the car's near-goal residual is not
timestep-converged at the 1e-2 level: both are findings, pinned below as measured.

The baselines that converge in MuJoCo at the defaults (issue 11, ``tc.BASELINE_CASES``: each vehicle's
from each realisable thesis IC, 60 s) are the converged rows: their final-window position error, angle
error and settling time change by <= 10 % or <= 1e-3 absolute when the timestep halves (measured
0.002 -> 0.001: position errors within 4.8e-4 m, angle errors within 5.9e-5 rad, settling within 0.1 s).
"""

from __future__ import annotations

import functools
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "timestep_convergence.py"
_spec = importlib.util.spec_from_file_location("timestep_convergence", SCRIPT)
tc = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = tc          # dataclasses resolve their module by name
_spec.loader.exec_module(tc)

CASES = {c.vehicle: c for c in tc.CASES}
BASELINES = {c.name: c for c in tc.BASELINE_CASES}


@functools.lru_cache(maxsize=None)
def result(vehicle: str, timesteps: tuple[float, ...] = (0.002, 0.001)):
    return tc.run_case(CASES[vehicle], timesteps)


@functools.lru_cache(maxsize=None)
def baseline_result(name: str, timesteps: tuple[float, ...] = (0.002, 0.001)):
    return tc.run_case(BASELINES[name], timesteps)


def assert_residual_converged(r) -> None:
    """The issue-11 criterion on a converged row, for every halving of ``r``."""
    assert r.converged, [j.verdict for j in r.judged]
    assert all(j.position_error <= 0.01 and j.angle_error <= 0.01 for j in r.judged)
    for i in range(1, len(r.timesteps)):
        assert all(r.residual_changes(i).values()), (i, r.residual_changes(i), r.judged)
    assert r.residual_passed


def rear_slip(run, t0: float, t1: float) -> float:
    """Largest slip speed [m/s] of the rear (driven) wheels over t0 <= t < t1."""
    window = (run.t >= t0) & (run.t < t1)
    return float(max(np.max(run.extra[k][window]) for k in run.extra if k.startswith("slip_wheel_r")))


def test_every_vehicle_has_one_pinned_case():
    assert sorted(CASES) == ["car", "car_trailer", "firetruck", "unicycle"]
    assert len(tc.CASES) == len(CASES)


@pytest.mark.parametrize("vehicle", ["car", "unicycle", "car_trailer", "firetruck"])
def test_halving_the_timestep_changes_the_deviation_by_less_than_five_percent(vehicle):
    r = result(vehicle)
    # the runs are bounded and end as they do at 0.002: same status, no early stop
    assert r.status[0] == r.status[1] and all(t == CASES[vehicle].t_final for t in r.t_stop)
    assert r.dev[0] > 0.1          # a real deviation (servo limits), not a vanishing one
    assert r.rel_change(1) < tc.TOLERANCE, (r.dev, r.rel_change(1))


def test_the_script_prints_a_table_and_a_verdict(capsys):
    assert tc.main(["--timesteps", "0.002", "0.001", "--case", "car_trailer", "--no-baselines"]) == 0
    out = capsys.readouterr().out
    assert "car_trailer astolfi testbed IC 1 2.5s" in out and "verdict: PASS" in out
    assert "residual verdict: PASS -- 0/0 converged rows" in out        # astolfi is not a converged row


def test_every_vehicle_has_converged_rows_from_its_realisable_thesis_ics():
    from nh_mujoco.thesis.converging import BASELINE_LAW, baseline_ics
    assert sorted({c.vehicle for c in tc.BASELINE_CASES}) == sorted(BASELINE_LAW)
    assert len(tc.BASELINE_CASES) == sum(len(baseline_ics(v)) for v in BASELINE_LAW) == 8
    assert all(c.t_final == 60.0 and c.law == BASELINE_LAW[c.vehicle] for c in tc.BASELINE_CASES)


def test_the_criterion_is_ten_percent_or_1e3_absolute():
    from nh_mujoco.thesis.converging import converged_change
    assert converged_change(19.34, 19.35) and converged_change(2.0e-3, 2.9e-3) and converged_change(0.1, 0.109)
    assert not converged_change(0.1, 0.112) and not converged_change(19.3, 22.0)
    assert not converged_change(float("nan"), float("nan")) and not converged_change(1.0, float("nan"))


@pytest.mark.slow
def test_the_unicycle_baseline_is_converged_in_the_timestep():
    """aicardi_stop from Fig. 5.4 (measured: position 9.96e-4 / 9.94e-4 m, heading 9.96e-4 / 9.70e-4 rad,
    settling 6.76 / 6.73 s at 0.002 / 0.001)."""
    r = baseline_result("unicycle aicardi_stop Fig. 5.4, (theta, x, y) 60s")
    assert_residual_converged(r)
    assert r.rel_change(1) < tc.TOLERANCE


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(BASELINES))
def test_every_baseline_is_converged_in_the_timestep(name):
    """Every converged row, 0.002 -> 0.001 -> 0.0005 (measured: every criterion ok on both halvings)."""
    r = baseline_result(name, (0.002, 0.001, 0.0005))
    assert_residual_converged(r)
    assert r.rel_change(1) < tc.TOLERANCE


def test_rolling_creep_and_trajectory_error_are_first_order_in_the_timestep():
    """While the car-with-trailer rolls (first 1 s, steering not at its limit) the driven wheels creep
    at a speed proportional to the timestep (measured 6.5 / 3.2 / 1.5 mm/s), and the position difference
    between successive timesteps halves with them (1.9e-3 m, then 9.5e-4 m at t = 1 s)."""
    r = result("car_trailer", (0.002, 0.001, 0.0005))
    creep = [rear_slip(run, 0.0, 1.0) for run in r.runs]
    assert creep[1] / creep[0] == pytest.approx(0.5, abs=0.1)
    assert creep[2] / creep[1] == pytest.approx(0.5, abs=0.1)
    k = int(round(1.0 / tc.DT))
    d1 = np.hypot(*(r.runs[1].q[k, :2] - r.runs[0].q[k, :2]))
    d2 = np.hypot(*(r.runs[2].q[k, :2] - r.runs[1].q[k, :2]))
    assert d2 / d1 == pytest.approx(0.5, abs=0.1)


def test_sliding_wheels_are_not_timestep_converged():
    """Finding: from ~1.5 s the car-with-trailer's steering sits at its range limit (phi = 1 rad, astolfi
    asks for more) and the driven rear wheels slide sideways at 0.1 - 0.45 m/s; in that friction-limited
    regime the slip speed grows as the timestep shrinks (0.26 / 0.36 / 0.45 m/s) and the difference
    between successive timesteps grows too (2.6e-2 m, then 5.6e-2 m at 2.5 s) instead of halving.
    The deviation from the ideal run still changes by only ~1 % (it is set by the limits)."""
    r = result("car_trailer", (0.002, 0.001, 0.0005))
    slide = [rear_slip(run, 1.75, 2.5) for run in r.runs]
    assert min(slide) > 0.1                                   # sliding, not creeping (mm/s)
    assert slide[0] < slide[1] < slide[2]
    assert r.step_error[2] > r.step_error[1]                  # no convergence of the trajectory
    assert r.rel_change(1) < tc.TOLERANCE and r.rel_change(2) < tc.TOLERANCE


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", ["car", "unicycle", "firetruck"])
def test_second_halving_also_changes_the_deviation_by_less_than_five_percent(vehicle):
    r = result(vehicle, (0.002, 0.001, 0.0005))
    assert r.rel_change(1) < tc.TOLERANCE and r.rel_change(2) < tc.TOLERANCE
    # rolling vehicles: the trajectory error shrinks with the timestep (first order: ratio ~0.5)
    assert r.step_error[2] < 0.8 * r.step_error[1]


@pytest.mark.slow
def test_car_near_goal_residual_is_not_timestep_converged():
    """Finding: the car's final error (the quantity behind its 'practical' verdict) is the amplitude of
    a slow residual oscillation in x near the goal (|x| ~ 2-3 cm, |v| < 0.04 m/s), measured 0.025 /
    0.015 / 0.018 / 0.022 at h = 0.002 / 0.001 / 0.0005 / 0.00025: no trend, changes of 20-40 % per
    halving. The acceleration limit acts ~330 times along the run and one more or fewer event shifts
    the tail; the verdict class (practical) is the same at every timestep."""
    r = result("car", (0.002, 0.001, 0.0005, 0.00025))
    assert all(s == "practical" for s in r.status)
    fe = np.array(r.final_error)
    assert np.all((fe > 0.01) & (fe < 0.05))
    changes = np.abs(np.diff(fe)) / fe[:-1]
    assert np.max(changes) > 0.15                             # not converged at the 1e-2 level
    assert r.rel_change(1) < tc.TOLERANCE                     # while dev is
