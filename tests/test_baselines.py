"""The baselines that converge in MuJoCo (issue 11; docs/baselines.md, scripts/baselines_check.py).

Pinned: each new law converges on the ideal model from the thesis ICs and from box ICs; the car's law
never asks more than the servo's default speed and steering-rate limits; the hold logic; and, in
MuJoCo, a couple of ICs per vehicle reach the 0.01 m / 0.01 rad criterion (short horizons; the full
60 s check at both timesteps is the slow test at the end).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.baselines_stop import scale_to_limits
from nh_mujoco.ideal.sim import SimOptions, simulate
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.thesis.catalogue import ICS

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "baselines_check.py"
_spec = importlib.util.spec_from_file_location("baselines_check", SCRIPT)
bc = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = bc
_spec.loader.exec_module(bc)


NOT_REALISABLE = {"Fig. 6.14, chained": "needs the tiller at -1.283 rad, beyond its servo's ctrlrange 1.25; "
                                        "the ideal run enters the singular set 'tiller' at 0.27 s"}
CONVERGING = ("unicycle", "car", "car_trailer", "firetruck")


def thesis_ics(vehicle: str, law: str) -> np.ndarray:
    """The thesis ICs of ``vehicle`` outside the law's singular sets and realisable in MuJoCo."""
    ctrl = make_controller(law, vehicle)
    out = []
    for ic in ICS:
        if ic.vehicle == vehicle and ic.label not in NOT_REALISABLE:
            q = ic.physical()[None, :]
            if not any(ss.inside(q, ctrl.model_params)[0] for ss in (*ctrl.singular_sets(),
                                                                       *ctrl.model.singular_sets.values())):
                out.append(q[0])
    return np.array(out)


@pytest.mark.parametrize("vehicle", [pytest.param(v, marks=pytest.mark.slow) if v in ("car_trailer", "firetruck") else v
                                     for v in bc.BASELINES])
def test_ideal_sampled_convergence(vehicle):
    """Ideal model, dt = 0.01, 40 s: thesis ICs and 6 box ICs converge by the script's criterion."""
    law = bc.BASELINES[vehicle]
    q0 = np.vstack([thesis_ics(vehicle, law), bc.sample_box(vehicle, 6, 1)])
    res = simulate(make_controller(law, vehicle), q0, options=SimOptions(t_final=40.0, dt=0.01))
    verdicts = [bc.judge(vehicle, res.t, res.q[i], str(res.status[i]), 40.0) for i in range(len(q0))]
    assert all(v[0] == "converged" for v in verdicts), verdicts
    assert max(v[1] for v in verdicts) < 4e-3 and max(v[2] for v in verdicts) < 4e-3


def test_unicycle_turns_in_place_then_holds():
    """Inside 1e-3 m with the heading 0.3 rad off, aicardi_stop turns in place (v = 0) and then holds u = 0."""
    ctrl = make_controller("aicardi_stop", "unicycle")
    res = simulate(ctrl, [5e-4, 0.0, 0.3], options=SimOptions(t_final=5.0, dt=0.01))
    assert np.all(res.u[0, :, 0] == 0.0)
    assert res.u[0, 0, 1] == pytest.approx(-0.9)               # omega = -k_turn theta
    assert abs(res.q[0, -1, 2]) <= 1e-3 and np.all(res.u[0, -10:] == 0.0)
    assert np.hypot(*res.q[0, -1, :2]) == pytest.approx(5e-4)
    assert ctrl.run_info()["goal_reached_time"][0] == pytest.approx(1.88, abs=0.01)   # ln(0.3 / 1e-3) / 3 = 1.90


