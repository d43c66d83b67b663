"""MJCF vehicles of the physics layer (models/, nh_mujoco.physics.models).

Layout and naming conventions, geometry against the kinematic models, stability under random commands,
straight-line and steering sanity in physics, parameter plumbing and error messages.
"""

from __future__ import annotations

import dataclasses
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics import (
    LAYOUTS,
    MODELS_DIR,
    VEHICLES,
    MjcfError,
    geometry,
    load_model,
    load_spec,
    parameter_names,
    vehicle_of,
)

REPO = Path(__file__).resolve().parents[1]


# ----------------------------------------------------------------------------------------------------
# helpers


def warnings_raised(data: mujoco.MjData) -> dict[str, int]:
    """Every MuJoCo warning that fired, by name (MuJoCo resets silently after a blow-up)."""
    return {name: int(data.warning[int(w)].number) for name, w in mujoco.mjtWarning.__members__.items()
            if name != "mjNWARNING" and data.warning[int(w)].number > 0}


def set_yaw(model: mujoco.MjModel, data: mujoco.MjData, yaw: float) -> None:
    adr = model.joint("chassis").qposadr[0]
    data.qpos[adr + 3:adr + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    mujoco.mj_forward(model, data)


def heading(data: mujoco.MjData, body: str) -> float:
    xmat = data.body(body).xmat.reshape(3, 3)
    return math.atan2(xmat[1, 0], xmat[0, 0])


def drive_ctrl(model: mujoco.MjModel, vehicle: str, omega: float, steer: dict[str, float] | None = None):
    """ctrl vector: every driven wheel at ``omega`` [rad/s], position servos at ``steer`` (default 0)."""
    ctrl = np.zeros(model.nu)
    for name in LAYOUTS[vehicle].drive:
        ctrl[model.actuator(name).id] = omega
    for name, angle in (steer or {}).items():
        ctrl[model.actuator(name).id] = angle
    return ctrl


def run(model, data, ctrl_of_t, t_final: float, record=None):
    """Step to ``t_final`` with ``ctrl = ctrl_of_t(t)``; ``record(data)`` after every step."""
    out = []
    for _ in range(int(round(t_final / model.opt.timestep))):
        data.ctrl[:] = ctrl_of_t(data.time)
        mujoco.mj_step(model, data)
        if record is not None:
            out.append(record(data))
    return np.array(out)


def turning_ctrl(model: mujoco.MjModel, vehicle: str, v: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """(wheel part, steering part) of ctrl for a steady turn at rear-axle speed v and bicycle angle phi:
    Ackermann angles tan(phi_l,r) = l tan(phi) / (l -+ (front_track / 2) tan(phi)) and the electronic
    differential omega_l,r = v (1 -+ kappa track / 2) / r, kappa = tan(phi) / l, from the measured
    geometry."""
    g = geometry(model)
    l, t = g.get("l", g.get("l0")), math.tan(phi)
    kappa, half = t / l, g["front_track"] / 2
    steer = drive_ctrl(model, vehicle, 0.0, {"steer_fl": math.atan(l * t / (l - half * t)),
                                             "steer_fr": math.atan(l * t / (l + half * t))})
    wheels = np.zeros(model.nu)
    for name, side in zip(LAYOUTS[vehicle].drive, (-1.0, 1.0), strict=False):
        wheels[model.actuator(name).id] = v * (1 + side * kappa * g["track"] / 2) / g["wheel_radius"]
    return wheels, steer


def ramp(t: float, t_ramp: float = 0.5) -> float:
    """Rate-limited start (a raw speed step spikes the normal forces, docs/mujoco_modelling.md)."""
    return min(1.0, t / t_ramp)


# ----------------------------------------------------------------------------------------------------
# files and naming


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_folder_layout(vehicle):
    folder = MODELS_DIR / vehicle
    for name in (f"{vehicle}.xml", "scene.xml", "README.md"):
        assert (folder / name).is_file(), f"models/{vehicle}/{name} missing"
    scene = ET.parse(folder / "scene.xml").getroot()
    includes = [el.get("file") for el in scene.iter("include")]
    assert f"{vehicle}.xml" in includes and "../common/floor.xml" in includes


def _xml_files():
    return sorted(MODELS_DIR.glob("*/*.xml"))


@pytest.mark.parametrize("path", _xml_files(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_xml_style(path):
    """2-space indentation (comments aside), no tabs, lines <= 110 characters; top-level element
    order of Menagerie."""
    text = re.sub(r"<!--.*?-->", "", path.read_text(), flags=re.S)
    for i, line in enumerate(text.splitlines(), 1):
        assert "\t" not in line, f"{path}:{i}: tab"
        indent = len(line) - len(line.lstrip(" "))
        assert indent % 2 == 0, f"{path}:{i}: indentation {indent} is not a multiple of 2"
        assert len(line) <= 110, f"{path}:{i}: {len(line)} characters"
    order = ["compiler", "option", "visual", "statistic", "default", "asset", "worldbody", "contact",
             "tendon", "actuator", "sensor", "keyframe"]
    tags = [el.tag for el in ET.parse(path).getroot() if el.tag in order]
    assert tags == sorted(tags, key=order.index), f"{path}: top-level order {tags}"


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_compiles_and_everything_named(vehicle):
    model = load_model(vehicle)
    lay = LAYOUTS[vehicle]
    kinds = {"body": model.nbody, "joint": model.njnt, "geom": model.ngeom, "actuator": model.nu,
             "site": model.nsite}
    for kind, count in kinds.items():
        for i in range(1 if kind == "body" else 0, count):  # body 0 is the world
            assert getattr(model, kind)(i).name, f"{vehicle}: unnamed {kind} {i}"
    assert tuple(model.actuator(i).name for i in range(model.nu)) == lay.actuators
    assert sorted(model.joint(i).name for i in range(model.njnt)) == sorted(lay.joints)
    assert set(lay.sites) <= {model.site(i).name for i in range(model.nsite)}
    assert model.joint("chassis").type == mujoco.mjtJoint.mjJNT_FREE
    assert vehicle_of(model) == vehicle
    for name in lay.actuators:  # actuator i drives the joint of the same name
        assert model.joint(int(model.actuator(name).trnid[0])).name == name


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_modelling_conventions(vehicle):
    """Visual geoms group 2 without contact or mass; collision geoms group 3; ellipsoid wheels with
    solref 0.005 1 and condim 3 (and the floor, whose values govern the floor contacts); servo armature."""
    model = load_model(vehicle)
    lay = LAYOUTS[vehicle]
    dt = model.opt.timestep
    for i in range(model.ngeom):
        geom = model.geom(i)
        if geom.name == "floor":
            assert model.geom_priority[i] == 1 and geom.condim == 3
            np.testing.assert_allclose(geom.solref, [0.005, 1.0])
        elif geom.name.endswith("_visual"):
            assert geom.group == 2 and geom.contype == 0 and geom.conaffinity == 0 and geom.bodyid >= 1
            assert model.geom_rbound[i] > 0 and float(geom.size[0]) > 0
        else:
            assert geom.group == 3, f"{vehicle}: collision geom {geom.name} not in group 3"
    for name in lay.wheels:
        geom = model.geom(name)
        assert geom.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID and geom.condim == 3
        np.testing.assert_allclose(geom.solref, [0.005, 1.0])
        r, w, r2 = geom.size
        assert r == r2 and w < r
    for name in lay.drive:
        kv = model.actuator(name).gainprm[0]
        assert model.dof_armature[model.joint(name).dofadr[0]] >= kv * dt / 2
    opt = model.opt
    assert opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST and opt.timestep == 0.002
    assert opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and opt.impratio == 10


@pytest.mark.parametrize("vehicle", ["car", "car_trailer", "firetruck"])
def test_steering_range_covers_ackermann(vehicle):
    """Joint range > servo ctrlrange >= inner Ackermann angle at the documented bicycle limit 1.0 rad."""
    model = load_model(vehicle)
    g = geometry(model)
    l = g.get("l", g.get("l0"))
    inner = math.atan(l / (l / math.tan(1.0) - g["front_track"] / 2))
    for name in LAYOUTS[vehicle].steer + LAYOUTS[vehicle].tiller:
        ctrl_hi = model.actuator(name).ctrlrange[1]
        assert model.joint(name).range[1] > ctrl_hi >= inner
        np.testing.assert_allclose(model.actuator(name).ctrlrange, [-ctrl_hi, ctrl_hi])


def test_physics_not_imported_by_kinematic_side():
    for pkg in ("kinematics", "controllers", "ideal"):
        for path in (REPO / "nh_mujoco" / pkg).glob("*.py"):
            assert not re.search(r"nh_mujoco\.physics|from \.\.physics|import mujoco", path.read_text()), path


# ----------------------------------------------------------------------------------------------------
# geometry: one source of truth with the kinematic models


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_geometry_matches_kinematic_defaults(vehicle):
    g = geometry(load_model(vehicle))
    for key, value in dataclasses.asdict(get_model(vehicle).params()).items():
        assert abs(g[key] - value) < 1e-9, (vehicle, key, g[key], value)
    if "hitch_offset" in g:
        assert g["hitch_offset"] < 1e-12
    assert g["wheel_radius"] == 0.15


@pytest.mark.parametrize("vehicle,lengths", [
    ("car", {"l": 1.5}),
    ("car_trailer", {"l": 1.5, "d": 0.7}),
    ("firetruck", {"l0": 1.5, "l1": 0.6}),
    ("firetruck", {"l1": 2.0}),
])
def test_geometry_follows_load_spec(vehicle, lengths):
    model = load_model(vehicle, **lengths)
    g = geometry(model)
    for key, value in dataclasses.asdict(get_model(vehicle).params(**lengths)).items():
        assert abs(g[key] - value) < 1e-9, (vehicle, key, g[key], value)
    if "hitch_offset" in g:
        assert g["hitch_offset"] < 1e-12
    # the stretched vehicle keeps its mass and still stands on its wheels
    assert model.body_subtreemass[model.body("chassis").id] == pytest.approx(
        load_model(vehicle).body_subtreemass[1])
    data = mujoco.MjData(model)
    run(model, data, lambda t: np.zeros(model.nu), 0.5)
    assert not warnings_raised(data) and abs(data.body("chassis").xpos[2] - 0.15) < 1e-3


# ----------------------------------------------------------------------------------------------------
# physics sanity


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("seed", [0, 1])
def test_random_controls_stable(vehicle, seed):
    """Seeded random commands inside ctrlrange, each held 0.25 s (raw steps: harsher than the servo
    layer's rate-limited commands), for 5 s: no warning, finite state, upright on the ground, and no
    contact except with the floor (steered wheels swing into chassis and trailer without the excludes)."""
    model = load_model(vehicle)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    lo, hi = model.actuator_ctrlrange.T
    ctrls = rng.uniform(lo, hi, size=(20, model.nu))
    chassis = model.body("chassis").id
    floor = model.geom("floor").id
    self_contacts = set()

    def record(d):
        for i in range(d.ncon):
            if floor not in d.contact[i].geom:
                self_contacts.add(tuple(model.geom(g).name for g in d.contact[i].geom))
        return d.xpos[chassis, 2], d.xmat[chassis, 8]

    rec = run(model, data, lambda t: ctrls[min(int(t / 0.25), 19)], 5.0, record)
    assert not self_contacts, f"contacts between vehicle parts (missing excludes): {self_contacts}"
    assert not warnings_raised(data), warnings_raised(data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    z, up = rec.T
    assert 0.14 < z.min() and z.max() < 0.2, (z.min(), z.max())  # axle height 0.15 m
    assert up.min() > math.cos(math.radians(15)), up.min()


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_straight_drive(vehicle):
    """Equal wheel speeds omega (steering and tiller at 0), starting at heading 0.3 rad: the reference
    site moves along the heading at r * omega within 2 %, lateral drift < 1 cm over 3 s."""
    model = load_model(vehicle)
    data = mujoco.MjData(model)
    yaw, v = 0.3, 0.5
    set_yaw(model, data, yaw)
    r = geometry(model)["wheel_radius"]
    ctrl = drive_ctrl(model, vehicle, v / r)
    p0 = data.site("ref").xpos.copy()
    pos = run(model, data, lambda t: ctrl * ramp(t), 3.0, lambda d: d.site("ref").xpos.copy())
    along = (pos - p0)[:, :2] @ np.array([math.cos(yaw), math.sin(yaw)])
    lateral = (pos - p0)[:, :2] @ np.array([-math.sin(yaw), math.cos(yaw)])
    k = int(1.5 / model.opt.timestep)
    speed = (along[-1] - along[k - 1]) / (len(along) - k) / model.opt.timestep
    assert speed / v == pytest.approx(1.0, abs=0.02), speed / v
    assert np.abs(lateral).max() < 0.01, np.abs(lateral).max()
    assert not warnings_raised(data)


@pytest.mark.parametrize("l", [1.0, 1.5])
def test_car_steering_sign_and_curvature(l):
    """Ackermann angles and electronic differential for bicycle angle phi = 0.3 (positive = left):
    the heading rate is v tan(phi) / l within 1 %, with l set through load_spec and the servo inputs
    computed from the measured geometry. (Equal rear-wheel speeds instead scrub the rigid rear axle: the
    yaw rate falls 2.6 % below v tan(phi) / l at l = 1, the path radius grows only 0.3 %, the rest is
    ground speed lost to scrub; models/car/README.md.)"""
    model = load_model("car", l=l)
    data = mujoco.MjData(model)
    phi, v = 0.3, 0.5
    wheels, steer = turning_ctrl(model, "car", v, phi)
    yaw = run(model, data, lambda t: wheels * ramp(t) + steer, 3.0, lambda d: heading(d, "chassis"))
    k = int(1.5 / model.opt.timestep)
    rate = (np.unwrap(yaw)[-1] - np.unwrap(yaw)[k - 1]) / ((len(yaw) - k) * model.opt.timestep)
    expected = v * math.tan(phi) / l
    assert rate / expected == pytest.approx(1.0, abs=0.01), rate / expected
    assert not warnings_raised(data)


def test_trailer_hitch_sign():
    """Steady left turn of the car_trailer: the hitch angle (theta1 - theta) tends to -asin(d kappa),
    the equilibrium of theta1' = (v / d) sin(theta - theta1) on a circle of curvature kappa."""
    model = load_model("car_trailer")
    data = mujoco.MjData(model)
    g = geometry(model)
    phi, v = 0.3, 1.0
    wheels, steer = turning_ctrl(model, "car_trailer", v, phi)
    run(model, data, lambda t: wheels * ramp(t) + steer, 8.0)
    hitch = data.joint("hitch").qpos[0]
    expected = -math.asin(g["d"] * math.tan(phi) / g["l"])
    assert hitch == pytest.approx(expected, abs=0.005), (hitch, expected)
    # the joint angle is the heading difference (up to the chassis' sub-milliradian roll and pitch)
    assert hitch - (heading(data, "trailer") - heading(data, "chassis")) == pytest.approx(0.0, abs=1e-4)
    assert not warnings_raised(data)


@pytest.mark.parametrize("vehicle,lengths", [("car_trailer", {}), ("firetruck", {}), ("car_trailer", {"d": 0.6})])
def test_trailer_axle_load_is_determinate(vehicle, lengths):
    """With the pitch hinge at the hitch the trailer rests on its axle and the hitch: at rest its wheels
    carry m g (1 - a / d), a = distance of the trailer's CoM ahead of its axle (statics), within 1 %."""
    model = load_model(vehicle, **lengths)
    data = mujoco.MjData(model)
    run(model, data, lambda t: np.zeros(model.nu), 1.0)
    trailer = model.body("trailer").id
    mass = model.body_subtreemass[trailer]
    hitch, axle = data.site("hitch").xpos, data.site("trailer_axle").xpos
    span = float(np.linalg.norm(hitch - axle))
    ahead = float(np.dot(data.subtree_com[trailer] - axle, (hitch - axle) / span))
    wheels = {model.geom(name).id for name in LAYOUTS[vehicle].wheels if name.startswith("trailer_")}
    force = np.zeros(6)
    load = 0.0
    for i in range(data.ncon):
        if set(data.contact[i].geom) & wheels:
            mujoco.mj_contactForce(model, data, i, force)
            load += force[0]
    expected = mass * 9.81 * (1 - ahead / span)
    assert load == pytest.approx(expected, rel=0.01), (load, expected)


def test_firetruck_tiller_sign():
    """Tractor straight, tiller at phi1 = 0.2 (positive = axle turned left): the hitch angle
    psi = theta1 - theta0 follows psi' = -v sin(psi + phi1) / (l1 cos(phi1)) (6.34) with the measured
    rear-axle speed v, to 2 % of its swing over 2 s."""
    model = load_model("firetruck")
    data = mujoco.MjData(model)
    g = geometry(model)
    phi1, v = 0.2, 0.5
    ctrl = drive_ctrl(model, "firetruck", v / g["wheel_radius"])
    tiller = drive_ctrl(model, "firetruck", 0.0, {"tiller": phi1})
    rec = run(model, data, lambda t: ctrl * ramp(t) + tiller, 2.0,
              lambda d: (d.site("ref").xpos[0], d.joint("hitch").qpos[0], d.joint("tiller").qpos[0]))
    x, psi, tiller_angle = rec.T
    dt = model.opt.timestep
    speed = np.gradient(x, dt)
    psi_kin = np.zeros_like(psi)
    for k in range(1, len(psi)):  # the kinematic model driven by the measured speed and tiller angle
        psi_kin[k] = psi_kin[k - 1] - dt * speed[k] * math.sin(psi_kin[k - 1] + tiller_angle[k]) / (
            g["l1"] * math.cos(tiller_angle[k]))
    assert psi[-1] < -0.05  # positive tiller turns the trailer clockwise
    assert abs(psi[-1] - psi_kin[-1]) < 0.02 * abs(psi_kin[-1]), (psi[-1], psi_kin[-1])
    assert not warnings_raised(data)


# ----------------------------------------------------------------------------------------------------
# parameters


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_friction_reaches_floor_contacts(vehicle):
    """friction sets the floor's mu, and (priority 1) every wheel-floor contact uses it."""
    model = load_model(vehicle, friction=0.37, solref=(0.01, 0.9))
    floor = model.geom("floor").id
    assert model.geom_friction[floor][0] == 0.37
    data = mujoco.MjData(model)
    run(model, data, lambda t: np.zeros(model.nu), 0.2)
    wheels = {model.geom(name).id for name in LAYOUTS[vehicle].wheels}
    contacts = [data.contact[i] for i in range(data.ncon) if set(data.contact[i].geom) & wheels]
    assert len(contacts) == len(wheels)
    for c in contacts:
        assert floor in c.geom and c.friction[0] == 0.37 and c.dim == 3
        np.testing.assert_allclose(c.solref, [0.01, 0.9])


def test_actuator_and_joint_parameters_applied():
    model = load_model("firetruck", wheel_kv=25.0, wheel_force=7.0, wheel_armature=0.1, steer_kp=60.0,
                       steer_force=4.0, tiller_kp=500.0, tiller_force=30.0)
    for name in LAYOUTS["firetruck"].drive:
        act = model.actuator(name)
        assert act.gainprm[0] == 25.0 and act.biasprm[2] == -25.0
        np.testing.assert_array_equal(act.forcerange, [-7.0, 7.0])
        assert model.dof_armature[model.joint(name).dofadr[0]] == 0.1
    for name, kp, force in (("steer_fl", 60.0, 4.0), ("steer_fr", 60.0, 4.0), ("tiller", 500.0, 30.0)):
        act = model.actuator(name)
        assert act.gainprm[0] == kp and act.biasprm[1] == -kp
        assert act.biasprm[2] < 0  # damping from dampratio = 1, recomputed for the new kp
        np.testing.assert_array_equal(act.forcerange, [-force, force])
    default = load_model("firetruck")
    assert default.actuator("wheel_rl").gainprm[0] == 40.0  # nothing leaks between loads


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_payload_sets_the_chassis_inertial_and_keeps_the_sizes(vehicle):
    """chassis_mass / chassis_com / chassis_inertia give the chassis body an explicit inertial; what is
    not given keeps the geom-derived value (the inertia scaled with the mass); sizes do not change."""
    base = load_model(vehicle)
    b0 = base.body("chassis")
    heavy = load_model(vehicle, chassis_mass=2 * float(b0.mass[0])).body("chassis")
    assert heavy.mass[0] == 2 * b0.mass[0]
    np.testing.assert_array_equal(heavy.ipos, b0.ipos)
    np.testing.assert_allclose(heavy.inertia, 2 * b0.inertia, rtol=1e-12)
    np.testing.assert_allclose(heavy.iquat, b0.iquat, atol=1e-12)
    model = load_model(vehicle, chassis_com=[0.2, 0.01, 0.03], chassis_inertia=(1.0, 2.0, 2.5))
    body = model.body("chassis")
    assert body.mass[0] == b0.mass[0]
    np.testing.assert_array_equal(body.ipos, [0.2, 0.01, 0.03])
    np.testing.assert_array_equal(body.inertia, [1.0, 2.0, 2.5])
    np.testing.assert_array_equal(body.iquat, [1.0, 0.0, 0.0, 0.0])
    for size in ("nq", "nv", "nu", "nbody", "ngeom", "nM", "nD", "nsensordata"):
        assert getattr(model, size) == getattr(base, size), size
    assert mujoco.mj_getTotalmass(load_model(vehicle, chassis_mass=float(b0.mass[0]) + 5.0)) == pytest.approx(
        mujoco.mj_getTotalmass(base) + 5.0)


def test_none_keeps_file_value():
    assert load_model("car", friction=None, l=None).geom("floor").friction[0] == 1.0


@pytest.mark.parametrize("vehicle,params,exc,pattern", [
    ("car", {"friction": -0.2}, errors.BadParameterError, r"'friction' of MuJoCo model car must be >= 0, got -0\.2"),
    ("car", {"l": 0}, errors.BadParameterError, r"'l' of model car must be > 0, got 0"),
    ("car_trailer", {"d": -1.0}, errors.BadParameterError, r"'d' of model car_trailer must be > 0, got -1\.0"),
    ("car", {"l": "abc"}, errors.BadParameterError, r"'l' of model car must be a number, got 'abc'"),
    ("car", {"wheel_kv": float("inf")}, errors.NonFiniteError, r"'wheel_kv' .* must be finite"),
    ("car", {"steer_kp": 0}, errors.BadParameterError, r"'steer_kp' of MuJoCo model car must be > 0, got 0"),
    ("car", {"solref": (0.001, 1.0)}, errors.BadParameterError, r"timeconst >= 2 \* timestep = 0\.004"),
    ("car", {"solref": (0.01,)}, errors.BadParameterError, r"two numbers \(timeconst, dampratio\)"),
    ("car", {"chassis_mass": 0}, errors.BadParameterError, r"'chassis_mass' of MuJoCo model car must be > 0"),
    ("car", {"chassis_com": [0.1, 0.0]}, errors.BadParameterError, r"'chassis_com' .* three numbers \(x, y, z\)"),
    ("car", {"chassis_com": [0.1, float("nan"), 0.0]}, errors.NonFiniteError, r"'chassis_com' .* must be finite"),
    ("car", {"chassis_inertia": [1.0, 1.0, 2.5]}, errors.BadParameterError, r"each <= the sum of the other two"),
    ("car", {"chassis_inertia": [1.0, -1.0, 1.0]}, errors.BadParameterError, r"'chassis_inertia' .* all > 0"),
    ("car", {"d": 1.0}, errors.UnknownNameError, r"unknown parameter of MuJoCo model car 'd'; allowed: .*\bl\b"),
    ("unicycle", {"l": 1.0}, errors.UnknownNameError, 
     r"'l'; allowed: chassis_com, chassis_inertia, chassis_mass, friction, payload, solref"),
    ("car", {"tiller_kp": 1.0}, errors.UnknownNameError, r"'tiller_kp'"),
    ("car", {"wheel_friction": 1.0}, errors.UnknownNameError, r"floor has priority 1.*set 'friction'"),
    ("bus", {}, errors.UnknownNameError, r"unknown MuJoCo vehicle 'bus'; allowed: car, car_trailer"),
])
def test_bad_parameters(vehicle, params, exc, pattern):
    with pytest.raises(exc, match=pattern):
        load_spec(vehicle, **params)


def test_parameter_names_listed():
    assert parameter_names("firetruck")[-2:] == ("l0", "l1")
    assert "tiller_kp" in parameter_names("firetruck") and "steer_kp" not in parameter_names("unicycle")


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(MjcfError, match=re.escape(str(tmp_path / "car" / "scene.xml")) + " of vehicle 'car' not found"):
        load_model("car", models_dir=tmp_path)
    (tmp_path / "car").mkdir()
    (tmp_path / "car" / "scene.xml").write_text("<mujoco><worldbody><body></worldbody></mujoco>")
    with pytest.raises(MjcfError, match=r"scene\.xml of vehicle 'car' could not be read: .*XML parse error"):
        load_model("car", models_dir=tmp_path)
    (tmp_path / "car" / "scene.xml").write_text(
        '<mujoco><worldbody><geom name="floor" type="plane" size="1 1 1"/>'
        '<body><joint type="hinge"/></body></worldbody></mujoco>')
    with pytest.raises(MjcfError, match=r"does not compile: .*mass and inertia"):
        load_model("car", models_dir=tmp_path)
    assert issubclass(MjcfError, errors.NhMujocoError)


def test_payload_adds_its_mass_at_the_centre_of_mass():
    import mujoco
    base, loaded = load_model("car"), load_model("car", payload=12.0)
    assert mujoco.mj_getTotalmass(loaded) == pytest.approx(mujoco.mj_getTotalmass(base) + 12.0)
    b0, b1 = base.body("chassis"), loaded.body("chassis")
    assert np.allclose(b1.ipos, b0.ipos) and np.allclose(b1.inertia, b0.inertia * (b1.mass[0] / b0.mass[0]))
    both = load_model("car", chassis_mass=20.0, payload=5.0)
    assert both.body("chassis").mass[0] == pytest.approx(25.0)
    with pytest.raises(errors.BadParameterError, match="'payload' of .* must be >= 0"):
        load_model("car", payload=-1.0)
