"""Chapter 4: "adaptive backstepping" for systems with drift, rigid body (4.5)-(4.29) and ENDI (4.32)-(4.71).

What the thesis does, for both plants:

1. an input choice that makes the model a chain of integrators ending in an
   *unactuated* state: rigid body (4.8) ``u1 = x2 - J23 x2 x3``, ``u2 = x3 - J31 x3 x1``
   gives ``x1' = x2, x2' = x3 + theta phi(x1), x3' = J12 x1 x2`` (4.9); ENDI (4.35)
   ``u1 = x2``, ``u2 = x3`` gives ``x1' = x4, x4' = x2, x2' = x5, x5' = x3 + theta phi(x1),
   x3' = x1 x5 - x2 x4``.  ``theta phi(x1)`` (``phi(x1) = x1``; the thesis gives no other
   phi) is read as the plant's matched uncertainty (``nh_mujoco.kinematics.plants``,
   parameter ``theta``, default 0 = the printed plant): a controller that does not know
   theta cannot put it in its input;
2. backstepping down the chain, *treating the unactuated last state (x3) as a virtual
   input*: ``z = T(x) = A x + B theta_hat phi(x1)`` ((4.26), (4.66));
3. at the last step the estimate term is renamed ``theta_hat phi(x1) = v - theta_hat``
   with ``v = theta_hat (phi(x1) + 1)``, and ``v'`` is then *chosen freely* ((4.19), (4.59))
   together with ``theta_hat'`` ((4.20), (4.60)), which makes the z-system linear and
   Hurwitz ((4.24), (4.64)).

Step 3 is where the construction breaks: ``v`` is a function of ``theta_hat`` and ``x1``,
so ``v' = theta_hat' (phi + 1) + theta_hat phi'(x1) x1'`` is not free.  The implementable
dynamic feedback closest to the text (this module) keeps ``v`` and ``theta_hat`` as
controller states integrated by the chosen ``v'`` and ``theta_hat'``, and applies the
inputs of step 1.  Those inputs do not contain ``v`` or ``theta_hat`` at all: the
controller states never reach the plant, and the closed loop on the REAL plant is the
open chain of step 1, whatever the adaptive part does.

* rigid body (J = 1, 2, 3: J12 = -1/3; the thesis gives no inertias): ``x1'' = x3``,
  ``x3 = x3(0) + J12 (x1^2 - x1(0)^2) / 2``, i.e. ``x1'' = const + (J12 / 2) x1^2`` with no
  damping; from the thesis's IC x = (0.2, 0.3, -0.2) ``x1'' <= -0.19``: finite-time
  blow-up at t = 9.83 s (continuous mode, status ``diverged``).  Sampled at dt = 0.01 the
  zero-order hold stops cancelling ``J23 x2 x3`` once |x| ~ 10, which stalls the escape
  at |x| ~ 1e3 (``not_converged``; ~1e4 at dt = 1e-3): an artefact, not stabilisation.
* ENDI: ``x1'''' = x3``, ``x3' = x1 x5 - x2 x4``: a chain of four integrators with no
  feedback; ``diverged`` (|x| > 1e6) between t = 5.3 s and 9.4 s from every thesis IC.

In z-coordinates (controller's own ``z``, built with ``v - theta_hat`` in place of
``theta_hat phi(x1)``) the real closed loop is the thesis's z-loop *plus* the
mismatch ``e = v - theta_hat (phi(x1) + 1)``:
rigid body ``z1' = z2 - z1 - x1 + theta_tilde phi - e``, ``z2' = -z2 - z1 + 2 theta_tilde phi
- 2 e``; the thesis sets ``e = 0`` for all t, but ``e' != 0`` (see :func:`rigid_relation_rate`).
The thesis's own claim is checked by :func:`rigid_z_loop_thesis` / :func:`endi_z_loop_thesis`:
those z-loops do converge (locally exponentially: their linear part is the Hurwitz M
of (4.24)/(4.64); the ``theta_tilde phi(x1)`` terms are quadratic), but a trajectory of
them mapped back through (4.28)/(4.68) is not a trajectory of the plant (its x3' is not
``J12 x1 x2`` / ``x1 x5 - x2 x4``; tests/test_ch4.py).

ERRATA found here (algebra checked with sympy, tests/test_ch4.py):

* The adaptive laws (4.20)/(4.60)/(4.71) contain the unknown ``theta_tilde``
  (``theta_hat' = -theta_tilde' = ... + theta_tilde``); implementable: drop that term.
* (4.17) prints ``-2 theta_tilde phi``; it is ``+2 theta_tilde phi`` (from (4.16)).  Hence
  (4.19) should read ``theta_tilde {(z1 + 2 z2) phi + theta_tilde'}`` and the law
  ``theta_tilde' = -(z1 + 2 z2) phi - theta_tilde``; with the printed
  ``(2 z2 - z1) phi - theta_tilde`` of (4.20)/(4.29),
  ``V' = -x1^2 - z1^2 - z2^2 - theta_tilde^2 + 4 theta_tilde phi(x1) z2``, not (4.23).
* (4.19): ``v' = -x1 x2 - ...`` cancels ``J12 x1 x2`` only if J12 = 1; it should be
  ``-J12 x1 x2``.
* (4.28): ``A_hat B = -B_hat`` (the text says ``A_hat B = B_hat``); (4.68) is right.
* ENDI (4.58): ``V4 = V3 + z4^2 / 2 + theta_tilde^2`` would give ``2 theta_tilde theta_tilde'``;
  (4.69)/(4.70) use ``theta_tilde^2 / 2``, as here.  (4.56)-(4.59) are otherwise correct.
* Figs. 4.1 and 4.2 use the same initial state: (x1, z1, z2) = (0.2, 0.5, 0.8) is
  x = (0.2, 0.3, -0.2) by (4.27) with theta_hat(0) = 0.
* Figs. 4.7-4.11 vary a "gain k" (k = -1, 2, -2, -theta_hat) that appears nowhere in the
  chapter's equations; it cannot be reproduced.

The implementable law uses the corrected signs and ``J12`` (it changes only the
controller's internal states, never the input).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from nh_mujoco.controllers.base import Controller, register
from nh_mujoco.kinematics.base import Array
from nh_mujoco.kinematics.plants import RigidBodyParams


def phi(x1: Array) -> Array:
    """The known regressor ``phi(x1) = x1`` (phi(0) = 0, as section 4.3 requires)."""
    return x1


# --- the transforms (4.26)/(4.28) and (4.66)/(4.68) ------------------------------------------------

RIGID_A = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 1.0]])           # (4.26)
RIGID_B = np.array([0.0, 0.0, 1.0])
RIGID_A_HAT = np.array([[1.0, 0.0, 0.0], [-1.0, 1.0, 0.0], [0.0, -2.0, 1.0]])     # (4.28)
RIGID_B_HAT = np.array([0.0, 0.0, -1.0])

ENDI_A = np.array([[1.0, 0.0, 0.0, 0.0, 0.0],                                     # (4.66)
                   [1.0, 0.0, 0.0, 1.0, 0.0],
                   [2.0, 1.0, 0.0, 2.0, 0.0],
                   [3.0, 3.0, 0.0, 5.0, 1.0],
                   [5.0, 9.0, 1.0, 10.0, 4.0]])
ENDI_B = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
ENDI_A_HAT = np.array([[1.0, 0.0, 0.0, 0.0, 0.0],                                 # (4.68)
                       [0.0, -2.0, 1.0, 0.0, 0.0],
                       [-3.0, 4.0, 3.0, -4.0, 1.0],
                       [-1.0, 1.0, 0.0, 0.0, 0.0],
                       [2.0, 1.0, -3.0, 1.0, 0.0]])
ENDI_B_HAT = np.array([0.0, 0.0, -1.0, 0.0, 0.0])

#: M of (4.24) and (4.64): the linear part of the thesis's z-loops (symmetric part -I).
RIGID_M = np.array([[-1.0, 1.0, 0.0], [-1.0, -1.0, 1.0], [0.0, -1.0, -1.0]])
ENDI_M = np.array([[-1.0, 1.0, 0.0, 0.0, 0.0],
                   [-1.0, -1.0, 1.0, 0.0, 0.0],
                   [0.0, -1.0, -1.0, 1.0, 0.0],
                   [0.0, 0.0, -1.0, -1.0, 1.0],
                   [0.0, 0.0, 0.0, -1.0, -1.0]])


def to_z(A: Array, B: Array, x: Array, theta_hat: Array) -> Array:
    """``z = A x + B theta_hat phi(x1)`` ((4.26)/(4.66)); ``x`` (N, n) -> (N, n)."""
    x = np.atleast_2d(x)
    return x @ A.T + (np.asarray(theta_hat) * phi(x[:, 0]))[:, None] * B


def from_z(A_hat: Array, B_hat: Array, z: Array, theta_hat: Array) -> Array:
    """``x = A_hat z + B_hat theta_hat phi(x1)`` ((4.28)/(4.68)); ``z[:, 0] = x1``."""
    z = np.atleast_2d(z)
    return z @ A_hat.T + (np.asarray(theta_hat) * phi(z[:, 0]))[:, None] * B_hat


def rigid_q_from_z(x1: float, z1: float, z2: float, theta_hat: float = 0.0) -> Array:
    """Plant state for the thesis's (x1, z1, z2) of Fig. 4.1 by (4.27): (0.2, 0.5, 0.8) -> (0.2, 0.3, -0.2)."""
    q: Array = from_z(RIGID_A_HAT, RIGID_B_HAT, np.array([[x1, z1, z2]]), np.array([theta_hat]))[0]
    return q


