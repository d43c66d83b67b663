"""Bring your own robot (docs/robots.md): a TOML binding of a user's MJCF robot to the unicycle model
(the car family: tests/test_robot_cars.py).

The shipped example ``examples/robots/diffbot`` (torque actuators, other sizes and masses than
models/unicycle) is stabilised by ``aicardi_stop`` in MuJoCo as the shipped unicycle is; the same
robot with velocity servos too; a broken binding is refused with one line naming the role and the name.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal.sim import SimOptions
from nh_mujoco.physics.robots import RobotGeometryWarning, load_robot, robot_spec, torque_plant
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.physics.state import servo_plant

ROOT = Path(__file__).resolve().parents[1]
DIFFBOT = ROOT / "examples" / "robots" / "diffbot"
BINDING = DIFFBOT / "diffbot.toml"
Q0 = np.array([[-1.0, 0.5, 0.3], [0.8, -0.6, 2.0], [-0.5, -1.0, -1.0]])
TOML = """vehicle = "unicycle"
mjcf = "robot.xml"
[roles]
chassis = "base"
left_wheel = "left_hinge"
right_wheel = "right_hinge"
caster = "ball"
[geometry]
wheel_radius = 0.06
track = 0.38
"""


def _converge(robot=None):
    ctrl = make_controller("aicardi_stop", "unicycle")
    return simulate_physics(ctrl, Q0, options=SimOptions(t_final=20, dt=0.01), physics=PhysicsOptions(robot=robot))


def _bind(tmp_path: Path, xml: str | None = None, toml: str = TOML) -> Path:
    (tmp_path / "robot.xml").write_text((DIFFBOT / "diffbot.xml").read_text() if xml is None else xml)
    (tmp_path / "robot.toml").write_text(toml)
    return tmp_path / "robot.toml"


def _edit(old: str, new: str) -> str:
    text = (DIFFBOT / "diffbot.xml").read_text()
    assert old in text
    return text.replace(old, new)


def test_diffbot_binding_is_measured_and_recorded():
    robot = load_robot(BINDING)
    rec = robot.record()
    assert rec["mjcf"] == "diffbot.xml" and rec["actuation"] == "torque"
    assert rec["measured"] == pytest.approx({"track": 0.38, "wheel_radius": 0.06})
    assert re.fullmatch(r"[0-9a-f]{64}", rec["model_sha256"])
    assert load_robot(robot.pinned()) == robot              # the pinned form loads the same robot
    model = robot_spec(robot).compile()
    assert mujoco.mj_getTotalmass(model) == pytest.approx(6.0)
    plant = servo_plant(model)
    assert plant.actuators == ("wheel_left", "wheel_right") and plant.lag == (0.0, 0.0)
    assert plant.ctrl_high == (30.0, 30.0)                   # the wheel-speed range of torque wheels
    pi = torque_plant(model, plant.drive, plant.wheel_radius)
    assert pi is not None
    # default gains from the inertia: kp = 2 J / tau, ki = J / tau^2, tau = 0.05 s
    j = pi.inertia[0]
    assert 0.012 < j < 0.014                                   # 0.002 armature + 0.3 kg tyre + 6 kg * r^2 / 2
    assert pi.kp[0] == pytest.approx(2 * j / 0.05) and pi.ki[0] == pytest.approx(j / 0.05 ** 2)
    assert pi.torque_high == (0.8, 0.8)


def test_aicardi_stop_converges_on_diffbot_as_on_the_unicycle():
    shipped, own = _converge(), _converge(load_robot(BINDING))
    assert list(shipped.status) == ["converged"] * 3
    assert list(own.status) == ["converged"] * 3
    for a, b in zip(shipped.metrics, own.metrics, strict=True):
        assert b["final_error_norm"] < 2e-3                  # inside the goal tolerance's release band
        assert abs(b["goal_reached_time"] - a["goal_reached_time"]) < 0.5
        assert b["saturation_count"]["wheel_torque"] < 20     # the PI loops rarely reach the motors' 0.8 N m


def test_velocity_servo_robot_converges(tmp_path):
    servo = 'kv="2" forcerange="-0.8 0.8" ctrlrange="-30 30"/>'
    xml = _edit('<motor name="left_motor" joint="left_hinge" gear="1" ctrlrange="-0.8 0.8"/>',
                f'<velocity name="left_motor" joint="left_hinge" {servo}')
    xml = xml.replace('<motor name="right_motor" joint="right_hinge" gear="1" ctrlrange="-0.8 0.8"/>',
                      f'<velocity name="right_motor" joint="right_hinge" {servo}')
    robot = load_robot(_bind(tmp_path, xml))
    assert robot.actuation == "velocity"
    res = _converge(robot)
    assert list(res.status) == ["converged"] * 3


def test_geometry_disagreement_warns(tmp_path):
    with pytest.warns(RobotGeometryWarning, match=r"track = 0.4 m differs from the model's 0.38 m by 5.26 %"):
        load_robot(_bind(tmp_path, toml=TOML.replace("track = 0.38", "track = 0.4")))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_robot(_bind(tmp_path, toml=TOML.replace("track = 0.38", "track = 0.385")))   # within 2 %


@pytest.mark.parametrize("xml_edit, toml_edit, message", [
    (None, ('chassis = "base"', 'chassis = "bse"'), r"role chassis: no body 'bse' in robot.xml"),
    (None, ('left_wheel = "left_hinge"', 'left_wheel = "left_hing"'), r"role left_wheel: no joint 'left_hing'"),
    (('<joint name="right_hinge" class="tyre"/>', '<joint name="right_hinge" class="tyre" type="slide"/>'), None,
     r"role right_wheel: joint 'right_hinge' is a slide joint, not a hinge"),
    (None, ('mjcf = "robot.xml"', 'mjcf = "nowhere.xml"'), r"mjcf file .*nowhere.xml not found"),
    (('pos="0.16 0 -0.04" mass="0.2"', 'pos="0.16 0 -0.03" mass="0.2"'), None,
     r"does not rest on the floor: role caster: geom 'ball' is 10 mm above the floor"),
    (None, ('caster = "ball"\n', ''), r"collision geom 'ball' reaches the floor .* a support geom is role caster"),
    (('<geom name="ball"', '<geom name="ball" contype="0" conaffinity="0"'), ('caster = "ball"\n', ''),
     r"does not rest on the floor: two wheels and no role caster"),
    (None, ('caster = "ball"', 'caster = "blal"'), r"role caster: no geom 'blal'"),
    (('<motor name="left_motor" joint="left_hinge" gear="1" ctrlrange="-0.8 0.8"/>',
      '<position name="left_motor" joint="left_hinge" kp="1"/>'), None,
     r"role left_wheel: actuator 'left_motor' must be a velocity servo or a motor"),
    (('<motor name="left_motor" joint="left_hinge" gear="1" ctrlrange="-0.8 0.8"/>',
      '<velocity name="left_motor" joint="left_hinge" kv="1"/>'), None,
     r"roles left_wheel, right_wheel: both wheel actuators must be of one kind"),
    (('</actuator>', '<motor name="lamp" joint="left_hinge"/></actuator>'), None,
     r"role left_wheel: joint 'left_hinge' needs one actuator \(velocity or motor\), or none .*, has 2"),
    (('<body name="left_wheel_link" pos="0 0.19 0">', '<body name="left_wheel_link" pos="0 0.19 0" euler="0 0 1">'),
     None, r"role left_wheel: joint 'left_hinge' must spin about the chassis y axis"),
])
def test_broken_bindings_are_refused_naming_role_and_name(tmp_path, xml_edit, toml_edit, message):
    xml = None if xml_edit is None else _edit(*xml_edit)
    toml = TOML if toml_edit is None else TOML.replace(*toml_edit)
    with pytest.raises(errors.BadParameterError, match=message) as info:
        load_robot(_bind(tmp_path, xml, toml))
    assert "\n" not in str(info.value)


def test_missing_binding_file(tmp_path):
    with pytest.raises(errors.BadParameterError, match=r"robot binding .*nope.toml: file not found"):
        load_robot(tmp_path / "nope.toml")


def test_robot_binds_its_vehicle_only():
    robot = load_robot(BINDING)
    ctrl = make_controller("sstsmc", "car")
    with pytest.raises(errors.BadParameterError, match="binds vehicle 'unicycle', not 'car'"):
        simulate_physics(ctrl, [0.3, 0.2, 0.1, 0.0], options=SimOptions(t_final=0.1, dt=0.01),
                         physics=PhysicsOptions(robot=robot))


# --- the binding through run / compare / the API -----------------------------------------------------


def run_cli(capsys, *args):
    from nh_mujoco import cli
    rc = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_run_records_the_binding_and_replays_it(tmp_path, capsys):
    import json
    rc, out, err = run_cli(capsys, "run", "--robot", BINDING, "--controller", "aicardi_stop", "--q0=-1,0.5,0.3",
                           "--t-final", "2", "--out", tmp_path / "own")
    assert rc == 0, err
    assert out.startswith("aicardi_stop on unicycle:")
    rec = json.loads((tmp_path / "own" / "run.json").read_text())
    robot = rec["config"]["robot"]
    assert robot["binding"] == str(BINDING) and robot["mjcf"] == "diffbot.xml"
    assert robot["model_sha256"] == load_robot(BINDING).model_sha256
    rc, _, err = run_cli(capsys, "run", "--vehicle", "unicycle", "--controller", "aicardi_stop", "--q0=-1,0.5,0.3",
                         "--t-final", "2", "--backend", "mujoco", "--out", tmp_path / "shipped")
    assert rc == 0, err
    shipped = json.loads((tmp_path / "shipped" / "run.json").read_text())
    assert "robot" not in shipped["config"] and shipped["run_id"] != rec["run_id"]   # the run-id holds the robot
    rc, _, err = run_cli(capsys, "run", "--config", tmp_path / "own" / "run.json", "--out", tmp_path / "again")
    assert rc == 0, err
    again = json.loads((tmp_path / "again" / "run.json").read_text())
    assert again["run_id"] == rec["run_id"] and again["metrics"] == rec["metrics"]


@pytest.mark.parametrize("args, message", [
    (("--robot", BINDING, "--vehicle", "car"), r"vehicle 'car' disagrees with the robot binding .* binds 'unicycle'"),
    (("--robot", "nowhere.toml"), r"robot binding .*nowhere.toml: file not found"),
    (("--robot", BINDING, "--backend", "kinematic"), r"runs in MuJoCo: needs backend 'mujoco'"),
])
def test_cli_refuses_a_wrong_binding_with_exit_2(tmp_path, capsys, args, message):
    rc, _, err = run_cli(capsys, "run", *args, "--controller", "aicardi_stop", "--q0=1,1,1", "--out", tmp_path / "x")
    assert rc == 2 and re.search(message, err) and err.count("\n") == 1


def test_api_simulate_with_a_robot(tmp_path):
    import nh_mujoco
    run = nh_mujoco.simulate(None, "aicardi_stop", [-1.0, 0.5, 0.3], robot=BINDING, t_final=2.0)
    assert run.config.backend == "mujoco" and run.config.robot.mjcf.endswith("diffbot.xml")
    assert run.record()["config"]["robot"]["actuation"] == "torque"


def test_compare_runs_on_the_robot(tmp_path, capsys):
    rc, out, err = run_cli(capsys, "compare", "--robot", BINDING, "--controller", "aicardi_stop", "--q0=0.8,-0.6,2",
                           "--t-final", "2", "--out", tmp_path / "cmp")
    assert rc == 0, err
    assert "MuJoCo physics" in (tmp_path / "cmp" / "report.md").read_text()


# --- studies ---------------------------------------------------------------------------------------------


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_the_diffbot_study_sweeps_the_robot(tmp_path, capsys):
    import json

    import pandas as pd
    rc, out, err = run_cli(capsys, "sweep", DIFFBOT / "study.toml", "--out", tmp_path / "res", "--workers", "0",
                           "--no-progress")
    assert rc == 0, err
    rows = pd.read_parquet(tmp_path / "res" / "parts")
    assert len(rows) == 6 and set(rows["status"]) == {"converged"}
    config = json.loads(rows["config_json"][0])
    assert config["vehicle"] == "unicycle" and config["robot"] == load_robot(BINDING).pinned()
    assert "saturation_fraction.wheel_torque" in rows      # the torque wheels' PI limit is counted


def test_a_study_names_its_robot_relative_to_itself(tmp_path):
    from nh_mujoco.studies import spec
    _bind(tmp_path)
    study = tmp_path / "s.toml"
    body = ('[study]\nname = "s"\n[base]\nrobot = "robot.toml"\ncontroller = "aicardi_stop"\n{extra}'
            '[initial]\npoints = [[1.0, 0.5, 0.2]]\n')
    study.write_text(body.format(extra=""))
    parsed = spec.load_study(study)
    assert parsed.cases[0]["robot"].startswith(f"{tmp_path / 'robot.toml'}#model_sha256=")
    study.write_text(body.format(extra='vehicle = "car"\n'))
    with pytest.raises(errors.BadParameterError, match=r"vehicle.*'car' disagrees with the robot binding"):
        spec.load_study(study)
    study.write_text(body.format(extra="").replace("robot.toml", "missing.toml"))
    with pytest.raises(errors.BadParameterError, match=r"robot.*missing.toml: file not found"):
        spec.load_study(study)


def test_cli_prints_a_geometry_disagreement_as_one_warning_line(tmp_path, capsys):
    binding = _bind(tmp_path, toml=TOML.replace("track = 0.38", "track = 0.4"))
    rc, _, err = run_cli(capsys, "run", "--robot", binding, "--controller", "aicardi_stop", "--q0=1,1,1",
                         "--t-final", "0.1", "--out", tmp_path / "x")
    assert rc == 0
    assert err.startswith("nh-mujoco: warning: robot binding ") and "track = 0.4 m differs" in err
    assert err.count("\n") == 1


# --- the torque loop alone -----------------------------------------------------------------------------


def _torque_servo(low=-0.1, high=0.1, j=0.01, tau=0.05, acceleration=100.0):
    from nh_mujoco.servo import ServoLimits, ServoPlant, make_servo
    from nh_mujoco.servo.torque import TorqueWheelPlant, TorqueWheels, default_gains
    plant = ServoPlant(vehicle="unicycle", actuators=("wheel_left", "wheel_right"), ctrl_low=(-30.0, -30.0),
                       ctrl_high=(30.0, 30.0), lag=(0.0, 0.0), drive=("wheel_left", "wheel_right"),
                       wheel_radius=0.06, track=0.38, wheel_integral_limit=0.0)
    kp, ki = default_gains(j, tau)
    wheels = TorqueWheelPlant(columns=(0, 1), inertia=(j, j), gear=(2.0, 2.0), torque_low=(low, low),
                              torque_high=(high, high), kp=(kp, kp), ki=(ki, ki))
    servo = TorqueWheels(make_servo(plant, ServoLimits(acceleration=acceleration)), wheels)
    servo.reset(np.zeros((1, 3)), 0.01)
    return servo


def test_the_pi_loop_tracks_a_wheel_speed_and_does_not_wind_up():
    """A wheel J dw/dt = gear * ctrl: the servo's 2 m/s^2 ramp tracked unsaturated, within 1 % 6 tau after
    it; held stalled at the torque limit for
    1 s, its integral does not grow, so on release the torque drops at once (no windup overshoot)."""
    j, dt = 0.01, 0.01
    servo = _torque_servo(low=-1.0, high=1.0, j=j, acceleration=2.0)
    w = np.zeros((1, 2))
    for k in range(45):                                   # the 0.15 s ramp, then 6 tau; torque limit 1 N m
        ctrl = servo.command(k * dt, np.zeros((1, 3)), np.array([[0.3, 0.0]]), wheel_speeds=w)
        w = w + 2.0 * ctrl * dt / j
    assert w == pytest.approx(np.full((1, 2), 0.3 / 0.06), rel=1e-2)
    assert servo.counts["wheel_torque"][0] == 0
    stalled = _torque_servo(low=-0.1, high=0.1, j=j)
    for k in range(100):                                  # the wheel is blocked: the error stays at 5 rad/s
        ctrl = stalled.command(k * dt, np.zeros((1, 3)), np.array([[0.3, 0.0]]), wheel_speeds=np.zeros((1, 2)))
    assert ctrl == pytest.approx(np.full((1, 2), 0.1 / 2.0))    # at the limit, in ctrl units (gear 2)
    assert stalled.counts["wheel_torque"][0] == 100
    assert np.all(np.abs(stalled._integral) < 1e-12)           # conditional integration: no growth
    ctrl = stalled.command(1.0, np.zeros((1, 3)), np.array([[0.3, 0.0]]), wheel_speeds=np.full((1, 2), 5.0))
    assert np.abs(ctrl).max() < 1e-9                            # released at the commanded speed: no torque
    assert list(stalled.all_limits)[-1] == "wheel_torque" and stalled.flags_array.shape[0] == len(stalled.all_limits)


def test_recorded_states_carry_the_composed_robot(tmp_path, capsys):
    """What ``render`` replays: states.npz holds the robot on the testbed's floor, its roles renamed."""
    from nh_mujoco.physics.record import RecordedStates
    rc, _, err = run_cli(capsys, "run", "--robot", BINDING, "--controller", "aicardi_stop", "--q0=-1,0.5,0.3",
                         "--t-final", "0.5", "--record-states", "--out", tmp_path / "rs")
    assert rc == 0, err
    states = RecordedStates.load(tmp_path / "rs" / "states.npz")
    model = mujoco.MjModel.from_xml_string(states.model_xml)
    assert model.nq == states.qpos.shape[1] == 9
    assert {model.actuator(i).name for i in range(model.nu)} == {"wheel_left", "wheel_right"}
    assert model.geom("floor").type[0] == mujoco.mjtGeom.mjGEOM_PLANE
    assert mujoco.mj_getTotalmass(model) == pytest.approx(6.0)


