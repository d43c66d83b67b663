"""Physics closed loop (nh_mujoco.physics.runner) and the measured state (nh_mujoco.physics.state).

Numbers against theory: steady tracking of v and omega, path curvature tan(phi)/l, the constant-input
circle, the trailer heading against its kinematic equation driven by the measured tractor motion;
saturation counting, divergence detection, latency/noise, determinism, batch == single runs; and
what the thesis laws and the baselines do in MuJoCo from the thesis initial conditions.
"""

from __future__ import annotations

import dataclasses
import math
import re

import mujoco
import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.base import Controller
from nh_mujoco.ideal import SimOptions, simulate
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics import load_model
from nh_mujoco.physics.runner import PhysicsOptions, build_model, simulate_physics, steps_per_period
from nh_mujoco.physics.state import VehicleState
from nh_mujoco.servo import ServoLimits
from nh_mujoco.thesis import ICS

VEHICLE_Q0 = {"unicycle": [0.3, -0.2, 3.5], "car": [0.3, -0.2, -2.9, 0.4],
              "car_trailer": [1.0, 2.0, 0.5, -0.3, 1.1], "firetruck": [0.5, -1.0, 0.2, 0.3, -0.4, 0.25]}


class Scheduled(Controller):
    """Open-loop inputs ``u(t)`` (the same for every row); not registered."""

    name = "scheduled"

    def __init__(self, vehicle: str, u_of_t):
        type(self).vehicle = vehicle
        super().__init__()
        self.u_of_t = u_of_t

    def output(self, t, q, xi):
        return np.tile(np.asarray(self.u_of_t(t), dtype=float), (len(q), 1))


def scheduled(vehicle: str, u_of_t) -> Controller:
    cls = type(f"Scheduled_{vehicle}", (Scheduled,), {"vehicle": vehicle})
    return cls(vehicle, u_of_t)


def constant(vehicle: str, *u: float) -> Controller:
    return scheduled(vehicle, lambda t: u)


