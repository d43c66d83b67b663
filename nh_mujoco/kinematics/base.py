"""Kinematic model and singular-set types shared by every plant.

A :class:`Model` is the vector field ``q' = f(t, q, u; p)`` written once and
vectorised over a leading batch axis: ``q`` has shape ``(N, n)`` and ``u``
shape ``(N, m)``.  State and input names (and their order) are the public
interface; code outside a model's own definition reads columns through
:meth:`Model.index` / :meth:`Model.get`, never by bare position.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nh_mujoco import errors
from nh_mujoco.jit import kernel

Array = NDArray[np.float64]
"""Float array: states ``(N, n)``, inputs ``(N, m)``, columns ``(N,)``; the project's one array type."""
BoolArray = NDArray[np.bool_]
"""Boolean mask, e.g. ``(N,)`` from :meth:`SingularSet.inside`."""
IntArray = NDArray[np.int_]
"""Integer array, e.g. per-run counters or phase numbers."""


@dataclasses.dataclass(frozen=True)
class SingularSet:
    """Where a map (transform, input substitution, the model itself) is undefined.

    Attributes:
      name: short identifier, e.g. ``"chained"`` or ``"aismc_input"``.
      margin: ``margin(q, params) -> (N,)``; the map is singular where the
        margin is zero.
      description: human-readable, e.g. ``"cos(theta) = 0 in u2 = y / cos(theta) (5.24)"``.
      domain: if True the map is only valid where ``margin > 0`` (e.g. the
        chained transforms need ``|theta| < pi/2``); if False only the zero set
        itself is singular and both signs are valid.
      tol: a state with ``|margin| <= tol`` counts as singular.
    """

    name: str
    margin: Callable[[Array, Any], Array]
    description: str
    domain: bool = False
    tol: float = 1e-6

    def _inside_margin(self, m: Array) -> BoolArray:
        return ~(m > self.tol) if self.domain else ~(np.abs(m) > self.tol)

    def inside(self, q: Array, params: Any) -> BoolArray:
        """Boolean mask ``(N,)``: True where ``q`` is in the singular set (or outside the domain)."""
        return self._inside_margin(self.margin_of(q, params))

    def margin_of(self, q: Array, params: Any) -> Array:
        """The margin ``(N,)`` of states ``q`` (promoted to 2-D) as floats."""
        return np.asarray(self.margin(np.atleast_2d(q), params), dtype=float)

    def crossed(self, q_prev: Array, q: Array, params: Any) -> BoolArray:
        """Mask ``(N,)``: the state entered the set, or stepped over its zero set, since ``q_prev``."""
        return self.crossed_margins(self.margin_of(q_prev, params), self.margin_of(q, params))

    def crossed_margins(self, m0: Array, m1: Array) -> BoolArray:
        """:meth:`crossed` from the margins before (``m0``) and after (``m1``) the step."""
        out = np.empty(len(m1), dtype=bool)
        crossed_rows(m0, m1, self.tol, self.domain, np.ones(len(m1), dtype=bool), out)
        return out

    def crossed_where(self, m0: Array, m1: Array, active: BoolArray, out: BoolArray) -> int:
        """:meth:`crossed_margins` of the rows where ``active``, into ``out`` (False elsewhere), in one
        compiled pass; returns how many rows crossed."""
        count: int = crossed_rows(m0, m1, self.tol, self.domain, active, out)
        return count


@kernel
def crossed_rows(m0: Array, m1: Array, tol: float, domain: bool, active: BoolArray, out: BoolArray) -> int:
    """Row by row: ``out[i] = active[i] and (m1[i] inside the set (``|m1| <= tol``, or ``m1 <= tol`` for a
    domain; a NaN margin is inside) or sign(m0[i]) sign(m1[i]) < 0)``; returns the count of True."""
    count = 0
    for i in range(m1.shape[0]):
        m = m1[i]
        inside = not (m > tol) if domain else not (abs(m) > tol)
        hit = active[i] and (inside or np.sign(m0[i]) * np.sign(m) < 0)
        out[i] = hit
        count += hit
    return count