def test_a_wheel_spinning_about_minus_y_is_turned_round(tmp_path):
    """A right hinge declared about -y is the same robot (to the model's bytes): the testbed orients it
    (positive = rolling forward); and the model hash does not depend on where the files are."""
    xml = _edit('<joint name="right_hinge" class="tyre"/>', '<joint name="right_hinge" class="tyre" axis="0 -1 0"/>')
    flipped = load_robot(_bind(tmp_path, xml))
    assert flipped.model_sha256 == load_robot(BINDING).model_sha256


def test_servo_settings_of_the_binding(tmp_path):
    robot = load_robot(_bind(tmp_path, toml=TOML + "[servo]\nwheel_kp = 0.3\nmax_wheel_speed = 20.0\n"))
    model = robot_spec(robot).compile()
    plant = servo_plant(model)
    pi = torque_plant(model, plant.drive, plant.wheel_radius)
    assert pi is not None and pi.kp == (0.3, 0.3) and plant.ctrl_high == (20.0, 20.0)
    assert robot.record()["servo"] == {"wheel_kp": 0.3, "max_wheel_speed": 20.0}
    xml = _edit('<motor name="left_motor" joint="left_hinge" gear="1" ctrlrange="-0.8 0.8"/>',
                '<velocity name="left_motor" joint="left_hinge" kv="2"/>').replace(
        '<motor name="right_motor" joint="right_hinge" gear="1" ctrlrange="-0.8 0.8"/>',
        '<velocity name="right_motor" joint="right_hinge" kv="2"/>')
    with pytest.raises(errors.BadParameterError, match=r"\[servo\] wheel_kp is a setting of torque-driven wheels"):
        load_robot(_bind(tmp_path, xml, TOML + "[servo]\nwheel_kp = 0.3\n"))
    with pytest.raises(errors.BadParameterError, match=r"unknown key of \[servo\]|key of \[servo\]"):
        load_robot(_bind(tmp_path, toml=TOML + "[servo]\nwheel_kd = 0.3\n"))