def velocities(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward speed, lateral speed and yaw rate per sample interval, from the measured states."""
    dx, dy, dth = np.diff(q[:, 0]), np.diff(q[:, 1]), np.diff(q[:, 2])
    th = q[:-1, 2] + 0.5 * dth
    return (dx * np.cos(th) + dy * np.sin(th)) / dt, (-dx * np.sin(th) + dy * np.cos(th)) / dt, dth / dt


# ----------------------------------------------------------------------------------------------------
# options and errors


def test_dt_must_be_a_multiple_of_the_timestep():
    with pytest.raises(errors.BadParameterError,
                       match=r"^dt \(0.015\) must be an integer multiple of the physics timestep 0.002$"):
        simulate_physics(constant("car", 0.0, 0.0), [0, 0, 0, 0], options=SimOptions(t_final=0.3, dt=0.015))
    assert steps_per_period(0.01, 0.002) == 5 and steps_per_period(0.002, 0.002) == 1
    with pytest.raises(errors.BadParameterError, match="must be an integer multiple"):
        steps_per_period(0.001, 0.002)


def test_timestep_beyond_half_the_contact_time_constant_is_refused():
    with pytest.raises(errors.BadParameterError,
                       match=r"timestep \(0.005\) must be <= half the contact time constant \(solref 0.005\)"):
        build_model("car", PhysicsOptions(timestep=0.005))
    build_model("car", PhysicsOptions(timestep=0.005, model_overrides={"solref": (0.01, 1.0)}))


def test_option_errors_name_the_option():
    ctrl = constant("unicycle", 0.0, 0.0)
    opt = SimOptions(t_final=0.1, dt=0.01)
    cases = [(dict(integrator="verlet"), errors.UnknownNameError, "unknown integrator 'verlet'"),
             (dict(latency=-1), errors.BadParameterError, "latency must be an integer"),
             (dict(noise_std={"z": 0.1}), errors.UnknownNameError, "unknown state for noise_std 'z'"),
             (dict(noise_std={"x": -1.0}), errors.BadParameterError, r"noise_std\['x'\] must be"),
             (dict(engine="gpu"), errors.UnknownNameError, "unknown physics engine 'gpu'"),
             (dict(model_overrides={"friction": 0.5}), errors.BadParameterError, "PhysicsOptions.friction"),
             (dict(model_overrides={"wheel_kv": -1.0}), errors.BadParameterError, "'wheel_kv'"),
             (dict(servo=ServoLimits(speed=0.0)), errors.BadParameterError, "'speed' must be > 0")]
    for kwargs, exc, text in cases:
        with pytest.raises(exc, match=text):
            simulate_physics(ctrl, [0, 0, 0], options=opt, physics=PhysicsOptions(**kwargs))
    with pytest.raises(errors.BadParameterError, match="sampled-data only"):
        simulate_physics(make_controller("aicardi", "unicycle"), [1, 1, 0],
                         options=SimOptions(t_final=1, dt=0.01, mode="continuous"))
    with pytest.raises(errors.BadParameterError, match="length of the kinematic model"):
        simulate_physics(constant("car", 0.0, 0.0), [0, 0, 0, 0], options=opt,
                         physics=PhysicsOptions(model_overrides={"l": 1.5}))


def test_q0_the_vehicle_cannot_take_is_refused():
    opt = SimOptions(t_final=0.1, dt=0.01)
    # Fig. 5.6 (car): phi = -2 rad, beyond any steering lock
    with pytest.raises(errors.BadParameterError,
                       match=r"needs steer_fl at -1.72717 rad, outside its servo's ctrlrange \[-1.25, 1.25\]"):
        simulate_physics(constant("car", 0.0, 0.0), ic("car", "Fig. 5.6"), options=opt)
    # a trailer folded onto the tractor: its wheels collide with the tractor's while settling
    with pytest.raises(errors.BadParameterError, match="cannot be realised in MuJoCo: after settling"):
        simulate_physics(constant("car_trailer", 0.0, 0.0), [0, 0, 0, 0, 2.8], options=opt)


def test_q0_is_validated_as_in_the_ideal_simulator():
    opt = SimOptions(t_final=0.1, dt=0.01)
    with pytest.raises(errors.BadShapeError, match="q0 for car must have 4 values"):
        simulate_physics(constant("car", 0.0, 0.0), [0, 0, 0], options=opt)
    with pytest.raises(errors.NonFiniteError):
        simulate_physics(constant("car", 0.0, 0.0), [0, 0, math.nan, 0], options=opt)
    with pytest.raises(errors.SingularStateError, match="singular set 'chained'"):
        simulate_physics(make_controller("astolfi", "car"), [0.5, 0.1, 2.0, 0.1], options=opt)


# ----------------------------------------------------------------------------------------------------
# measured state


@pytest.mark.parametrize("vehicle", list(VEHICLE_Q0))
def test_state_round_trip_by_name(vehicle):
    model = load_model(vehicle)
    st = VehicleState(model)
    q = np.array([VEHICLE_Q0[vehicle]])
    qpos = st.initial_qpos(q, model.qpos0)
    assert np.allclose(st.read(qpos, previous=q), q, atol=1e-12)        # headings unwrapped near q
    data = mujoco.MjData(model)
    data.qpos[:] = qpos[0]
    mujoco.mj_forward(model, data)
    assert data.site("ref").xpos == pytest.approx([q[0, 0], q[0, 1], st.ride_height], abs=1e-12)
    lowest = min(data.geom(w).xpos[2] - model.geom(w).size[2] for w in st.layout.drive)
    assert lowest == pytest.approx(0.0, abs=1e-12)                       # driven wheels touch the ground
    if st.layout.hitch:
        assert st.joint(qpos, "hitch")[0] == pytest.approx(q[0, -2 if vehicle == "firetruck" else -1] - q[0, 2])
    with pytest.raises(errors.UnknownNameError, match=f"joint of {vehicle} 'rudder'"):
        st.joint(qpos, "rudder")


def test_heading_is_unwrapped_against_the_previous_reading():
    model = load_model("unicycle")
    st = VehicleState(model)
    qpos = st.initial_qpos(np.array([[0.0, 0.0, 3.0 + 2 * math.pi]]), model.qpos0)
    assert st.read(qpos)[0, 2] == pytest.approx(wrap(3.0), abs=1e-12)
    assert st.read(qpos, previous=np.array([[0.0, 0.0, 9.0]]))[0, 2] == pytest.approx(3.0 + 2 * math.pi, abs=1e-12)


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize("vehicle", list(VEHICLE_Q0))
def test_settled_state_is_q0_at_rest(vehicle):
    res = simulate_physics(constant(vehicle, *([0.0] * {"unicycle": 2, "firetruck": 3}.get(vehicle, 2))),
                           VEHICLE_Q0[vehicle], options=SimOptions(t_final=0.5, dt=0.01))
    r = res.run(0)
    q0 = np.array(VEHICLE_Q0[vehicle])
    assert r.q[0, :3] == pytest.approx(q0[:3], abs=1e-12)                # x, y, heading placed exactly
    assert r.q[0] == pytest.approx(q0, abs=2e-4)                         # steering, hitch, tiller: servo-held
    assert np.max(np.abs(r.q - r.q[0])) < 1e-4                           # stays at rest under zero command
    assert max(r.metrics["max_slip_speed"].values()) < 1e-3


# ----------------------------------------------------------------------------------------------------
# tracking against theory


def test_unicycle_tracks_v_and_omega_within_one_percent():
    """Steady state of (v, omega) at mu = 1. Without the servo's wheel integral action the yaw rate is
    0.73 % per m/s of speed low (measured), because the proportional wheel servos need a speed error
    for the torque difference that holds the centre of mass (0.155 m ahead of the axle) on the circle."""
    cmds = [(0.5, 0.0), (1.0, 0.5), (1.5, -1.0), (2.0, 0.25), (0.3, 2.0)]
    for wheel_integral_time, worst in ((0.1, 0.01), (0.0, None)):
        errs = []
        for v, w in cmds:
            r = simulate_physics(constant("unicycle", v, w), [0, 0, 0], options=SimOptions(t_final=6, dt=0.01),
                                 physics=PhysicsOptions(servo=ServoLimits(wheel_integral_time=wheel_integral_time))).run(0)
            fwd, lat, yaw = velocities(r.q, 0.01)
            steady = r.t[:-1] >= 3.0
            errs.append((fwd[steady].mean() / v - 1, yaw[steady].mean() / w - 1 if w else yaw[steady].mean()))
        errs = np.array(errs)
        if worst is not None:
            assert np.max(np.abs(errs)) <= worst
        else:
            assert errs[3, 1] < -0.012                                   # 2 m/s: the P-only servo turns 1.4 % slow
            assert errs[3, 1] == pytest.approx(-0.0073 * 2.0, rel=0.25)


def test_car_path_curvature_is_tan_phi_over_l():
    phis = np.array([0.1, 0.3, 0.6, 0.9])
    q0 = np.column_stack([np.zeros((4, 3)), phis])
    res = simulate_physics(constant("car", 1.0, 0.0), q0, options=SimOptions(t_final=6, dt=0.01))
    for i, phi in enumerate(phis):
        r = res.run(i)
        fwd, lat, yaw = velocities(r.q, 0.01)
        steady = r.t[:-1] >= 2.0
        kappa = yaw[steady].mean() / fwd[steady].mean()
        assert kappa / math.tan(phi) == pytest.approx(1.0, abs=0.01)
        assert fwd[steady].mean() == pytest.approx(1.0, rel=0.01)
        assert r.q[-1, 3] == pytest.approx(phi, abs=1e-4)                # the servo holds the steering


def test_constant_input_circle_matches_its_closed_form():
    """Constant inputs: the reference point runs on the circle of radius R about
    (x - R sin(theta), y + R cos(theta)) taken at any point of the run, and the heading stays tangent.
    Car (v = 1, phi = 0.4 held from t = 0): R = l / tan(phi), centre from q0. Unicycle (v = 1,
    omega = 0.5): R = v / omega = 2 m, centre from the state at t = 1 s, after the servo's ramps (v and
    omega ramp at different rates, so the curvature is not constant while they do)."""
    for vehicle, q0, u, radius, t_ref in (("car", [1.0, -2.0, 0.7, 0.4], (1.0, 0.0), 1.0 / math.tan(0.4), 0.0),
                                          ("unicycle", [1.0, -2.0, 0.7], (1.0, 0.5), 2.0, 1.0)):
        r = simulate_physics(constant(vehicle, *u), q0, options=SimOptions(t_final=10, dt=0.01)).run(0)
        x0, y0, th0 = r.q[int(round(t_ref / 0.01)), :3]
        cx, cy = x0 - radius * math.sin(th0), y0 + radius * math.cos(th0)
        after = r.t >= t_ref
        dist = np.hypot(r.q[after, 0] - cx, r.q[after, 1] - cy)
        assert np.max(np.abs(dist / radius - 1)) < 0.005
        tangent = [wrap(a) for a in r.q[after, 2] - np.arctan2(r.q[after, 1] - cy, r.q[after, 0] - cx) - math.pi / 2]
        assert np.max(np.abs(tangent)) < 0.005
        assert r.q[-1, 2] - th0 > 4.0                                     # most of a lap or more


def test_trailer_heading_follows_its_kinematic_equation():
    """theta1 measured against theta1 integrated (Heun) from the measured tractor speed and heading:
    car_trailer theta1' = v/d sin(theta - theta1);
    firetruck theta1' = -v sin(theta1 - theta0 + phi1) / (l1 cos phi1)."""
    cases = (("car_trailer", (0, 0, 0, 0, 0), lambda t: (1.0, 0.8 * math.cos(1.5 * t)),
              lambda v, th, th1, ph1: v * math.sin(th - th1)),
             ("firetruck", (0, 0, 0, 0, 0, 0), lambda t: (1.0, 0.8 * math.cos(1.5 * t), 0.5 * math.cos(t)),
              lambda v, th, th1, ph1: -v * math.sin(th1 - th + ph1) / math.cos(ph1)))
    for vehicle, q0, u, rhs in cases:
        r = simulate_physics(scheduled(vehicle, u), q0, options=SimOptions(t_final=12, dt=0.01)).run(0)
        q, dt = r.q, 0.01
        fwd, _, _ = velocities(q, dt)
        ph1 = q[:, 5] if vehicle == "firetruck" else np.zeros(len(q))
        th1 = [q[0, 4]]
        for k in range(len(q) - 1):
            k1 = rhs(fwd[k], q[k, 2], th1[-1], ph1[k])
            k2 = rhs(fwd[k], q[k + 1, 2], th1[-1] + dt * k1, ph1[k + 1])
            th1.append(th1[-1] + 0.5 * dt * (k1 + k2))
        err = q[:, 4] - np.array(th1)
        assert np.ptp(q[:, 4]) > 0.5                                     # the trailer did swing
        assert np.max(np.abs(err)) < 2e-3 and np.sqrt(np.mean(err ** 2)) < 5e-4


