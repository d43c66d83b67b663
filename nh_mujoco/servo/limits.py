"""Limits of the servo layer, per run of a batch (the saturations that count every time they act are
the compiled kernels of ``nh_mujoco.servo.kernels``)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from nh_mujoco import errors
from nh_mujoco.kinematics.base import Array


@dataclasses.dataclass(frozen=True)
class ServoLimits:
    """Limits and settings of the servo layer (SI units). Defaults fit the MJCF models of ``models/``.

    Attributes:
      speed: |v| limit [m/s], default 2.0. The wheel servos' ctrlrange is +-20 rad/s = 3 m/s of rim
        speed; with the electronic differential the outer rear wheel of the car turns at
        v (1 + tan(1.0) * 0.3) / 0.15 = 19.6 rad/s at v = 2 and full lock, and the unicycle's outer
        wheel at (2 + 4 * 0.25) / 0.15 = 20 rad/s at v = 2 and the default yaw rate: so at the
        defaults no wheel command ever reaches the ctrlrange. 2 m/s is also the top speed of
        1 m-class field robots (e.g. Clearpath Jackal).
      acceleration: |dv/dt| limit [m/s^2], default 2.0. The torque limits allow 2 * 12 / 0.15 / 30 =
        5.3 m/s^2 (car), 3.9 (car_trailer, 41 kg), 5.5 (unicycle, 2 * 5 N m, 12.2 kg); traction on
        the driven wheels at mu = 1 is ~4.7 m/s^2 (car). 2 m/s^2 keeps a factor >= 2 from both, so
        the wheels roll instead of slipping and hopping (models/README.md); at low mu (0.3: 1.4
        m/s^2 of traction) they slip, and the run shows it.
      yaw_rate: |omega| limit of the unicycle [rad/s], default 4.0 (see ``speed``).
      yaw_acceleration: |d omega/dt| limit of the unicycle [rad/s^2], default 8.0: 2 m/s^2 at the rim
        of a wheel 0.25 m from the axle centre, as ``acceleration``.
      steer_range: |phi| limit of the bicycle steering angle [rad], default 1.0: the inner Ackermann
        angle at phi = 1.0 is 1.24 rad, inside the steering servos' ctrlrange (1.25) and joint range
        (1.3) (models/car/README.md).
      steer_rate: |phi_rate| limit [rad/s], default 3.0: lock to lock (2 rad) in 0.67 s, a fast
        electric steering actuator; the position servos (~60 rad/s natural frequency) follow it
        with the lag compensation.
      tiller_range: |phi1| limit of the firetruck's tiller [rad], default 1.15: the tiller servo's
        ctrlrange 1.25 minus the lag-compensation headroom at full rate (0.034 s * 3 rad/s = 0.1).
      tiller_rate: |phi1_rate| limit [rad/s], default 3.0, as ``steer_rate``.
      command_timeout: a row whose command is missing (non-finite) holds the last valid command for
        this long [s], then the servo brings v (and omega) to 0 at the acceleration limits and holds
        the steering; default 0.5 s (ros2 diff_drive_controller's ``cmd_vel_timeout``).
      integrate_from: ``"commanded"`` (default) or ``"measured"``: what the steering-angle command
        integrates the commanded rate from. ``commanded``: the servo's own command state
        phi_c(k+1) = phi_c(k) + dt * rate, reset from q0: the steering angle is then exactly the
        integral the kinematic model assumes, the position servo tracks it with a bounded error, and
        sensor noise or latency on the measured angle does not enter the command. ``measured``:
        phi_c(k+1) = phi_measured(k) + dt * rate; no drift between command and wheels, but the
        servo lag and the measurement noise enter every period.
      lag_compensation: add each servo's lag times the commanded rate of its set-point (a velocity
        feed-forward of the steering ramp, an acceleration lead on the wheels), so that the
        servos track ramps without the kv/kp = 33 ms (steering) / J/kv = 5-13 ms (wheels) lag.
        Default True.
      wheel_integral_time: integral time T_i [s] of the wheel-speed loop (integral term
        (1/T_i) * integral of (commanded - measured wheel speed), bounded by the torque limit over
        kv), used when the measured wheel speeds are given to ``command``; 0 turns it off. Default
        0.1 s: ten times the slowest wheel servo's time constant J/kv (13 ms) and ten control periods
        at dt = 0.01, so the loop stays a slow trim on the proportional servo.
    """

    speed: float = 2.0
    acceleration: float = 2.0
    yaw_rate: float = 4.0
    yaw_acceleration: float = 8.0
    steer_range: float = 1.0
    steer_rate: float = 3.0
    tiller_range: float = 1.15
    tiller_rate: float = 3.0
    command_timeout: float = 0.5
    integrate_from: str = "commanded"
    lag_compensation: bool = True
    wheel_integral_time: float = 0.1

    def validate(self) -> None:
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if f.type in ("float", float):
                if not (isinstance(val, (int, float)) and not isinstance(val, bool) and math.isfinite(val)):
                    raise errors.NonFiniteError(f"servo limit {f.name!r} must be a finite number, got {val!r}")
                if not (val > 0 or (f.name == "wheel_integral_time" and val == 0)):
                    raise errors.BadParameterError(
                        f"servo limit {f.name!r} must be > 0"
                        f"{' (or 0: off)' if f.name == 'wheel_integral_time' else ''}, got {val!r}")
        for name in ("steer_range", "tiller_range"):
            if not getattr(self, name) < math.pi / 2:
                raise errors.BadParameterError(
                    f"servo limit {name!r} must be < pi/2 (tan and sec of the angle are singular there), "
                    f"got {getattr(self, name)!r}")
        if self.integrate_from not in ("commanded", "measured"):
            raise errors.BadParameterError(
                f"servo setting 'integrate_from' must be 'commanded' or 'measured', got {self.integrate_from!r}")
        if not isinstance(self.lag_compensation, bool):
            raise errors.BadParameterError(
                f"servo setting 'lag_compensation' must be True or False, got {self.lag_compensation!r}")


NUMERIC_LIMITS = tuple(f.name for f in dataclasses.fields(ServoLimits) if f.type in ("float", float))
"""The ServoLimits fields that may differ from row to row of a batch (the others choose code paths)."""


@dataclasses.dataclass(frozen=True)
class RowLimits:
    """The servo limits of each row of a batch: one :class:`ServoLimits` per row (or one for all).

    ``value(name)`` is the limit as a float where every row has the same value (the arithmetic of a
    single run) or as an ``(N,)`` array; so a row of a batch is limited exactly as the same run alone."""

    rows: tuple[ServoLimits, ...]
    values: dict[str, float | Array]

    @property
    def first(self) -> ServoLimits:
        return self.rows[0]

    def value(self, name: str) -> float | Array:
        return self.values[name]

    def check_rows(self, n: int) -> None:
        if len(self.rows) > 1 and len(self.rows) != n:
            raise errors.BadShapeError(f"{len(self.rows)} rows of servo limits for a batch of {n} runs")


def row_limits(limits: ServoLimits | Sequence[ServoLimits] | None) -> RowLimits:
    """:class:`RowLimits` of one ``ServoLimits`` (or None: the defaults) or of one per row, each
    validated; rows may differ only in the numeric limits."""
    rows = (ServoLimits() if limits is None else limits,) if not isinstance(limits, Sequence) else tuple(limits)
    if not rows:
        raise errors.BadShapeError("no servo limits given (an empty sequence)")
    for lim in rows:
        if not isinstance(lim, ServoLimits):
            raise errors.BadParameterError(f"servo limits must be ServoLimits, got {lim!r}")
        lim.validate()
    for f in dataclasses.fields(ServoLimits):
        if f.name not in NUMERIC_LIMITS and len({getattr(r, f.name) for r in rows}) > 1:
            raise errors.BadParameterError(f"servo setting {f.name!r} must be the same for every row of a batch "
                                           f"(it chooses the servo's code path); got "
                                           f"{sorted({str(getattr(r, f.name)) for r in rows})}")
    values: dict[str, float | Array] = {}
    for name in NUMERIC_LIMITS:
        col = [float(getattr(r, name)) for r in rows]
        values[name] = col[0] if len(set(col)) == 1 else np.asarray(col, dtype=float)
    return RowLimits(rows, values)


SLACK = 1e-12
"""Relative slack below which a limit is not counted as active (a command exactly at its limit is not
saturated; rounding of dt * rate must not count either); the servo's kernels
(``nh_mujoco.servo.kernels``) apply it."""
