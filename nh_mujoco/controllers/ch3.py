"""Chapter 3 laws: sliding-mode control of Example 3.1 and the adaptive backstepping example (3.10).

Example 3.1, plant (3.42) (``nh_mujoco.kinematics.plants``, model ``example31``)::

    x1' = x2,   x2' = beta sin(x1) + u + d(t),   d(t) = cos(2 pi 0.5 t),  |d| <= D = 1

with the sliding variable ``sigma = x2 + c x1`` (3.44) and three laws:

``smc``   (3.48)-(3.52)  ``u = -c x2 - beta sin(x1) - Gamma sign(sigma)``.
          The thesis never gives Gamma (ERRATA); a sliding mode needs ``Gamma > D``.
          We read (3.52), ``Gamma - D = gamma / sqrt(2)``, as the definition of Gamma
          from the printed ``gamma = 1``: ``Gamma = D + gamma / sqrt(2) = 1.7071``.
          (The remark after Fig. 3.13, "sigma' oscillates between +0.707 and -0.707",
          would rather fit ``Gamma = gamma / sqrt(2) = 0.707 < D``, for which no sliding
          mode exists; that reading is not the default.)
``sta``   (3.53)  ``u = -lambda1 |sigma|^(1/2) sign(sigma) + w``,  ``w' = -lambda2 sign(sigma)``.
``ssta``  (3.54)  ``u = -lambda1 |sigma|^((rho-1)/rho) sign(sigma) + w``,
          ``w' = -lambda2 |sigma|^((rho-2)/rho) sign(sigma)``  (rho = 2 gives ``sta``).

The printed STA/SSTA ``u`` has no equivalent-control term ``-c x2 - beta sin(x1)``
(the SMC has one).  Both are implemented as printed (gain ``equivalent_control =
False``); ``equivalent_control = True`` adds the term.  Without it the super-twisting
state ``w`` has to absorb the whole drift ``c x2 + beta sin(x1) + d(t)`` of sigma.
The super-twisting state ``w`` is the controller's internal state (``xi``), ``w(0) = 0``
(not given by the thesis).

What the laws do on the plant (sampled at ``dt = 0.01``; tests/test_ch3.py):

* ``smc``: sigma is held in a boundary layer ``|sigma| <= (Gamma + D) dt``; the state
  stays within ~2.6e-2 of the origin ("practical" at tol 1e-2), the input chatters
  by ``2 Gamma`` around ``-c x2 - beta sin x1``; at dt = 1e-3 it converges (6.95 s).
* ``sta`` (printed, no equivalent control): converges (|x| < 1e-2 from 5.4 s on); the
  drift's time derivative (``|d'| <= pi`` plus state terms) is dominated by ``lambda2 = 8``.
* ``ssta`` with ``rho = 4``: ``w'`` vanishes with sigma (``|sigma|^(1/2)``), so ``w``
  cannot follow the non-vanishing ``-d(t)``; sigma must stay away from zero (about
  ``(|d'| / lambda2)^2``) for ``w'`` to track ``-d'``: only practical (|x| ~ 2.5e-2);
  with ``d = 0`` the same law converges.

Adaptive backstepping, plant (3.10) (model ``backstep310``, ``theta`` unknown to the law)::

    x1' = x2,  x2' = x3 + theta,  x3' = u
    z1 = x2 + x1,  z2 = x3 + 2 z1 + theta_hat                      (3.14), (3.19)

The thesis chooses ``theta_tilde' = -z1 - 2 z2 - theta_tilde`` and
``u = -3 z2 + z1 + 2 x1 - theta_hat'`` (ERRATA: the printed ``theta_tilde'`` in u and in
(3.20) means ``theta_hat'``; (3.22c) reads ``z2' = -z2 - z1 + 2 theta_tilde``).  With
``theta_hat' = -theta_tilde'`` the adaptive law is ``theta_hat' = z1 + 2 z2 + theta_tilde``:
it contains the unknown ``theta_tilde = theta - theta_hat`` and cannot be implemented
(NEW erratum of (3.20)-(3.22d)).  The implementable law drops that term::

    theta_hat' = z1 + 2 z2,      u = -3 z2 + z1 + 2 x1 - theta_hat' = -5 z2 + 2 x1

and gives ``V2' = -x1^2 - z1^2 - z2^2`` (negative semi-definite); the closed loop in
``(x1, z1, z2, theta_tilde)`` is the *linear* system (3.22a-c) with
``theta_tilde' = -z1 - 2 z2``, whose matrix is Hurwitz (eigenvalues -0.62 +- 2.45j,
-0.88 +- 0.80j; :data:`BACKSTEP_IMPLEMENTABLE_MATRIX`): x -> (0, 0, -theta) (the plant's
equilibrium: x2' = x3 + theta) and theta_hat -> theta.  Gain
``oracle = True`` uses the plant's true theta to add the ``-theta_tilde`` term, which
reproduces (3.22) exactly (a check of the algebra, not a controller).
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller, register, sig
from nh_mujoco.kinematics.base import Array, require_positive
from nh_mujoco.kinematics.plants import Backstep310Params

# --- Example 3.1: sliding-mode laws ---------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class SmcGains:
    """Conventional SMC (3.44)-(3.52).

    ``c``: sliding-surface slope (3.44), > 0 (thesis: 1).  ``gamma``: reaching rate of
    (3.52), > 0 (thesis: 1).  ``D``: the disturbance bound the design assumes, ``|d| <= D``
    (thesis: 1), >= 0.  ``beta``: the law's value of the plant parameter (thesis: 1).
    The thesis does NOT give the switching gain Gamma; here ``Gamma = D + gamma / sqrt(2)``
    (read from (3.51)-(3.52)), so ``gamma > 0`` is exactly the sliding condition ``Gamma > D``.
    """

    owner: ClassVar[str] = "controller smc on example31"

    c: float = 1.0
    gamma: float = 1.0
    D: float = 1.0
    beta: float = 1.0

    @property
    def Gamma(self) -> float:
        return self.D + self.gamma / math.sqrt(2.0)

    def validate(self) -> None:
        require_positive(self.owner, c=self.c, gamma=self.gamma)
        if not self.D >= 0:
            raise errors.BadParameterError(f"parameter 'D' of {self.owner} must be >= 0, got {self.D!r}")


@dataclasses.dataclass(frozen=True)
class StaGains:
    """Super-twisting algorithm (3.53).

    ``c``: surface slope (3.44) (thesis: 1); ``lambda1``, ``lambda2``: STA gains (thesis 5, 8);
    all > 0.  ``beta``: the law's value of beta (thesis: 1; used only with the equivalent
    control).  ``equivalent_control``: add ``-c x2 - beta sin(x1)`` to u (the printed (3.53)
    has no such term: default False).  ``w0``: initial super-twisting state (not given: 0).
    """

    owner: ClassVar[str] = "controller sta on example31"

    c: float = 1.0
    lambda1: float = 5.0
    lambda2: float = 8.0
    beta: float = 1.0
    equivalent_control: bool = False
    w0: float = 0.0

    rho: ClassVar[float] = 2.0

    def validate(self) -> None:
        require_positive(self.owner, c=self.c, lambda1=self.lambda1, lambda2=self.lambda2)


@dataclasses.dataclass(frozen=True)
class SstaGains(StaGains):
    """Smooth super-twisting algorithm (3.54).

    As :class:`StaGains` with the thesis's ``lambda1 = 10``, ``lambda2 = 15`` and the power
    ``rho = 4`` (>= 2; rho = 2 is the STA, rho < 2 would make ``|sigma|^((rho-2)/rho)``
    blow up at sigma = 0).
    """

    owner: ClassVar[str] = "controller ssta on example31"

    lambda1: float = 10.0
    lambda2: float = 15.0
    # a gain of the SSTA, a fixed constant (ClassVar) of the STA; instances read it alike
    rho: float = 4.0  # type: ignore[misc]

    def validate(self) -> None:
        super().validate()
        if not self.rho >= 2:
            raise errors.BadParameterError(f"parameter 'rho' of {self.owner} must be >= 2, got {self.rho!r}")


class Example31Law(Controller):
    """Common part of the Example 3.1 laws: the sliding variable and the equivalent control."""

    vehicle = "example31"
    smooth = False
    gains: SmcGains | StaGains

    def sigma(self, q: Array) -> Array:
        """``sigma = x2 + c x1`` (3.44)."""
        q = np.atleast_2d(q)
        return self.model.get(q, "x2") + self.gains.c * self.model.get(q, "x1")

    def equivalent_control(self, q: Array) -> Array:
        """``-c x2 - beta sin(x1)``: cancels the known drift of sigma (3.46)."""
        q = np.atleast_2d(q)
        return -self.gains.c * self.model.get(q, "x2") - self.gains.beta * np.sin(self.model.get(q, "x1"))


@register
class Smc(Example31Law):
    """Conventional SMC on Example 3.1, (3.44)-(3.52)."""

    name = "smc"
    title = "conventional sliding-mode control, thesis Example 3.1 (3.44)-(3.52)"
    Gains = SmcGains
    gains: SmcGains

    def output(self, t: float, q: Array, xi: Array) -> Array:
        u = self.equivalent_control(q) - self.gains.Gamma * np.sign(self.sigma(q))
        return u[:, None]


class SuperTwistingLaw(Example31Law):
    """(Smooth) super-twisting on Example 3.1, (3.53)/(3.54); ``rho = 2`` is the STA."""

    xi_names = ("w",)
    gains: StaGains

    def initial_state(self, q0: Array) -> Array:
        return np.full((len(q0), 1), float(self.gains.w0))

    def output(self, t: float, q: Array, xi: Array) -> Array:
        rho = self.gains.rho
        u = -self.gains.lambda1 * sig(self.sigma(q), (rho - 1.0) / rho) + xi[:, 0]
        if self.gains.equivalent_control:
            u = u + self.equivalent_control(q)
        return u[:, None]

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        rho = self.gains.rho
        return (-self.gains.lambda2 * sig(self.sigma(q), (rho - 2.0) / rho))[:, None]


@register
class Sta(SuperTwistingLaw):
    """Super-twisting algorithm on Example 3.1 (3.53)."""

    name = "sta"
    title = "super-twisting algorithm, thesis Example 3.1 (3.53)"
    Gains = StaGains


@register
class Ssta(SuperTwistingLaw):
    """Smooth super-twisting algorithm on Example 3.1 (3.54)."""

    name = "ssta"
    title = "smooth super-twisting algorithm, thesis Example 3.1 (3.54)"
    Gains = SstaGains


# --- the adaptive backstepping example (3.10)-(3.22) -------------------------------------------

#: Closed-loop matrix of the implementable law in (x1, z1, z2, theta_tilde): (3.22a-c) with
#: (3.22c) corrected and ``theta_tilde' = -z1 - 2 z2`` (the unknown ``-theta_tilde`` dropped).
BACKSTEP_IMPLEMENTABLE_MATRIX = np.array([[-1.0, 1.0, 0.0, 0.0],
                                          [-1.0, -1.0, 1.0, 1.0],
                                          [0.0, -1.0, -1.0, 2.0],
                                          [0.0, -1.0, -2.0, 0.0]])

#: (3.22) as derived (ERRATA (3.22c)), with the printed (3.22d) ``theta_tilde' = -z1 - 2 z2 - theta_tilde``.
BACKSTEP_THESIS_MATRIX = BACKSTEP_IMPLEMENTABLE_MATRIX + np.diag([0.0, 0.0, 0.0, -1.0])


def backstep310_to_z(q: Array, theta_hat: Array, theta: float) -> Array:
    """``(x1, z1, z2, theta_tilde)`` of (3.14)/(3.19) from the plant state and the estimate; (N, 4)."""
    x1, x2, x3 = np.atleast_2d(q).T
    z1 = x2 + x1
    z2 = x3 + 2.0 * z1 + theta_hat
    return np.stack([x1, z1, z2, theta - theta_hat], axis=-1)


def backstep310_q_from_z(x1: float, z1: float, z2: float, theta_hat: float = 0.0) -> Array:
    """Plant state ``(x1, x2, x3)`` for the thesis's initial values ``(x1, z1, z2)`` (Fig. 3.2).

    ``x2 = z1 - x1``, ``x3 = z2 - 2 z1 - theta_hat``; with ``theta_hat(0) = 0`` the thesis's
    (1, 2, 3) is ``x = (1, 1, -1)``.
    """
    return np.array([x1, z1 - x1, z2 - 2.0 * z1 - theta_hat])


@dataclasses.dataclass(frozen=True)
class BacksteppingGains:
    """Adaptive backstepping (3.10)-(3.22).  The feedback coefficients are fixed by the derivation.

    ``theta_hat0``: initial estimate (not given by the thesis: 0).  ``oracle``: add the
    printed ``-theta_tilde`` term to the adaptive law using the plant's TRUE theta
    (reproduces (3.22) exactly; no real controller can do this).  Default False: the
    implementable ``theta_hat' = z1 + 2 z2``.
    """

    theta_hat0: float = 0.0
    oracle: bool = False

    def validate(self) -> None:
        pass


@register
class Backstepping310(Controller):
    """Adaptive backstepping on (3.10): ``u = -3 z2 + z1 + 2 x1 - theta_hat'`` (3.20)-(3.21), ERRATA applied."""

    name = "backstepping"
    vehicle = "backstep310"
    title = "adaptive backstepping, thesis example (3.10)-(3.22), implementable adaptive law"
    Gains = BacksteppingGains
    gains: BacksteppingGains
    model_params: Backstep310Params
    xi_names = ("theta_hat",)
    smooth = True

    def initial_state(self, q0: Array) -> Array:
        return np.full((len(q0), 1), float(self.gains.theta_hat0))

    def _z(self, q: Array, xi: Array) -> tuple[Array, Array, Array]:
        x1, x2, x3 = (self.model.get(q, nm) for nm in ("x1", "x2", "x3"))
        z1 = x2 + x1
        z2 = x3 + 2.0 * z1 + xi[:, 0]
        return x1, z1, z2

    def _theta_hat_rate(self, q: Array, xi: Array) -> Array:
        _, z1, z2 = self._z(q, xi)
        rate = z1 + 2.0 * z2
        if self.gains.oracle:
            rate = rate + (self.model_params.theta - xi[:, 0])
        return rate

    def output(self, t: float, q: Array, xi: Array) -> Array:
        x1, z1, z2 = self._z(q, xi)
        return (-3.0 * z2 + z1 + 2.0 * x1 - self._theta_hat_rate(q, xi))[:, None]

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        return self._theta_hat_rate(q, xi)[:, None]