# --- the thesis's z closed loops, exactly as printed ----------------------------------------------

def rigid_z_loop_thesis(zeta: Array) -> Array:
    """(4.29) as printed; ``zeta = (x1, z1, z2, theta_tilde)`` (N, 4)."""
    x1, z1, z2, tt = np.atleast_2d(zeta).T
    p = phi(x1)
    return np.stack([z1 - x1,
                     z2 - z1 - x1 + tt * p,
                     -z2 - z1 + 2.0 * tt * p,
                     (2.0 * z2 - z1) * p - tt], axis=-1)


def endi_z_loop_thesis(zeta: Array) -> Array:
    """(4.63) with the adaptive law (4.60)/(4.71); ``zeta = (x1, z1, z2, z3, z4, theta_tilde)`` (N, 6)."""
    x1, z1, z2, z3, z4, tt = np.atleast_2d(zeta).T
    p = phi(x1)
    return np.stack([z1 - x1,
                     z2 - z1 - x1,
                     z3 - z2 - z1,
                     z4 - z3 - z2 + tt * p,
                     -z4 - z3 + 4.0 * tt * p,
                     -(z3 + 4.0 * z4) * p - tt], axis=-1)


# --- the implementable dynamic feedback ------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class AdaptiveBacksteppingGains:
    """Chapter 4 adaptive backstepping.  The feedback coefficients are fixed by the derivation.

    ``theta_hat0``: initial estimate (not given by the thesis: 0); ``v(0) = theta_hat0
    (phi(x1(0)) + 1)``, so the relation ``v = theta_hat (phi + 1)`` holds at t = 0.
    The "gain k" of Figs. 4.7-4.11 is never defined in the thesis and is not offered.
    """

    theta_hat0: float = 0.0

    def validate(self) -> None:
        pass


