"""Baselines that converge to a tolerance and then stop: ``aicardi_stop`` and ``homogeneous_tv_stop``.

Each is an existing law of the package run unchanged far from the goal, plus a goal hold with
hysteresis: from the first sample where the position error ``hypot(x, y) <= goal_tolerance`` and
the angles are within their tolerances of the goal, the law stands still (``aicardi_stop`` first
turns in place; ``homogeneous_tv_stop`` centres the steering); it resumes the underlying law only
when the position error or a heading / hitch angle leaves its band (``release_factor`` times its
tolerance).  The classes' docstrings give the exact entry and release conditions.  The published
laws keep their names, behaviour and goldens
(``aicardi``, ``homogeneous_tv``); the derivation and the measurements are in docs/baselines.md.

Why a hold (docs/baselines.md, "The physics floor"): in MuJoCo the soft contact lets a rolling
wheel creep sideways by ~3e-5 of the distance it rolls.  For ``homogeneous_tv`` the chain's
homogeneous norm weighs ``y`` with the power 1/3 and ``tan(theta)`` with 1/2, so a lateral creep of
3e-7 m counts as 7e-3 and the law's exciting term ``k_h rho~ sin(omega t)`` keeps ``x`` oscillating
by +-0.035 m: the closed loop never gets below the 0.01 of ``converged``, while ``x`` passes
through 0 every half period with ``y``, ``theta`` and ``phi`` inside 3e-3.  The hold catches that
pass.  For ``aicardi`` the polar angle is singular at the goal (see
:mod:`nh_mujoco.controllers.aicardi`); ``aicardi_stop`` stops at the goal tolerance of ``aicardi`` and,
if the heading is not yet within its tolerance, first turns in place (the published law alone would
let ``e`` fall into the singular region and spin).

Input bound (``homogeneous_tv_stop``): with ``speed_limit > 0`` and ``rate_limit > 0`` the
physical command ``(v, steering rates)`` is scaled by ``s = min(1, speed_limit / |v|, rate_limit /
|rate_j|)`` (direction kept).  For a driftless system ``q' = G(q) u`` a positive scaling of
``u`` is a change of the time scale along the same path, so the bound never turns the command
into one the vehicle could not have followed; the defaults are the servo's default limits
(2 m/s, 3 rad/s), so the law never asks more speed or steering / tiller rate than the servo allows
(it does not bound the acceleration or the steering angle).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.aicardi import Aicardi, AicardiGains, polar_coordinates
from nh_mujoco.controllers.base import register
from nh_mujoco.controllers.chained_base import ChainedGains, ChainedLaw, register_vehicles, require_hurwitz
from nh_mujoco.controllers.kernels import HomogeneousTvTerms
from nh_mujoco.kinematics.base import Array, BoolArray, Model, require_positive, wrap_angle

DEFAULT_SPEED_LIMIT = 2.0
"""[m/s] the servo layer's default ``ServoLimits.speed`` (not imported: controllers sit below the servo)."""
DEFAULT_RATE_LIMIT = 3.0
"""[rad/s] the servo layer's default ``ServoLimits.steer_rate`` = ``tiller_rate``."""


def hold_angles(model: Model) -> tuple[str, ...]:
    """Names of every angle a hold checks: headings and hitch angles, then steering angles."""
    return tuple(model.angle_states) + tuple(model.steering_states)


def goal_errors(model: Model, q: Array, steering: bool = True) -> tuple[Array, Array]:
    """``(position error hypot(x, y), largest |wrapped angle|)`` (N,) of states ``q`` (N, n), goal 0
    (the angles: headings and hitch angles, and with ``steering`` the steering angles)."""
    pos = np.hypot(model.get(q, "x"), model.get(q, "y"))
    ang = np.zeros(len(q))
    for name in hold_angles(model) if steering else model.angle_states:
        ang = np.maximum(ang, np.abs(wrap_angle(model.get(q, name))))
    return pos, ang


def validate_hold(owner: str, goal_tolerance: float, angle_tolerance: float, release_factor: float) -> None:
    require_positive(owner, goal_tolerance=goal_tolerance, angle_tolerance=angle_tolerance)
    if not release_factor > 1:
        raise errors.BadParameterError(
            f"parameter 'release_factor' of {owner} must be > 1, got {release_factor!r}")