# ----------------------------------------------------------------------------------------------------
# saturation, divergence, latency and noise, determinism


def test_a_law_asking_fifty_metres_per_second_shows_it():
    r = simulate_physics(constant("car", 50.0, 0.0), [0, 0, 0, 0], options=SimOptions(t_final=3, dt=0.01)).run(0)
    assert np.all(r.u[:, 0] == 50.0)                                     # rows keep the commanded input
    assert r.metrics["saturation_count"]["speed"] == 300
    assert r.metrics["saturation_fraction"]["speed"] == 1.0
    assert np.max(r.extra["v_applied"]) == pytest.approx(2.0)
    assert np.all(r.extra["sat_speed"][:300] == 1.0)
    fwd, _, _ = velocities(r.q, 0.01)
    assert fwd[-50:].mean() == pytest.approx(2.0, rel=0.01)             # the car does 2 m/s, not 50
    assert r.metrics["saturation_count"]["ctrlrange"] == 0


def test_divergence_is_detected_named_and_leaves_no_nan_rows(tmp_path, monkeypatch):
    """Absurd steering gains (kp 1e7 N m/rad on 0.011 kg m^2): MuJoCo flags a bad acceleration and resets
    the state silently; the runner stops the run as 'diverged' naming the warning."""
    monkeypatch.chdir(tmp_path)   # MuJoCo writes its warnings to ./MUJOCO_LOG.TXT
    bad = PhysicsOptions(model_overrides={"steer_kp": 1e7, "steer_force": 1e9})
    for settle_time, when in ((0.2, "while settling the initial state"), (0.0, "during [0, 0.01] s")):
        res = simulate_physics(constant("car", 1.0, 0.5), [[0, 0, 0, 0.2], [1, 1, 0, 0]],
                               options=SimOptions(t_final=2, dt=0.01),
                               physics=dataclasses.replace(bad, settle_time=settle_time))
        for i in range(2):
            r = res.run(i)
            assert r.status == "diverged"
            assert "mjWARN_BADQACC" in r.stop_reason and when in r.stop_reason
        assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.u))
        assert np.all(res.q[:, -1] == res.q[:, 0])                       # rows after the stop repeat the last valid one