@pytest.mark.slow
def test_the_commands_of_docs_robots_md_print_what_it_says(tmp_path, capsys, monkeypatch):
    """Each ``$ nh-mujoco ...`` line of docs/robots.md, run in a scratch directory, prints the line under
    it (the sweep's wall time aside)."""
    import shlex
    doc = (ROOT / "docs" / "robots.md").read_text().splitlines()
    pairs = [(line[2:], doc[i + 1]) for i, line in enumerate(doc) if line.startswith("$ nh-mujoco ")]
    assert len(pairs) == 6
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    wall = re.compile(r"; [0-9.]+ s;")
    for command, expected in pairs:
        rc, out, err = run_cli(capsys, *shlex.split(command)[1:])
        assert rc == 0, err
        assert wall.sub("; T s;", out.splitlines()[0]) == wall.sub("; T s;", expected), command


@pytest.mark.slow
def test_a_dask_sweep_of_the_robot_equals_the_in_process_one(tmp_path):
    import pandas as pd

    from nh_mujoco.studies import spec, sweep
    study = spec.load_study(DIFFBOT / "study.toml")
    here = sweep.run_sweep(study, tmp_path / "here", workers=0, progress=False)
    dask = sweep.run_sweep(study, tmp_path / "dask", workers=2, chunk_size=1, progress=False)
    assert here.written == dask.written == 6 and not dask.failed
    a = pd.read_parquet(tmp_path / "here" / "parts").sort_values("run_id").reset_index(drop=True)
    b = pd.read_parquet(tmp_path / "dask" / "parts").sort_values("run_id").reset_index(drop=True)
    assert a["run_id"].tolist() == b["run_id"].tolist()
    assert a["final_error_norm"].tolist() == b["final_error_norm"].tolist()


def test_unactuated_wheels_get_the_shipped_unicycle_servos(tmp_path):
    xml = _edit('<motor name="left_motor" joint="left_hinge" gear="1" ctrlrange="-0.8 0.8"/>', '').replace(
        '<motor name="right_motor" joint="right_hinge" gear="1" ctrlrange="-0.8 0.8"/>', '')
    robot = load_robot(_bind(tmp_path, xml))
    assert robot.actuation == "velocity"
    assert dict(robot.actuators) == {"left_wheel": "added velocity", "right_wheel": "added velocity"}
    model = robot_spec(robot).compile()
    left = model.actuator("wheel_left")
    assert left.gainprm[0] == 40.0 and list(left.forcerange) == [-5.0, 5.0]   # class drive_unicycle
    ctrl = make_controller("aicardi_stop", "unicycle")
    res = simulate_physics(ctrl, Q0[0], options=SimOptions(t_final=1.0, dt=0.01), physics=PhysicsOptions(robot=robot))
    assert list(res.status) == ["not_converged"] and np.hypot(*res.q[0, -1, :2]) < np.hypot(*Q0[0, :2])
