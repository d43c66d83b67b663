"""Servo layer (nh_mujoco.servo): geometry, limits and their counters, timeout, lag compensation, vectorisation.

No physics stepping here: the servos are driven with synthetic measured states, against the ServoPlant
measured from the compiled MJCF models (nh_mujoco.physics.state.servo_plant).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.physics import load_model
from nh_mujoco.physics.state import servo_plant
from nh_mujoco.servo import (
    AckermannServo,
    DiffDriveServo,
    FiretruckServo,
    ServoLimits,
    ServoPlant,
    ackermann_angles,
    bicycle_angle,
    diff_drive_wheel_speeds,
    differential_wheel_speeds,
    make_servo,
)

DT = 0.01
PLANTS = {v: servo_plant(load_model(v)) for v in ("unicycle", "car", "car_trailer", "firetruck")}


def servo_for(vehicle: str, q0, **limits):
    servo = make_servo(PLANTS[vehicle], ServoLimits(**limits))
    servo.reset(np.atleast_2d(np.asarray(q0, dtype=float)), DT)
    return servo


def drive(servo, q, u, steps: int, t0: float = 0.0):
    """Command ``u`` (N, m) for ``steps`` periods; returns the applied commands (steps, N, m) and the ctrls."""
    applied, ctrls = [], []
    for k in range(steps):
        ctrls.append(servo.command(t0 + k * DT, q, u))
        applied.append(servo.applied.copy())
    return np.array(applied), np.array(ctrls)


# ----------------------------------------------------------------------------------------------------
# geometry


def test_plants_are_measured_from_the_models():
    car = PLANTS["car"]
    assert car.actuators == ("wheel_rl", "wheel_rr", "steer_fl", "steer_fr")
    assert (car.wheel_radius, car.track, car.wheelbase, car.front_track) == pytest.approx((0.15, 0.6, 1.0, 0.6))
    assert PLANTS["firetruck"].actuators[-1] == "tiller" and PLANTS["unicycle"].track == pytest.approx(0.5)
    # position servos: lag kv/kp = 2 zeta / omega_n ~ 2/60 s; velocity servos J_eff / kv ~ 5-13 ms (READMEs)
    assert car.lag[2] == pytest.approx(0.0329, abs=5e-4)
    assert PLANTS["unicycle"].lag[0] == pytest.approx(0.196 / 40, rel=0.02)
    assert car.wheel_integral_limit == pytest.approx(12 / 40)


@pytest.mark.parametrize("phi", [-1.0, -0.4, -1e-9, 0.0, 0.3, 1.0])
def test_ackermann_angles_and_their_inverse(phi):
    l, ft = 1.0, 0.6
    left, right = ackermann_angles(np.array([phi]), l, ft)
    t = math.tan(phi)
    assert left[0] == pytest.approx(math.atan(l * t / (l - ft / 2 * t)), abs=1e-15)
    assert right[0] == pytest.approx(math.atan(l * t / (l + ft / 2 * t)), abs=1e-15)
    assert bicycle_angle(left, right, l, ft)[0] == pytest.approx(phi, abs=1e-15)
    # each wheel alone gives the same bicycle angle: atan(l / (l / tan(phi_l) + ft/2))
    if phi != 0.0:
        assert math.atan(l / (l / math.tan(left[0]) + ft / 2)) == pytest.approx(phi, abs=1e-12)


def test_inner_wheel_turns_more_and_full_lock_fits_the_ctrlrange():
    left, right = ackermann_angles(np.array([1.0]), 1.0, 0.6)
    assert left[0] > 1.0 > right[0] > 0
    assert left[0] == pytest.approx(1.2412, abs=1e-4) and left[0] < PLANTS["car"].ctrl_high[2]


def test_bicycle_angle_is_the_mean_of_the_two_inverse_ackermann_values():
    l, ft = 1.0, 0.6
    left, right = ackermann_angles(np.array([0.5]), l, ft)
    skewed = bicycle_angle(left + 0.02, right, l, ft)[0]     # the left servo 0.02 rad ahead
    inv_l = math.atan(l * math.tan(left[0] + 0.02) / (l + ft / 2 * math.tan(left[0] + 0.02)))
    assert skewed == pytest.approx(0.5 * (inv_l + 0.5), abs=1e-14)


def test_wheel_speed_maps():
    wl, wr = differential_wheel_speeds(np.array([1.0]), np.array([0.4]), 1.0, 0.6, 0.15)
    kappa = math.tan(0.4)
    assert (wl[0], wr[0]) == pytest.approx(((1 - 0.3 * kappa) / 0.15, (1 + 0.3 * kappa) / 0.15))
    wl, wr = diff_drive_wheel_speeds(np.array([1.0]), np.array([2.0]), 0.5, 0.15)
    assert (wl[0], wr[0]) == pytest.approx((0.5 / 0.15, 1.5 / 0.15))


# ----------------------------------------------------------------------------------------------------
# limits and their counters


def test_servo_limits_validation_names_the_limit():
    ServoLimits().validate()
    with pytest.raises(errors.BadParameterError, match="'speed' must be > 0, got -1"):
        ServoLimits(speed=-1).validate()
    with pytest.raises(errors.NonFiniteError, match="'steer_rate' must be a finite number"):
        ServoLimits(steer_rate=math.nan).validate()
    with pytest.raises(errors.BadParameterError, match="'steer_range' must be < pi/2"):
        ServoLimits(steer_range=1.6).validate()
    with pytest.raises(errors.BadParameterError, match="'integrate_from' must be 'commanded' or 'measured'"):
        ServoLimits(integrate_from="both").validate()
    ServoLimits(wheel_integral_time=0.0).validate()
    with pytest.raises(errors.BadParameterError, match=r"'wheel_integral_time' must be > 0 \(or 0: off\)"):
        ServoLimits(wheel_integral_time=-0.1).validate()


def test_fifty_metres_per_second_is_clipped_ramped_and_counted():
    servo = servo_for("unicycle", [0.0, 0.0, 0.0])
    applied, ctrls = drive(servo, np.zeros((1, 3)), np.array([[50.0, 0.0]]), 200)
    v = applied[:, 0, 0]
    lim = servo.limits
    assert servo.counts["speed"][0] == 200                       # every period asked too much
    assert np.max(v) == pytest.approx(lim.speed)                 # never more than the limit
    assert np.all(np.diff(v) <= lim.acceleration * DT + 1e-12)   # ramped at the acceleration limit
    # held back in every period of the ramp but its last, which needs exactly one full step
    assert servo.counts["acceleration"][0] == int(round(lim.speed / (lim.acceleration * DT))) - 1
    assert servo.counts["wheel_speed"][0] == 0 and servo.counts["ctrlrange"][0] == 0
    assert np.all(np.abs(ctrls) <= 20.0)


def test_steering_rate_is_integrated_limited_and_counted():
    servo = servo_for("car", [0.0, 0.0, 0.0, 0.2])
    applied, ctrls = drive(servo, np.array([[0.0, 0.0, 0.0, 0.2]]), np.array([[0.0, 10.0]]), 60)
    lim = servo.limits
    rate = applied[:, 0, 1]
    phi = 0.2 + np.cumsum(rate) * DT
    assert servo.counts["steer_rate"][0] == 60
    steps_to_lock = math.ceil((lim.steer_range - 0.2) / (lim.steer_rate * DT) - 1e-9)
    assert np.allclose(rate[:steps_to_lock - 1], lim.steer_rate)
    assert phi[-1] == pytest.approx(lim.steer_range) and servo.steering_command["phi"][0] == pytest.approx(1.0)
    assert servo.counts["steer_range"][0] == 60 - steps_to_lock + 1
    # once at lock and still, the front wheels are commanded their Ackermann angles exactly
    left, right = ackermann_angles(np.array([1.0]), 1.0, 0.6)
    assert ctrls[-1, 0, 2:] == pytest.approx([left[0], right[0]], abs=1e-12)


def test_steering_ramp_is_commanded_at_its_midpoint_plus_the_servo_lag():
    servo = servo_for("car", [0.0, 0.0, 0.0, 0.0])
    ctrl = servo.command(0.0, np.zeros((1, 4)), np.array([[0.0, 1.0]]))
    p = PLANTS["car"]
    start, end = ackermann_angles(np.array([0.0, 0.01]), 1.0, 0.6)
    assert ctrl[0, 2] == pytest.approx(0.5 * (start[0] + start[1]) + p.lag[2] * (start[1] - start[0]) / DT)
    off = make_servo(p, ServoLimits(lag_compensation=False))
    off.reset(np.zeros((1, 4)), DT)
    ctrl_off = off.command(0.0, np.zeros((1, 4)), np.array([[0.0, 1.0]]))
    assert ctrl_off[0, 2] == pytest.approx(0.5 * (start[0] + start[1]))


def test_firetruck_tiller_has_its_own_limits():
    servo = servo_for("firetruck", np.zeros(6))
    applied, ctrls = drive(servo, np.zeros((1, 6)), np.array([[0.0, 0.0, 9.0]]), 50)
    lim = servo.limits
    assert servo.counts["tiller_rate"][0] == 50 and servo.counts["steer_rate"][0] == 0
    assert servo.steering_command["phi1"][0] == pytest.approx(lim.tiller_range)
    assert servo.counts["tiller_range"][0] > 0
    assert ctrls[-1, 0, PLANTS["firetruck"].index("tiller")] == pytest.approx(lim.tiller_range)


def test_wheel_speed_limit_keeps_the_curvature():
    # limits above what the wheels can do: the servo scales v and omega together, MuJoCo would clip per wheel
    servo = servo_for("unicycle", np.zeros(3), speed=2.9, yaw_rate=10.0, acceleration=100.0, yaw_acceleration=1000.0)
    applied, ctrls = drive(servo, np.zeros((1, 3)), np.array([[2.5, 4.0]]), 30)
    v, w = applied[-1, 0]
    assert servo.counts["wheel_speed"][0] > 0
    assert w / v == pytest.approx(4.0 / 2.5)
    assert max(abs(c) for c in ctrls[-1, 0]) == pytest.approx(20.0)


def test_ctrlrange_is_never_left_to_mujoco():
    rng = np.random.default_rng(5)
    for vehicle in ("unicycle", "car", "firetruck"):
        n, m = PLANTS[vehicle].nu, {"unicycle": 2, "car": 2, "firetruck": 3}[vehicle]
        q = np.zeros((64, {"unicycle": 3, "car": 4, "firetruck": 6}[vehicle]))
        servo = servo_for(vehicle, q, speed=2.9, acceleration=50.0, steer_rate=60.0, tiller_rate=60.0,
                          tiller_range=1.2)
        for k in range(40):
            ctrl = servo.command(k * DT, q, rng.normal(scale=30.0, size=(64, m)))
            assert (np.all(ctrl >= np.array(PLANTS[vehicle].ctrl_low))
                    and np.all(ctrl <= np.array(PLANTS[vehicle].ctrl_high)))
            assert ctrl.shape == (64, n)
        assert servo.counts["ctrlrange"].sum() > 0   # the lead terms at these rates do reach the ctrlrange


def test_missing_command_holds_then_times_out():
    servo = servo_for("car", np.zeros(4))
    q = np.zeros((1, 4))
    drive(servo, q, np.array([[1.0, 0.0]]), 100)                       # cruising at 1 m/s
    applied, _ = drive(servo, q, np.array([[np.nan, np.nan]]), 100, t0=1.0)
    v = applied[:, 0, 0]
    hold = int(round(servo.limits.command_timeout / DT))   # periods after the last valid one (t = 0.99)
    assert np.all(v[:hold] == 1.0)                                     # held for the timeout
    assert v[hold] == pytest.approx(1.0 - servo.limits.acceleration * DT)
    assert v[-1] == 0.0 and servo.counts["timeout"][0] == 100 - hold
    applied, _ = drive(servo, q, np.array([[0.5, 0.0]]), 1, t0=2.0)    # a valid command ends it
    assert servo.flags["timeout"][0] == False and applied[0, 0, 0] > 0   # noqa: E712


def test_hold_puts_the_steering_at_its_ackermann_angles():
    servo = servo_for("firetruck", np.zeros(6))
    q = np.array([[0.0, 0.0, 0.0, 0.4, 0.0, -0.3]])
    ctrl = servo.hold(q)
    left, right = ackermann_angles(np.array([0.4]), 1.0, 0.6)
    p = PLANTS["firetruck"]
    assert ctrl[0, p.index("steer_fl")] == pytest.approx(left[0])
    assert ctrl[0, p.index("steer_fr")] == pytest.approx(right[0])
    assert ctrl[0, p.index("tiller")] == pytest.approx(-0.3) and ctrl[0, p.index("wheel_rl")] == 0.0


def test_integrate_from_measured_restarts_every_period_at_the_measured_angle():
    q = np.array([[0.0, 0.0, 0.0, 0.3]])
    cmd = servo_for("car", q)
    meas = servo_for("car", q, integrate_from="measured")
    lagging = np.array([[0.0, 0.0, 0.0, 0.25]])                        # the wheels lag 0.05 behind
    for servo in (cmd, meas):
        servo.command(0.0, lagging, np.array([[0.0, 1.0]]))
    assert cmd.steering_command["phi"][0] == pytest.approx(0.31)
    assert meas.steering_command["phi"][0] == pytest.approx(0.26)


def test_wheel_integral_action_removes_a_steady_speed_error():
    servo = servo_for("unicycle", np.zeros(3), acceleration=100.0)
    q = np.zeros((1, 3))
    target = 1.0 / 0.15
    ctrl = None
    for k in range(100):   # the wheels run 0.1 rad/s slow, as a proportional servo under load does
        ctrl = servo.command(k * DT, q, np.array([[1.0, 0.0]]), wheel_speeds=np.array([[target - 0.1, target - 0.1]]))
    # integral term: (dt / T_i) * 0.1 per period, bounded by torque limit / kv = 5 / 40
    assert ctrl[0, 0] - target == pytest.approx(min(0.1 * 99 * DT / 0.1, 5 / 40))
    free = servo_for("unicycle", np.zeros(3), acceleration=100.0, wheel_integral_time=0.0)
    for k in range(100):
        ctrl = free.command(k * DT, q, np.array([[1.0, 0.0]]), wheel_speeds=np.array([[target - 0.1, target - 0.1]]))
    assert ctrl[0, 0] == pytest.approx(target)


def test_batch_equals_single_rows_bit_for_bit():
    rng = np.random.default_rng(11)
    N = 7
    q0 = np.column_stack([rng.normal(size=(N, 3)), rng.uniform(-0.8, 0.8, N), rng.normal(size=N),
                          rng.uniform(-1, 1, N)])
    u = rng.normal(scale=3.0, size=(30, N, 3))
    u[5:9, 2] = np.nan                                                  # a row loses its command for a while
    batch = servo_for("firetruck", q0)
    singles = [servo_for("firetruck", q0[i]) for i in range(N)]
    for k in range(30):
        qk = q0 + 0.01 * k
        cb = batch.command(k * DT, qk, u[k], wheel_speeds=u[k, :, :2])
        for i, s in enumerate(singles):
            ci = s.command(k * DT, qk[i:i + 1], u[k, i:i + 1], wheel_speeds=u[k, i:i + 1, :2])
            assert np.array_equal(cb[i], ci[0]) and np.array_equal(batch.applied[i], s.applied[0])
    for name in batch.all_limits:
        assert np.array_equal(batch.counts[name], np.concatenate([s.counts[name] for s in singles]))


def test_errors_name_the_problem():
    with pytest.raises(errors.UnknownNameError, match="vehicle of the servo layer 'boat'"):
        make_servo(dataclasses.replace(PLANTS["car"], vehicle="boat"))
    with pytest.raises(errors.UnknownNameError, match="DiffDriveServo drives unicycle, not 'car'"):
        DiffDriveServo(PLANTS["car"])
    servo = make_servo(PLANTS["car"])
    assert isinstance(servo, AckermannServo) and isinstance(make_servo(PLANTS["firetruck"]), FiretruckServo)
    with pytest.raises(RuntimeError, match="reset"):
        servo.command(0.0, np.zeros((1, 4)), np.zeros((1, 2)))
    with pytest.raises(errors.BadShapeError, match="must have 4 values"):
        servo.reset(np.zeros((1, 3)), DT)
    servo.reset(np.zeros((2, 4)), DT)
    with pytest.raises(errors.BadShapeError, match=r"shape \(2, 2\)"):
        servo.command(0.0, np.zeros((2, 4)), np.zeros((2, 3)))
    assert isinstance(PLANTS["car"], ServoPlant)
    with pytest.raises(errors.UnknownNameError, match="actuator of car 'tiller'"):
        PLANTS["car"].index("tiller")


@pytest.mark.parametrize("vehicle", ["unicycle", "car", "car_trailer", "firetruck"])
def test_per_row_limits_limit_each_row_as_the_same_servo_alone(vehicle):
    """One servo over a batch whose rows have their own numeric limits gives, bit for bit, what each
    row's servo alone gives (applied command, ctrl, flags, counts), including rows that time out."""
    from nh_mujoco.kinematics import get_model
    model = get_model(vehicle)
    rows = [ServoLimits(), ServoLimits(speed=0.7, acceleration=1.1, steer_rate=1.5, tiller_rate=2.0, yaw_rate=1.3),
            ServoLimits(speed=1.3, command_timeout=0.05, wheel_integral_time=0.0, steer_range=0.6)]
    rng = np.random.default_rng(7)
    q0 = np.zeros((3, model.n))
    batch = make_servo(PLANTS[vehicle], rows)
    alone = [make_servo(PLANTS[vehicle], lim) for lim in rows]
    batch.reset(q0, 0.01)
    for i, s in enumerate(alone):
        s.reset(q0[i:i + 1], 0.01)
    for k in range(60):
        u = rng.normal(0.0, 3.0, (3, model.m))
        if k > 30:
            u[2] = np.nan                                      # row 2's command goes missing: it times out
        q = rng.normal(0.0, 0.2, (3, model.n))
        wheels = rng.normal(0.0, 1.0, (3, len(PLANTS[vehicle].drive)))
        ctrl = batch.command(0.01 * k, q, u, wheel_speeds=wheels)
        for i, s in enumerate(alone):
            alone_ctrl = s.command(0.01 * k, q[i:i + 1], u[i:i + 1], wheel_speeds=wheels[i:i + 1])
            assert np.array_equal(ctrl[i:i + 1], alone_ctrl)
            assert np.array_equal(batch.applied[i:i + 1], s.applied)
            assert all(np.array_equal(batch.flags[f][i:i + 1], s.flags[f]) for f in s.flags)
    assert all(np.array_equal(batch.counts[f][i:i + 1], s.counts[f]) for i, s in enumerate(alone) for f in s.counts)
    assert batch.counts["speed"][1] > 0 and batch.counts["timeout"][2] > 0 and batch.counts["timeout"][0] == 0