def test_a_tipped_vehicle_stops_as_diverged():
    # 1e9 N m at the rear wheels flips the car over on its first period (no MuJoCo warning: a state
    # check of the runner)
    r = simulate_physics(constant("car", 1.0, 0.0), [0, 0, 0, 0], options=SimOptions(t_final=1, dt=0.01),
                         physics=PhysicsOptions(model_overrides={"wheel_kv": 1e7, "wheel_force": 1e9})).run(0)
    assert r.status == "diverged" and "tipped over" in r.stop_reason and r.t_stop < 0.1


def test_latency_and_noise_change_the_run_and_the_seed_reproduces_it():
    ctrl = lambda: make_controller("aicardi", "unicycle")                 # noqa: E731
    q0, opt = [-1.0, 1.0, 2.0], SimOptions(t_final=3, dt=0.01)
    base = simulate_physics(ctrl(), q0, options=opt)
    late = simulate_physics(ctrl(), q0, options=opt, physics=PhysicsOptions(latency=3))
    noisy = PhysicsOptions(noise_std={"x": 0.01, "y": 0.01, "theta": 0.02}, seed=7)
    n1 = simulate_physics(ctrl(), q0, options=opt, physics=noisy)
    n2 = simulate_physics(ctrl(), q0, options=opt, physics=noisy)
    n3 = simulate_physics(ctrl(), q0, options=opt, physics=dataclasses.replace(noisy, seed=8))
    assert np.array_equal(n1.q, n2.q) and np.array_equal(n1.u, n2.u)
    assert all(np.array_equal(n1.extra[k], n2.extra[k]) for k in n1.extra)
    for other in (late, n1, n3):
        assert np.max(np.abs(other.q - base.q)) > 1e-3 or other is n3
    assert np.max(np.abs(n3.q - n1.q)) > 1e-4
    # latency L: the first L + 1 commands all see the initial state (the law reacts late)
    assert np.array_equal(late.u[0, :4], np.tile(base.u[0, 0], (4, 1)))
    assert not np.array_equal(base.u[0, 1], base.u[0, 0])
    # noise goes to the controller only: the recorded row 0 is the truth
    assert np.array_equal(n1.q[0, 0], base.q[0, 0])


