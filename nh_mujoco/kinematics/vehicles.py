"""Kinematic models of the four wheeled vehicles.

State and input names are the public interface (README, CSV columns, CLI).
``v`` is always the rear-axle speed of the (front) vehicle.  The thesis drives
some models by the *front-wheel* speed (model (5.56), its ``u1``); the one
conversion between the two is :func:`rear_axle_speed` / :func:`front_wheel_speed`.

unicycle  (5.20), (6.18)            state (x, y, theta)                      inputs (v, omega)
car       (5.37), (6.29), ERRATA   state (x, y, theta, phi)                 inputs (v, phi_rate)
    x' = v cos(theta), y' = v sin(theta), theta' = v tan(phi) / l, phi' = phi_rate
car_trailer (5.56), ERRATA          state (x, y, theta, phi, theta1)         inputs (v, phi_rate)
    the car, plus a trailer hitched at the car's rear-axle centre, axle at d behind:
    theta1' = (v / d) sin(theta - theta1)
firetruck (6.34), ERRATA            state (x, y, theta0, phi0, theta1, phi1) inputs (v, phi0_rate, phi1_rate)
    tractor as the car (wheelbase l0); trailer hitched at the tractor's rear-axle
    centre, its tiller-steered axle l1 behind the hitch:
    theta1' = -v sin(theta1 - theta0 + phi1) / (l1 cos(phi1))
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import numpy as np

from nh_mujoco.kinematics.base import Array, Model, SingularSet, columns, require_positive


@dataclasses.dataclass(frozen=True)
class UnicycleParams:
    """The unicycle has no geometric parameter in its kinematic model."""

    def validate(self) -> None:
        pass


@dataclasses.dataclass(frozen=True)
class CarParams:
    """Front-steered car. ``l``: wheelbase [m] (thesis: l = 1)."""

    l: float = 1.0

    def validate(self) -> None:
        require_positive("model car", l=self.l)


@dataclasses.dataclass(frozen=True)
class CarTrailerParams:
    """Car with on-axle trailer. ``l``: car wheelbase [m]; ``d``: hitch-to-trailer-axle [m] (thesis: 1, 1)."""

    l: float = 1.0
    d: float = 1.0

    def validate(self) -> None:
        require_positive("model car_trailer", l=self.l, d=self.d)


@dataclasses.dataclass(frozen=True)
class FiretruckParams:
    """Firetruck. ``l0``: tractor wheelbase [m]; ``l1``: hitch to the trailer's steered axle [m] (thesis: 1, 1)."""

    l0: float = 1.0
    l1: float = 1.0

    def validate(self) -> None:
        require_positive("model firetruck", l0=self.l0, l1=self.l1)


def _unicycle(t: float, q: Array, u: Array, p: UnicycleParams) -> Array:
    x, y, th = q.T
    v, w = u.T
    return columns(v * np.cos(th), v * np.sin(th), w)


def _car(t: float, q: Array, u: Array, p: CarParams) -> Array:
    x, y, th, ph = q.T
    v, ph_rate = u.T
    return columns(v * np.cos(th), v * np.sin(th), v * np.tan(ph) / p.l, ph_rate)


def _car_trailer(t: float, q: Array, u: Array, p: CarTrailerParams) -> Array:
    x, y, th, ph, th1 = q.T
    v, ph_rate = u.T
    return columns(v * np.cos(th), v * np.sin(th), v * np.tan(ph) / p.l, ph_rate, v * np.sin(th - th1) / p.d)


def _firetruck(t: float, q: Array, u: Array, p: FiretruckParams) -> Array:
    x, y, th0, ph0, th1, ph1 = q.T
    v, ph0_rate, ph1_rate = u.T
    return columns(v * np.cos(th0), v * np.sin(th0), v * np.tan(ph0) / p.l0, ph0_rate,
                   -v * np.sin(th1 - th0 + ph1) / (p.l1 * np.cos(ph1)), ph1_rate)


def _cos_col(col: int) -> Callable[[Array, Any], Array]:
    return lambda q, p: np.cos(q[:, col])


STEERING = SingularSet("steering", _cos_col(3), "cos(phi) = 0: tan(phi) in theta' = v tan(phi) / l")

UNICYCLE = Model(
    name="unicycle",
    title="differential-drive unicycle (5.20)/(6.18)",
    state_names=("x", "y", "theta"),
    input_names=("v", "omega"),
    params_cls=UnicycleParams,
    rhs=_unicycle,
    angle_states=("theta",),
)

CAR = Model(
    name="car",
    title="front-steered car, rear-axle reference (5.37)/(6.29)",
    state_names=("x", "y", "theta", "phi"),
    input_names=("v", "phi_rate"),
    params_cls=CarParams,
    rhs=_car,
    singular_sets={"steering": STEERING},
    angle_states=("theta",),
    steering_states=("phi",),
)

CAR_TRAILER = Model(
    name="car_trailer",
    title="car with trailer hitched at the rear-axle centre (5.56)",
    state_names=("x", "y", "theta", "phi", "theta1"),
    input_names=("v", "phi_rate"),
    params_cls=CarTrailerParams,
    rhs=_car_trailer,
    singular_sets={"steering": STEERING},
    angle_states=("theta", "theta1"),
    steering_states=("phi",),
)

FIRETRUCK = Model(
    name="firetruck",
    title="firetruck: tractor + trailer with tiller-steered rear axle (6.34)",
    state_names=("x", "y", "theta0", "phi0", "theta1", "phi1"),
    input_names=("v", "phi0_rate", "phi1_rate"),
    params_cls=FiretruckParams,
    rhs=_firetruck,
    singular_sets={
        "steering": SingularSet("steering", _cos_col(3), "cos(phi0) = 0: tan(phi0) in theta0'"),
        "tiller": SingularSet("tiller", _cos_col(5), "cos(phi1) = 0: sec(phi1) in theta1'"),
    },
    angle_states=("theta0", "theta1"),
    steering_states=("phi0", "phi1"),
)


def front_wheel_speed(v: Array, phi: Array) -> Array:
    """Front-wheel speed u1 of the thesis from rear-axle speed v: ``u1 = v / cos(phi)`` (5.56)."""
    return v / np.cos(phi)


def rear_axle_speed(u1: Array, phi: Array) -> Array:
    """Rear-axle speed v from the thesis's front-wheel speed u1: ``v = cos(phi) u1`` (5.56)."""
    return np.cos(phi) * u1


VEHICLES = {m.name: m for m in (UNICYCLE, CAR, CAR_TRAILER, FIRETRUCK)}
