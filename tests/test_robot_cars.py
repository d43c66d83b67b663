"""Robot bindings of the car family (docs/robots.md): car, car_trailer and firetruck robots of the user's.

Each robot here is *derived* from a shipped model: its MJCF (``models/<vehicle>/<vehicle>.xml``, no floor)
written out by ``mujoco.MjSpec`` with every element renamed (``my_`` + the shipped name), bound by a TOML
file naming its roles. The binding must rename them back, measure the shipped model's geometry and run
as the shipped model runs: ``homogeneous_tv_stop`` (docs/baselines.md) then gives the same status and
the same trajectory (measured: at most 1.6e-8 / 1.9e-5 / 3.2e-8 apart over 60 s on car / car_trailer /
firetruck, all converged). Broken bindings are refused with one line naming the role and the name.
"""

from __future__ import annotations

import dataclasses
import json
import re
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal.sim import SimOptions
from nh_mujoco.physics.models import LAYOUTS, geometry, load_model
from nh_mujoco.physics.robots import ROLE_TABLE, RobotGeometryWarning, load_robot, robot_spec
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.physics.state import servo_plant
from nh_mujoco.runs.config import RunConfig

ROOT = Path(__file__).resolve().parents[1]
CARS = ("car", "car_trailer", "firetruck")
# the baselines' initial states (docs/baselines.md): chained for car and firetruck, physical for car_trailer
INITIAL = {"car": {"q0_chained": [0.3, 0.4, 0.2, 0.5]}, "car_trailer": {"q0": [0.5, 0.3, 0.2, 0.0, 0.1]},
           "firetruck": {"q0_chained": [0.8, 0.5, 0.7, 0.3, 0.6, 0.4]}}
KINEMATIC = {"l": "wheelbase", "l0": "wheelbase", "d": "trailer_length", "l1": "trailer_length"}


def derive(vehicle: str, out: Path, *, edits: tuple[tuple[str, str], ...] = (), roles: dict[str, str] | None = None,
           extra: str = "") -> Path:
    """The shipped ``vehicle`` as a user's robot in ``out``: every named element renamed ``my_<name>``,
    written by MjSpec (defaults and materials inlined); ``edits``: text replacements of that MJCF;
    ``roles``: replacements of the binding's roles; ``extra``: TOML appended. Returns the binding."""
    spec = mujoco.MjSpec.from_file(str(ROOT / "models" / vehicle / f"{vehicle}.xml"))
    for group in (spec.bodies, spec.joints, spec.geoms, spec.sites, spec.actuators, spec.excludes):
        for element in group:
            if element.name and element.name != "world":
                element.name = "my_" + element.name
    for act in spec.actuators:
        act.target = "my_" + act.target
    for ex in spec.excludes:
        ex.bodyname1, ex.bodyname2 = "my_" + ex.bodyname1, "my_" + ex.bodyname2
    xml = spec.to_xml()
    for old, new in edits:
        assert old in xml, old
        xml = xml.replace(old, new)
    (out / "robot.xml").write_text(xml)
    bound = {r.key: "my_" + r.target for r in ROLE_TABLE[vehicle]} | (roles or {})
    toml = f'vehicle = "{vehicle}"\nmjcf = "robot.xml"\n[roles]\n' + "".join(
        f'{k} = "{v}"\n' for k, v in bound.items() if v) + extra
    (out / "robot.toml").write_text(toml)
    return out / "robot.toml"


def _initial(vehicle: str) -> np.ndarray:
    return RunConfig.build(vehicle, "homogeneous_tv_stop", **INITIAL[vehicle]).q0


def _run(vehicle: str, t_final: float, robot=None):
    return simulate_physics(make_controller("homogeneous_tv_stop", vehicle), _initial(vehicle),
                            options=SimOptions(t_final=t_final, dt=0.01), physics=PhysicsOptions(robot=robot))


def _apart(a, b) -> float:
    return float(np.abs(np.asarray(a.q) - np.asarray(b.q)).max())


@pytest.mark.parametrize("vehicle", CARS)
def test_a_derived_robot_is_measured_as_the_shipped_model_and_runs_as_it(vehicle, tmp_path):
    robot = load_robot(derive(vehicle, tmp_path))
    shipped = geometry(load_model(vehicle))
    assert dict(robot.measured) == pytest.approx({KINEMATIC.get(k, k): v for k, v in shipped.items()})
    assert robot.lengths() == pytest.approx({k: v for k, v in shipped.items() if k in LAYOUTS[vehicle].stretch})
    model = robot_spec(robot).compile()
    joints = {model.joint(i).name for i in range(model.njnt)}
    assert joints == set(LAYOUTS[vehicle].joints)                 # the testbed's names, every one
    own, plant = servo_plant(model), servo_plant(load_model(vehicle))
    assert dataclasses.replace(own, lag=()) == dataclasses.replace(plant, lag=())   # geometry and ranges
    assert own.lag == pytest.approx(plant.lag, rel=1e-5)   # the steering kv as MjSpec.to_xml rounds it (6 digits)
    assert robot.actuation == "velocity" and dict(robot.actuators)["front_left_steer"] == "position"
    assert not robot.flipped
    a, b = _run(vehicle, 2.0), _run(vehicle, 2.0, robot)
    assert list(a.status) == list(b.status)
    assert _apart(a, b) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", CARS)