def test_batch_equals_single_runs_bit_for_bit():
    q0 = np.array([[-1.0, 1.0, 2.0], [0.5, -0.3, 0.2], [1.0, 1.0, -1.0]])
    opt = SimOptions(t_final=2, dt=0.01)
    batch = simulate_physics(make_controller("aicardi", "unicycle"), q0, options=opt)          # mujoco.batch
    for i in range(3):
        single = simulate_physics(make_controller("aicardi", "unicycle"), q0[i], options=opt)  # mj_step loop
        assert np.array_equal(batch.q[i], single.q[0]) and np.array_equal(batch.u[i], single.u[0])
        assert all(np.array_equal(batch.extra[k][i], single.extra[k][0]) for k in batch.extra)
        assert batch.metrics[i] == single.metrics[0]
    noisy = PhysicsOptions(noise_std={"theta": 0.01}, latency=1, seed=3)
    b = simulate_physics(make_controller("aicardi", "unicycle"), q0, options=opt, physics=noisy)
    loop = simulate_physics(make_controller("aicardi", "unicycle"), q0, options=opt,
                            physics=dataclasses.replace(noisy, engine="loop", threads=1))
    assert np.array_equal(b.q, loop.q) and all(np.array_equal(b.extra[k], loop.extra[k]) for k in b.extra)


# --- batches of runs on different model values and noise (simulate_physics(rows=...)) -----------------

CAR_Q0 = np.array([[0.3, -0.2, 0.4, 0.1], [-0.5, 0.4, -0.3, -0.2], [0.8, 0.6, 1.2, 0.3]])
CAR_OPT = SimOptions(t_final=1.5, dt=0.01)
ROW_AXES = {   # per batchable axis kind: the options of three rows
    "friction": [dict(friction=0.3), dict(), dict(friction=0.8)],
    "mjcf": [dict(model_overrides={"wheel_kv": 25.0}), dict(model_overrides={"solref": [0.01, 1.0]}),
             dict(model_overrides={"wheel_force": 6.0, "steer_kp": 60.0})],
    "payload": [dict(model_overrides={"chassis_mass": 45.0}), dict(),
                dict(model_overrides={"chassis_com": [0.3, 0.05, 0.08], "chassis_inertia": [0.4, 6.0, 6.2]})],
    "noise": [dict(noise_std={"theta": 0.01}, seed=4), dict(noise_std={"x": 0.02, "phi": 0.01}, seed=4),
              dict(noise_std={"theta": 0.03})],
    "servo": [dict(servo=ServoLimits(speed=0.8, steer_rate=1.5)), dict(),
              dict(servo=ServoLimits(acceleration=1.0, steer_range=0.7, wheel_integral_time=0.0))],
    "latency": [dict(latency=3), dict(), dict(latency=1)],
    "true_lengths": [dict(true_lengths={"l": 1.1}), dict(), dict(true_lengths={"l": 0.9})],
    "mixed": [dict(friction=0.4, model_overrides={"chassis_mass": 40.0, "wheel_kv": 30.0},
                   noise_std={"theta": 0.01}, seed=1),
              dict(model_overrides={"solref": [0.01, 1.0], "chassis_com": [0.6, 0.0, 0.0]}, seed=2),
              dict(friction=0.9, noise_std={"x": 0.01, "y": 0.01}, seed=3, latency=2,
                   servo=ServoLimits(speed=1.2))],
}


