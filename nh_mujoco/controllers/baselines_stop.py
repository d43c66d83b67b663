"""Baselines that converge to a tolerance and then stop: ``aicardi_stop`` and ``homogeneous_tv_stop``.

Each is an existing law of the package run unchanged far from the goal, plus a goal hold with
hysteresis: from the first sample where the position error ``hypot(x, y) <= goal_tolerance`` and
*every* angle (headings, hitch and steering angles, wrapped) is within ``angle_tolerance`` of the
goal, the law returns ``u = 0`` (stand still, steering held); it resumes the underlying law only
when the position error exceeds ``release_factor * goal_tolerance`` or an angle exceeds
``release_factor * angle_tolerance``.  The published laws keep their names, behaviour and goldens
(``aicardi``, ``homogeneous_tv``); the derivation and the measurements are in docs/baselines.md.

Why a hold (docs/baselines.md, "The physics floor"): in MuJoCo the soft contact lets a rolling
wheel creep sideways by ~3e-5 of the distance it rolls.  For ``homogeneous_tv`` the chain's
homogeneous norm weighs ``y`` with the power 1/3 and ``tan(theta)`` with 1/2, so a lateral creep of
3e-7 m counts as 7e-3 and the law's exciting term ``k_h rho~ sin(omega t)`` keeps ``x`` oscillating
by +-0.035 m: the closed loop never gets below the 0.01 of ``converged``, while ``x`` passes
through 0 every half period with ``y``, ``theta`` and ``phi`` inside 3e-3.  The hold catches that
pass.  For ``aicardi`` the polar angle is singular at the goal (see
:mod:`nh_mujoco.controllers.aicardi`); ``aicardi_stop`` is ``aicardi`` with its own goal tolerance
switched on by default.

Input bound (``homogeneous_tv_stop``): with ``speed_limit > 0`` and ``rate_limit > 0`` the
physical command ``(v, phi_rate)`` is scaled by ``s = min(1, speed_limit / |v|, rate_limit /
|phi_rate|)`` (direction kept).  For a driftless system ``q' = G(q) u`` a positive scaling of
``u`` is a change of the time scale along the same path, so the bound never turns the command
into one the vehicle could not have followed; the defaults are the servo's default limits
(2 m/s, 3 rad/s), so the law never asks more speed or steering rate than the servo allows.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.aicardi import Aicardi, AicardiGains, polar_coordinates
from nh_mujoco.controllers.base import register
from nh_mujoco.controllers.baselines_chained import CarHomogeneousTvGains, HomogeneousTvController
from nh_mujoco.controllers.chained_base import register_vehicles
from nh_mujoco.kinematics.base import Array, BoolArray, Model, require_positive, wrap_angle

DEFAULT_SPEED_LIMIT = 2.0
"""[m/s] the servo layer's default ``ServoLimits.speed`` (not imported: controllers sit below the servo)."""
DEFAULT_RATE_LIMIT = 3.0
"""[rad/s] the servo layer's default ``ServoLimits.steer_rate`` = ``tiller_rate``."""


def hold_angles(model: Model) -> tuple[str, ...]:
    """Names of every angle a hold checks: headings and hitch angles, then steering angles."""
    return tuple(model.angle_states) + tuple(model.steering_states)


def goal_errors(model: Model, q: Array) -> tuple[Array, Array]:
    """``(position error hypot(x, y), largest |wrapped angle|)`` (N,) of states ``q`` (N, n), goal 0."""
    pos = np.hypot(model.get(q, "x"), model.get(q, "y"))
    ang = np.zeros(len(q))
    for name in hold_angles(model):
        ang = np.maximum(ang, np.abs(wrap_angle(model.get(q, name))))
    return pos, ang


def hold_mask(pos: Array, ang: Array, holding: Array, goal_tolerance: float, angle_tolerance: float,
              release_factor: float) -> BoolArray:
    """Hysteresis: enter when both errors are inside their tolerance, leave when one exceeds its band."""
    inside = (pos <= goal_tolerance) & (ang <= angle_tolerance)
    released = (pos > release_factor * goal_tolerance) | (ang > release_factor * angle_tolerance)
    out: BoolArray = np.where(holding > 0.5, ~released, inside)
    return out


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