def scale_to_limits(u: Array, limits: tuple[float, ...]) -> Array:
    """``u`` (N, m) scaled per row by ``min(1, limit_j / |u_j|)`` over the columns (direction kept)."""
    s = np.ones(len(u))
    for j, lim in enumerate(limits):
        a = np.abs(u[:, j])
        s = np.minimum(s, np.where(a > lim, lim / np.where(a > 0, a, 1.0), 1.0))
    out: Array = u * s[:, None]
    return out


# --- unicycle: aicardi, then turn in place, then hold ------------------------------------------------

LAW, TURN, HOLD = 0.0, 1.0, 2.0
"""Modes of ``aicardi_stop`` (its internal state ``mode``)."""


@dataclasses.dataclass(frozen=True)
class AicardiStopGains(AicardiGains):
    """``aicardi``'s gains (gamma = 1, k = 3, h = 2; Aicardi et al. 1995) plus the arrival logic.

    ``goal_tolerance`` [m] = 1e-3 and ``heading_tolerance`` [rad] = 1e-3, ``release_factor`` 2: the values
    of docs/physics_results.md's remedy row, a tenth of the 0.01 of ``converged``.  ``k_turn`` [1/s] = 3
    (= k): the in-place turn ``omega = -k_turn wrap(theta)``, bounded by ``yaw_rate_limit`` [rad/s] = 4
    (the servo's default yaw-rate limit).  Both tolerances must be > 0 (with 0 the law is ``aicardi``).
    Values chosen here (docs/baselines.md).
    """

    goal_tolerance: float = 1e-3
    heading_tolerance: float = 1e-3
    k_turn: float = 3.0
    yaw_rate_limit: float = 4.0

    def validate(self) -> None:
        super().validate()
        owner = "controller aicardi_stop on unicycle"
        if not self.stops_at_goal:
            raise errors.BadParameterError(
                f"parameters 'goal_tolerance' and 'heading_tolerance' of {owner} must be > 0 (with 0 it is the "
                f"published aicardi), got {self.goal_tolerance!r} and {self.heading_tolerance!r}")
        require_positive(owner, k_turn=self.k_turn, yaw_rate_limit=self.yaw_rate_limit)


@register
class AicardiStop(Aicardi):
    """Aicardi et al. (1995) far from the goal; inside the goal tolerance: turn in place, then hold.

    Modes (internal state ``mode``): ``LAW`` (0) the published law; ``TURN`` (1) ``v = 0``,
    ``omega = -k_turn wrap(theta)`` (bounded by ``yaw_rate_limit``); ``HOLD`` (2) ``u = 0``.
    ``LAW -> TURN / HOLD`` when ``e <= goal_tolerance`` (HOLD if also ``|theta| <= heading_tolerance``);
    ``TURN -> HOLD`` when ``|theta| <= heading_tolerance``; ``HOLD -> TURN`` when ``|theta| >
    release_factor * heading_tolerance``; ``TURN / HOLD -> LAW`` when ``e > release_factor *
    goal_tolerance``.  The turn is what deployed goal checkers do (ROS 2 Nav2: reach
    ``xy_goal_tolerance``, then rotate to the goal heading): the published law alone lets ``e`` fall
    into the polar singularity (e ~ 5e-5 m) before the heading is within 1e-3 from some initial
    states, and then spins (docs/baselines.md).  ``run_info()["goal_reached_time"]``: first HOLD.
    """

    name = "aicardi_stop"
    title = ("Aicardi et al. (1995) polar-coordinate steering to a goal tolerance of 1e-3 m, then an in-place "
             "turn to 1e-3 rad and a hold (hysteresis; docs/baselines.md)")
    Gains = AicardiStopGains
    smooth = False
    xi_names = ("mode",)
    gains: AicardiStopGains

    def next_mode(self, q: Array, xi: Array) -> Array:
        """The mode (N,) for the current sample, from the previous mode ``xi[:, 0]``."""
        g = self.gains
        e = np.hypot(self.model.get(q, "x"), self.model.get(q, "y"))
        th = np.abs(wrap_angle(self.model.get(q, "theta")))
        mode = xi[:, 0]
        near = np.where(mode == LAW, e <= g.goal_tolerance, e <= g.release_factor * g.goal_tolerance)
        aligned = np.where(mode == HOLD, th <= g.release_factor * g.heading_tolerance, th <= g.heading_tolerance)
        out: Array = np.where(near, np.where(aligned, HOLD, TURN), LAW)
        return out

    def holding(self, q: Array, xi: Array) -> BoolArray:
        hold: BoolArray = self.next_mode(q, xi) == HOLD
        return hold

    def output(self, t: float, q: Array, xi: Array) -> Array:
        g = self.gains
        q = np.atleast_2d(q)
        mode = self.next_mode(q, xi)
        e, a, tp = polar_coordinates(q).T                   # the published law, Aicardi.output's formula
        ca = np.cos(a)
        law = np.stack([g.gamma * ca * e, g.k * a + g.gamma * ca * np.sinc(a / np.pi) * (a + g.h * tp)], axis=-1)
        w_turn = np.clip(-g.k_turn * wrap_angle(self.model.get(q, "theta")), -g.yaw_rate_limit, g.yaw_rate_limit)
        turn = np.stack([np.zeros(len(q)), w_turn], axis=-1)
        return np.where((mode == LAW)[:, None], law, np.where((mode == TURN)[:, None], turn, 0.0))

    def update(self, t: float, q: Array, xi: Array, u: Array, dt: float) -> Array:
        mode = self.next_mode(np.atleast_2d(q), xi)
        self._t_goal = np.where((mode == HOLD) & np.isnan(self._t_goal), t, self._t_goal)
        return mode[:, None]


