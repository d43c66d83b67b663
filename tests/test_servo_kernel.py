"""The servo layer's compiled kernels (nh_mujoco.servo.kernels): agreement with the numpy servo they
replaced (tests/servo_reference.py), a batch equal to its rows alone bit for bit, and the outputs'
ownership (new arrays every period, as callers keep them).

The kernels use the C library's tan / atan2, the reference numpy's SIMD versions, which may differ in
the last bits: ctrl, applied and the steering commands agree to rtol 1e-12 / atol 1e-13, the flags and
counts exactly. The commands are random but kept off the knife edges where an ulp could flip a flag:
the rows whose wheels the wheel_speed limit scales (ctrl at the ctrlrange up to an ulp unless the
lead or the integral moves it) have the wheel integral on and noisy wheel readings, so their wheel
ctrl is never within an ulp of the range.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
import servo_reference

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics import load_model
from nh_mujoco.physics.state import servo_plant
from nh_mujoco.servo import ServoLimits, kernels, make_servo

DT = 0.01
VEHICLES = ("unicycle", "car", "car_trailer", "firetruck")
PLANTS = {v: servo_plant(load_model(v)) for v in VEHICLES}

FAST = dict(speed=2.9, acceleration=40.0, yaw_rate=10.0, yaw_acceleration=400.0, steer_rate=6.0, tiller_rate=6.0)
"""Limits above what the wheels and servos can do: wheel_speed and ctrlrange act."""
ROWS = (ServoLimits(), ServoLimits(**FAST),
        ServoLimits(speed=1.1, acceleration=0.9, yaw_rate=1.5, steer_rate=1.2, steer_range=0.7, tiller_rate=1.4,
                    tiller_range=0.8, command_timeout=0.05, wheel_integral_time=0.0),
        ServoLimits(command_timeout=0.2, wheel_integral_time=0.03),
        ServoLimits(**FAST, command_timeout=0.3),
        ServoLimits(speed=1.7, steer_range=1.2, tiller_range=1.0))
"""Per-row limits of the batches: every limit acts in some row."""
CASES = {
    "one limits": dict(limits=ServoLimits()),
    "per-row limits": dict(limits=list(ROWS)),
    "measured": dict(limits=[dataclasses.replace(r, integrate_from="measured") for r in ROWS]),
    "no lag compensation": dict(limits=[dataclasses.replace(r, lag_compensation=False) for r in ROWS]),
    "per-row plants": dict(limits=list(ROWS), plants=True),
    "fast, one limits": dict(limits=ServoLimits(**FAST)),
}


def row_plants(vehicle: str, n: int) -> list:
    """n plants of ``vehicle`` differing in their lag, integral bound and lengths (use_plants)."""
    p, rng = PLANTS[vehicle], np.random.default_rng(5)
    out = []
    for i in range(n):
        s = rng.uniform(0.85, 1.15, 6)
        out.append(dataclasses.replace(
            p, lag=tuple(float(x) * s[0] for x in p.lag), wheel_integral_limit=p.wheel_integral_limit * s[1],
            wheel_radius=p.wheel_radius * s[2], track=p.track * s[3], wheelbase=p.wheelbase * s[4],
            front_track=p.front_track * s[5]) if i else p)
    return out


def commands(vehicle: str, n: int, periods: int, seed: int) -> np.ndarray:
    """(periods, n, m): piecewise-constant random commands (speeds up to ~4 m/s, rates up to ~8 rad/s,
    held 5-50 periods so the angles reach their ranges) plus noise, and NaN stretches (missing
    commands, some longer than the timeouts)."""
    m = get_model(vehicle).m
    rng = np.random.default_rng(seed)
    u = np.empty((periods, n, m))
    for i in range(n):
        k = 0
        while k < periods:
            hold = int(rng.integers(5, 50))
            u[k:k + hold, i] = rng.normal(0.0, [2.5] + [4.0] * (m - 1)) * rng.choice([0.3, 1.0, 2.0])
            k += hold
    u += rng.normal(0.0, 0.05, u.shape)
    for i in range(1, n):
        start = int(rng.integers(20, periods - 60))
        u[start:start + int(rng.integers(8, 60)), i] = np.nan
    return u


def states(vehicle: str, n: int, seed: int) -> np.ndarray:
    """(n, n_state) initial states, steering angles inside every row's range."""
    model = get_model(vehicle)
    q = np.random.default_rng(seed).uniform(-0.5, 0.5, (n, model.n))
    return q


