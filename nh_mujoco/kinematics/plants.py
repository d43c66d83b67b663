"""The non-vehicle plants of chapters 3 and 4.

example31   Example 3.1 (3.42): x1' = x2, x2' = beta sin(x1) + u + d(t),
            d(t) = d_amp cos(2 pi d_freq t)  (thesis: beta = 1, |d| <= D = 1, f = 0.5 Hz)
backstep310 Example (3.10): x1' = x2, x2' = x3 + theta, x3' = u  (theta unknown to the law;
            the thesis does not give its value: default 1.0).  Its equilibrium with u = 0 is
            x = (0, 0, -theta), not the origin (unless theta = 0): the backstepping law
            drives x1, z1 = x1 + x2 and z2 = x3 + 2 z1 + theta_hat to 0 and theta_hat to theta.
rigid_body  (4.5)-(4.7): x1' = J23 x2 x3 + u1, x2' = J31 x3 x1 + u2 + theta phi(x1),
            x3' = J12 x1 x2, J23 = (J2 - J3)/J1, J31 = (J3 - J1)/J2, J12 = (J1 - J2)/J3.
            (4.7b) prints J13 where (4.6) has J31; (4.6) is used.  The thesis gives no
            inertias (default 1, 2, 3) and no value for the unknown theta (default 0:
            the printed plant); phi(x1) = x1.
endi        ENDI (4.32): x1' = x4, x2' = x5, x3' = x1 x5 - x2 x4, x4' = u1, x5' = u2 + theta phi(x1)
            (theta default 0: the printed plant; phi(x1) = x1).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from nh_mujoco.kinematics.base import Array, Model, require_positive


@dataclasses.dataclass(frozen=True)
class Example31Params:
    """Example 3.1 (3.42). ``beta``: plant parameter; ``d_amp``/``d_freq``: disturbance cos(2 pi f t)."""

    beta: float = 1.0
    d_amp: float = 1.0
    d_freq: float = 0.5

    def validate(self) -> None:
        pass

    def disturbance(self, t: float) -> float:
        d: float = self.d_amp * np.cos(2.0 * np.pi * self.d_freq * t)
        return d


@dataclasses.dataclass(frozen=True)
class Backstep310Params:
    """Example (3.10). ``theta``: the constant unknown to the law (not given by the thesis)."""

    theta: float = 1.0

    def validate(self) -> None:
        pass


@dataclasses.dataclass(frozen=True)
class RigidBodyParams:
    """Rigid body (4.5)-(4.7). Principal inertias J1..J3 (not given by the thesis); ``theta``: matched uncertainty."""

    J1: float = 1.0
    J2: float = 2.0
    J3: float = 3.0
    theta: float = 0.0

    def validate(self) -> None:
        require_positive("model rigid_body", J1=self.J1, J2=self.J2, J3=self.J3)

    @property
    def J23(self) -> float:
        return (self.J2 - self.J3) / self.J1

    @property
    def J31(self) -> float:
        return (self.J3 - self.J1) / self.J2

    @property
    def J12(self) -> float:
        return (self.J1 - self.J2) / self.J3


@dataclasses.dataclass(frozen=True)
class EndiParams:
    """ENDI (4.32). ``theta``: matched uncertainty theta*x1 in the u2 channel (0: the printed plant)."""

    theta: float = 0.0

    def validate(self) -> None:
        pass


def _example31(t: float, q: Array, u: Array, p: Example31Params) -> Array:
    x1, x2 = q.T
    return np.stack([x2, p.beta * np.sin(x1) + u[:, 0] + p.disturbance(t)], axis=-1)


def _backstep310(t: float, q: Array, u: Array, p: Backstep310Params) -> Array:
    x1, x2, x3 = q.T
    return np.stack([x2, x3 + p.theta, u[:, 0]], axis=-1)


def _rigid_body(t: float, q: Array, u: Array, p: RigidBodyParams) -> Array:
    x1, x2, x3 = q.T
    u1, u2 = u.T
    return np.stack([p.J23 * x2 * x3 + u1, p.J31 * x3 * x1 + u2 + p.theta * x1, p.J12 * x1 * x2], axis=-1)


def _endi(t: float, q: Array, u: Array, p: EndiParams) -> Array:
    x1, x2, x3, x4, x5 = q.T
    u1, u2 = u.T
    return np.stack([x4, x5, x1 * x5 - x2 * x4, u1, u2 + p.theta * x1], axis=-1)


EXAMPLE31 = Model("example31", "second-order plant with matched disturbance, Example 3.1 (3.42)",
                  ("x1", "x2"), ("u",), Example31Params, _example31, vehicle=False)
BACKSTEP310 = Model("backstep310", "strict-feedback example (3.10) with unknown constant",
                    ("x1", "x2", "x3"), ("u",), Backstep310Params, _backstep310, vehicle=False,
                    # x2' = x3 + theta: the equilibrium with x1 = x2 = 0 is x3 = -theta, not the origin
                    equilibrium=lambda p: np.array([0.0, 0.0, -p.theta]))
RIGID_BODY = Model("rigid_body", "rigid body with two torques (4.5)-(4.7)",
                   ("x1", "x2", "x3"), ("u1", "u2"), RigidBodyParams, _rigid_body, vehicle=False)
ENDI = Model("endi", "extended nonholonomic double integrator (4.32)",
             ("x1", "x2", "x3", "x4", "x5"), ("u1", "u2"), EndiParams, _endi, vehicle=False)

PLANTS = {m.name: m for m in (EXAMPLE31, BACKSTEP310, RIGID_BODY, ENDI)}
