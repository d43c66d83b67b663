"""The servo layer's per-period work as compiled kernels (``nh_mujoco.jit``), one row at a time.

:meth:`~nh_mujoco.servo.servos.Servo.command` makes one call per control period: to
:func:`diff_drive_period` (unicycle) or :func:`ackermann_period` (car, car_trailer, firetruck), which
loop over the rows of the batch in scalar code, so a row computes exactly what the same run alone
computes (the formulas are those of ``servos.py``'s module docstring). Per row, in this order (the
stages are the kernels below; those that take arrays loop over all rows, called once per period):

* :func:`resolve_timeouts`: a row whose command has a non-finite entry holds its last valid command;
  once that is older than ``command_timeout (1 + 1e-9)`` it is commanded zero (flag ``timeout``);
* :func:`speed_limit`: ``v`` (and the unicycle's ``omega``) clipped to ``+-speed`` and then moved from
  last period's value by at most ``acceleration * dt`` (flags: the clip, the rate limit acted; a
  command within the relative :data:`~nh_mujoco.servo.limits.SLACK` of its limit does not count);
* :func:`steer_ramp`: the angle command's ramp over the period, ``start`` = the command state (or the
  measured angle, ``integrate_from="measured"``) clipped to the range, ``end = start + dt rate`` with
  the rate clipped to its limit and ``end`` to the range; applied rate ``(end - start) / dt``; the
  front wheels get the Ackermann angles of both ends (:func:`~nh_mujoco.servo.geometry.ackermann_pair`:
  ``tan(phi_l,r) = l tan(phi) / (l -+ (ft/2) tan(phi))``), the firetruck's tiller its own ramp;
* :func:`wheel_scale`: the driven-wheel speeds, diff drive ``omega_l,r = (v -+ omega track/2) / r``,
  electronic differential ``omega_l,r = v (1 -+ kappa track/2) / r``, ``kappa = tan(phi_mid) / l``
  (:func:`~nh_mujoco.servo.geometry.differential_factors`, at the ramp's midpoint), scaled by one
  factor ``<= 1`` if the faster wheel exceeds the ctrlrange (flag ``wheel_speed``);
* :func:`wheel_integral`: the wheel loop's integral ``I + (dt / T_i) (w_cmd,prev - w_measured)``
  clipped to ``+-bound``; kept as it is for ``T_i = 0`` or a non-finite reading;
* :func:`ramp_ctrl`, :func:`wheel_ctrl` (in :func:`drive_ctrl`, with the integral): the ctrl, position
  servos ``(start + end) / 2 + lag (end - start) / dt``, wheels ``w + lag (w - w_prev) / dt + I``;
  then :func:`close_rows` clips each column to its ctrlrange (flag ``ctrlrange``: any column changed)
  and adds the flags to the counts.

The clips follow numpy's ``clip`` exactly (:func:`clip`: NaN and signed zeros included), so the kernels
compute what the numpy servo they replaced computed (kept as tests/servo_reference.py), except for
``tan`` / ``atan2``, which here are the C library's (``jit``'s module docstring): a few ulp.

The per-row numbers come in as arrays built once per reset: ``rows`` (:data:`LIMIT_ROWS` +
:data:`PLANT_ROWS`, N), ``lag`` (N, nu), ``ctrlrange`` (2, nu: low, high); the column indices as
``cols`` (int array, :data:`DIFF_COLS` / :data:`ACK_COLS`). Without wheel speeds (or without the
integral) ``speeds`` has no rows; ``q`` has rows only for ``integrate_from="measured"``.
"""

from __future__ import annotations

import math

from nh_mujoco.jit import kernel
from nh_mujoco.kinematics.base import Array, BoolArray, IntArray
from nh_mujoco.servo.geometry import ackermann_pair, differential_factors
from nh_mujoco.servo.limits import SLACK

LIMIT_ROWS = ("speed", "acceleration", "yaw_rate", "yaw_acceleration", "steer_range", "steer_rate",
              "tiller_range", "tiller_rate", "command_timeout", "wheel_integral_time")