def same_value(a, b) -> bool:
    """Equal, NaN equal to NaN, through dicts and lists."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same_value(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return type(a) is type(b) and a == b


def assert_same_run(a, b) -> None:
    """Two RunResults bit for bit: t, q, u, every extra array, status, reason, metrics."""
    assert np.array_equal(a.t, b.t) and np.array_equal(a.q, b.q) and np.array_equal(a.u, b.u)
    assert a.extra.keys() == b.extra.keys()
    for k in a.extra:
        assert np.array_equal(a.extra[k], b.extra[k]), k
    assert (a.status, a.stop_reason, a.t_stop) == (b.status, b.stop_reason, b.t_stop)
    assert same_value(a.metrics, b.metrics)


def car_law() -> Controller:
    return make_controller("homogeneous_tv", "car")


@pytest.mark.parametrize("axis", list(ROW_AXES))
def test_a_row_of_a_batch_is_the_same_run_alone(axis):
    """Rows on their own friction / MJCF parameters / payload / noise (and all at once), batched on
    mujoco.batch (set_models) or the mj_step loop: row i is bit for bit the run of rows[i] alone."""
    rows = [PhysicsOptions(**kw) for kw in ROW_AXES[axis]]
    batch = simulate_physics(car_law(), CAR_Q0, options=CAR_OPT, rows=rows)
    loop = simulate_physics(car_law(), CAR_Q0, options=CAR_OPT, physics=PhysicsOptions(engine="loop"), rows=rows)
    for i, row in enumerate(rows):
        alone = simulate_physics(car_law(), CAR_Q0[i], options=CAR_OPT, physics=row)
        assert_same_run(batch.run(i), alone.run(0))
        assert_same_run(loop.run(i), alone.run(0))
    # the axis matters: the same q0 on row 0's and row 2's settings differ
    other = simulate_physics(car_law(), CAR_Q0[0], options=CAR_OPT, physics=rows[2])
    assert not np.array_equal(other.q[0], batch.q[0])


def test_noise_streams_are_per_run_seed_not_per_row():
    """Run i of a batch draws from default_rng([seed_i, 0]): one seed for the whole batch gives every
    row the noise of its run alone; a single run is what it always was."""
    noisy = PhysicsOptions(noise_std={"theta": 0.02, "x": 0.01}, seed=11)
    batch = simulate_physics(car_law(), CAR_Q0, options=CAR_OPT, physics=noisy)
    for i in range(len(CAR_Q0)):
        assert_same_run(batch.run(i), simulate_physics(car_law(), CAR_Q0[i], options=CAR_OPT, physics=noisy).run(0))
    # a permuted batch: each run keeps its own rows
    perm = simulate_physics(car_law(), CAR_Q0[::-1], options=CAR_OPT, physics=noisy)
    assert_same_run(perm.run(0), batch.run(2))


def test_payload_changes_the_run_and_its_weight():
    heavy = PhysicsOptions(model_overrides={"chassis_mass": 60.0})
    base = simulate_physics(car_law(), CAR_Q0[:1], options=CAR_OPT)
    res = simulate_physics(car_law(), np.repeat(CAR_Q0[:1], 2, axis=0), options=CAR_OPT,
                           rows=[PhysicsOptions(), heavy])
    assert_same_run(res.run(0), base.run(0))
    assert np.max(np.abs(res.q[1] - res.q[0])) > 1e-4
    # the normal force is over the run's own weight: 60 + 5 kg of the car's 30 kg -> about half the ratio
    m0, m1 = mujoco.mj_getTotalmass(load_model("car")), mujoco.mj_getTotalmass(load_model("car", chassis_mass=60.0))
    assert m1 == pytest.approx(m0 + 35.0)
    normal = res.extra["normal_force_max"]
    g = 9.81
    for i, m in enumerate((m0, m1)):
        assert res.metrics[i]["max_normal_force_over_weight"] == pytest.approx(normal[i].max() / (m * g), rel=1e-3)


@pytest.mark.parametrize("field, value", [("timestep", 0.001), ("integrator", "rk4"),
                                          ("settle_time", 0.1)])
def test_rows_must_share_what_is_not_a_model_value(field, value):
    rows = [PhysicsOptions(), PhysicsOptions(**{field: value}), PhysicsOptions()]
    with pytest.raises(errors.BadParameterError, match=rf"rows\[1\]\.{field} = .* differs from the batch's"):
        simulate_physics(car_law(), CAR_Q0, options=CAR_OPT, rows=rows)


def test_rows_must_share_the_servo_code_path():
    rows = [PhysicsOptions(), PhysicsOptions(servo=ServoLimits(integrate_from="measured")), PhysicsOptions()]
    with pytest.raises(errors.BadParameterError, match="'integrate_from' must be the same for every row"):
        simulate_physics(car_law(), CAR_Q0, options=CAR_OPT, rows=rows)


def test_rows_errors():
    with pytest.raises(errors.BadShapeError, match=r"one PhysicsOptions per initial state \(3\), got 2"):
        simulate_physics(car_law(), CAR_Q0, options=CAR_OPT, rows=[PhysicsOptions()] * 2)
    with pytest.raises(errors.BadParameterError, match=r"friction must be a finite number >= 0"):
        simulate_physics(car_law(), CAR_Q0, options=CAR_OPT,
                         rows=[PhysicsOptions(), PhysicsOptions(friction=-1.0), PhysicsOptions()])
    from nh_mujoco.physics.record import StateRecorder
    with pytest.raises(errors.BadParameterError, match="a recorded batch must share one MuJoCo model"):
        simulate_physics(car_law(), CAR_Q0[:2], options=CAR_OPT, recorder=StateRecorder(50.0),
                         rows=[PhysicsOptions(), PhysicsOptions(friction=0.5)])
    # engine and threads are the batch's, whatever a row says
    res = simulate_physics(car_law(), CAR_Q0[:2], options=CAR_OPT, physics=PhysicsOptions(threads=1),
                           rows=[PhysicsOptions(engine="loop"), PhysicsOptions(threads=4)])
    assert_same_run(res.run(1), simulate_physics(car_law(), CAR_Q0[1], options=CAR_OPT).run(0))


def test_result_has_the_ideal_simulators_shape_plus_the_physics_columns():
    res = simulate_physics(constant("firetruck", 0.5, 0.2, -0.2), np.zeros(6), options=SimOptions(t_final=1, dt=0.01))
    ideal = simulate(constant("firetruck", 0.5, 0.2, -0.2), np.zeros(6), options=SimOptions(t_final=1, dt=0.01))
    assert type(res) is type(ideal) and res.q.shape == ideal.q.shape and res.u.shape == ideal.u.shape
    assert set(res.metrics[0]) >= set(ideal.metrics[0])
    r = res.run(0)
    for key in ("v_applied", "phi0_rate_applied", "phi1_rate_applied", "phi0_command", "phi1_command",
                "sat_tiller_rate", "sat_ctrlrange", "slip_wheel_rl", "slip_trailer_wheel_r", "normal_force_max"):
        assert r.extra[key].shape == r.t.shape
    assert set(r.metrics["saturation_count"]) == {"speed", "acceleration", "steer_rate", "steer_range", "tiller_rate",
                                                   "tiller_range", "wheel_speed", "ctrlrange", "timeout"}
    assert r.metrics["physics_steps"] == 500
    assert 0.1 < r.metrics["max_normal_force_over_weight"] < 0.5         # ~76 N on a tractor wheel, weight 402 N
    # the ideal plant starts at 0.5 m/s at once; the servo ramps at 2 m/s^2 and loses v^2 / (2 a) of travel
    qi = ideal.run(0).q
    assert qi[-1, 0] - r.q[-1, 0] == pytest.approx(0.5 ** 2 / (2 * 2.0), rel=0.1)
    assert np.max(np.abs(r.q[:, 3:] - qi[:, 3:])) < 2e-3                # steering and trailer angles follow


# ----------------------------------------------------------------------------------------------------
# thesis laws and baselines in MuJoCo from the thesis initial conditions (default servo limits)


def ic(vehicle: str, label_start: str) -> np.ndarray:
    return next(c for c in ICS if c.vehicle == vehicle and c.label.startswith(label_start)).physical()


def closed_loop(law: str, vehicle: str, q0, t_final: float = 30.0):
    opt = SimOptions(t_final=t_final, dt=0.01)
    ideal = simulate(make_controller(law, vehicle), q0, options=opt).run(0)
    phys = simulate_physics(make_controller(law, vehicle), q0, options=opt).run(0)
    j = min(len(ideal.t), len(phys.t))
    dev = float(np.max(np.hypot(*(ideal.q[:j, :2] - phys.q[:j, :2]).T)))
    return ideal, phys, dev


def test_car_homogeneous_tv_is_practical_in_mujoco():
    """The one (vehicle, law) pair that meets the ideal verdict class in physics at the default limits
    (car, rho-homogeneous time-periodic law, thesis IC of Figs 6.7/6.16/6.17): measured final error
    0.025 (ideal: converged, 1.7e-3 at 30 s), max position deviation from the ideal run 0.38 m."""
    ideal, phys, dev = closed_loop("homogeneous_tv", "car", ic("car", "Figs 6.7"))
    assert ideal.status == "converged"
    assert phys.status == "practical"
    assert phys.metrics["final_error_norm"] < 0.05 and dev < 0.5


def test_sstsmc_step_four_relay_becomes_a_limit_cycle():
    """SSTSMC's step 4 drives x1 by a relay (v = -k_return sign(x1), |v| = 1 m/s). On the ideal plant the
    relay chatters by k dt = 0.01; through any acceleration limit a it becomes the undamped oscillator
    x1'' = -a sign(x1), amplitude v^2 / (2 a) = 0.25 m at a = 2 m/s^2 (measured 0.23), so the car ends
    not_converged where the ideal car is practical (0.043)."""
    ideal, phys, dev = closed_loop("sstsmc", "car", ic("car", "Figs 6.7"))
    assert ideal.status == "practical" and phys.status == "not_converged"
    tail = phys.q[phys.t >= 24.0, 0]
    amplitude = 0.5 * np.ptp(tail)
    assert amplitude == pytest.approx(1.0 ** 2 / (2 * 2.0), rel=0.2)
    assert phys.metrics["saturation_fraction"]["acceleration"] > 0.3


def test_aicardi_on_the_unicycle_reaches_the_goal_and_then_spins():
    """Aicardi's polar law (Fig. 5.4 IC) brings x, y to < 1 mm as in the ideal run, but at e ~ 4e-5 m a
    lateral creep of 1e-8 m (MuJoCo's soft contact) turns the polar angle alpha = atan2(-y, -x) - theta
    by O(1): omega = k alpha spins the robot in place. Position converged, heading not."""
    ideal, phys, dev = closed_loop("aicardi", "unicycle", ic("unicycle", "Fig. 5.4"))
    assert ideal.status == "converged" and phys.status == "not_converged"
    tail = phys.t >= 20.0
    assert np.max(np.hypot(phys.q[tail, 0], phys.q[tail, 1])) < 2e-3
    assert phys.metrics["final_window_max_error"] > 1.0                  # the heading wanders by radians
    assert dev < 0.6


def test_astolfi_runs_away_at_the_speed_limit():
    """Astolfi's sigma-process divides the chain by x1 = theta, which decays as e^{-kt}: once the speed
    limit keeps y from following, v = -K xi grows without bound (1e10 m/s asked at 25 s) and the
    unicycle leaves at the 2 m/s limit; ideal: converged."""
    ideal, phys, dev = closed_loop("astolfi", "unicycle", ic("unicycle", "Fig. 5.4"), t_final=15.0)
    assert ideal.status == "converged" and phys.status == "not_converged"
    assert phys.metrics["saturation_fraction"]["speed"] > 0.9
    assert phys.metrics["peak_abs_input"]["v"] > 1e5 and abs(phys.q[-1, 0]) > 15.0


@pytest.mark.slow
@pytest.mark.parametrize("vehicle, laws", [("unicycle", ("aicardi", "astolfi", "sstsmc")),
                                           ("car_trailer", ("astolfi", "sstsmc")),
                                           ("firetruck", ("astolfi", "sstsmc"))])
def test_no_law_reaches_practical_at_the_default_limits(vehicle, laws, tmp_path, monkeypatch):
    """Measured: on these vehicles no law of the truth table reaches converged or practical in MuJoCo
    from any thesis (or testbed) IC at the default servo limits (mechanisms in the tests above)."""
    monkeypatch.chdir(tmp_path)
    for law in laws:
        for c in ICS:
            if c.vehicle != vehicle:
                continue
            try:
                phys = simulate_physics(make_controller(law, vehicle), c.physical(),
                                        options=SimOptions(t_final=30, dt=0.01))
            except errors.SingularStateError:
                continue
            except errors.BadParameterError as exc:   # Fig. 6.14: phi1 = -1.28 is beyond the tiller's reach
                assert "cannot be realised in MuJoCo" in str(exc)
                continue
            assert phys.run(0).status not in ("converged", "practical"), (law, c.label)


def test_true_lengths_make_a_model_parameter_error():
    """true_l: the MJCF car has wheelbase 1.2 while the law believes l = 1 (PhysicsOptions.true_lengths)."""
    import nh_mujoco
    from nh_mujoco.kinematics import get_model
    from nh_mujoco.physics.models import geometry
    from nh_mujoco.physics.runner import PhysicsOptions, build_model
    model = build_model("car", PhysicsOptions(true_lengths={"l": 1.2}), get_model("car").params())
    assert geometry(model)["l"] == pytest.approx(1.2, abs=1e-9)
    kw = dict(q0_chained=[0.3, 0.4, 0.2, 0.5], backend="mujoco", t_final=3, dt=0.01)
    exact = nh_mujoco.simulate("car", "homogeneous_tv", **kw)
    same = nh_mujoco.simulate("car", "homogeneous_tv", overrides={"true_l": "1.0"}, **kw)
    wrong = nh_mujoco.simulate("car", "homogeneous_tv", overrides={"true_l": "1.2"}, **kw)
    assert np.array_equal(exact.result.q, same.result.q)
    assert np.abs(wrong.result.q - exact.result.q).max() > 1e-3
    assert wrong.record()["config"]["physics"]["true_lengths"] == {"l": 1.2}
    with pytest.raises(errors.UnknownNameError, match="true_l"):
        nh_mujoco.simulate("car", "homogeneous_tv", overrides={"true_l": "1.2"}, q0_chained=[0.3, 0.4, 0.2, 0.5],
                           t_final=1, dt=0.01)          # kinematic backend: no MJCF to differ
    with pytest.raises(errors.BadParameterError, match="true length l must be a finite number > 0"):
        build_model("car", PhysicsOptions(true_lengths={"l": -1.0}), get_model("car").params())
    with pytest.raises(errors.UnknownNameError, match="length of the car model"):
        build_model("car", PhysicsOptions(true_lengths={"d": 1.0}), get_model("car").params())


def test_non_physical_contact_stops_the_run_as_diverged():
    """A contact so soft that the wheels sink more than PENETRATION_LIMIT (the run keys refuse such a
    solref up front; the runner checks what it is given): diverged, the reason names the check."""
    from nh_mujoco.physics.runner import PENETRATION_LIMIT
    soft = PhysicsOptions(model_overrides={"solref": [0.5, 1.0]})
    r = simulate_physics(car_law(), CAR_Q0[0], options=CAR_OPT, physics=soft).run(0)
    assert r.status == "diverged"
    assert re.fullmatch(r"non-physical contact: wheel_\w+ 1\d(\.\d+)? mm into the floor \(more than 10 mm\) "
                        r"during \[.*\] s", r.stop_reason), r.stop_reason
    assert PENETRATION_LIMIT == 0.01
    # the models' own contact: 0.02-0.03 mm, far inside the bound, and no hull contact
    ok = simulate_physics(car_law(), CAR_Q0[0], options=CAR_OPT).run(0)
    assert ok.status != "diverged"


def test_the_hull_and_the_penetration_are_read_from_the_contact_sensors():
    from nh_mujoco.physics.state import VehicleState, WheelContacts
    model = build_model("car", PhysicsOptions(), get_model("car").params())
    data = mujoco.MjData(model)
    data.qpos[:] = VehicleState(model).initial_qpos(np.zeros((1, 4)), model.qpos0)[0]
    mujoco.mj_forward(model, data)
    contacts = WheelContacts(model)
    assert contacts.hull == ("chassis",)
    assert not contacts.hull_contact(data.sensordata[None]).any()
    assert np.all(np.abs(contacts.penetration(data.sensordata[None])) < 1e-6)   # placed touching, not pressed
    data.qpos[2] -= 0.12                       # the chassis 12 cm lower: on the floor, the wheels 12 cm deep
    mujoco.mj_forward(model, data)
    assert contacts.hull_contact(data.sensordata[None]).all()
    np.testing.assert_allclose(contacts.penetration(data.sensordata[None]), 0.12, atol=1e-9)