# --- chained vehicles: homogeneous_tv on every chain, input-bounded, with the goal hold ----------------

@dataclasses.dataclass(frozen=True)
class HomogeneousTvStopGains(ChainedGains):
    """Gains of ``homogeneous_tv_stop`` (chosen here; docs/baselines.md).

    The law's: ``k1``, ``k_h``, ``omega`` as :class:`~nh_mujoco.controllers.baselines_chained.HomogeneousTvGains`
    (defaults 1, 5, 1: the car's ``homogeneous_tv``); ``path`` (chain 1) and ``path_b`` (the firetruck's
    chain 2): ``(k_2, ..., k_{L+1})`` with ``lambda^L + k_2 lambda^(L-1) + ... + k_{L+1}`` Hurwitz, the
    defaults ``(lambda + 2)^L``.  The hold: ``goal_tolerance`` [m] = 3e-3 and ``angle_tolerance`` [rad]
    = 3e-3 (> 0), entered inside both; ``release_factor`` (> 1) = 2: left beyond 6e-3, still inside
    the 0.01 of ``converged``.  The bound: ``speed_limit`` [m/s] = 2 and ``rate_limit`` [rad/s] = 3
    (the servo's defaults for speed, steering and tiller rate): the command is scaled (direction
    kept) so that |v| and every |steering rate| stay within them; 0 turns the bound off.  ``k_center``
    [1/s] = 10 (> 0): while holding, ``v = 0`` and each steering angle is brought back to 0 at
    ``rate = -k_center angle`` (within ``rate_limit``): the servo integrates the last commanded rate into
    its steering set-point, so the wheels may stop up to ``dt * rate`` beyond the angle at which the
    hold began; the steering angles therefore do not release the hold.  ``steering_entry_tolerance``
    [rad] (> 0): the hold is entered with every steering angle inside it (it then centres them);
    3e-3 (car, firetruck), 0.03 (car_trailer): with 3e-3 the car_trailer's hold, which must catch a
    pass of x1 through 0 while the steering swings by +-0.06 rad, came late or never (18/20 box ICs at
    timestep 0.002, 17/20 with seed 1; 20/20 with 0.03); on the car 0.03 lets the centring at
    standstill move the car by up to 2.5e-3 m (final error 5.6e-3, close to the release at 6e-3).
    ``deceleration`` [m/s^2] = 2 (> 0; the servo's default acceleration limit): entering also needs
    ``v^2 / (2 deceleration) <= goal_tolerance`` (the vehicle brakes to rest inside the release band;
    caught at 0.2 m/s it coasted 0.01 m and released the hold at once).
    """

    k1: float = 1.0
    k_h: float = 5.0
    omega: float = 1.0
    path: tuple[float, ...] = (6.0, 12.0, 8.0)
    goal_tolerance: float = 3e-3
    angle_tolerance: float = 3e-3
    release_factor: float = 2.0
    speed_limit: float = DEFAULT_SPEED_LIMIT
    rate_limit: float = DEFAULT_RATE_LIMIT
    k_center: float = 10.0
    steering_entry_tolerance: float = 3e-3
    deceleration: float = 2.0

    def validate(self) -> None:
        require_positive(self.owner, k1=self.k1, k_h=self.k_h, omega=self.omega, k_center=self.k_center,
                         steering_entry_tolerance=self.steering_entry_tolerance, deceleration=self.deceleration)
        self.check_lengths("path")
        for nm, path in zip(self.chain_fields("path"), self.per_chain("path"), strict=False):
            require_hurwitz(self.owner, nm, (1.0,) + tuple(path))
        validate_hold(self.owner, self.goal_tolerance, self.angle_tolerance, self.release_factor)
        for name in ("speed_limit", "rate_limit"):
            if not getattr(self, name) >= 0:
                raise errors.BadParameterError(
                    f"parameter {name!r} of {self.owner} must be >= 0 (0: no bound), got {getattr(self, name)!r}")

    def limits(self, m: int) -> tuple[float, ...]:
        """Bound of each of the ``m`` physical inputs (speed first, then the rates; inf where off)."""
        lims = (self.speed_limit,) + (self.rate_limit,) * (m - 1)
        return tuple(lim if lim > 0 else np.inf for lim in lims)