"""The first rows of the per-run numbers ``rows`` (ServoLimits fields) ..."""
PLANT_ROWS = ("wheel_radius", "track", "wheelbase", "front_track", "wheel_integral_limit")
"""... then these (ServoPlant fields): ``rows[k, i]`` is run i's value of ``(LIMIT_ROWS + PLANT_ROWS)[k]``."""
(SPEED, ACCEL, YAW_RATE, YAW_ACCEL, STEER_RANGE, STEER_RATE, TILLER_RANGE, TILLER_RATE, TIMEOUT, TI,
 RADIUS, TRACK, WHEELBASE, FRONT_TRACK, BOUND) = range(15)
ACK_STATE = ("v", "phi", "phi1", "left", "right")
"""Columns of :func:`ackermann_period`'s ``state``: the speed, the angle commands (phi1: the tiller's,
unused for the car) and the Ackermann angles of the phi command (NaN: not computed yet), with which
the next ramp starts when it starts there (``integrate_from="commanded"``)."""
V, PHI, PHI1, LEFT, RIGHT = range(5)
DIFF_COLS = ("v", "omega", "wheel_left", "wheel_right")
"""``cols`` of :func:`diff_drive_period`: the inputs v, omega; the driven wheels' ctrl columns."""
ACK_COLS = ("v", "phi_rate", "phi1_rate", "q_phi", "q_phi1", "wheel_left", "wheel_right", "steer_left",
            "steer_right", "tiller")
"""``cols`` of :func:`ackermann_period`: inputs; measured angles in q; ctrl columns (-1: none)."""


# -- saturations --------------------------------------------------------------------------------------
@kernel
def clip(x: float, low: float, high: float) -> float:
    """numpy's ``clip`` exactly: ``min(max(x, low), high)``, where a NaN in either operand wins and
    of two equal operands (-0.0, 0.0) the first is kept (tests/test_servo_kernel.py checks it)."""
    y = x if math.isnan(x) else (low if (math.isnan(low) or x < low) else x)
    return y if math.isnan(y) else (high if (math.isnan(high) or high < y) else y)


@kernel
def limited(x: float, bound: float) -> tuple[float, bool]:
    """``x`` clipped to ``[-bound, bound]`` and whether that acted (beyond the slack)."""
    return clip(x, -bound, bound), abs(x) > bound * (1.0 + SLACK)


@kernel
def rate_limited(prev: float, target: float, step: float) -> tuple[float, bool]:
    """``target`` moved to within ``step`` of ``prev`` and whether that held it back."""
    return clip(target, prev - step, prev + step), abs(target - prev) > step * (1.0 + SLACK)


# -- stages -------------------------------------------------------------------------------------------
@kernel
def resolve_timeouts(t: float, u: Array, last_u: Array, t_valid: Array, rows: Array, timed_out: BoolArray) -> None:
    """Every row: a finite command becomes the last valid one (at ``t``); ``timed_out[i]``: row i's
    last valid command is older than its timeout."""
    for i in range(u.shape[0]):
        valid = True
        for j in range(u.shape[1]):
            valid = valid and math.isfinite(u[i, j])
        if valid:
            for j in range(u.shape[1]):
                last_u[i, j] = u[i, j]
            t_valid[i] = t
        since: float = t - t_valid[i]
        timed_out[i] = since > rows[TIMEOUT, i] * (1.0 + 1e-9)   # 0 > timeout: False for a valid row


@kernel
def command_of(last_u: Array, i: int, j: int, timed_out: bool) -> float:
    """Input ``j`` of row ``i`` to limit: the last valid command, or 0 once timed out."""
    return 0.0 if timed_out else last_u[i, j]


@kernel
def speed_limit(command: float, prev: float, bound: float, rate: float, dt: float) -> tuple[float, bool, bool]:
    """(speed, clipped to ``bound``, held back by ``rate``) of one speed-like input."""
    target, over = limited(command, bound)
    out, held = rate_limited(prev, target, rate * dt)
    return out, over, held


@kernel
def steer_ramp(rate_command: float, current: float, rate_bound: float, range_bound: float,
               dt: float) -> tuple[float, float, float, bool, bool]:
    """(start, end, applied rate, rate limited, range limited) of one angle command's ramp."""
    rate, rate_over = limited(rate_command, rate_bound)
    start = clip(current, -range_bound, range_bound)
    end, range_over = limited(start + dt * rate, range_bound)
    return start, end, (end - start) / dt, rate_over, range_over