# --- car: homogeneous_tv, input-bounded, with the goal hold ------------------------------------------

@dataclasses.dataclass(frozen=True)
class CarHomogeneousTvStopGains(CarHomogeneousTvGains):
    """``homogeneous_tv``'s car gains (k1 = 1, k_h = 5, omega = 1, path (6, 12, 8)) plus the hold and the bound.

    ``goal_tolerance`` [m] = 3e-3 and ``angle_tolerance`` [rad] = 3e-3 (> 0): the hold is entered inside
    both; ``release_factor`` (> 1) = 2: it is left beyond 6e-3, still inside the 0.01 of ``converged``.
    ``speed_limit`` [m/s] = 2 and ``rate_limit`` [rad/s] = 3 (the servo's defaults): the command is
    scaled (direction kept) so that |v| and |phi_rate| stay within them; 0 turns the bound off.
    Values chosen here (docs/baselines.md).
    """

    owner: ClassVar[str] = "controller homogeneous_tv_stop on car"
    goal_tolerance: float = 3e-3
    angle_tolerance: float = 3e-3
    release_factor: float = 2.0
    speed_limit: float = DEFAULT_SPEED_LIMIT
    rate_limit: float = DEFAULT_RATE_LIMIT

    def validate(self) -> None:
        super().validate()
        validate_hold(self.owner, self.goal_tolerance, self.angle_tolerance, self.release_factor)
        for name in ("speed_limit", "rate_limit"):
            if not getattr(self, name) >= 0:
                raise errors.BadParameterError(
                    f"parameter {name!r} of {self.owner} must be >= 0 (0: no bound), got {getattr(self, name)!r}")

    @property
    def limits(self) -> tuple[float, ...]:
        """Per physical input, its bound (inf where off)."""
        return tuple(lim if lim > 0 else np.inf for lim in (self.speed_limit, self.rate_limit))


class HomogeneousTvStopController(HomogeneousTvController):
    """``homogeneous_tv`` with the input bound and the goal hold (module docstring).

    Internal state ``holding`` (0/1); ``run_info()["goal_reached_time"]``: first time the hold was
    entered (NaN if never).  Discontinuous (the hold): ``smooth = False``.
    """

    name = "homogeneous_tv_stop"
    smooth = False
    xi_names = ("holding",)
    gains: Any

    def __init__(self, gains: Any = None, model_params: Any = None) -> None:
        super().__init__(gains, model_params)
        self._t_goal = np.zeros(0)

    def initial_state(self, q0: Array) -> Array:
        self._t_goal = np.full(len(q0), np.nan)
        return np.zeros((len(q0), 1))

    def holding(self, q: Array, xi: Array) -> BoolArray:
        g = self.gains
        pos, ang = goal_errors(self.model, q)
        return hold_mask(pos, ang, xi[:, 0], g.goal_tolerance, g.angle_tolerance, g.release_factor)

    def output(self, t: float, q: Array, xi: Array) -> Array:
        q = np.atleast_2d(q)
        u = scale_to_limits(super().output(t, q, xi), self.gains.limits)
        return np.where(self.holding(q, xi)[:, None], 0.0, u)

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        return np.zeros_like(xi)

    def update(self, t: float, q: Array, xi: Array, u: Array, dt: float) -> Array:
        hold = self.holding(np.atleast_2d(q), xi)
        self._t_goal = np.where(hold & np.isnan(self._t_goal), t, self._t_goal)
        return hold[:, None].astype(float)

    def run_info(self) -> dict[str, Array]:
        return {"goal_reached_time": self._t_goal.copy()}


HOMOGENEOUS_TV_STOP = register_vehicles(HomogeneousTvStopController, {
    "car": (CarHomogeneousTvStopGains, "homogeneous_tv (designed in this project, not published) with inputs "
                                       "bounded to the servo limits and a goal hold at 3e-3 (docs/baselines.md)"),
})
