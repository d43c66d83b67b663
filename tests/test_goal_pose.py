"""Any goal pose (controllers/goal.py, Model.to_goal_frame): a run to a goal elsewhere is the run to the
origin seen from the goal, in the ideal model and in MuJoCo; the default is the law's own run."""

from __future__ import annotations

import json

import numpy as np
import pytest

import nh_mujoco
from nh_mujoco import cli, errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.runs import RunConfig

GOAL = (2.0, -1.0, 0.5)
AICARDI = {"goal_tolerance": 1e-3, "heading_tolerance": 1e-3}


@pytest.mark.parametrize("vehicle", ["unicycle", "car", "car_trailer", "firetruck"])
def test_the_goal_frame_and_its_inverse(vehicle):
    kin = get_model(vehicle)
    q = np.random.default_rng(1).uniform(-1, 1, (5, kin.n))
    local = kin.to_goal_frame(q, GOAL)
    np.testing.assert_allclose(kin.from_goal_frame(local, GOAL), q, atol=1e-14)
    np.testing.assert_allclose(kin.to_goal_frame(kin.goal_state(GOAL)[None], GOAL), 0.0, atol=1e-15)
    # distances and steering angles are kept; headings shift by the goal heading
    np.testing.assert_allclose(np.hypot(local[:, 0], local[:, 1]), np.hypot(q[:, 0] - 2.0, q[:, 1] + 1.0))
    for name in kin.steering_states:
        np.testing.assert_array_equal(kin.get(local, name), kin.get(q, name))
    for name in kin.heading_states:
        np.testing.assert_allclose(kin.get(local, name), kin.get(q, name) - 0.5)


@pytest.mark.parametrize("vehicle, law, local, settings", [
    ("unicycle", "aicardi", [1.0, 2.0, 0.3], {}),
    ("car", "homogeneous_tv", [0.5, 0.2, 0.1, 0.0], {}),
])
def test_an_ideal_run_to_a_goal_is_the_run_to_the_origin_seen_from_the_goal(vehicle, law, local, settings):
    kin = get_model(vehicle)
    world = kin.from_goal_frame(np.array([local]), GOAL)[0]
    at_origin = nh_mujoco.simulate(vehicle, law, local, overrides=settings, t_final=10).run(0)
    at_goal = nh_mujoco.simulate(vehicle, law, world.tolist(), overrides={**settings, "goal": list(GOAL)},
                                 t_final=10).run(0)
    np.testing.assert_allclose(kin.to_goal_frame(at_goal.q, GOAL), at_origin.q, atol=1e-9)
    np.testing.assert_allclose(at_goal.u, at_origin.u, atol=1e-9)
    assert at_goal.status == at_origin.status
    assert at_goal.metrics["final_error_norm"] == pytest.approx(at_origin.metrics["final_error_norm"], rel=1e-6)
    start, end = (np.hypot(at_goal.q[i, 0] - 2.0, at_goal.q[i, 1] + 1.0) for i in (0, -1))
    assert end < 0.2 * start      # it went towards the goal


def test_a_mujoco_run_to_a_goal_converges_where_the_run_to_the_origin_does():
    kin = get_model("unicycle")
    local = [1.0, 2.0, 0.3]
    world = kin.from_goal_frame(np.array([local]), GOAL)[0].tolist()
    at_origin = nh_mujoco.simulate("unicycle", "aicardi", local, backend="mujoco", overrides=AICARDI, t_final=15)
    at_goal = nh_mujoco.simulate("unicycle", "aicardi", world, backend="mujoco",
                                 overrides={**AICARDI, "goal": list(GOAL)}, t_final=15)
    assert at_origin.run(0).status == at_goal.run(0).status == "converged"
    final = at_goal.run(0).q[-1]
    assert abs(final[0] - 2.0) < 0.01 and abs(final[1] + 1.0) < 0.01 and abs(final[2] - 0.5) < 0.01


