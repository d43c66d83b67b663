"""Test-only reference: the numpy servo layer as it was before the compiled kernels (main's
``nh_mujoco/servo/servos.py`` at the time the kernels replaced it, with the numpy angle maps and
saturations it used from ``geometry.py`` / ``limits.py`` copied in), so tests/test_servo_kernel.py can
check the kernels against the formulas they replace. Elementwise numpy only (``np.tan``,
``np.arctan2``: numpy's SIMD versions, which may differ from the C library's in the last bits).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import Array, BoolArray, IntArray
from nh_mujoco.servo.geometry import ServoPlant
from nh_mujoco.servo.limits import ServoLimits, row_limits

# -- copied from limits.py (before the kernels) ------------------------------------------------------
_SLACK = 1e-12


def clip(x: Array, bound: float | Array) -> tuple[Array, BoolArray]:
    """``x`` clipped to ``[-bound, bound]`` and the mask of rows the clip changed."""
    out = x.clip(-bound, bound)
    return out, np.abs(x) > bound * (1.0 + _SLACK)


def rate_limit(prev: Array, target: Array, step: float | Array) -> tuple[Array, BoolArray]:
    """Move from ``prev`` towards ``target`` by at most ``step``; the mask of rows where it held back."""
    out = target.clip(prev - step, prev + step)
    return out, np.abs(target - prev) > step * (1.0 + _SLACK)


def clip_range(x: Array, low: Array, high: Array) -> tuple[Array, BoolArray]:
    """``x`` (N, k) clipped column-wise to ``[low, high]`` (k,); the mask (N,) of rows with any clip."""
    out = x.clip(low, high)
    return out, (out != x).any(axis=1)


# -- copied from geometry.py (before the kernels: numpy) ----------------------------------------------
def ackermann_angles(phi: Array, wheelbase: float | Array, front_track: float | Array) -> tuple[Array, Array]:
    phi = np.asarray(phi, dtype=float)
    s, c, h = np.sin(phi), np.cos(phi), 0.5 * front_track
    return np.arctan2(wheelbase * s, wheelbase * c - h * s), np.arctan2(wheelbase * s, wheelbase * c + h * s)


def diff_drive_wheel_speeds(v: Array, omega: Array, track: float | Array,
                            radius: float | Array) -> tuple[Array, Array]:
    return (v - 0.5 * omega * track) / radius, (v + 0.5 * omega * track) / radius


# -- main's servos.py from here on ---------------------------------------------------------------------

Ramps = dict[str, tuple[Array, Array]]
"""{position-servo actuator: (start, end) of its ramp over the period}."""

GEOMETRY = ("wheel_radius", "track", "wheelbase", "front_track")
"""The :class:`ServoPlant` lengths the servo computes with; per row in a batch of vehicles whose true
geometry differs (:meth:`Servo.use_plants`)."""


@dataclasses.dataclass(frozen=True)
class RowGeometry:
    """The servo's lengths [m]: each a float (every row the same: the arithmetic of a single run) or an
    (N,) array (row i's value), so that a row computes exactly what the servo of its own plant does."""

    wheel_radius: float | Array
    track: float | Array
    wheelbase: float | Array
    front_track: float | Array

    @classmethod
    def of(cls, plants: Sequence[ServoPlant]) -> RowGeometry:
        values: dict[str, float | Array] = {}
        for name in GEOMETRY:
            col = [float(getattr(p, name)) for p in plants]
            values[name] = col[0] if len(set(col)) == 1 else np.asarray(col, dtype=float)
        return cls(**values)


def _as_2d_float(x: ArrayLike) -> Array:
    """``x`` as a 2-D float array; an array that already is one is returned as it is (no copy)."""
    if isinstance(x, np.ndarray) and x.ndim == 2 and x.dtype == np.float64:
        return x
    return np.atleast_2d(np.asarray(x, dtype=float))


def _differential_factors(phi: Array, wheelbase: float | Array, track: float | Array) -> tuple[Array, Array]:
    """``(1 -+ kappa track/2)`` of :func:`~nh_mujoco.servo.geometry.differential_wheel_speeds`, the
    same operations in the same order, so that ``v * f / r`` equals its result bit for bit."""
    kappa = np.tan(phi) / wheelbase
    return 1.0 - 0.5 * kappa * track, 1.0 + 0.5 * kappa * track


class Servo:
    """Base class: limits, counters, command timeout, lag compensation and ctrl assembly.

    Subclasses set ``vehicles`` and ``limit_names`` and implement :meth:`_reset_state` and
    :meth:`_limit`, which turns the (timeout-resolved) kinematic command into the applied command,
    the driven-wheel speeds and the position-servo ramps of this period.
    """

    vehicles: ClassVar[tuple[str, ...]] = ()
    limit_names: ClassVar[tuple[str, ...]] = ()
    _common: ClassVar[tuple[str, ...]] = ("wheel_speed", "ctrlrange", "timeout")

    def __init__(self, plant: ServoPlant, limits: ServoLimits | Sequence[ServoLimits] | None = None):
        if plant.vehicle not in self.vehicles:
            raise errors.UnknownNameError(
                f"{type(self).__name__} drives {', '.join(self.vehicles)}, not {plant.vehicle!r}")
        self.plant = plant
        self.geo = RowGeometry.of([plant])
        self.row_limits = row_limits(limits)
        self.limits = self.row_limits.first
        self.model = get_model(plant.vehicle)
        self._low = np.asarray(plant.ctrl_low, dtype=float)
        self._high = np.asarray(plant.ctrl_high, dtype=float)
        # (nu,), or (N, nu) per run after use_plants; likewise the wheel integral's bound
        self._lag = np.asarray(plant.lag, dtype=float) if self.limits.lag_compensation else np.zeros(plant.nu)
        self._integral_limit: float | Array = plant.wheel_integral_limit
        self._drive = [plant.index(a) for a in plant.drive]
        self._columns = {a: plant.index(a) for a in plant.actuators}
        # fastest wheel command that stays inside every driven wheel's ctrlrange, both directions
        self._wheel_max = float(min(np.min(-self._low[self._drive]), np.min(self._high[self._drive])))
        self.dt: float | None = None
        self.applied: Array | None = None
        self._flags: BoolArray | None = None    # (L, N) bool, rows in all_limits order
        self._counts: IntArray | None = None   # (L, N) int, a new array every period

    @property
    def flags(self) -> dict[str, BoolArray]:
        """{limit: (N,) bool}: where each limit acted in the last period ({} before reset)."""
        if self._flags is None:
            return {}
        return dict(zip(self.all_limits, self._flags, strict=False))

    @property
    def flags_array(self) -> BoolArray | None:
        """The flags of the last period as one (L, N) bool array, rows in :attr:`all_limits` order."""
        return self._flags

    @property
    def counts(self) -> dict[str, IntArray]:
        """{limit: (N,) int}: in how many periods each limit acted since reset ({} before reset)."""
        if self._counts is None:
            return {}
        return dict(zip(self.all_limits, self._counts, strict=False))

    @property
    def steering_command(self) -> dict[str, Array]:
        """The angle-command state(s) {state name: (N,)} at the end of the last period ({} if none)."""
        return {}

    @property
    def all_limits(self) -> tuple[str, ...]:
        """Every counted limit of this servo, in report order."""
        return self.limit_names + self._common

    # -- public -------------------------------------------------------------------------------
    def use_plants(self, plants: Sequence[ServoPlant]) -> None:
        """Run i uses the lag, the wheel-integral bound and the lengths (:data:`GEOMETRY`) of
        ``plants[i]`` (one per run of the next :meth:`reset`): runs of one batch on models that differ
        in masses, gains, force limits or their true geometry. The actuators and ctrl ranges must be
        those of :attr:`plant`.  Each run computes exactly what a servo of its own plant computes (the
        same operations, elementwise)."""
        for i, p in enumerate(plants):
            if dataclasses.replace(p, lag=self.plant.lag, wheel_integral_limit=self.plant.wheel_integral_limit,
                                   **{name: getattr(self.plant, name) for name in GEOMETRY}) != self.plant:
                raise errors.BadParameterError(
                    f"servo plant {i} differs from the servo's in more than its lag, wheel integral limit and "
                    f"lengths (actuators or ctrl ranges): {p} vs {self.plant}")
        self.geo = RowGeometry.of(plants)
        lag = np.array([p.lag for p in plants], dtype=float)
        self._lag = lag if self.limits.lag_compensation else np.zeros_like(lag)
        self._integral_limit = np.array([[p.wheel_integral_limit] for p in plants], dtype=float)

    def reset(self, q0: Array, dt: float, t0: float = 0.0) -> None:
        """Start N runs at rest in kinematic states ``q0`` (N, n) with control period ``dt`` [s]."""
        q0 = np.atleast_2d(np.asarray(q0, dtype=float))
        if q0.shape[1] != self.model.n:
            raise errors.BadShapeError(f"q0 for the {self.model.name} servo must have {self.model.n} values "
                                       f"({', '.join(self.model.state_names)}), got shape {q0.shape}")
        if not dt > 0:
            raise errors.BadParameterError(f"servo dt must be > 0, got {dt!r}")
        n = len(q0)
        self.row_limits.check_rows(n)
        self.dt = float(dt)
        self._last_u = np.zeros((n, self.model.m))
        self._t_valid = np.full(n, float(t0))
        self._wheel_prev = np.zeros((n, len(self._drive)))
        self._integral = np.zeros((n, len(self._drive)))
        self.applied = np.zeros((n, self.model.m))
        self._counts = np.zeros((len(self.all_limits), n), dtype=int)
        self._flags = np.zeros((len(self.all_limits), n), dtype=bool)
        self._no_timeout = np.zeros(n, dtype=bool)
        ti = self.row_limits.value("wheel_integral_time")
        self._integral_on = bool(np.any(np.asarray(ti) > 0))
        self._reset_state(q0)

    def hold(self, q: Array, clip: bool = True) -> Array:
        """ctrl (N, nu) holding a vehicle at rest in kinematic states ``q``: wheels stopped, steering at
        its Ackermann angles (used to settle the initial state); changes no servo state. ``clip=False``
        returns the angles unclipped, to check that ``q`` is inside the ctrlrange."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        ctrl = np.zeros((len(q), self.plant.nu))
        for name, angle in self._hold_angles(q).items():
            ctrl[:, self.plant.index(name)] = angle
        return np.clip(ctrl, self._low, self._high) if clip else ctrl

    def command(self, t: float, q_measured: Array, u: Array,
                wheel_speeds: Array | None = None) -> Array:
        """ctrl (N, nu) to hold over ``[t, t + dt)`` for kinematic command ``u`` (N, m).

        ``wheel_speeds`` (N, n_drive): measured driven-wheel speeds [rad/s] (left, right), for the
        wheel loop's integral action; None leaves the wheels on MuJoCo's proportional servo alone.

        Rows of ``u`` with a non-finite entry are a missing command: the last valid command is held
        for ``command_timeout`` seconds, then v (omega) is brought to zero at the acceleration limits
        and the steering held. Sets :attr:`applied` (N, m), :attr:`flags` {limit: (N,) bool} of this
        period, and adds them to :attr:`counts`.
        """
        if self.dt is None or self._counts is None:   # reset() sets both
            raise RuntimeError("call reset(q0, dt) before command()")
        q = _as_2d_float(q_measured)
        u = _as_2d_float(u)
        if u.shape != self._last_u.shape:
            raise errors.BadShapeError(f"u for the {self.model.name} servo must have shape {self._last_u.shape} "
                                       f"({', '.join(self.model.input_names)}), got {u.shape}")
        u_eff, timed_out = self._resolve_timeout(float(t), u)
        flags: dict[str, BoolArray] = {"timeout": timed_out}
        applied, wheels, ramps = self._limit(q, u_eff, flags)
        if wheel_speeds is not None and self._integral_on:
            self._integrate_wheels(_as_2d_float(wheel_speeds))
        ctrl = self._controls(wheels, ramps)
        ctrl, flags["ctrlrange"] = clip_range(ctrl, self._low, self._high)
        self._wheel_prev = wheels
        self.applied = applied
        self._flags = np.empty((len(self.all_limits), len(u)), dtype=bool)   # new each period: flags are kept
        for c, k in enumerate(self.all_limits):
            self._flags[c] = flags[k]
        self._counts = self._counts + self._flags
        return ctrl

    def _resolve_timeout(self, t: float, u: Array) -> tuple[Array, BoolArray]:
        """(the command to limit, the mask of timed-out rows): the rows of ``u`` that are finite
        become the last valid command; a row whose last valid command is older than
        ``command_timeout`` is commanded zero."""
        valid: BoolArray = np.asarray(np.isfinite(u).all(axis=1))
        if valid.all():   # the usual period: every row commanded, none timed out
            self._last_u = u.copy()
            self._t_valid = np.full(len(u), t)
            return self._last_u, self._no_timeout
        self._last_u = np.where(valid[:, None], u, self._last_u)
        self._t_valid = np.where(valid, t, self._t_valid)
        timed_out: BoolArray = np.asarray((t - self._t_valid) > self.row_limits.value("command_timeout") * (1.0 + 1e-9))
        return np.where(timed_out[:, None], 0.0, self._last_u), timed_out

    def _integrate_wheels(self, wheel_speeds: Array) -> None:
        """The wheel loop's integral, from the speed error of the period just ended against the speed
        commanded over it; a missing (non-finite) reading leaves it as it is, as does a row with the
        loop off."""
        assert self.dt is not None, "command() checks that reset() set dt"
        err = self._wheel_prev - wheel_speeds
        bound, ti = self._integral_limit, self.row_limits.value("wheel_integral_time")
        keep = np.isfinite(err)
        if isinstance(ti, float):
            gain: float | Array = self.dt / ti
        else:
            gain = np.divide(self.dt, ti, out=np.zeros_like(ti), where=ti > 0)[:, None]
            keep &= np.asarray(ti > 0)[:, None]
        self._integral = np.where(keep, (self._integral + gain * err).clip(-bound, bound), self._integral)

    def _controls(self, wheels: Array, ramps: Ramps) -> Array:
        """ctrl (N, nu) before the ctrlrange clip: the driven wheels' speeds (+ acceleration lead and
        the integral), the position servos' ramp midpoints (+ rate feed-forward)."""
        assert self.dt is not None, "command() checks that reset() set dt"
        dt, drive = self.dt, self._drive
        ctrl = np.zeros((len(wheels), self.plant.nu))
        ctrl[:, drive] = wheels + self._lag[..., drive] * (wheels - self._wheel_prev) / dt + self._integral
        for name, (start, end) in ramps.items():
            col = self._columns[name]
            ctrl[:, col] = 0.5 * (start + end) + self._lag[..., col] * (end - start) / dt
        return ctrl

    # -- shared pieces for the subclasses ----------------------------------------------------------
    def _speed(self, u_v: Array, prev: Array, flags: dict[str, BoolArray], limit: str, accel: str,
               bound: float | Array, rate: float | Array) -> Array:
        assert self.dt is not None, "command() checks that reset() set dt"
        target, flags[limit] = clip(u_v, bound)
        out, flags[accel] = rate_limit(prev, target, rate * self.dt)
        return out

    def _wheel_scale(self, wl: Array, wr: Array, flags: dict[str, BoolArray]) -> Array:
        """Factor (N,) <= 1 that brings both driven-wheel speeds inside the ctrlrange (keeps the curvature)."""
        peak = np.maximum(np.abs(wl), np.abs(wr))
        over = peak > self._wheel_max
        flags["wheel_speed"] = over
        return np.where(over, self._wheel_max / np.where(over, peak, 1.0), 1.0)

    # -- subclass interface ---------------------------------------------------------------------
    def _reset_state(self, q0: Array) -> None:
        raise NotImplementedError

    def _hold_angles(self, q: Array) -> dict[str, Array]:
        return {}

    def _limit(self, q: Array, u: Array, flags: dict[str, BoolArray]) -> tuple[Array, Array, Ramps]:
        """(applied command (N, m), driven-wheel speeds (N, n_drive), position-servo ramps)."""
        raise NotImplementedError