@pytest.mark.parametrize("vehicle", ["car", "car_trailer", "firetruck"])
def test_input_bound_on_the_ideal_model(vehicle):
    """homogeneous_tv_stop never asks |v| > 2 m/s or a steering / tiller rate > 3 rad/s (the servo defaults)."""
    q0 = np.vstack([thesis_ics(vehicle, "homogeneous_tv_stop"), bc.sample_box(vehicle, 6, 2)])
    res = simulate(make_controller("homogeneous_tv_stop", vehicle), q0, options=SimOptions(t_final=10.0, dt=0.01))
    assert np.abs(res.u[..., 0]).max() <= 2.0 + 1e-12 and np.abs(res.u[..., 1:]).max() <= 3.0 + 1e-12
    assert np.abs(res.u[..., 0]).max() > 1.9                   # the bound is active


@pytest.mark.slow
def test_car_bound_where_homogeneous_tv_asks_too_much():
    """From Fig. 6.9 homogeneous_tv asks 6.5 m/s; the bounded law stays at 2 m/s and still converges."""
    q0 = thesis_ics("car", "homogeneous_tv")[1]
    opt = SimOptions(t_final=40.0, dt=0.01)
    ref = simulate(make_controller("homogeneous_tv", "car"), q0, options=opt)
    res = simulate(make_controller("homogeneous_tv_stop", "car"), q0, options=opt)
    assert np.abs(ref.u[..., 0]).max() > 6.0 and np.abs(res.u[..., 0]).max() <= 2.0 + 1e-12
    assert bc.judge("car", res.t, res.q[0], str(res.status[0]), 40.0)[0] == "converged"


def test_scale_keeps_direction():
    u = np.array([[4.0, 1.5], [1.0, -6.0], [0.5, 0.5], [0.0, 0.0]])
    s = scale_to_limits(u, (2.0, 3.0))
    np.testing.assert_allclose(s, [[2.0, 0.75], [0.5, -3.0], [0.5, 0.5], [0.0, 0.0]])


