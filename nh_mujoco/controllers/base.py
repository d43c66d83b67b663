"""Controller protocol and registry.

A controller is a plain object: gains in a frozen dataclass (``Gains``, with the
thesis's equation numbers in its docstring), internal states reset from ``q0``,
and a sampled update ``u = ctrl.step(t, q)`` called every control period ``dt``
(zero-order hold).  Everything is vectorised over a leading batch axis: ``q`` is
``(N, n)``, ``u`` is ``(N, m)``, internal states are ``(N, k)``.  Controllers know
nothing of MuJoCo; they read and return the *physical* state and inputs of their
model (``nh_mujoco.kinematics``), converting to the thesis's conventions inside.

Subclasses implement
  ``initial_state(q0) -> xi0``          (N, k); default: no internal state
  ``output(t, q, xi) -> u``             the feedback law
  ``xi_rate(t, q, xi) -> xi'``          internal-state dynamics (integral terms,
                                        adaptive weights, super-twisting states)
and may override ``update`` for discrete logic (phase latches).  The default
sampled update integrates ``xi`` by forward Euler over ``dt``, as a digital
controller does.  Laws with ``smooth = True`` can also be simulated in
continuous time (``q`` and ``xi`` integrated together by ``solve_ivp``).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, Mapping

import numpy as np

from nh_mujoco import errors
from nh_mujoco.kinematics import Model, SingularSet, get_model
from nh_mujoco.kinematics.base import Array, make_params


@dataclasses.dataclass(frozen=True)
class NoGains:
    """A law without tunable parameters."""

    def validate(self) -> None:
        pass


class Controller:
    """Base class; see the module docstring."""

    name: ClassVar[str] = ""          # registry name, e.g. "aismc"
    vehicle: ClassVar[str] = ""       # model name, e.g. "unicycle"
    title: ClassVar[str] = ""         # one line, with the reference
    Gains: ClassVar[type] = NoGains
    smooth: bool = False              # continuous-time simulation allowed (a law may clear it per instance)
    xi_names: ClassVar[tuple[str, ...]] = ()   # names of the internal states (columns of xi)

    def __init__(self, gains: Any = None, model_params: Any = None) -> None:
        self.model: Model = get_model(self.vehicle)
        # subclasses narrow ``gains`` (and, bound to one model, ``model_params``) to their dataclasses
        self.gains: Any = self.Gains() if gains is None else gains
        self.model_params: Any = self.model.params() if model_params is None else model_params
        self.dt: float | None = None
        self.xi: Array | None = None
        self.t0 = 0.0

    # -- interface --------------------------------------------------------------------------
    def initial_state(self, q0: Array) -> Array:
        return np.zeros((len(q0), len(self.xi_names)))

    def output(self, t: float, q: Array, xi: Array) -> Array:
        raise NotImplementedError

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        return np.zeros_like(xi)

    def update(self, t: float, q: Array, xi: Array, u: Array, dt: float) -> Array:
        """Internal state at ``t + dt`` (default: forward Euler of ``xi_rate``)."""
        if xi.shape[1] == 0:
            return xi
        return xi + dt * self.xi_rate(t, q, xi)

    def singular_sets(self) -> tuple[SingularSet, ...]:
        """Singular sets of the maps this law uses (the model's own are always checked)."""
        return ()

    def run_info(self) -> dict[str, Array]:
        """Per-run values for the metrics, e.g. ``{"phase_switch_time": (N,)}``."""
        return {}

    def goal_state(self) -> Array:
        """The state the law stabilises, which verdicts measure the error to: the model's goal (the
        origin), or a goal pose's state (``nh_mujoco.controllers.goal``)."""
        return self.model.goal(self.model_params)

    # -- sampled-data use ---------------------------------------------------------------------
    def reset(self, q0: Array, dt: float, t0: float = 0.0) -> None:
        q0 = np.atleast_2d(np.asarray(q0, dtype=float))
        self.dt = float(dt)
        self.t0 = float(t0)
        self.xi = np.asarray(self.initial_state(q0), dtype=float).reshape(len(q0), -1)

    def step(self, t: float, q: Array) -> Array:
        """Input to hold over ``[t, t + dt)`` for measured state ``q`` (N, n); advances ``xi``."""
        if self.xi is None or self.dt is None:   # reset() sets both
            raise RuntimeError("call reset(q0, dt) before step()")
        q = np.atleast_2d(q)
        u = self.output(t, q, self.xi)
        self.xi = self.update(t, q, self.xi, u, self.dt)
        return u

    def config(self) -> dict[str, Any]:
        return {"name": self.name, "vehicle": self.vehicle, "title": self.title,
                "gains": dataclasses.asdict(self.gains)}


# --- registry -----------------------------------------------------------------------------------

REGISTRY: dict[str, dict[str, type[Controller]]] = {}


def register(cls: type[Controller]) -> type[Controller]:
    """Class decorator: add ``cls`` under ``(cls.name, cls.vehicle)``; a duplicate raises."""
    if not cls.name or not cls.vehicle:
        raise TypeError(f"{cls.__name__} needs class attributes name and vehicle")
    get_model(cls.vehicle)
    per = REGISTRY.setdefault(cls.name, {})
    if cls.vehicle in per:
        raise ValueError(f"controller {cls.name!r} for {cls.vehicle!r} registered twice")
    per[cls.vehicle] = cls
    return cls


def controller_class(name: str, vehicle: str) -> type[Controller]:
    if name not in REGISTRY:
        raise errors.unknown_name("controller", name, REGISTRY)
    per = REGISTRY[name]
    if vehicle not in per:
        get_model(vehicle)  # unknown vehicle -> its own message
        raise errors.UnknownNameError(
            f"controller {name!r} does not apply to vehicle {vehicle!r}; it applies to: {', '.join(sorted(per))}")
    return per[vehicle]


def make_controller(name: str, vehicle: str, gains: Mapping[str, Any] | None = None,
                    model_params: Mapping[str, Any] | None = None) -> Controller:
    """Controller ``name`` for ``vehicle`` with gain and model-parameter overrides (validated)."""
    cls = controller_class(name, vehicle)
    g = make_params(cls.Gains, gains or {}, owner=f"controller {name} on {vehicle}")
    mp = get_model(vehicle).params(**(model_params or {}))
    return cls(gains=g, model_params=mp)


# --- small shared helpers for the laws -------------------------------------------------------

def sig(x: Array, p: float) -> Array:
    """``|x|**p * sign(x)`` (the super-twisting power), with sig(0) = 0 for every p >= 0."""
    return np.abs(x) ** p * np.sign(x)