def test_the_origin_goal_is_the_law_s_own_run_and_run_id():
    plain = RunConfig.build("car", "homogeneous_tv", q0=[0.5, 0.2, 0.1, 0.0])
    origin = RunConfig.build("car", "homogeneous_tv", q0=[0.5, 0.2, 0.1, 0.0], settings={"goal": [0, 0, 0]})
    moved = RunConfig.build("car", "homogeneous_tv", q0=[0.5, 0.2, 0.1, 0.0], settings={"goal": "1,0,0"})
    assert origin.goal is None and origin.run_id() == plain.run_id()
    assert "goal" not in plain.identity() and moved.identity()["goal"] == [1.0, 0.0, 0.0]
    assert moved.run_id() != plain.run_id()
    assert type(plain.make_controller()) is type(origin.make_controller())
    assert RunConfig.from_record(moved.record()).run_id() == moved.run_id()


def test_singular_sets_are_checked_in_the_goal_frame():
    """The car's chained form needs |theta| < pi/2 relative to the goal: theta = 1.8 is singular at the
    origin and fine for a goal heading 1.0."""
    with pytest.raises(errors.SingularStateError):
        nh_mujoco.simulate("car", "homogeneous_tv", [0.5, 0.2, 1.8, 0.0], t_final=1)
    r = nh_mujoco.simulate("car", "homogeneous_tv", [0.5, 0.2, 1.8, 0.0], overrides={"goal": [0.0, 0.0, 1.0]},
                           t_final=1).run(0)
    assert r.status != "singular"


def test_the_cli_goal_flag_records_the_goal_and_bad_goals_are_refused(tmp_path, capsys):
    rc = cli.main(["run", "--vehicle", "unicycle", "--controller", "aicardi", "--q0=3,0,0.2", "--goal=2,-1,0.5",
                   "--t-final", "1", "--out", str(tmp_path / "a")])
    assert rc == 0, capsys.readouterr().err
    rec = json.loads((tmp_path / "a" / "run.json").read_text())
    assert rec["config"]["goal"] == [2.0, -1.0, 0.5]
    capsys.readouterr()
    for bad, needle in (("--goal=2,-1", "three finite numbers"),
                        ("--goal=a,b,c", "--goal must be comma-separated numbers"),
                        ("--goal=1,2,nan", "three finite numbers")):
        rc = cli.main(["run", "--vehicle", "unicycle", "--controller", "aicardi", "--q0=3,0,0.2", bad,
                       "--out", str(tmp_path / "b")])
        err = capsys.readouterr().err
        assert rc == 2 and needle in err and err.count("\n") == 1, err
    rc = cli.main(["run", "--vehicle", "example31", "--controller", "sta", "--q0=1,0", "--goal=1,0,0",
                   "--out", str(tmp_path / "c")])
    assert rc == 2 and "unknown parameter of sta on example31 'goal'" in capsys.readouterr().err


def test_the_video_and_the_plots_mark_the_goal(tmp_path):
    from nh_mujoco.rendering.video import load_replay
    run = nh_mujoco.simulate("unicycle", "aicardi", [3.0, 0.0, 0.2], backend="mujoco", record_states=30.0,
                             overrides={"goal": list(GOAL)}, t_final=0.5)
    path = run.save(tmp_path / "run")
    replay = load_replay(path)
    np.testing.assert_array_equal(replay.goal, get_model("unicycle").goal_state(GOAL))


def test_a_study_sweeps_goal_poses(tmp_path):
    from nh_mujoco.studies import spec, sweep
    study = spec.parse_study("""
[study]
name = "goals"
[base]
vehicle = "unicycle"
controller = "aicardi"
goal_tolerance = 0.001
heading_tolerance = 0.001
t_final = 20.0
[initial]
points = [[1.0, 0.5, 0.2]]
[grid]
goal = [[0.0, 0.0, 0.0], [2.0, -1.0, 0.5]]
""")
    assert study.n_runs == 2
    res = sweep.run_sweep(study, tmp_path / "res", workers=0, progress=False)
    assert res.written == 2 and not res.failed
    import pandas as pd
    rows = pd.read_parquet(tmp_path / "res" / "parts")
    assert sorted(rows["status"]) == ["converged", "converged"]