class AdaptiveBackstepping(Controller):
    """Common part: internal states ``(v, theta_hat)``, inputs of step 1, rates of step 3."""

    name = "adaptive_backstepping"
    Gains = AdaptiveBacksteppingGains
    gains: AdaptiveBacksteppingGains
    xi_names = ("v", "theta_hat")
    smooth = True

    def initial_state(self, q0: Array) -> Array:
        th0 = float(self.gains.theta_hat0)
        x1 = self.model.get(np.atleast_2d(q0), "x1")
        return np.stack([th0 * (phi(x1) + 1.0), np.full(len(x1), th0)], axis=-1)

    def relation_residual(self, q: Array, xi: Array) -> Array:
        """``e = v - theta_hat (phi(x1) + 1)``: zero in the thesis's derivation, not along the loop."""
        return xi[:, 0] - xi[:, 1] * (phi(self.model.get(np.atleast_2d(q), "x1")) + 1.0)

    def z(self, q: Array, xi: Array) -> Array:
        """The controller's z = (x1, z1, ...), with ``v - theta_hat`` in place of ``theta_hat phi(x1)``."""
        raise NotImplementedError

    def rates(self, q: Array, xi: Array) -> tuple[Array, Array]:
        """``(v', theta_hat')`` of the chosen laws."""
        raise NotImplementedError

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        v_rate, th_rate = self.rates(q, xi)
        return np.stack([v_rate, th_rate], axis=-1)