@dataclasses.dataclass(frozen=True)
class CarHomogeneousTvStopGains(HomogeneousTvStopGains):
    """Car (chain x2, x3, x4): the car's ``homogeneous_tv`` gains, path (lambda + 2)^3 = (6, 12, 8)."""

    owner: ClassVar[str] = "controller homogeneous_tv_stop on car"
    chain_lengths: ClassVar[tuple[int, ...]] = (3,)


@dataclasses.dataclass(frozen=True)
class CarTrailerHomogeneousTvStopGains(HomogeneousTvStopGains):
    """Car with trailer (chain x2..x5): path (lambda + 3)^4 = (12, 54, 108, 81), steering entry 0.03 rad.

    Why this path and not (lambda + 2)^4 or (lambda + 4)^4: docs/baselines.md (the trials re-measured,
    ideal and MuJoCo, by tests/test_baselines_numbers.py)."""

    owner: ClassVar[str] = "controller homogeneous_tv_stop on car_trailer"
    chain_lengths: ClassVar[tuple[int, ...]] = (4,)
    path: tuple[float, ...] = (12.0, 54.0, 108.0, 81.0)
    steering_entry_tolerance: float = 0.03


@dataclasses.dataclass(frozen=True)
class FiretruckHomogeneousTvStopGains(HomogeneousTvStopGains):
    """Firetruck (chains x2, x3, x4 and x5, x6): paths (lambda + 2)^3 = (6, 12, 8) and (lambda + 2)^2 = (4, 4)."""

    owner: ClassVar[str] = "controller homogeneous_tv_stop on firetruck"
    chain_lengths: ClassVar[tuple[int, ...]] = (3, 2)
    path_b: tuple[float, ...] = (4.0, 4.0)