def test_homogeneous_tv_stop_converges_on_a_derived_robot_as_on_the_shipped_model(vehicle, tmp_path):
    a, b = _run(vehicle, 60.0), _run(vehicle, 60.0, load_robot(derive(vehicle, tmp_path)))
    assert list(a.status) == list(b.status) == ["converged"]
    assert _apart(a, b) < 1e-4                                    # measured 1.6e-8 / 1.9e-5 / 3.2e-8
    assert abs(a.metrics[0]["goal_reached_time"] - b.metrics[0]["goal_reached_time"]) < 0.05


def test_a_longer_wheelbase_is_measured_and_the_law_uses_it(tmp_path):
    edits = (('<body name="my_steer_fl" childclass="steer" pos="1 0.3 0">',
              '<body name="my_steer_fl" childclass="steer" pos="1.2 0.3 0">'),
             ('<body name="my_steer_fr" childclass="steer" pos="1 -0.3 0">',
              '<body name="my_steer_fr" childclass="steer" pos="1.2 -0.3 0">'))
    binding = derive("car", tmp_path, edits=edits, extra="[geometry]\nwheelbase = 1.0\n")
    with pytest.warns(RobotGeometryWarning, match=r"wheelbase = 1 m differs from the model's 1.2 m by 16.7 %"):
        robot = load_robot(binding)
    assert dict(robot.measured)["wheelbase"] == pytest.approx(1.2)
    config = RunConfig.build(None, "homogeneous_tv_stop", q0=[0.3, 0.2, 0.1, 0.0], backend="mujoco", robot=robot)
    assert config.model_params.l == pytest.approx(1.2)             # the law's l is the robot's
    assert servo_plant(robot_spec(robot).compile()).wheelbase == pytest.approx(1.2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_robot(derive("car", tmp_path, edits=edits, extra="[geometry]\nwheelbase = 1.19\n"))


def test_a_steering_hinge_about_minus_z_is_turned_round(tmp_path):
    """The same robot (to the model's bytes): axis and range reversed, positive = turned left."""
    plain = load_robot(derive("car", tmp_path))
    other = tmp_path / "flipped"
    other.mkdir()
    flipped = load_robot(derive("car", other, edits=(('<joint name="my_steer_fl"/>',
                                                      '<joint name="my_steer_fl" axis="0 0 -1"/>'),)))
    assert flipped.flipped == ("front_left_steer",)
    assert flipped.model_sha256 == plain.model_sha256


def test_unactuated_joints_get_the_shipped_actuators(tmp_path):
    """No actuators at all: the testbed adds the shipped model's (velocity wheels, position steering and
    tiller); the robot then runs as the shipped firetruck."""
    xml_actuators = re.compile(r"<actuator>.*</actuator>", re.S)
    binding = derive("firetruck", tmp_path)
    (tmp_path / "robot.xml").write_text(xml_actuators.sub("", (tmp_path / "robot.xml").read_text()))
    robot = load_robot(binding)
    assert dict(robot.actuators) == {"rear_left_wheel": "added velocity", "rear_right_wheel": "added velocity",
                                     "front_left_steer": "added position", "front_right_steer": "added position",
                                     "tiller": "added position"}
    assert robot.actuation == "velocity"
    a, b = _run("firetruck", 2.0), _run("firetruck", 2.0, robot)
    assert _apart(a, b) < 1e-6


def test_torque_motors_on_the_driven_wheels_of_a_car(tmp_path):
    edits = tuple((f'<general name="my_wheel_r{s}" class="drive" joint="my_wheel_r{s}"/>',
                   f'<motor name="my_wheel_r{s}" joint="my_wheel_r{s}" gear="1" ctrlrange="-12 12"/>') for s in "lr")
    robot = load_robot(derive("car", tmp_path, edits=edits))
    assert robot.actuation == "torque"
    assert dict(robot.actuators)["rear_left_wheel"] == "torque"
    res = _run("car", 3.0, robot)
    ref = _run("car", 3.0)
    assert list(res.status) == ["not_converged"]                  # 3 s: on its way, as the shipped car
    assert _apart(res, ref) < 0.05                                 # PI loops instead of velocity servos: 0.030


@pytest.mark.parametrize("vehicle, edits, roles, message", [
    ("car", (), {"front_left_steer": "my_steer"}, r"role front_left_steer: no joint 'my_steer' in robot.xml"),
    ("car", (('<joint name="my_steer_fl"/>', '<joint name="my_steer_fl" type="slide"/>'),), None,
     r"role front_left_steer: joint 'my_steer_fl' is a slide joint, not a hinge"),
    ("car", (('<joint name="my_steer_fl"/>', '<joint name="my_steer_fl" axis="1 0 0"/>'),), None,
     r"role front_left_steer: joint 'my_steer_fl' must turn about the chassis z axis \(vertical\)"),
    ("car", (), {"front_left_wheel": "my_wheel_fr", "front_right_wheel": "my_wheel_fl"},
     r"role front_left_wheel: joint 'my_wheel_fr' must be in a child body of 'my_steer_fl'"),
    ("car", (), {"rear_left_wheel": "my_wheel_rr", "rear_right_wheel": "my_wheel_rl"},
     r"role rear_left_wheel: joint 'my_wheel_rr' is on the right of 'my_wheel_rl'"),
    ("car", (('<general name="my_wheel_rl" class="drive" joint="my_wheel_rl"/>',
              '<position name="my_wheel_rl" joint="my_wheel_rl" kp="10"/>'),), None,
     r"role rear_left_wheel: actuator 'my_wheel_rl' must be a velocity servo or a motor .* position actuators on "
     r"wheels are refused"),
    ("car", (('<general name="my_steer_fl" class="steer" joint="my_steer_fl" biasprm="0 -40 -1.31544"/>',
              '<velocity name="my_steer_fl" joint="my_steer_fl" kv="10"/>'),), None,
     r"role front_left_steer: actuator 'my_steer_fl' must be a position servo"),
    ("car", (('</actuator>', '<velocity name="spin" joint="my_wheel_fl" kv="1"/></actuator>'),), None,
     r"role front_left_wheel: joint 'my_wheel_fl' is passive; actuator 'spin' on it is refused"),
    ("car", (('<body name="my_wheel_fl" childclass="wheel">', '<body name="my_wheel_fl" childclass="wheel" '
                                                               'pos="0 0 0.01">'),), None,
     r"the robot does not rest on the floor: role front_left_wheel: wheel 'my_wheel_fl' is 10 mm above"),
    ("car", (('<body name="my_wheel_fl" childclass="wheel">', '<body name="my_wheel_fl" childclass="wheel" '
                                                               'pos="0.05 0 0">'),), None,
     r"role front_left_steer: joint 'my_steer_fl' must pass through the centre of its wheel 'my_wheel_fl'"),
    ("car_trailer", (('<body name="my_trailer">', '<body name="my_trailer" pos="-0.2 0 0">'),), None,
     r"role hitch: joint 'my_hitch' is 0.2 m from the rear-axle midpoint; the car_trailer model hitches"),
    ("car_trailer", (), {"hitch_pitch": ""},
     r"role hitch: joint 'my_hitch' must be the only joint of the trailer body 'my_trailer' \(or name its pitch"),
    ("firetruck", (('<joint name="my_tiller"/>', '<joint name="my_tiller" axis="0 1 0"/>'),), None,
     r"role tiller: joint 'my_tiller' must turn about the chassis z axis"),
    ("firetruck", (), {"tiller": "my_hitch_pitch"}, r"role tiller: joint 'my_hitch_pitch' must be in a child body"),
])
def test_broken_car_bindings_are_refused_naming_role_and_name(tmp_path, vehicle, edits, roles, message):
    with pytest.raises(errors.BadParameterError, match=message) as info:
        load_robot(derive(vehicle, tmp_path, edits=edits, roles=roles))
    assert "\n" not in str(info.value)


def test_the_cli_runs_a_derived_car_and_records_its_actuators(tmp_path, capsys):
    from nh_mujoco import cli
    binding = derive("car", tmp_path)
    rc = cli.main(["run", "--robot", str(binding), "--controller", "homogeneous_tv_stop",
                   "--q0-chained=0.3,0.4,0.2,0.5", "--t-final", "1", "--out", str(tmp_path / "run")])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert out.startswith("homogeneous_tv_stop on car:")
    rec = json.loads((tmp_path / "run" / "run.json").read_text())
    assert rec["config"]["robot"]["actuators"]["front_left_steer"] == "position"
    assert rec["config"]["model_params"] == {"l": 1.0}
    rc = cli.main(["run", "--robot", str(binding), "--vehicle", "firetruck", "--controller", "homogeneous_tv_stop",
                   "--q0=1,1,1,0,1,0", "--out", str(tmp_path / "x")])
    _, err = capsys.readouterr()
    assert rc == 2 and "disagrees with the robot binding" in err and err.count("\n") == 1


MAST = ('<site name="my_front_axle" size="0.02" pos="1 0 0" material="marker"/>',
        '<site name="my_front_axle" size="0.02" pos="1 0 0" material="marker"/>'
        '<body name="mast" pos="0.5 0 0.1"><joint name="pan" axis="0 0 1"/>'
        '<geom type="box" size="0.02 0.02 0.1" mass="0.1" contype="0" conaffinity="0"/></body>'
        '<body name="reel" pos="0.2 0 0.1"><joint name="spin" axis="1 0 0"/>'
        '<geom type="cylinder" size="0.05 0.02" mass="0.1" contype="0" conaffinity="0"/></body>')


def test_other_actuators_are_held_at_their_rest_command(tmp_path):
    """A pan servo and a reel motor on joints in no role: held (the servo at its joint's rest position, a
    spring kp with damping kv; the motor at ctrl 0, no force), not refused; the car runs as the shipped one."""
    acts = ('</actuator>', '<position name="pan_servo" joint="pan" kp="5" kv="0.5"/>'
                           '<motor name="reel_motor" joint="spin" gear="1" ctrlrange="-1 1"/></actuator>')
    robot = load_robot(derive("car", tmp_path, edits=(MAST, acts)))
    assert dict(robot.held) == {"pan_servo": "position 0", "reel_motor": "ctrl 0"}
    model = robot_spec(robot).compile()
    pan = model.joint("pan")
    assert model.nu == 4 and pan.stiffness[0] == 5.0 and model.dof_damping[pan.dofadr[0]] == 0.5
    a, b = _run("car", 2.0), _run("car", 2.0, robot)
    assert list(a.status) == list(b.status)
    assert _apart(a, b) < 1e-4                                     # 0.2 kg more on the chassis: 1.0e-5
    tendon = ('</actuator>', '<velocity name="pan_servo" joint="my_chassis" kv="1"/></actuator>')
    with pytest.raises(errors.BadParameterError, match=r"actuator 'pan_servo' drives no bound role and is not a motor"):
        load_robot(derive("car", tmp_path, edits=(MAST, tendon)))


KART = ROOT / "examples" / "robots" / "kart" / "kart.toml"


def test_added_steering_servos_stay_inside_the_joint_range(tmp_path):
    narrow = ('<joint name="my_steer_fl"/>', '<joint name="my_steer_fl" range="-0.6 0.9"/>')
    unactuated = ('<general name="my_steer_fl" class="steer" joint="my_steer_fl" biasprm="0 -40 -1.31544"/>', '')
    binding = derive("car", tmp_path, edits=(narrow, unactuated))
    plant = servo_plant(robot_spec(load_robot(binding)).compile())
    assert plant.ctrl_low[plant.index("steer_fl")] == -0.6 and plant.ctrl_high[plant.index("steer_fl")] == 0.9


def test_the_kart_example_is_measured_and_runs():
    robot = load_robot(KART)
    assert dict(robot.measured) == pytest.approx({"wheel_radius": 0.1, "track": 0.5, "wheelbase": 0.8,
                                                  "front_track": 0.5})
    assert robot.actuation == "torque" and dict(robot.actuators)["front_left_steer"] == "added position"
    model = robot_spec(robot).compile()
    assert mujoco.mj_getTotalmass(model) == pytest.approx(15.8)
    res = _run_law(robot, 2.0)
    assert list(res.status) == ["not_converged"] and res.metrics[0]["saturation_count"]["wheel_torque"] == 0


def _run_law(robot, t_final: float):
    config = RunConfig.build(None, "homogeneous_tv_stop", q0_chained=[0.3, 0.4, 0.2, 0.5], backend="mujoco",
                             robot=robot, t_final=t_final)
    assert config.model_params.l == pytest.approx(0.8)
    return simulate_physics(config.make_controller(), config.q0, options=config.options, physics=config.physics)


@pytest.mark.slow
def test_homogeneous_tv_stop_converges_on_the_kart():
    res = _run_law(load_robot(KART), 60.0)
    assert list(res.status) == ["converged"]
    assert res.metrics[0]["goal_reached_time"] < 20.0 and res.metrics[0]["final_error_norm"] < 2e-3


def test_a_trailer_without_a_pitch_hinge_gets_one(tmp_path):
    """The testbed adds the pitch freedom the shipped trailers have: the same model, to its bytes."""
    full = load_robot(derive("car_trailer", tmp_path))
    other = tmp_path / "rigid"
    other.mkdir()
    rigid = load_robot(derive("car_trailer", other, edits=(('<joint name="my_hitch_pitch" axis="0 1 0"/>', ''),),
                              roles={"hitch_pitch": ""}))
    assert rigid.added == ("hitch_pitch",) and rigid.role("hitch_pitch") is None
    assert rigid.model_sha256 == full.model_sha256