@kernel
def wheel_scale(left: float, right: float, wheel_max: float) -> tuple[float, bool]:
    """(factor <= 1 bringing both wheel speeds within ``wheel_max``, whether it is < 1)."""
    a, b = abs(left), abs(right)
    peak = a if (math.isnan(a) or a >= b) else b   # numpy's maximum
    over = peak > wheel_max
    return (wheel_max / peak if over else 1.0), over


@kernel
def wheel_integral(integral: float, prev: float, speed: float, ti: float, bound: float, dt: float) -> float:
    """The wheel loop's integral after one period (kept for ``ti == 0`` or a non-finite reading)."""
    err = prev - speed
    if not (ti > 0.0 and math.isfinite(err)):
        return integral
    return clip(integral + dt / ti * err, -bound, bound)


@kernel
def wheel_ctrl(wheel: float, prev: float, lag: float, integral: float, dt: float) -> float:
    """ctrl of a driven wheel: its speed, the acceleration lead and the integral."""
    return wheel + lag * (wheel - prev) / dt + integral


@kernel
def ramp_ctrl(start: float, end: float, lag: float, dt: float) -> float:
    """ctrl of a position servo: its ramp's midpoint plus the rate feed-forward."""
    return 0.5 * (start + end) + lag * (end - start) / dt


# -- the period's common tail: all rows ------------------------------------------------------------------
@kernel
def drive_ctrl(speeds: Array, rows: Array, lag: Array, cols: IntArray, dt: float, wheel_prev: Array,
               integral: Array, ctrl: Array) -> None:
    """The driven wheels' ctrl columns ``cols`` (left, right), which hold the wheels' speeds on entry:
    the integral from last period's speeds (``speeds``: no rows: none), the ctrl, the new previous speeds."""
    for i in range(ctrl.shape[0]):
        for k in range(2):
            wheel = ctrl[i, cols[k]]
            if speeds.shape[0] > 0:
                integral[i, k] = wheel_integral(integral[i, k], wheel_prev[i, k], speeds[i, k], rows[TI, i],
                                                rows[BOUND, i], dt)
            ctrl[i, cols[k]] = wheel_ctrl(wheel, wheel_prev[i, k], lag[i, cols[k]], integral[i, k], dt)
            wheel_prev[i, k] = wheel


@kernel
def close_rows(ctrl: Array, ctrlrange: Array, flags: BoolArray, counts_prev: IntArray, counts: IntArray) -> None:
    """Clip every ctrl column to its ctrlrange (flag ``ctrlrange``, row -2 of ``flags``: any column
    changed, a NaN too) and add the flags to the counts."""
    n = flags.shape[0]
    for i in range(ctrl.shape[0]):
        changed = False
        for c in range(ctrl.shape[1]):
            x = ctrl[i, c]
            ctrl[i, c] = clip(x, ctrlrange[0, c], ctrlrange[1, c])
            changed = changed or ctrl[i, c] != x
        flags[n - 2, i] = changed
        for k in range(n):
            counts[k, i] = counts_prev[k, i] + flags[k, i]


# -- the periods --------------------------------------------------------------------------------------
@kernel
def diff_drive_period(t: float, dt: float, u: Array, speeds: Array, rows: Array, lag: Array, ctrlrange: Array,
                      wheel_max: float, cols: IntArray, last_u: Array, t_valid: Array, state: Array,
                      wheel_prev: Array, integral: Array, ctrl: Array, applied: Array, flags: BoolArray,
                      counts_prev: IntArray, counts: IntArray) -> None:
    """One period of the unicycle's servo; ``state`` (N, 2) is (v, omega), updated in place; flags
    rows: speed, acceleration, yaw_rate, yaw_acceleration, wheel_speed, ctrlrange, timeout."""
    iv, iw = cols[0], cols[1]
    timed_out = flags[flags.shape[0] - 1]
    resolve_timeouts(t, u, last_u, t_valid, rows, timed_out)
    for i in range(u.shape[0]):
        v, flags[0, i], flags[1, i] = speed_limit(command_of(last_u, i, iv, timed_out[i]), state[i, 0],
                                                  rows[SPEED, i], rows[ACCEL, i], dt)
        w, flags[2, i], flags[3, i] = speed_limit(command_of(last_u, i, iw, timed_out[i]), state[i, 1],
                                                  rows[YAW_RATE, i], rows[YAW_ACCEL, i], dt)
        track, r = rows[TRACK, i], rows[RADIUS, i]
        scale, flags[4, i] = wheel_scale((v - 0.5 * w * track) / r, (v + 0.5 * w * track) / r, wheel_max)
        v, w = v * scale, w * scale
        state[i, 0], state[i, 1] = v, w
        for j in range(applied.shape[1]):
            applied[i, j] = 0.0
        applied[i, iv], applied[i, iw] = v, w
        for c in range(ctrl.shape[1]):
            ctrl[i, c] = 0.0
        ctrl[i, cols[2]], ctrl[i, cols[3]] = (v - 0.5 * w * track) / r, (v + 0.5 * w * track) / r   # -> drive_ctrl
    drive_ctrl(speeds, rows, lag, cols[2:4], dt, wheel_prev, integral, ctrl)
    close_rows(ctrl, ctrlrange, flags, counts_prev, counts)