class DiffDriveServo(Servo):
    """Unicycle (differential drive): (v, omega) -> wheel speeds by the diff-drive inverse kinematics.

    Limits: ``speed`` and ``acceleration`` on v, ``yaw_rate`` and ``yaw_acceleration`` on omega, then
    both scaled by one factor if a wheel would exceed its ctrlrange (``wheel_speed``: the path
    curvature omega / v is kept, as MuJoCo's per-wheel clipping would not).
    """

    vehicles: ClassVar[tuple[str, ...]] = ("unicycle",)
    limit_names: ClassVar[tuple[str, ...]] = ("speed", "acceleration", "yaw_rate", "yaw_acceleration")

    def _reset_state(self, q0: Array) -> None:
        self._v = np.zeros(len(q0))
        self._w = np.zeros(len(q0))

    def _limit(self, q: Array, u: Array, flags: dict[str, BoolArray]) -> tuple[Array, Array, Ramps]:
        lim, geo = self.row_limits, self.geo
        iv, iw = self.model.input_index("v"), self.model.input_index("omega")
        v = self._speed(u[:, iv], self._v, flags, "speed", "acceleration", lim.value("speed"),
                        lim.value("acceleration"))
        w = self._speed(u[:, iw], self._w, flags, "yaw_rate", "yaw_acceleration", lim.value("yaw_rate"),
                        lim.value("yaw_acceleration"))
        scale = self._wheel_scale(*diff_drive_wheel_speeds(v, w, geo.track, geo.wheel_radius), flags)
        v, w = v * scale, w * scale
        self._v, self._w = v, w
        applied = np.zeros_like(u)
        applied[:, iv], applied[:, iw] = v, w
        wheels = np.empty((len(v), 2))
        wheels[:, 0], wheels[:, 1] = diff_drive_wheel_speeds(v, w, geo.track, geo.wheel_radius)
        return applied, wheels, {}


