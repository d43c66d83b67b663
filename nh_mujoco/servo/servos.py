"""Servo layer: kinematic inputs of each vehicle -> MuJoCo actuator controls.

What ros2_controllers' ``diff_drive_controller`` and ``steering_controllers_library`` do for a real
base, for the kinematic models of ``nh_mujoco.kinematics``, plus what they leave out:

* every limit (speed, acceleration, yaw rate and acceleration, steering range and rate, tiller range
  and rate, wheel-speed and actuator ranges, command timeout) is applied *and counted* per run and per
  control period (:attr:`Servo.counts`, :attr:`Servo.flags`): a law asking for 50 m/s shows it;
* the post-limit kinematic command is reported (:attr:`Servo.applied`), in the model's input order;
* nothing is left to MuJoCo's silent ctrlrange clipping: the servo clips itself and counts it;
* the steering rates the kinematic models take as inputs are integrated into an angle command (the
  internal command state, reset from q0; ``ServoLimits.integrate_from`` says from what);
* within a control period the position servos are commanded the *midpoint* of the steering ramp the
  kinematic model integrates over that period, plus the servo's lag times the ramp's rate (velocity
  feed-forward), and the wheel servos their speed plus ``J/kv`` times its change per period
  (acceleration lead): the servos then follow ramps without their natural lag
  (``ServoLimits.lag_compensation``).

Use (vectorised over N runs: one compiled kernel call per period, :mod:`nh_mujoco.servo.kernels`, the same
scalar code for every row, so a batch equals N single runs bit for bit)::

    servo = make_servo(plant, limits)        # plant = nh_mujoco.physics.state.servo_plant(model)
    servo.reset(q0, dt)                      # q0 (N, n) kinematic states
    ctrl = servo.command(t, q_measured, u, wheel_speeds=w)   # u (N, m) -> ctrl (N, nu); w (N, 2) encoders
    servo.applied, servo.flags, servo.counts

Mapping (``nh_mujoco.servo.geometry``): unicycle ``omega_l,r = (v -+ omega track/2) / r``;
car, car_trailer, firetruck: Ackermann front-wheel angles ``tan(phi_l,r) = l tan(phi) / (l -+ (ft/2)
tan(phi))`` and the electronic differential ``omega_l,r = v (1 -+ kappa track/2) / r``,
``kappa = tan(phi) / l``; the firetruck's tiller takes phi1 directly.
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
from nh_mujoco.servo import kernels
from nh_mujoco.servo.geometry import ServoPlant, ackermann_angles
from nh_mujoco.servo.limits import ServoLimits, row_limits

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
    """``x`` as a 2-D C-contiguous float array (the kernels' layout); one that already is one is
    returned as it is (no copy)."""
    if isinstance(x, np.ndarray) and x.ndim == 2 and x.dtype == np.float64 and x.flags.c_contiguous:
        return x
    return np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=float)))


def _per_run(values: Sequence[float | Array], n: int) -> Array:
    """(len(values), n) float array: row k is ``values[k]`` (a float: every run the same; or (n,))."""
    out = np.empty((len(values), n))
    for k, val in enumerate(values):
        out[k] = np.ravel(val) if isinstance(val, np.ndarray) else val
    return out


class Servo:
    """Base class: limits, counters, the per-run numbers and state the kernels work on.

    Subclasses set ``vehicles`` and ``limit_names`` and implement :meth:`_reset_state` (the vehicle's
    command state, (N, k)) and :meth:`_period`, which calls the vehicle's kernel
    (:mod:`nh_mujoco.servo.kernels`: timeout, limits, ramps, wheel speeds, integral, ctrl assembly and
    the ctrlrange clip, row by row).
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
        self._ctrlrange = np.array([self._low, self._high])   # the kernels' (2, nu)
        # (nu,), or (N, nu) per run after use_plants; likewise the wheel integral's bound
        self._lag = np.asarray(plant.lag, dtype=float) if self.limits.lag_compensation else np.zeros(plant.nu)
        self._integral_limit: float | Array = plant.wheel_integral_limit
        self._drive = [plant.index(a) for a in plant.drive]
        # fastest wheel command that stays inside every driven wheel's ctrlrange, both directions
        self._wheel_max = float(min(np.min(-self._low[self._drive]), np.min(self._high[self._drive])))
        self._no_speeds = np.zeros((0, len(self._drive)))   # the kernels' wheel_speeds when there are none
        self.dt: float | None = None
        self.applied: Array | None = None
        self._n_limits = len(self.all_limits)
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
        """The angle-command state(s) {state name: (N,)} at the end of the last period, copies of
        :attr:`steering_array`'s columns ({} before reset or without steering)."""
        if self.dt is None:
            return {}
        arr = self.steering_array
        return {a: arr[:, k].copy() for k, a in enumerate(self.model.steering_states)}

    @property
    def steering_array(self) -> Array:
        """The angle-command states (N, S) at the end of the last period, columns in the model's
        ``steering_states`` order (S = 0 without steering): a view of the servo's state, valid until
        the next :meth:`command` (copy it to keep it); (0, S) before reset."""
        return np.zeros((len(self._last_u) if self.dt is not None else 0, 0))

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
        same operations, row by row)."""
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
        if self.dt is not None:   # already reset: the kernels' per-run numbers change now
            self._build_rows(len(self._t_valid))

    def _build_rows(self, n: int) -> None:
        """The per-run numbers the kernels take, (rows, n) and (n, nu) float arrays (once per reset)."""
        geo = self.geo
        plant = {"wheel_integral_limit": self._integral_limit, **{name: getattr(geo, name) for name in GEOMETRY}}
        self._rows = _per_run([self.row_limits.value(name) for name in kernels.LIMIT_ROWS]
                              + [plant[name] for name in kernels.PLANT_ROWS], n)
        self._lag_rows = np.ascontiguousarray(np.broadcast_to(self._lag, (n, self.plant.nu)), dtype=float)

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
        self._build_rows(n)
        self.dt = float(dt)
        self._last_u = np.zeros((n, self.model.m))
        self._t_valid = np.full(n, float(t0))
        self._wheel_prev = np.zeros((n, len(self._drive)))
        self._integral = np.zeros((n, len(self._drive)))
        self.applied = np.zeros((n, self.model.m))
        self._counts = np.zeros((len(self.all_limits), n), dtype=int)
        self._flags = np.zeros((len(self.all_limits), n), dtype=bool)
        ti = self.row_limits.value("wheel_integral_time")
        self._integral_on = bool(np.any(np.asarray(ti) > 0))
        self._state = self._reset_state(q0)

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
        u = _as_2d_float(u)
        if u.shape != self._last_u.shape:
            raise errors.BadShapeError(f"u for the {self.model.name} servo must have shape {self._last_u.shape} "
                                       f"({', '.join(self.model.input_names)}), got {u.shape}")
        speeds = self._no_speeds
        if wheel_speeds is not None and self._integral_on:
            speeds = _as_2d_float(wheel_speeds)
            if speeds.shape != self._wheel_prev.shape:
                raise errors.BadShapeError(f"wheel_speeds for the {self.model.name} servo must have shape "
                                           f"{self._wheel_prev.shape} ({', '.join(self.plant.drive)}), "
                                           f"got {speeds.shape}")
        n = len(u)
        ctrl = np.empty((n, self.plant.nu))
        applied = np.empty((n, self.model.m))   # new each period, as the flags and counts: callers keep them
        flags = np.empty((self._n_limits, n), dtype=bool)
        counts = np.empty_like(self._counts)
        self._period(float(t), q_measured, u, speeds, ctrl, applied, flags, counts)
        self.applied, self._flags, self._counts = applied, flags, counts
        return ctrl

    # -- subclass interface ---------------------------------------------------------------------
    def _reset_state(self, q0: Array) -> Array:
        """The command state (N, k) the kernel keeps (speeds, angle commands) at the start."""
        raise NotImplementedError

    def _hold_angles(self, q: Array) -> dict[str, Array]:
        return {}

    def _period(self, t: float, q_measured: Array, u: Array, speeds: Array, ctrl: Array, applied: Array,
                flags: BoolArray, counts: IntArray) -> None:
        """One period's kernel call: fills ``ctrl``, ``applied``, ``flags``, ``counts`` (new arrays) and
        updates the servo's state."""
        raise NotImplementedError