def check_equal_flags(kernel, ref, k):
    assert np.array_equal(kernel.flags_array, ref.flags_array), f"flags differ in period {k}"
    assert all(np.array_equal(kernel.counts[f], ref.counts[f]) for f in kernel.all_limits), f"counts, period {k}"


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_kernels_agree_with_the_numpy_servo(vehicle, case):
    spec = CASES[case]
    limits = spec["limits"]
    n = len(limits) if isinstance(limits, list) else 4
    servo = make_servo(PLANTS[vehicle], limits)
    ref = servo_reference.make_servo(PLANTS[vehicle], limits)
    if spec.get("plants"):
        servo.use_plants(row_plants(vehicle, n))
        ref.use_plants(row_plants(vehicle, n))
    q0 = states(vehicle, n, 1)
    servo.reset(q0, DT)
    ref.reset(q0, DT)
    periods = 200
    u = commands(vehicle, n, periods, seed=len(case) + len(vehicle))
    rng = np.random.default_rng(3)
    model, drive = get_model(vehicle), PLANTS[vehicle].drive
    ctrl = np.zeros((n, PLANTS[vehicle].nu))
    for k in range(periods):
        q = q0 + rng.normal(0.0, 0.05, q0.shape)
        for a in model.steering_states:   # measured angles near the commanded ones
            q[:, model.index(a)] = servo.steering_command[a] + rng.normal(0.0, 0.03, n)
        wheels = ctrl[:, :len(drive)] + rng.normal(0.0, 0.3, (n, len(drive)))
        wheels[rng.random((n, len(drive))) < 0.05] = np.nan      # a missing encoder reading now and then
        ctrl = servo.command(k * DT, q, u[k], wheel_speeds=wheels)
        ctrl_ref = ref.command(k * DT, q, u[k], wheel_speeds=wheels)
        np.testing.assert_allclose(ctrl, ctrl_ref, rtol=1e-12, atol=1e-13, err_msg=f"ctrl, period {k}")
        np.testing.assert_allclose(servo.applied, ref.applied, rtol=1e-12, atol=1e-13, err_msg=f"applied, {k}")
        for a, val in ref.steering_command.items():
            np.testing.assert_allclose(servo.steering_command[a], val, rtol=1e-12, atol=1e-13, err_msg=f"{a}, {k}")
        check_equal_flags(servo, ref, k)
    if case in ("per-row limits", "per-row plants"):   # every limit acted in these batches
        missing = [f for f in servo.all_limits if servo.counts[f].sum() == 0]
        assert not missing, f"no row hit {missing}"


@pytest.mark.parametrize("measured", [False, True], ids=["commanded", "measured"])
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_batch_equals_each_row_alone_bit_for_bit(vehicle, measured):
    rows = [dataclasses.replace(r, integrate_from="measured" if measured else "commanded") for r in ROWS]
    n = len(rows)
    plants = row_plants(vehicle, n)
    batch = make_servo(PLANTS[vehicle], rows)
    batch.use_plants(plants)
    alone = [make_servo(plants[i], rows[i]) for i in range(n)]
    q0 = states(vehicle, n, 2)
    batch.reset(q0, DT)
    for i, s in enumerate(alone):
        s.reset(q0[i:i + 1], DT)
    u = commands(vehicle, n, 150, seed=9)
    rng = np.random.default_rng(4)
    drive = len(PLANTS[vehicle].drive)
    for k in range(150):
        q = q0 + rng.normal(0.0, 0.1, q0.shape)
        wheels = rng.normal(0.0, 10.0, (n, drive))
        wheels[rng.random((n, drive)) < 0.05] = np.nan
        ctrl = batch.command(k * DT, q, u[k], wheel_speeds=wheels)
        for i, s in enumerate(alone):
            c = s.command(k * DT, q[i:i + 1], u[k, i:i + 1], wheel_speeds=wheels[i:i + 1])
            assert np.array_equal(ctrl[i:i + 1], c), (k, i)
            assert np.array_equal(batch.applied[i:i + 1], s.applied), (k, i)
            assert np.array_equal(batch.flags_array[:, i:i + 1], s.flags_array), (k, i)
            assert all(np.array_equal(batch.steering_command[a][i:i + 1], v) for a, v in s.steering_command.items())
    for i, s in enumerate(alone):
        assert all(np.array_equal(batch.counts[f][i:i + 1], s.counts[f]) for f in s.all_limits)
    assert batch.counts["timeout"].sum() > 0 and batch.counts["speed"].sum() > 0


def test_outputs_are_new_arrays_every_period():
    servo = make_servo(PLANTS["firetruck"])
    servo.reset(np.zeros((2, 6)), DT)
    c1 = servo.command(0.0, np.zeros((2, 6)), np.full((2, 3), 5.0))
    kept = (c1.copy(), servo.applied.copy(), servo.flags_array.copy(), servo.counts["speed"].copy(),
            servo.steering_command["phi0"].copy())
    refs = (c1, servo.applied, servo.flags_array, servo.counts["speed"], servo.steering_command["phi0"])
    servo.command(DT, np.zeros((2, 6)), np.full((2, 3), -5.0))
    assert all(np.array_equal(a, b) for a, b in zip(kept, refs, strict=True))
    assert servo.steering_command["phi0"][0] != kept[4][0]


def test_clip_is_numpys():
    """The kernels' clip gives what np.clip gives, NaN and the sign of zero included, whatever the bounds."""
    values = [np.nan, -np.inf, -2.0, -1.0, -0.0, 0.0, 0.5, 1.0, 3.0, np.inf]
    for x, lo, hi in itertools.product(values, repeat=3):
        got, want = kernels.clip(x, lo, hi), float(np.clip(np.array([x]), lo, hi)[0])
        same = got == want and np.signbit(got) == np.signbit(want)
        assert (np.isnan(got) and np.isnan(want)) or same, (x, lo, hi)


def test_bad_wheel_speeds_and_measured_states_name_the_shape():
    servo = make_servo(PLANTS["car"], ServoLimits(integrate_from="measured"))
    servo.reset(np.zeros((2, 4)), DT)
    with pytest.raises(errors.BadShapeError, match=r"wheel_speeds for the car servo must have shape \(2, 2\)"):
        servo.command(0.0, np.zeros((2, 4)), np.zeros((2, 2)), wheel_speeds=np.zeros((2, 3)))
    with pytest.raises(errors.BadShapeError, match=r"q_measured for the car servo must have shape \(2, 4\)"):
        servo.command(0.0, np.zeros((2, 3)), np.zeros((2, 2)))