class AckermannServo(Servo):
    """Car and car with trailer: (v, phi_rate) -> rear-wheel speeds and front-wheel angles.

    Limits: ``speed`` and ``acceleration`` on v; ``steer_rate`` on phi_rate, whose integral is the
    steering-angle command, kept in ``steer_range``; v scaled down if the outer rear wheel would
    exceed its ctrlrange (``wheel_speed``). The differential uses the period's midpoint steering
    command (the angle the front wheels are commanded).
    """

    vehicles: ClassVar[tuple[str, ...]] = ("car", "car_trailer")
    limit_names: ClassVar[tuple[str, ...]] = ("speed", "acceleration", "steer_rate", "steer_range")

    def _reset_state(self, q0: Array) -> None:
        self._v = np.zeros(len(q0))
        self._phi = self.model.get(q0, self.model.steering_states[0]).astype(float)
        # (end of last period's steering ramp, its Ackermann angles): the next period's ramp starts there
        self._ack_cache: tuple[Array, tuple[Array, Array]] | None = None

    @property
    def steering_command(self) -> dict[str, Array]:
        return {self.model.steering_states[0]: self._phi}

    def _hold_angles(self, q: Array) -> dict[str, Array]:
        p = self.plant
        left, right = ackermann_angles(self.model.get(q, self.model.steering_states[0]), self.geo.wheelbase,
                                       self.geo.front_track)
        return {p.steer[0]: left, p.steer[1]: right}

    def _steer_ramp(self, q: Array, u: Array, applied: Array, state: str, limit_range: str, limit_rate: str,
                    current: Array, flags: dict[str, BoolArray], cached: bool = False) -> tuple[Array, Array]:
        """(start, end) of the ramp of angle ``state`` integrating its commanded rate (input
        ``<state>_rate``) over the period; writes the applied rate into ``applied``. ``cached``: ``current``
        is the ``end`` of a previous call (in range), so it needs no clipping."""
        assert self.dt is not None, "command() checks that reset() set dt"
        lim = self.row_limits
        col = self.model.input_index(f"{state}_rate")
        rate, flags[limit_rate] = clip(u[:, col], lim.value(limit_rate))
        start = current if self.limits.integrate_from == "commanded" else self.model.get(q, state)
        if not (cached and start is current):
            # ``current`` is last period's ``end``, already clipped to the range: clipping it again is the identity
            start = np.asarray(start).clip(-lim.value(limit_range), lim.value(limit_range))
        end, flags[limit_range] = clip(start + self.dt * rate, lim.value(limit_range))
        applied[:, col] = (end - start) / self.dt
        return start, end

    def _limit(self, q: Array, u: Array, flags: dict[str, BoolArray]) -> tuple[Array, Array, Ramps]:
        lim, p, m, geo = self.row_limits, self.plant, self.model, self.geo
        iv = m.input_index("v")
        v = self._speed(u[:, iv], self._v, flags, "speed", "acceleration", lim.value("speed"),
                        lim.value("acceleration"))
        applied = np.zeros_like(u)
        ramps: Ramps = {}
        cache = self._ack_cache
        cached = cache is not None and cache[0] is self._phi
        start, end = self._steer_ramp(q, u, applied, m.steering_states[0], "steer_range", "steer_rate",
                                      self._phi, flags, cached=cached)
        self._phi = end
        # the ramp starts where the last one ended (integrate_from="commanded"): reuse its angles
        if cache is not None and cached and start is cache[0]:
            ls, rs = cache[1]
        else:
            ls, rs = ackermann_angles(start, geo.wheelbase, geo.front_track)
        le, re = ackermann_angles(end, geo.wheelbase, geo.front_track)
        self._ack_cache = (end, (le, re))
        ramps[p.steer[0]], ramps[p.steer[1]] = (ls, le), (rs, re)
        mid = 0.5 * (start + end)
        fl, fr = _differential_factors(mid, geo.wheelbase, geo.track)
        r = geo.wheel_radius
        v = v * self._wheel_scale(v * fl / r, v * fr / r, flags)
        self._v = v
        applied[:, iv] = v
        self._extra_limits(q, u, applied, ramps, flags)
        wheels = np.empty((len(v), 2))
        wheels[:, 0], wheels[:, 1] = v * fl / r, v * fr / r
        return applied, wheels, ramps

    def _extra_limits(self, q: Array, u: Array, applied: Array, ramps: Ramps, flags: dict[str, BoolArray]) -> None:
        pass