def test_per_row_limits_refuse_mixed_code_paths_and_wrong_batch_sizes():
    with pytest.raises(errors.BadParameterError, match="'integrate_from' must be the same for every row"):
        make_servo(PLANTS["car"], [ServoLimits(), ServoLimits(integrate_from="measured")])
    s = make_servo(PLANTS["car"], [ServoLimits(), ServoLimits(speed=1.0)])
    with pytest.raises(errors.BadShapeError, match="2 rows of servo limits for a batch of 3 runs"):
        s.reset(np.zeros((3, 4)), 0.01)


@pytest.mark.parametrize("vehicle", ["unicycle", "car", "firetruck"])
def test_steering_array_is_the_steering_command_as_columns(vehicle):
    model = PLANTS[vehicle]
    kin_n = {"unicycle": 3, "car": 4, "firetruck": 6}[vehicle]
    m = {"unicycle": 2, "car": 2, "firetruck": 3}[vehicle]
    q = np.zeros((3, kin_n))
    servo = make_servo(model, ServoLimits())
    assert servo.steering_array.shape[0] == 0
    servo.reset(q, DT)
    u = np.full((3, m), 0.5)
    servo.command(0.0, q, u)
    arr = servo.steering_array
    names = list(servo.steering_command)
    assert arr.shape == (3, len(names))
    for c, name in enumerate(names):
        assert np.array_equal(arr[:, c], servo.steering_command[name])
    if names:
        assert arr[0, 0] == pytest.approx(0.5 * DT)      # phi_rate 0.5 rad/s integrated over one period
