"""Adaptive integral sliding mode control (AISMC), thesis chapter 5, (5.2)-(5.72).

One law, three vehicles.  The thesis makes, for every vehicle, the same three moves:

1. an input substitution that turns the model into an integrator chain with
   "uncertainties" F (Step 2): the driving speed is set to ``y / cos(theta)``
   ((5.24), (5.41), (5.59)), so that ``x' = y`` exactly and every further link of
   the chain is ``chain[j]' = chain[j+1] + F_j``; the last link is driven by the
   new input ``v`` (the turn rate / steering rate);
2. a sliding surface ``s = s0 + z`` with ``s0 = sum_j c_j chain[j]`` and binomial
   coefficients ``c`` (1,2,1 / 1,3,3,1 / 1,4,6,4,1; (5.28), (5.46), (5.63)), an
   integral term ``z`` started at ``z(0) = -s0(0)`` so that ``s(0) = 0`` (no
   reaching phase, Step 6), the nominal input
   ``v0 = -sum_{j<n-1} c_j chain[j+1] - k sign(s0)`` ((5.9), (5.30), (5.48), (5.65)),
   ``z' = -sum_{j<n-1} c_j chain[j+1] - v0`` and the compensator
   ``vs = -sum_i c_i w_hat_i phi_i(t) - k sign(s)`` ((5.15), (5.33), (5.52), (5.69));
3. adaptive weights ``w_hat_i`` for ``F_i ~ w_i phi_i(t)`` with basis functions of
   time only (section 5.5).

The per-vehicle classes below only declare data: the thesis's state order, the
chain (as physical state names), the coefficients, which links carry an F term
(with the thesis's formula for it and its basis function), the gains, and the
input substitution (which cosines divide the speed, and whether the thesis's
speed is the front-wheel speed of (5.56)).  The law itself is
:class:`AismcController`.

ERRATA applied (see docs/ERRATA.md):

* The adaptive laws (5.15)/(5.17)/(5.33)/(5.52)/(5.69) are written with the
  unknown ``w_tilde = w - w_hat``.  Two implementable readings are offered, gain
  field ``adaptive``:
  ``"leakage"`` ``w_hat_i' = c_i s phi_i(t) - k_i w_hat_i`` (sigma-modification) and
  ``"pure"``    ``w_hat_i' = c_i s phi_i(t)`` (the leakage gains are then unused).
  Default ``"leakage"``: it is the reading closest to the printed law (it keeps the
  ``-k_i`` term and so uses the ``k_i`` values of section 5.5, which the pure
  reading would ignore), and it bounds ``w_hat`` whenever ``s`` is bounded, while
  the pure integrator has nothing against parameter drift when ``s`` stays away
  from 0 (measured over 30 s near the origin: pure-reading weights 2-3 times the
  leakage ones).  Either way the weights stay below ~0.13, so the compensator's
  adaptive part (``<= c_i |w_hat_i|``) is small beside ``k = 5``: a basis of time
  only cannot represent the state-dependent F's.  The run's reading is in
  ``config()["gains"]["adaptive"]`` (and ``config()["adaptive_law"]``).
* (5.32)/(5.33): ``x3 + 2 x2`` read as ``x3 + 2 x1`` (x3' = x1 + F).
* (5.44)-(5.52): x1 and x2 swapped back to the order of (5.41)/(5.42): the chain
  is x2 -> x3 -> x4 -> x1 (x, y, theta, phi) and ``3 x2`` reads ``3 x1``.
* (5.60): the F's are F2, F4, F5 of Step 3, computed from (5.59).
* Section 5.5: the third trailer basis function is ``phi5 = sin(4 pi t)``.

``v0`` uses ``k sign(s0)`` exactly as printed (5.9).  Consequence (exact algebra):
``z' = k sign(s0)``, so on ``s = 0`` the nominal surface obeys ``s0' = -k sign(s0)``
and reaches ``s0 = 0`` at ``t = |s0(0)| / k``; from then on both ``sign(s0)`` and
``sign(s)`` switch at the sampling rate, and the commanded ``v`` chatters with an
amplitude up to about ``2 k``.  The alternative (a linear nominal law) is not what
the thesis prints and is not offered.

What the closed loop does (measured with :func:`nh_mujoco.ideal.simulate` on the
*real* vehicle model, never on the nominal chain (5.6); dt = 0.01 and 0.001, both
readings; tests/test_aismc.py):

* Thesis initial conditions: all three runs stop ``singular`` (cos(theta) = 0 in
  the substitution): unicycle at t ~ 0.09-0.10 s, car at 1.18-1.20 s, trailer at
  0.10-0.11 s; the thesis claims convergence (settling 4 / 6 / 10 s).  Every one
  has ``|theta(0)| > pi/2``, so reaching the origin means crossing ``cos(theta) = 0``
  where the speed ``y / cos(theta)`` is infinite.  For the unicycle and the trailer
  ``|sum c_i F_i| > k`` already at t = 0 (8.4 and 13 against k = 5): no sliding
  mode exists.  The car slides, ``s0`` reaches 0 at ``|s0(0)|/k = 1 s``, but with
  ``theta ~ 2.07`` still beyond pi/2 (and the steering driven to ``phi ~ -4.2``).
  The same law on the nominal chain (5.6) converges, like the thesis's figures.
* The substitution sets the rear-axle speed to ``y / cos(theta)`` (for the trailer
  ``u1 = y / (cos(phi) cos(theta))``, i.e. the same rear-axle speed), so the plant
  obeys ``y' = v sin(theta) = y tan(theta)``: ``y`` never changes sign and ``y = 0``
  is invariant (the vehicle stops).  ``x' = y`` is monotone and ``x`` freezes at
  ``x0 + integral(y)``: every state with ``y = 0`` on ``s0 = 0`` is an equilibrium,
  and ``s -> 0`` (even ``s0 -> 0``) does not imply ``x -> 0``.  The F terms enter
  the chain away from the input channel (not in span B) and contain linear parts
  (``-x1`` in F of (5.25)).
* Not locally stabilising.  Unicycle on ``s0 = 0``: ``x' = y, y' = y tan(-x - 2y)``.
  From ``y0 > 0`` the vehicle stops at ``x ~ sqrt(2 y0)`` (y0 = 0.01: x -> 0.13-0.14);
  from ``y0 < 0`` theta grows, |y| grows and the run reaches cos(theta) = 0
  (y0 = -0.01: singular at t ~ 16-17 s).  Car and trailer from y0 = +-0.01 stop
  at ``|x| ~ 0.25-0.27`` (final error 30-80 times the initial one).  Random initial
  conditions in a box of half-width 0.1: 2-4 of 8 runs singular, the rest
  ``not_converged`` with final errors 0.1-1.9.
* The two relays (``sign(s0)`` in v0, ``sign(s)`` in vs) switch at the sampling
  rate: ``|s| ~ k dt`` and the driven state (theta / phi) chatters by ~``k dt``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, ClassVar

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller, register
from nh_mujoco.kinematics import SingularSet
from nh_mujoco.kinematics.base import Array, require_positive
from nh_mujoco.kinematics.vehicles import rear_axle_speed

ADAPTIVE_READINGS = ("leakage", "pure")

_TINY = 1e-300   # floor of |cos| in the substitution; only reached inside the declared singular sets


@dataclasses.dataclass(frozen=True)
class Basis:
    """A basis function ``phi(t) = kind(2 pi freq t)`` of section 5.5 (``kind`` ``"cos"`` or ``"sin"``)."""

    kind: str
    freq: float

    def __call__(self, t: float) -> float:
        arg = 2.0 * math.pi * self.freq * t
        return math.cos(arg) if self.kind == "cos" else math.sin(arg)

    @property
    def label(self) -> str:
        return f"{self.kind}({2 * self.freq:g} pi t)"


@dataclasses.dataclass(frozen=True)
class AismcGains:
    """Gains shared by every vehicle (section 5.5).

    ``k``: switching gain of ``v0`` (5.9) and of ``vs`` (5.15), > 0 (thesis: 5 for all
    three vehicles).  ``adaptive``: reading of the adaptive law, ``"leakage"``
    (``w_hat' = c s phi - k_i w_hat``, default) or ``"pure"`` (``w_hat' = c s phi``);
    the thesis prints neither (ERRATA).  The per-vehicle subclasses add the leakage
    gains ``k1, k2, ...`` (one per adapted weight, > 0 as (5.15) requires; unused by
    ``"pure"``).  The thesis does not give the initial weights: ``w_hat(0) = 0``.
    """

    owner: ClassVar[str] = "controller aismc"

    k: float = 5.0
    adaptive: str = "leakage"

    def leakage(self) -> tuple[float, ...]:
        """The leakage gains k1, k2, ... in order."""
        names = sorted((f.name for f in dataclasses.fields(self) if f.name[:1] == "k" and f.name[1:].isdigit()),
                       key=lambda s: int(s[1:]))
        return tuple(getattr(self, n) for n in names)

    def validate(self) -> None:
        if self.adaptive not in ADAPTIVE_READINGS:
            raise errors.BadParameterError(
                f"parameter 'adaptive' of {self.owner} must be one of {', '.join(map(repr, ADAPTIVE_READINGS))}, "
                f"got {self.adaptive!r}")
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "adaptive"}
        require_positive(self.owner, **values)


@dataclasses.dataclass(frozen=True)
class UnicycleGains(AismcGains):
    """Unicycle, (5.33) and section 5.5: ``k = 5``, leakage ``k1 = 2`` (weight of F on x3 = y)."""

    owner: ClassVar[str] = "controller aismc on unicycle"

    k1: float = 2.0


@dataclasses.dataclass(frozen=True)
class CarGains(AismcGains):
    """Front-wheel car, (5.52) and section 5.5: ``k = 5``, leakage ``k1 = 3`` (w3), ``k2 = 3`` (w4)."""

    owner: ClassVar[str] = "controller aismc on car"

    k1: float = 3.0
    k2: float = 3.0


@dataclasses.dataclass(frozen=True)
class CarTrailerGains(AismcGains):
    """Car with trailer, (5.69) and section 5.5: ``k = 5``, leakage ``k1 = 1`` (w2), ``k2 = 4`` (w4),
    ``k3 = 6`` (w5)."""

    owner: ClassVar[str] = "controller aismc on car_trailer"

    k1: float = 1.0
    k2: float = 4.0
    k3: float = 6.0


def _cos_column(col: int) -> Callable[[Array, Any], Array]:
    """Margin ``cos(q[:, col])`` of a speed-substitution singular set."""
    return lambda q, p: np.cos(q[:, col])


def _safe(c: Array) -> Array:
    """``c`` with ``|c|`` floored at a tiny value (sign kept): used only inside a declared singular set."""
    return np.where(c < 0, -1.0, 1.0) * np.maximum(np.abs(c), _TINY)


class AismcController(Controller):
    """AISMC (5.2)-(5.19) applied through a vehicle's input substitution; see the module docstring.

    Class data a vehicle declares:
      thesis_states: physical state names in the thesis's order x1, x2, ... (for
        initial conditions and the F formulas).
      chain: physical state names in chain order; ``chain[0]' = chain[1]`` exactly,
        ``chain[j]' = chain[j+1] + F_j``, the last one is driven by the new input.
      coeffs: sliding-surface coefficients c_j of ``s0 = sum c_j chain[j]``.
      adapted: chain positions j that carry an F term (one weight each).
      basis: basis function of each adapted weight (section 5.5).
      uncertainty_terms: the thesis's F_j as functions of the thesis state columns
        ``x[1], x[2], ...`` (1-based dict), one per adapted position.
      speed_divisors: state names whose cosines divide ``y`` in the speed substitution.
      front_wheel: the substituted speed is the thesis's front-wheel speed (5.56),
        converted to our rear-axle ``v`` with :func:`rear_axle_speed`.
      steer_input: physical input that receives the new input ``v``.
    """

    name = "aismc"
    smooth = False
    Gains = AismcGains
    gains: AismcGains

    thesis_states: ClassVar[tuple[str, ...]] = ()
    chain: ClassVar[tuple[str, ...]] = ()
    coeffs: ClassVar[tuple[float, ...]] = ()
    adapted: ClassVar[tuple[int, ...]] = ()
    basis: ClassVar[tuple[Basis, ...]] = ()
    uncertainty_terms: ClassVar[tuple[Callable[[dict[int, Array]], Array], ...]] = ()
    speed_divisors: ClassVar[tuple[str, ...]] = ("theta",)
    front_wheel: ClassVar[bool] = False
    steer_input: ClassVar[str] = ""
    substitution_ref: ClassVar[str] = ""    # equation of the substitution, for messages

    # -- coordinates ------------------------------------------------------------------------
    def to_thesis(self, q: Array) -> Array:
        """Physical state(s) -> the thesis's (x1, ..., xn) of this section."""
        q = np.asarray(q, dtype=float)
        return np.stack([self.model.get(q, nm) for nm in self.thesis_states], axis=-1)

    def from_thesis(self, x: Array) -> Array:
        """The thesis's (x1, ..., xn) -> physical state(s) in the model's order."""
        x = np.asarray(x, dtype=float)
        cols = [x[..., self.thesis_states.index(nm)] for nm in self.model.state_names]
        return np.stack(cols, axis=-1)

    def _chain(self, q: Array) -> list[Array]:
        return [q[:, self.model.index(nm)] for nm in self.chain]

    # -- the law ------------------------------------------------------------------------------
    def sliding_variables(self, q: Array, xi: Array) -> tuple[Array, Array]:
        """``(s0, s)`` of (5.7)/(5.11) for states ``q`` (N, n) and internal states ``xi`` (N, k)."""
        s0, _ = self._nominal(np.atleast_2d(q))
        return s0, s0 + xi[:, 0]

    def _nominal(self, q: Array) -> tuple[Array, Array]:
        """``(s0, d)`` with ``d = sum_{j<n-1} c_j chain[j+1]``, the nominal drift of s0 (5.8)."""
        X = self._chain(q)
        s0 = self.coeffs[0] * X[0]
        d = self.coeffs[0] * X[1]
        for j in range(1, len(X)):
            s0 = s0 + self.coeffs[j] * X[j]
            if j + 1 < len(X):
                d = d + self.coeffs[j] * X[j + 1]
        return s0, d

    def _v0(self, q: Array) -> tuple[Array, Array, Array]:
        s0, d = self._nominal(q)
        return s0, d, -d - self.gains.k * np.sign(s0)          # (5.9)

    def initial_state(self, q0: Array) -> Array:
        """``z(0) = -s0(0)`` (no reaching phase, Step 6) and ``w_hat(0) = 0``."""
        s0, _ = self._nominal(np.atleast_2d(q0))
        xi = np.zeros((len(q0), len(self.xi_names)))
        xi[:, 0] = -s0
        return xi

    def new_input(self, t: float, q: Array, xi: Array) -> Array:
        """The chain input ``v = v0 + vs`` (5.9), (5.15)."""
        s0, _, v0 = self._v0(q)
        s = s0 + xi[:, 0]
        vs = -self.gains.k * np.sign(s)
        for i, (j, phi) in enumerate(zip(self.adapted, self.basis, strict=False)):
            vs = vs - self.coeffs[j] * xi[:, 1 + i] * phi(t)
        return v0 + vs

    def substituted_speed(self, q: Array) -> Array:
        """Rear-axle speed of the substitution: ``y / prod cos(...)`` ((5.24), (5.41), (5.59))."""
        den = np.ones(len(q))
        for nm in self.speed_divisors:
            den = den * np.cos(self.model.get(q, nm))
        u_speed = self.model.get(q, "y") / _safe(den)
        if self.front_wheel:
            return rear_axle_speed(u_speed, self.model.get(q, "phi"))
        return u_speed

    def plant_input(self, q: Array, v: Array) -> Array:
        """Physical inputs (N, m) for the substitution's speed and the chain input ``v``."""
        u = np.zeros((len(q), self.model.m))
        u[:, self.model.input_index("v")] = self.substituted_speed(q)
        u[:, self.model.input_index(self.steer_input)] = v
        return u

    def output(self, t: float, q: Array, xi: Array) -> Array:
        return self.plant_input(q, self.new_input(t, q, xi))

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        """``z' = -d - v0`` (5.15) and the adaptive law of the chosen reading (ERRATA)."""
        s0, d, v0 = self._v0(q)
        s = s0 + xi[:, 0]
        rate = np.empty_like(xi)
        rate[:, 0] = -d - v0
        leak = self.gains.leakage()
        for i, (j, phi) in enumerate(zip(self.adapted, self.basis, strict=False)):
            rate[:, 1 + i] = self.coeffs[j] * s * phi(t)
            if self.gains.adaptive == "leakage":
                rate[:, 1 + i] = rate[:, 1 + i] - leak[i] * xi[:, 1 + i]
        return rate

    # -- diagnostics ------------------------------------------------------------------------
    def uncertainty(self, q: Array) -> Array:
        """The thesis's F terms (5.25)/(5.43)/(5.60 as ERRATA) at ``q`` (N, n): (N, number of weights)."""
        x = self.to_thesis(np.atleast_2d(q))
        cols = {i + 1: x[:, i] for i in range(x.shape[1])}
        return np.stack([f(cols) for f in self.uncertainty_terms], axis=-1)

    def uncertainty_from_plant(self, q: Array) -> Array:
        """The same F terms measured on the real model: ``chain[j]'`` under the substitution minus ``chain[j+1]``."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        dq = self.model.f(q, self.plant_input(q, np.zeros(len(q))), self.model_params)
        X = self._chain(q)
        out = [dq[:, self.model.index(self.chain[j])] - X[j + 1] for j in self.adapted]
        return np.stack(out, axis=-1)

    def singular_sets(self) -> tuple[SingularSet, ...]:
        sets = []
        for nm in self.speed_divisors:
            col = self.model.index(nm)
            divisors = " ".join(f"cos({d})" for d in self.speed_divisors)
            sets.append(SingularSet(
                f"aismc_cos_{nm}", _cos_column(col),
                f"cos({nm}) = 0 in the AISMC speed substitution y / ({divisors}) ({self.substitution_ref})",
                domain=False))
        return tuple(sets)

    def config(self) -> dict[str, Any]:
        cfg = super().config()
        cfg["adaptive_law"] = {"leakage": "w_hat' = c s phi - k_i w_hat",
                               "pure": "w_hat' = c s phi"}[self.gains.adaptive]
        cfg["basis"] = {nm: b.label for nm, b in zip(self.xi_names[1:], self.basis, strict=False)}
        cfg["chain"] = list(self.chain)
        cfg["coeffs"] = list(self.coeffs)
        return cfg


@register
class AismcUnicycle(AismcController):
    """(5.23)-(5.36): thesis state (theta, x, y), u1 = omega = v, u2 = y / cos(theta)."""

    vehicle = "unicycle"
    title = "adaptive integral sliding mode control, thesis ch. 5 (5.23)-(5.36)"
    Gains = UnicycleGains
    xi_names = ("z", "w3")
    thesis_states = ("theta", "x", "y")
    chain = ("x", "y", "theta")                      # x2 -> x3 -> x1 (5.25)
    coeffs = (1.0, 2.0, 1.0)                          # (5.28)
    adapted = (1,)                                     # x3' = x1 + F
    basis = (Basis("cos", 1.0),)                       # section 5.5
    uncertainty_terms = (lambda x: -x[1] + x[3] * np.tan(x[1]),)   # (5.25)
    speed_divisors = ("theta",)
    steer_input = "omega"
    substitution_ref = "(5.24)"


@register
class AismcCar(AismcController):
    """(5.40)-(5.55): thesis state (phi, x, y, theta), u1 = steering rate = v, u2 = y / cos(theta)."""

    vehicle = "car"
    title = "adaptive integral sliding mode control, thesis ch. 5 (5.40)-(5.55) with the x1/x2 erratum"
    Gains = CarGains
    xi_names = ("z", "w3", "w4")
    thesis_states = ("phi", "x", "y", "theta")
    chain = ("x", "y", "theta", "phi")               # x2 -> x3 -> x4 -> x1 (5.42)
    coeffs = (1.0, 3.0, 3.0, 1.0)                     # (5.46)
    adapted = (1, 2)                                   # x3' = x4 + F3, x4' = x1 + F4
    basis = (Basis("cos", 1.0), Basis("sin", 1.0))     # section 5.5
    uncertainty_terms = (lambda x: -x[4] + x[3] * np.tan(x[4]),                      # (5.43)
                         lambda x: -x[1] + x[3] * np.tan(x[1]) / np.cos(x[4]))
    speed_divisors = ("theta",)
    steer_input = "phi_rate"
    substitution_ref = "(5.41)"


@register
class AismcCarTrailer(AismcController):
    """(5.58)-(5.72): thesis state (x, y, phi, theta, theta1), u1 = y / (cos(phi) cos(theta)), u2 = v."""

    vehicle = "car_trailer"
    title = "adaptive integral sliding mode control, thesis ch. 5 (5.58)-(5.72) with the F2/F4/F5 erratum"
    Gains = CarTrailerGains
    xi_names = ("z", "w2", "w4", "w5")
    thesis_states = ("x", "y", "phi", "theta", "theta1")
    chain = ("x", "y", "theta", "theta1", "phi")     # x1 -> x2 -> x4 -> x5 -> x3 (5.60)
    coeffs = (1.0, 4.0, 6.0, 4.0, 1.0)                # (5.63)
    adapted = (1, 2, 3)                                # x2' = x4 + F2, x4' = x5 + F4, x5' = x3 + F5
    basis = (Basis("cos", 1.0), Basis("sin", 1.0), Basis("sin", 2.0))   # section 5.5 (phi5 erratum)
    uncertainty_terms = (lambda x: -x[4] + x[2] * np.tan(x[4]),                      # F2 (ERRATA)
                         lambda x: -x[5] + x[2] * np.tan(x[3]) / np.cos(x[4]),       # F4
                         lambda x: -x[3] + x[2] * np.sin(x[4] - x[5]) / np.cos(x[4]))  # F5
    speed_divisors = ("phi", "theta")
    front_wheel = True
    steer_input = "phi_rate"
    substitution_ref = "(5.59), u1 front-wheel speed"
