"""Smooth super-twisting sliding mode control (SSTSMC) on the chained form, thesis chapter 6, §6.3.

One law, four vehicles (unicycle §6.4.1, car §6.4.2, firetruck §6.4.3, and the
car with trailer, to which chapter 6 does not apply it but whose chained form is
the same kind).  On the chained form (6.2) (``nh_mujoco.kinematics.chained``):

Step 3 (6.13)-(6.17), for every chain ``(h, ..., e)`` with its own sliding variable
``s = sum_j c_j x_{h+j}`` (coefficients head first; binomial 1,1 / 1,2,1 /
1,3,3,1 as (6.28), (6.33)) and its own super-twisting state ``z``:

    v1 = 1,
    v_chain = v_eq + v_s,   v_eq = -(1/c_0) sum_{j>=1} c_j x_{h+j-1}           (6.15)
                            v_s  = (1/c_0) (-k1 |s|^((rho-1)/rho) sign(s) + z)  (6.16)
    z' = -k2 |s|^((rho-2)/rho) sign(s)                                          (6.17)

so that ``s' = -k1 |s|^((rho-1)/rho) sign(s) + z`` (6.11) (the ``1/c_0`` only
matters for a head coefficient other than the thesis's 1).  With ``v1 = 1`` the
chain is an integrator chain ``x_e' = x_{e-1}, ..., x_h' = v`` (ERRATA: (6.3)
prints ``x(n-1)' = x(n-1)``; it is ``x(n-1)' = x(n-2)``), and on ``s = 0`` it
decays with the roots of ``sum_j c_j lambda^(L-1-j)`` (Hurwitz: checked).

Phase latch (not in the thesis: "until the system reaches S", a set reached only
asymptotically; ERRATA): step 3 ends, for good, at the first sample where
``max(|x2|, ..., |xn|) < switch_tol``.

Step 4 (as printed): ``v1 = -k_return sign(x1)``, every chain input ``v = 0``.  With
``v = 0`` the chain heads are frozen, and ``x_{i+1}' = x_i v1`` moves the others by
``x_i * (change of x1)``: the residual at the switch (< switch_tol) is carried,
scaled by ``|x1(switch)|``, into the final state.

Firetruck (ERRATA): (6.38) mixes both chains in one surface and never defines
``v3``; it is not implementable.  Here: ``s_a`` on (x2, x3, x4) driven by ``v2`` and
``s_b`` on (x5, x6) driven by ``v3``, each with its own super-twisting state.

What it does (measured with ``nh_mujoco.ideal.simulate`` at dt = 0.01, defaults;
tests/test_sstsmc.py):

* Step 3 drives ``x1`` at unit speed: for the car ``x1 = x``, the vehicle drives
  away (``x`` grows like ``t``); for the unicycle ``x1 = theta``, it spins on the
  spot while its chain converges.  The switch comes at 8.1-9.5 s (car 8.85 s from
  (0.3, 0.4, 0.2, 0.5): the chain part of §6.4.4's "settling ~8 s"), with
  ``|x1|`` ~ 9-10.5, and step 4 then needs ``|x1(switch)| / k_return`` ~ 10 s more:
  within the default 20 s horizon every thesis IC ends ``not_converged``.
* Step 4 freezes the chain heads at their switch values (< switch_tol), and the
  chain integrates them along the return: the car ends with
  ``y = x4 ~ x2(switch) x1(switch)^2 / 2`` = 0.042; the 5-state car-with-trailer
  chain with ``~ switch_tol |x1|^3 / 6``.  At 40 s: unicycle, car, firetruck
  ``practical`` (|q| 0.010-0.059), not ``converged`` as the thesis claims.
* Sampled data: ``sign(x1)`` in step 4 makes ``x1`` settle into a two-cycle with
  jumps of ``k_return * dt`` (0.01 for the defaults, the size of the default
  tolerance 1e-2): a larger ``k_return`` returns sooner but chatters more.  Only
  ``switch_tol = 1e-4`` with ``k_return = 0.5`` reached ``converged`` (car, 60 s).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import sig
from nh_mujoco.controllers.chained_base import ChainedGains, ChainedLaw, register_vehicles, require_hurwitz
from nh_mujoco.kinematics.base import Array, BoolArray, IntArray, require_positive


@dataclasses.dataclass(frozen=True)
class SstsmcGains(ChainedGains):
    """Gains of SSTSMC, §6.3 (6.13)-(6.17) and step 4.

    ``k1``, ``k2`` (> 0): super-twisting gains (6.16)/(6.17).  Thesis: unicycle 1, 5
    (§6.4.1.3); car and firetruck 4, 10 (§6.4.2.3, §6.4.3.3); the car with trailer is
    not in chapter 6 (the car's values are used).
    ``rho`` (>= 2): NOT given in chapter 6; default 4, the value of chapter 3's
    smooth super-twisting example (§3.5, Fig. 3.11-3.13).  rho = 2 is the classical
    super-twisting algorithm.
    ``switch_tol`` (> 0): step 3 -> 4 when ``max |x2..xn| < switch_tol``; NOT given
    (ERRATA); default 1e-3, a tenth of the simulator's default tolerance.
    ``k_return`` (> 0): the gain k of step 4, ``v1 = -k sign(x1)``; NOT given
    (ERRATA); default 1, the step-3 speed ``|v1| = 1``.
    ``surface`` (and ``surface_b`` for the firetruck's second chain): coefficients
    of ``s``, head of the chain first, > 0 and Hurwitz; defaults binomial as
    (6.28) ``s = x3 + x2``, (6.33) ``s = x4 + 2 x3 + x2``.
    ``boundary_layer`` (>= 0): NOT in the thesis. 0 (default) keeps the printed relay
    ``v1 = -k sign(x1)`` of step 4; > 0 replaces sign by the saturation
    ``clip(x1 / boundary_layer, -1, 1)`` (the boundary layer of Slotine & Li, *Applied
    Nonlinear Control*, 1991, §7.3).  Behind an acceleration limit a the relay becomes the
    oscillator x1'' = -a sign(x1) of amplitude k^2 / (2 a) (0.25 m at the servo's 2 m/s^2);
    a layer of width >= k^2 / a never asks more than a (docs/physics_results.md).
    """

    k1: float = 4.0
    k2: float = 10.0
    rho: float = 4.0
    switch_tol: float = 1e-3
    k_return: float = 1.0
    surface: tuple[float, ...] = (1.0, 2.0, 1.0)
    boundary_layer: float = 0.0

    def validate(self) -> None:
        require_positive(self.owner, k1=self.k1, k2=self.k2)
        if not self.rho >= 2:
            raise errors.BadParameterError(f"parameter 'rho' of {self.owner} must be >= 2, got {self.rho!r}")
        require_positive(self.owner, switch_tol=self.switch_tol, k_return=self.k_return)
        if not self.boundary_layer >= 0:
            raise errors.BadParameterError(
                f"parameter 'boundary_layer' of {self.owner} must be >= 0, got {self.boundary_layer!r}")
        self.check_lengths("surface")
        for nm, coeffs in zip(self.chain_fields("surface"), self.per_chain("surface"), strict=False):
            require_hurwitz(self.owner, nm, coeffs)


@dataclasses.dataclass(frozen=True)
class UnicycleSstsmcGains(SstsmcGains):
    """Unicycle, §6.4.1: k1 = 1, k2 = 5; surface (6.28) ``s = x2 + x3``."""

    owner: ClassVar[str] = "controller sstsmc on unicycle"
    chain_lengths: ClassVar[tuple[int, ...]] = (2,)
    k1: float = 1.0
    k2: float = 5.0
    surface: tuple[float, ...] = (1.0, 1.0)


@dataclasses.dataclass(frozen=True)
class CarSstsmcGains(SstsmcGains):
    """Front-wheel car, §6.4.2: k1 = 4, k2 = 10; surface (6.33) ``s = x2 + 2 x3 + x4``."""

    owner: ClassVar[str] = "controller sstsmc on car"
    chain_lengths: ClassVar[tuple[int, ...]] = (3,)


@dataclasses.dataclass(frozen=True)
class CarTrailerSstsmcGains(SstsmcGains):
    """Car with trailer (not in ch. 6): the car's k1 = 4, k2 = 10; surface 1, 3, 3, 1 on (x2..x5)."""

    owner: ClassVar[str] = "controller sstsmc on car_trailer"
    chain_lengths: ClassVar[tuple[int, ...]] = (4,)
    surface: tuple[float, ...] = (1.0, 3.0, 3.0, 1.0)


@dataclasses.dataclass(frozen=True)
class FiretruckSstsmcGains(SstsmcGains):
    """Firetruck, §6.4.3: k1 = 4, k2 = 10; ``s_a = x2 + 2 x3 + x4`` (v2), ``s_b = x5 + x6`` (v3) (ERRATA for (6.38))."""

    owner: ClassVar[str] = "controller sstsmc on firetruck"
    chain_lengths: ClassVar[tuple[int, ...]] = (3, 2)
    surface_b: tuple[float, ...] = (1.0, 1.0)


class SstsmcController(ChainedLaw):
    """SSTSMC, §6.3 steps 3-4, on every chain of the vehicle's chained form; see the module docstring.

    Internal states: one super-twisting state ``z`` per chain, then ``step4`` (0 in
    step 3, 1 once latched into step 4).  :meth:`phase` gives the phase (3 or 4) of
    each run; ``run_info()["phase_switch_time"]`` the time of the switch (NaN if the
    run never switched).
    """

    name = "sstsmc"
    smooth = False
    Gains = SstsmcGains
    gains: SstsmcGains

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        n = len(cls.Gains.chain_lengths)
        cls.xi_names = (("z",) if n == 1 else tuple(f"z_{c}" for c in "abcdefgh"[:n])) + ("step4",)

    def __init__(self, gains: Any = None, model_params: Any = None) -> None:
        super().__init__(gains, model_params)
        self.surfaces = self.gains.per_chain("surface")
        self._t_switch = np.zeros(0)

    # -- pieces -------------------------------------------------------------------------------
    def in_step4(self, x: Array, xi: Array) -> BoolArray:
        """Mask (N,): latched, or ``max |x2..xn| < switch_tol`` now (the latch condition)."""
        reached: BoolArray = np.max(np.abs(x[:, 1:]), axis=1) < self.gains.switch_tol
        return (xi[:, -1] > 0.5) | reached

    def sliding(self, x: Array) -> list[tuple[Array, Array]]:
        """Per chain ``(s, d)``: ``s = sum_j c_j x_{h+j}`` and its drift ``d = sum_{j>=1} c_j x_{h+j-1}`` (v1 = 1)."""
        out = []
        for cols, c in zip(self.chain_columns(x), self.surfaces, strict=False):
            s = c[0] * cols[0]
            d = np.zeros(len(x))
            for j in range(1, len(cols)):
                s = s + c[j] * cols[j]
                d = d + c[j] * cols[j - 1]
            out.append((s, d))
        return out

    # -- the law ------------------------------------------------------------------------------
    def chained_inputs(self, t: float, x: Array, xi: Array) -> Array:
        g = self.gains
        step4 = self.in_step4(x, xi)
        v = np.zeros((len(x), 1 + len(self.form.chains)))
        relay = (np.sign(x[:, 0]) if g.boundary_layer == 0
                 else np.clip(x[:, 0] / max(g.boundary_layer, 1e-300), -1.0, 1.0))
        v[:, 0] = np.where(step4, -g.k_return * relay, 1.0)                       # (6.13), step 4
        for c, ((s, d), coef) in enumerate(zip(self.sliding(x), self.surfaces, strict=False)):
            v_eq = -d / coef[0]                                                     # (6.15)
            v_s = (-g.k1 * sig(s, (g.rho - 1.0) / g.rho) + xi[:, c]) / coef[0]       # (6.16)
            v[:, c + 1] = np.where(step4, 0.0, v_eq + v_s)                          # (6.14), step 4
        return v

    def chained_xi_rate(self, t: float, x: Array, xi: Array) -> Array:
        """``z' = -k2 |s|^((rho-2)/rho) sign(s)`` (6.17) in step 3; every state frozen in step 4."""
        g = self.gains
        step4 = self.in_step4(x, xi)
        rate = np.zeros_like(xi)
        for c, (s, _) in enumerate(self.sliding(x)):
            rate[:, c] = np.where(step4, 0.0, -g.k2 * sig(s, (g.rho - 2.0) / g.rho))
        return rate

    def initial_state(self, q0: Array) -> Array:
        """``z(0) = 0`` for every chain (not given in the thesis), step 3."""
        self._t_switch = np.full(len(q0), np.nan)
        return np.zeros((len(q0), len(self.form.chains) + 1))

    def update(self, t: float, q: Array, xi: Array, u: Array, dt: float) -> Array:
        """Forward Euler of ``z`` and the step-3 -> 4 latch (recording the switch time ``t``)."""
        x = self.chained(q)
        step4 = self.in_step4(x, xi)
        self._t_switch = np.where(step4 & ~(xi[:, -1] > 0.5), t, self._t_switch)
        out = xi + dt * self.chained_xi_rate(t, x, xi)
        out[:, -1] = np.where(step4, 1.0, 0.0)
        return out

    def phase(self) -> IntArray:
        """Current phase of each run: 3 (step 3) or 4 (step 4)."""
        if self.xi is None:
            raise RuntimeError("call reset(q0, dt) before phase()")
        return np.where(self.xi[:, -1] > 0.5, 4, 3)

    def run_info(self) -> dict[str, Array]:
        return {"phase_switch_time": self._t_switch.copy()}


SSTSMC = register_vehicles(SstsmcController, {
    "unicycle": (UnicycleSstsmcGains, "SSTSMC on the chained form (6.20)-(6.28), thesis §6.3/§6.4.1"),
    "car": (CarSstsmcGains, "SSTSMC on the chained form (6.31)-(6.33), thesis §6.3/§6.4.2"),
    "car_trailer": (CarTrailerSstsmcGains, "SSTSMC (thesis §6.3) on the car-with-trailer chained form "
                                           "(not applied in the thesis)"),
    "firetruck": (FiretruckSstsmcGains, "SSTSMC on the chained form (6.36)-(6.37), two surfaces "
                                        "(ERRATA for (6.38)), thesis §6.4.3"),
})