def columns(*cols: Array) -> Array:
    """The (N, k) array of the k columns ``cols`` (each (N,)): ``np.stack(cols, axis=-1)``, the same
    values, without its cost per call (the laws assemble their outputs every control period)."""
    out = np.empty((len(cols[0]), len(cols)), dtype=np.result_type(*cols))   # complex steps stay complex
    for i, col in enumerate(cols):
        out[:, i] = col
    return out


def wrap_angle(a: ArrayLike) -> Array:
    """Wrap angles to ``[-pi, pi)``; angles already inside are returned exactly (no rounding of tiny values)."""
    arr = np.asarray(a, dtype=float)
    inside = (arr >= -np.pi) & (arr < np.pi)
    if inside.all():   # the usual case, without computing the wrapped values (a new array, as np.where's)
        return arr.copy() if arr is a else arr
    return np.where(inside, arr, (arr + np.pi) % (2.0 * np.pi) - np.pi)


@dataclasses.dataclass(frozen=True)
class Model:
    """A kinematic (or low-order) plant ``q' = f(t, q, u; params)``.

    Attributes:
      name: registry name (``"unicycle"``, ``"car"``, ...).
      title: one-line description with the thesis equation numbers.
      state_names / input_names: ordered names; the public interface.
      params_cls: frozen dataclass of model parameters (its defaults are the
        thesis's values).
      rhs: ``rhs(t, q, u, params) -> (N, n)``; vectorised.
      singular_sets: singular sets of the model's own vector field and of the
        maps written for it (chained form, input substitutions), by name.
      angle_states: states that are angles modulo 2*pi (wrapped in errors).
      steering_states: steering angles, reported as peak steering metrics.
      vehicle: True for the wheeled vehicles (those get a MuJoCo model).
      equilibrium: ``equilibrium(params) -> (n,)`` when the target is not the origin.
    """

    name: str
    title: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    params_cls: type
    rhs: Callable[[float, Array, Array, Any], Array]
    singular_sets: Mapping[str, SingularSet] = dataclasses.field(default_factory=dict)
    angle_states: tuple[str, ...] = ()
    steering_states: tuple[str, ...] = ()
    vehicle: bool = True
    equilibrium: Callable[[Any], Array] | None = None

    def goal(self, params: Any = None) -> Array:
        """The state the laws stabilise: the origin, unless the plant's equilibrium depends on its
        parameters (e.g. example (3.10): x = (0, 0, -theta))."""
        if self.equilibrium is None:
            return np.zeros(self.n)
        return np.asarray(self.equilibrium(self.params() if params is None else params), dtype=float)

    @property
    def n(self) -> int:
        return len(self.state_names)

    @property
    def m(self) -> int:
        return len(self.input_names)

    def index(self, name: str) -> int:
        try:
            return self.state_names.index(name)
        except ValueError:
            raise errors.unknown_name(f"state of {self.name}", name, self.state_names) from None

    def input_index(self, name: str) -> int:
        try:
            return self.input_names.index(name)
        except ValueError:
            raise errors.unknown_name(f"input of {self.name}", name, self.input_names) from None

    def get(self, q: Array, name: str) -> Array:
        """Column ``name`` of a state batch ``q`` (shape ``(N, n)`` or ``(n,)``)."""
        return np.asarray(q)[..., self.index(name)]

    def params(self, **overrides: Any) -> Any:
        """Parameters with ``overrides`` applied; unknown names raise :class:`UnknownNameError`."""
        return make_params(self.params_cls, overrides, owner=f"model {self.name}")

    def f(self, q: Array, u: Array, params: Any = None, t: float = 0.0) -> Array:
        """Vector field; ``q`` ``(N, n)`` and ``u`` ``(N, m)`` (1-D inputs are promoted)."""
        params = self.params() if params is None else params
        q2 = np.atleast_2d(np.asarray(q, dtype=float))
        u2 = np.atleast_2d(np.asarray(u, dtype=float))
        out = self.rhs(t, q2, u2, params)
        return out if np.ndim(q) == 2 else out[0]

    @property
    def heading_states(self) -> tuple[str, ...]:
        """The angle states that are headings in the world frame (not the steering angles)."""
        return tuple(a for a in self.angle_states if a not in self.steering_states)

    def check_goal_pose(self, pose: Any) -> tuple[float, float, float]:
        """``pose`` = (x, y, heading) as floats; BadParameterError unless this is a vehicle with a
        position and a heading and the pose is three finite numbers."""
        if not (self.vehicle and {"x", "y"} <= set(self.state_names) and self.heading_states):
            raise errors.BadParameterError(f"a goal pose needs a vehicle with x, y and a heading; {self.name} has "
                                           f"states {', '.join(self.state_names)}")
        try:
            values = tuple(float(v) for v in pose)
        except (TypeError, ValueError):
            raise errors.BadParameterError(f"goal must be x, y, heading (three numbers), got {pose!r}") from None
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise errors.BadParameterError(f"goal must be x, y, heading (three finite numbers [m, m, rad]), "
                                           f"got {pose!r}")
        return values[0], values[1], values[2]

    def goal_state(self, pose: Any) -> Array:
        """The state (n,) of the vehicle parked at goal pose ``pose`` = (x, y, heading): the position, every
        heading state at the heading (a trailer aligned), the steering angles 0."""
        x, y, heading = self.check_goal_pose(pose)
        q = np.zeros(self.n)
        q[self.index("x")], q[self.index("y")] = x, y
        for name in self.heading_states:
            q[self.index(name)] = heading
        return q

    def to_goal_frame(self, q: Array, pose: Any) -> Array:
        """States ``q`` (N, n) seen from goal pose ``pose``: the position relative to the goal in the goal's
        axes, every heading minus the goal heading; the steering angles (relative to the body) unchanged."""
        x0, y0, heading = self.check_goal_pose(pose)
        q = np.array(np.atleast_2d(q), dtype=float)
        c, s = math.cos(heading), math.sin(heading)
        ix, iy = self.index("x"), self.index("y")
        dx, dy = q[:, ix] - x0, q[:, iy] - y0
        q[:, ix], q[:, iy] = c * dx + s * dy, -s * dx + c * dy
        for name in self.heading_states:
            q[:, self.index(name)] -= heading
        return q

    def from_goal_frame(self, q: Array, pose: Any) -> Array:
        """The inverse of :meth:`to_goal_frame`: world-frame states of goal-frame states ``q``."""
        x0, y0, heading = self.check_goal_pose(pose)
        q = np.array(np.atleast_2d(q), dtype=float)
        c, s = math.cos(heading), math.sin(heading)
        ix, iy = self.index("x"), self.index("y")
        gx, gy = q[:, ix].copy(), q[:, iy].copy()
        q[:, ix], q[:, iy] = x0 + c * gx - s * gy, y0 + s * gx + c * gy
        for name in self.heading_states:
            q[:, self.index(name)] += heading
        return q

    def state_error(self, q: Array, goal: Array | None = None) -> Array:
        """``q - goal`` with angle states wrapped to ``[-pi, pi)``; shape of ``q``."""
        q = np.asarray(q, dtype=float)
        e = q - (0.0 if goal is None else np.asarray(goal, dtype=float))
        for name in self.angle_states:
            i = self.index(name)
            e[..., i] = wrap_angle(e[..., i])
        return e


    @property
    def error_part_names(self) -> tuple[str, ...]:
        """The parts of :meth:`error_parts`, in order: ``position`` (a model with states x and y),
        ``angle`` (angle or steering states), ``state`` (the remaining states: a plant's)."""
        names = []
        if {"x", "y"} <= set(self.state_names):
            names.append("position")
        if self.angle_states or self.steering_states:
            names.append("angle")
        if self._other_states():
            names.append("state")
        return tuple(names)

    def _other_states(self) -> tuple[str, ...]:
        position = ("x", "y") if {"x", "y"} <= set(self.state_names) else ()
        return tuple(s for s in self.state_names
                     if s not in position and s not in self.angle_states and s not in self.steering_states)

    def error_parts(self, e: Array) -> dict[str, Array]:
        """The state error ``e`` (..., n) of :meth:`state_error` in parts of one unit each, every part
        (...,): ``position`` = hypot(x, y) [m]; ``angle`` = the largest |angle error| over the angle and
        steering states [rad]; ``state`` = the Euclidean norm of the other states (the plants'). The
        verdicts judge each part against the same bound (docs/thesis_results.md)."""
        e = np.asarray(e, dtype=float)
        parts: dict[str, Array] = {}
        for name in self.error_part_names:
            if name == "position":
                parts[name] = np.hypot(self.get(e, "x"), self.get(e, "y"))
            elif name == "angle":
                angles = tuple(self.angle_states) + tuple(self.steering_states)
                parts[name] = abs_max([self.get(e, a) for a in angles])
            else:
                others = self._other_states()
                parts[name] = np.linalg.norm(np.stack([self.get(e, s) for s in others], axis=-1), axis=-1)
        return parts