class FiretruckServo(AckermannServo):
    """Firetruck: the car's servo plus the tiller, whose angle command integrates phi1_rate
    (``tiller_rate``, ``tiller_range``) and goes to the tiller's position servo directly."""

    vehicles: ClassVar[tuple[str, ...]] = ("firetruck",)
    limit_names: ClassVar[tuple[str, ...]] = AckermannServo.limit_names + ("tiller_rate", "tiller_range")

    def _reset_state(self, q0: Array) -> None:
        super()._reset_state(q0)
        self._phi1 = self.model.get(q0, self.model.steering_states[1]).astype(float)

    @property
    def steering_command(self) -> dict[str, Array]:
        return {**super().steering_command, self.model.steering_states[1]: self._phi1}

    def _hold_angles(self, q: Array) -> dict[str, Array]:
        return {**super()._hold_angles(q), self.plant.tiller[0]: self.model.get(q, self.model.steering_states[1])}

    def _extra_limits(self, q: Array, u: Array, applied: Array, ramps: Ramps, flags: dict[str, BoolArray]) -> None:
        start, end = self._steer_ramp(q, u, applied, self.model.steering_states[1], "tiller_range",
                                      "tiller_rate", self._phi1, flags)
        self._phi1 = end
        ramps[self.plant.tiller[0]] = (start, end)


SERVOS: dict[str, type[Servo]] = {v: cls for cls in (DiffDriveServo, AckermannServo, FiretruckServo)
                                  for v in cls.vehicles}


def make_servo(plant: ServoPlant, limits: ServoLimits | Sequence[ServoLimits] | None = None) -> Servo:
    """The servo of ``plant.vehicle`` with ``limits`` (default :class:`ServoLimits`; a sequence: one per
    row of the batch, differing only in the numeric limits)."""
    try:
        cls = SERVOS[plant.vehicle]
    except KeyError:
        raise errors.unknown_name("vehicle of the servo layer", plant.vehicle, SERVOS) from None
    return cls(plant, limits)