class DiffDriveServo(Servo):
    """Unicycle (differential drive): (v, omega) -> wheel speeds by the diff-drive inverse kinematics.

    Limits: ``speed`` and ``acceleration`` on v, ``yaw_rate`` and ``yaw_acceleration`` on omega, then
    both scaled by one factor if a wheel would exceed its ctrlrange (``wheel_speed``: the path
    curvature omega / v is kept, as MuJoCo's per-wheel clipping would not).
    """

    vehicles: ClassVar[tuple[str, ...]] = ("unicycle",)
    limit_names: ClassVar[tuple[str, ...]] = ("speed", "acceleration", "yaw_rate", "yaw_acceleration")

    def _reset_state(self, q0: Array) -> Array:
        m = self.model
        self._cols = np.array([m.input_index("v"), m.input_index("omega"), *self._drive],
                              dtype=np.int64)   # kernels.DIFF_COLS
        return np.zeros((len(q0), 2))   # v, omega

    def _period(self, t: float, q_measured: Array, u: Array, speeds: Array, ctrl: Array, applied: Array,
                flags: BoolArray, counts: IntArray) -> None:
        assert self.dt is not None and self._counts is not None, "command() checks that reset() set them"
        kernels.diff_drive_period(t, self.dt, u, speeds, self._rows, self._lag_rows, self._ctrlrange,
                                  self._wheel_max, self._cols, self._last_u, self._t_valid, self._state,
                                  self._wheel_prev, self._integral, ctrl, applied, flags, self._counts, counts)