@kernel
def ackermann_period(t: float, dt: float, u: Array, q: Array, speeds: Array, rows: Array, lag: Array,
                     ctrlrange: Array, wheel_max: float, cols: IntArray, last_u: Array, t_valid: Array,
                     state: Array, wheel_prev: Array, integral: Array, ctrl: Array, applied: Array,
                     flags: BoolArray, counts_prev: IntArray, counts: IntArray) -> None:
    """One period of the car's (and, with a tiller column in ``cols``, the firetruck's) servo;
    ``state`` (N, :data:`ACK_STATE`) updated in place; flags rows: speed, acceleration, steer_rate,
    steer_range[, tiller_rate, tiller_range], wheel_speed, ctrlrange, timeout."""
    iv, irate, irate1, qphi, qphi1 = cols[0], cols[1], cols[2], cols[3], cols[4]
    csl, csr, ct = cols[7], cols[8], cols[9]
    measured, ws = q.shape[0] > 0, flags.shape[0] - 3
    timed_out = flags[flags.shape[0] - 1]
    resolve_timeouts(t, u, last_u, t_valid, rows, timed_out)
    for i in range(u.shape[0]):
        v, flags[0, i], flags[1, i] = speed_limit(command_of(last_u, i, iv, timed_out[i]), state[i, V],
                                                  rows[SPEED, i], rows[ACCEL, i], dt)
        for j in range(applied.shape[1]):
            applied[i, j] = 0.0
        for c in range(ctrl.shape[1]):
            ctrl[i, c] = 0.0
        start, end, applied[i, irate], flags[2, i], flags[3, i] = steer_ramp(
            command_of(last_u, i, irate, timed_out[i]), q[i, qphi] if measured else state[i, PHI], rows[STEER_RATE, i],
            rows[STEER_RANGE, i], dt)
        wb, ft = rows[WHEELBASE, i], rows[FRONT_TRACK, i]
        if measured or math.isnan(state[i, LEFT]):
            ls, rs = ackermann_pair(start, wb, ft)
        else:   # the ramp starts where the last one ended (start is that end: in range, clipped to itself)
            ls, rs = state[i, LEFT], state[i, RIGHT]
        le, re = ackermann_pair(end, wb, ft)
        state[i, PHI], state[i, LEFT], state[i, RIGHT] = end, le, re
        ctrl[i, csl], ctrl[i, csr] = ramp_ctrl(ls, le, lag[i, csl], dt), ramp_ctrl(rs, re, lag[i, csr], dt)
        fl, fr = differential_factors(0.5 * (start + end), wb, rows[TRACK, i])
        r = rows[RADIUS, i]
        scale, flags[ws, i] = wheel_scale(v * fl / r, v * fr / r, wheel_max)
        v = v * scale
        state[i, V] = v
        applied[i, iv] = v
        if ct >= 0:   # the firetruck's tiller
            start1, end1, applied[i, irate1], flags[4, i], flags[5, i] = steer_ramp(
                command_of(last_u, i, irate1, timed_out[i]), q[i, qphi1] if measured else state[i, PHI1],
                rows[TILLER_RATE, i], rows[TILLER_RANGE, i], dt)
            state[i, PHI1] = end1
            ctrl[i, ct] = ramp_ctrl(start1, end1, lag[i, ct], dt)
        ctrl[i, cols[5]], ctrl[i, cols[6]] = v * fl / r, v * fr / r   # the wheel speeds -> drive_ctrl
    drive_ctrl(speeds, rows, lag, cols[5:7], dt, wheel_prev, integral, ctrl)
    close_rows(ctrl, ctrlrange, flags, counts_prev, counts)