def test_hold_entry_release_and_steering_centring():
    """Enter inside 3e-3 (position, heading), steering inside its entry tolerance (here 0.03, the
    car_trailer's) and slow enough to stop inside 3e-3 (v^2 / 4 <= 3e-3: |v| <= 0.11); leave beyond 6e-3
    in position or heading, not in steering; while holding v = 0 and phi_rate = -k_center phi."""
    assert make_controller("homogeneous_tv_stop", "car").gains.steering_entry_tolerance == 3e-3
    assert make_controller("homogeneous_tv_stop", "car_trailer").gains.steering_entry_tolerance == 0.03
    ctrl = make_controller("homogeneous_tv_stop", "car", {"steering_entry_tolerance": 0.03})
    q = np.array([[2e-3, 0, 2e-3, 2e-3], [4e-3, 0, 2e-3, 2e-3], [7e-3, 0, 2e-3, 2e-3],
                  [2e-3, 0, 5e-3, 2e-3], [2e-3, 0, 7e-3, 2e-3], [2e-3, 0, 2e-3, 0.02], [2e-3, 0, 2e-3, 0.05]])
    slow, fast = np.full((7, 2), 0.1), np.full((7, 2), 0.12)
    np.testing.assert_array_equal(ctrl.holding(q, np.zeros((7, 1)), slow), [1, 0, 0, 0, 0, 1, 0])
    np.testing.assert_array_equal(ctrl.holding(q, np.zeros((7, 1)), fast), [0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(ctrl.holding(q, np.ones((7, 1)), fast), [1, 1, 0, 1, 0, 1, 1])
    np.testing.assert_allclose(ctrl.hold_command(q[[0, 5]]), [[0.0, -0.02], [0.0, -0.2]])
    fire = make_controller("homogeneous_tv_stop", "firetruck")
    np.testing.assert_allclose(fire.hold_command(np.array([[0, 0, 0, 0.1, 0, -0.5]])), [[0.0, -1.0, 3.0]])


def test_gain_validation():
    with pytest.raises(errors.BadParameterError, match="aicardi_stop"):
        make_controller("aicardi_stop", "unicycle", {"goal_tolerance": 0.0, "heading_tolerance": 0.0})
    with pytest.raises(errors.BadParameterError, match="release_factor"):
        make_controller("homogeneous_tv_stop", "car", {"release_factor": 1.0})
    with pytest.raises(errors.BadParameterError, match="angle_tolerance"):
        make_controller("homogeneous_tv_stop", "car", {"angle_tolerance": 0.0})
    with pytest.raises(errors.BadParameterError, match="deceleration"):
        make_controller("homogeneous_tv_stop", "car_trailer", {"deceleration": 0.0})
    with pytest.raises(errors.BadParameterError, match="k_center"):
        make_controller("homogeneous_tv_stop", "firetruck", {"k_center": 0.0})
    with pytest.raises(errors.BadParameterError, match="path_b"):
        make_controller("homogeneous_tv_stop", "firetruck", {"path_b": (1.0, -1.0)})
    with pytest.raises(errors.BadParameterError, match="speed_limit"):
        make_controller("homogeneous_tv_stop", "car", {"speed_limit": -1.0})


def test_published_laws_unchanged():
    """The hold lives under new names: aicardi and homogeneous_tv keep their defaults and behaviour."""
    assert make_controller("aicardi", "unicycle").gains.goal_tolerance == 0.0
    q0 = [0.3, 0.5, 0.19739556, 0.36065113]
    a = simulate(make_controller("homogeneous_tv", "car"), q0, options=SimOptions(t_final=5.0, dt=0.01))
    b = simulate(make_controller("homogeneous_tv_stop", "car", {"speed_limit": 0.0, "rate_limit": 0.0}), q0,
                 options=SimOptions(t_final=5.0, dt=0.01))
    np.testing.assert_array_equal(a.q, b.q)          # bound off, far from the goal: the same law


MUJOCO_CASES = {
    # vehicle: (ICs, horizon [s]); the hold is entered by 16-20 s (car, firetruck), 7-14 s (unicycle)
    "unicycle": (np.array([[-1.0, 1.0, 2.0], [1.22, -0.125, 0.32]]), 25.0),
    "car": (np.array([[0.3, 0.5, 0.19739556, 0.36065113], [1.15, 1.1, -0.481, -0.241]]), 30.0),
    "car_trailer": (bc.sample_box("car_trailer", 20, 0)[[3, 10]], 30.0),     # box #3, #10: hold by 20 s
    "firetruck": (np.array([[0.8, 0.3, 0.6107259643892086, 0.26828257429813457, 0.4, -0.281110271870952],
                            [-0.26, -0.19, 0.41, -0.42, -0.45, -0.25]]), 30.0),
}


@pytest.mark.parametrize("vehicle", [pytest.param(v, marks=pytest.mark.slow) if v in ("car_trailer", "firetruck") else v
                                     for v in MUJOCO_CASES])
def test_mujoco_converges(vehicle):
    q0, horizon = MUJOCO_CASES[vehicle]
    res = simulate_physics(make_controller(bc.BASELINES[vehicle], vehicle), q0,
                           options=SimOptions(t_final=horizon, dt=0.01), physics=PhysicsOptions(threads=1))
    for i in range(len(q0)):
        verdict, pos, ang, settling = bc.judge(vehicle, res.t, res.q[i], str(res.status[i]), horizon)
        assert verdict == "converged", (i, pos, ang)
        assert pos < 4e-3 and ang < 4e-3


def test_script_quick_mode(capsys):
    assert bc.main(["--quick", "--vehicles", "unicycle"]) == 0
    out = capsys.readouterr().out
    assert "| unicycle | aicardi_stop | 0.002 | box #2 |" in out


@pytest.mark.slow
def test_full_check_at_both_timesteps():
    """The issue's criterion: every realisable thesis IC and >= 90 % of 20 box ICs, timesteps 0.002 and 0.001."""
    for vehicle in CONVERGING:
        for ts in (0.002, 0.001):
            cases = bc.run_vehicle(vehicle, ts, 60.0, 20, 0)
            box = [c for c in cases if c.label.startswith("box")]
            thesis = [c for c in cases if not c.label.startswith("box") and not c.refused]
            assert all(c.verdict == "converged" for c in thesis), (vehicle, ts)
            assert sum(c.verdict == "converged" for c in box) >= 18, (vehicle, ts)