class AckermannServo(Servo):
    """Car and car with trailer: (v, phi_rate) -> rear-wheel speeds and front-wheel angles.

    Limits: ``speed`` and ``acceleration`` on v; ``steer_rate`` on phi_rate, whose integral is the
    steering-angle command, kept in ``steer_range``; v scaled down if the outer rear wheel would
    exceed its ctrlrange (``wheel_speed``). The differential uses the period's midpoint steering
    command (the angle the front wheels are commanded).
    """

    vehicles: ClassVar[tuple[str, ...]] = ("car", "car_trailer")
    limit_names: ClassVar[tuple[str, ...]] = ("speed", "acceleration", "steer_rate", "steer_range")

    def _reset_state(self, q0: Array) -> Array:
        m, p = self.model, self.plant
        angles = m.steering_states
        none = [-1] * (2 - len(angles))   # the car has no phi1
        rates, measured = [m.input_index(f"{a}_rate") for a in angles] + none, [m.index(a) for a in angles] + none
        ctrl = [*self._drive, p.index(p.steer[0]), p.index(p.steer[1]), p.index(p.tiller[0]) if p.tiller else -1]
        self._cols = np.array([m.input_index("v"), *rates, *measured, *ctrl], dtype=np.int64)   # kernels.ACK_COLS
        self._measured = self.limits.integrate_from == "measured"
        self._no_q = np.zeros((0, m.n))   # the kernel reads q only for integrate_from="measured"
        state = np.zeros((len(q0), len(kernels.ACK_STATE)))   # v, the angle commands, the Ackermann angles
        for k, a in enumerate(angles):
            state[:, kernels.PHI + k] = m.get(q0, a)
        state[:, kernels.LEFT:] = np.nan   # not computed yet
        return state

    def use_plants(self, plants: Sequence[ServoPlant]) -> None:
        super().use_plants(plants)
        if self.dt is not None:   # the Ackermann angles of the commands are the new lengths'
            self._state[:, kernels.LEFT:] = np.nan

    @property
    def steering_array(self) -> Array:
        if self.dt is None:
            return np.zeros((0, len(self.model.steering_states)))
        view: Array = self._state[:, kernels.PHI:kernels.PHI + len(self.model.steering_states)]
        return view

    def _hold_angles(self, q: Array) -> dict[str, Array]:
        p = self.plant
        left, right = ackermann_angles(self.model.get(q, self.model.steering_states[0]), self.geo.wheelbase,
                                       self.geo.front_track)
        return {p.steer[0]: left, p.steer[1]: right}

    def _period(self, t: float, q_measured: Array, u: Array, speeds: Array, ctrl: Array, applied: Array,
                flags: BoolArray, counts: IntArray) -> None:
        assert self.dt is not None and self._counts is not None, "command() checks that reset() set them"
        q = self._no_q
        if self._measured:
            q = _as_2d_float(q_measured)
            if q.shape != (len(u), self.model.n):
                raise errors.BadShapeError(f"q_measured for the {self.model.name} servo must have shape "
                                           f"{(len(u), self.model.n)}, got {q.shape}")
        kernels.ackermann_period(t, self.dt, u, q, speeds, self._rows, self._lag_rows, self._ctrlrange,
                                 self._wheel_max, self._cols, self._last_u, self._t_valid, self._state,
                                 self._wheel_prev, self._integral, ctrl, applied, flags, self._counts, counts)


class FiretruckServo(AckermannServo):
    """Firetruck: the car's servo plus the tiller, whose angle command integrates phi1_rate
    (``tiller_rate``, ``tiller_range``) and goes to the tiller's position servo directly."""

    vehicles: ClassVar[tuple[str, ...]] = ("firetruck",)
    limit_names: ClassVar[tuple[str, ...]] = AckermannServo.limit_names + ("tiller_rate", "tiller_range")

    def _hold_angles(self, q: Array) -> dict[str, Array]:
        return {**super()._hold_angles(q), self.plant.tiller[0]: self.model.get(q, self.model.steering_states[1])}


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