def abs_max(cols: list[Array]) -> Array:
    """The largest ``|col|`` of ``cols`` (each of one shape) at each element: the values of
    ``np.max(np.abs(np.stack(cols, axis=-1)), axis=-1)`` (NaN if any is NaN), without its reduction over a
    short last axis."""
    out = np.abs(cols[0])
    for col in cols[1:]:
        out = np.maximum(out, np.abs(col))
    return out


def make_params(cls: type, overrides: Mapping[str, Any], *, owner: str) -> Any:
    """Build frozen dataclass ``cls`` with ``overrides``, validating names and finiteness."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in overrides:
        if key not in fields:
            raise errors.unknown_name(f"parameter of {owner}", key, fields)
    values: dict[str, Any] = {}
    for key, val in overrides.items():
        default = getattr(cls(), key)
        values[key] = coerce_like(default, val, name=key, owner=owner)
    obj = dataclasses.replace(cls(), **values)
    validate = getattr(obj, "validate", None)
    if validate is not None:
        validate()
    return obj


def coerce_like(default: Any, val: Any, *, name: str, owner: str) -> Any:
    """Convert ``val`` to the type of ``default`` (bool, int, float, str, tuple of floats)."""
    if isinstance(default, bool):
        if isinstance(val, str):
            low = val.strip().lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise errors.BadParameterError(
                f"parameter {name!r} of {owner} must be a boolean (true/false), got {val!r}")
        return bool(val)
    if isinstance(default, str):
        return str(val)
    if isinstance(default, tuple):
        items = val.split(",") if isinstance(val, str) else (list(val) if np.iterable(val) else [val])
        try:
            out = tuple(float(x) for x in items)
        except (TypeError, ValueError):
            raise errors.BadParameterError(
                f"parameter {name!r} of {owner} must be a comma-separated list of numbers, got {val!r}") from None
        if not np.all(np.isfinite(out)):
            raise errors.NonFiniteError(f"parameter {name!r} of {owner} must be finite, got {val!r}")
        return out
    if isinstance(default, (int, float)):
        try:
            num = float(val)
        except (TypeError, ValueError):
            raise errors.BadParameterError(
                f"parameter {name!r} of {owner} must be a number, got {val!r}") from None
        if not np.isfinite(num):
            raise errors.NonFiniteError(f"parameter {name!r} of {owner} must be finite, got {val!r}")
        if isinstance(default, int):
            if num != int(num):
                raise errors.BadParameterError(
                    f"parameter {name!r} of {owner} must be an integer, got {val!r}")
            return int(num)
        return num
    return val


def require_positive(owner: str, **values: float) -> None:
    """Raise :class:`BadParameterError` naming the first non-positive value."""
    for key, val in values.items():
        if not val > 0:
            raise errors.BadParameterError(f"parameter {key!r} of {owner} must be > 0, got {val!r}")