class HomogeneousTvStopController(ChainedLaw):
    """``homogeneous_tv`` on every chain, with the input bound and the goal hold (module docstring).

    With ``rho`` the homogeneous norm of the whole chained state (weight 1 for x1, 1, 2, ..., L along
    each chain) and ``rho~`` that of the chains alone::

        v1 = -k1 x1 + k_h rho~ sin(omega t)
        v_c = -sum_{j=0}^{L_c-1} k_{c,j} w_j x_{h_c+j} / rho^(j+1),   w_j = |v1| (j even), v1 (j odd)

    for every chain c (head h_c, length L_c): on one chain of length 3 this is ``homogeneous_tv``
    exactly (tests/test_baselines.py); the sign pattern ``w_j`` makes each chain, in the travelled
    distance and in the coordinates ``sign(v1)^j x_{h+j}``, the companion system of its ``path``
    polynomial for either sign of ``v1`` (docs/baselines.md).  Then the bound and the hold.
    Internal state ``holding`` (0/1); ``run_info()["goal_reached_time"]``: first hold (NaN if none).
    Discontinuous (the hold): ``smooth = False``.
    """

    name = "homogeneous_tv_stop"
    smooth = False
    Gains = HomogeneousTvStopGains
    xi_names = ("holding",)
    gains: HomogeneousTvStopGains

    def __init__(self, gains: Any = None, model_params: Any = None) -> None:
        super().__init__(gains, model_params)
        g = self.gains
        self.terms = HomogeneousTvTerms(self.form.chains, g.per_chain("path"), g.k1, g.k_h, g.omega)
        self._t_goal = np.zeros(0)
        self._hold = np.zeros(0, dtype=bool)

    def initial_state(self, q0: Array) -> Array:
        self._t_goal = np.full(len(q0), np.nan)
        return np.zeros((len(q0), 1))

    def chained_inputs(self, t: float, x: Array, xi: Array) -> Array:
        return self.terms.inputs(t, x)

    def holding(self, q: Array, xi: Array, u_law: Array) -> BoolArray:
        """Mask (N,): hold at this sample.

        Entered when the position and the headings / hitch angles are inside their tolerances, every
        steering angle inside ``steering_entry_tolerance``, and the vehicle can stop within the
        tolerance: ``v^2 / (2 deceleration) <= goal_tolerance`` with ``v`` the law's command (the speed
        servo brakes at its acceleration limit, so a vehicle caught fast would coast out of the band).
        Left when the position or a heading / hitch angle leaves its band.  The steering angles do not
        release the hold: the hold centres them itself (:meth:`hold_command`)."""
        g = self.gains
        pos, heading = goal_errors(self.model, q, steering=False)
        _, ang = goal_errors(self.model, q)
        v = u_law[:, self.model.input_index("v")]
        stops = v ** 2 <= 2.0 * g.deceleration * g.goal_tolerance
        inside = ((pos <= g.goal_tolerance) & (heading <= g.angle_tolerance)
                  & (ang <= g.steering_entry_tolerance) & stops)
        released = (pos > g.release_factor * g.goal_tolerance) | (heading > g.release_factor * g.angle_tolerance)
        out: BoolArray = np.where(xi[:, 0] > 0.5, ~released, inside)
        return out

    def hold_command(self, q: Array) -> Array:
        """The command while holding: ``v = 0``, each steering rate ``clip(-k_center angle, +-rate_limit)``."""
        g = self.gains
        u = np.zeros((len(q), self.model.m))
        lim = g.limits(self.model.m)[1] if self.model.m > 1 else np.inf
        for name in self.model.steering_states:
            u[:, self.model.input_index(f"{name}_rate")] = np.clip(-g.k_center * self.model.get(q, name), -lim, lim)
        return u

    def output(self, t: float, q: Array, xi: Array) -> Array:
        q = np.atleast_2d(q)
        u = scale_to_limits(super().output(t, q, xi), self.gains.limits(self.model.m))
        self._hold = self.holding(q, xi, u)
        return np.where(self._hold[:, None], self.hold_command(q), u)

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        return np.zeros_like(xi)

    def update(self, t: float, q: Array, xi: Array, u: Array, dt: float) -> Array:
        """The hold decided by :meth:`output` for this sample (``step`` calls output, then update)."""
        hold = self._hold
        self._t_goal = np.where(hold & np.isnan(self._t_goal), t, self._t_goal)
        return hold[:, None].astype(float)

    def run_info(self) -> dict[str, Array]:
        return {"goal_reached_time": self._t_goal.copy()}


_TITLE = ("homogeneous_tv (designed in this project, not published) on every chain of the chained form, inputs "
          "bounded to the servo limits, goal hold at 3e-3 (docs/baselines.md)")
HOMOGENEOUS_TV_STOP = register_vehicles(HomogeneousTvStopController, {
    "car": (CarHomogeneousTvStopGains, _TITLE),
    "car_trailer": (CarTrailerHomogeneousTvStopGains, _TITLE),
    "firetruck": (FiretruckHomogeneousTvStopGains, _TITLE),
})