@register
class RigidBodyAdaptiveBackstepping(AdaptiveBackstepping):
    """Rigid body (4.8)-(4.20): u from (4.8); ``v' = -J12 x1 x2 - 3 z2 + z1 + 2 x1 + theta_hat'``,
    ``theta_hat' = (z1 + 2 z2) phi(x1)`` (signs and J12 corrected, unknown theta_tilde dropped)."""

    vehicle = "rigid_body"
    model_params: RigidBodyParams
    title = "adaptive backstepping for the rigid body, thesis ch. 4 (4.8)-(4.29), implementable reading"

    def output(self, t: float, q: Array, xi: Array) -> Array:
        p = self.model_params
        x1, x2, x3 = (self.model.get(q, nm) for nm in ("x1", "x2", "x3"))
        return np.stack([x2 - p.J23 * x2 * x3, x3 - p.J31 * x3 * x1], axis=-1)   # (4.8)

    def z(self, q: Array, xi: Array) -> Array:
        x1, x2, x3 = (self.model.get(q, nm) for nm in ("x1", "x2", "x3"))
        z1 = x1 + x2
        z2 = x3 + 2.0 * z1 + xi[:, 0] - xi[:, 1]
        return np.stack([x1, z1, z2], axis=-1)

    def rates(self, q: Array, xi: Array) -> tuple[Array, Array]:
        x1, z1, z2 = self.z(q, xi).T
        x2 = self.model.get(q, "x2")
        th_rate = (z1 + 2.0 * z2) * phi(x1)
        v_rate = -self.model_params.J12 * x1 * x2 - 3.0 * z2 + z1 + 2.0 * x1 + th_rate
        return v_rate, th_rate


@register
class EndiAdaptiveBackstepping(AdaptiveBackstepping):
    """ENDI (4.35)-(4.62): u1 = x2, u2 = x3; ``v'`` (4.59), ``theta_hat' = (z3 + 4 z4) phi(x1)``
    ((4.60) without the unknown theta_tilde)."""

    vehicle = "endi"
    title = "adaptive backstepping for the extended nonholonomic double integrator, thesis ch. 4 (4.35)-(4.71)"

    def output(self, t: float, q: Array, xi: Array) -> Array:
        return np.stack([self.model.get(q, "x2"), self.model.get(q, "x3")], axis=-1)   # (4.35)

    def z(self, q: Array, xi: Array) -> Array:
        x1, x2, x3, x4, x5 = (self.model.get(q, nm) for nm in ("x1", "x2", "x3", "x4", "x5"))
        z1 = x4 + x1                                                  # (4.65)
        z2 = x2 + 2.0 * z1
        z3 = x5 + 3.0 * z2 - z1 - 2.0 * x1
        z4 = x3 + 4.0 * z3 - 3.0 * z2 - 4.0 * z1 + 3.0 * x1 + xi[:, 0] - xi[:, 1]
        return np.stack([x1, z1, z2, z3, z4], axis=-1)

    def rates(self, q: Array, xi: Array) -> tuple[Array, Array]:
        x1, z1, z2, z3, z4 = self.z(q, xi).T
        x2, x4, x5 = (self.model.get(q, nm) for nm in ("x2", "x4", "x5"))
        beta = x1 * x5 - x2 * x4                                      # (4.57)
        th_rate = (z3 + 4.0 * z4) * phi(x1)
        v_rate = -beta - 5.0 * z4 + 6.0 * z3 + 5.0 * z2 - 10.0 * z1 - x1 + th_rate   # (4.59)
        return v_rate, th_rate


def rigid_relation_rate(ctrl: RigidBodyAdaptiveBackstepping, q: Array, xi: Array) -> Array:
    """``e'`` along the real loop, ``e = v - theta_hat (phi + 1)``:
    ``-J12 x1 x2 - 3 z2 + z1 + 2 x1 - theta_hat' phi(x1) - theta_hat x2`` (derived in the module docstring)."""
    x1, z1, z2 = ctrl.z(q, xi).T
    x2 = ctrl.model.get(q, "x2")
    _, th_rate = ctrl.rates(q, xi)
    rate: Array = -ctrl.model_params.J12 * x1 * x2 - 3.0 * z2 + z1 + 2.0 * x1 - th_rate * phi(x1) - xi[:, 1] * x2
    return rate
