"""Chained-form baselines: Astolfi's sigma-process law, and a rho-homogeneous time-periodic law.

Both are designed on the chained form of their vehicle and share the machinery of
:mod:`nh_mujoco.controllers.chained_base` (``ChainedLaw``: ``x = to_chained(q)``,
``u = inputs_from_chained(q, v)``; one law per registry name, one data-only class per
vehicle).

``astolfi``  (unicycle, car, car_trailer, firetruck)
    A. Astolfi, "Discontinuous control of nonholonomic systems", Systems & Control
    Letters 27 (1996) 37-45 (sigma-process for chained systems; also A. Astolfi,
    "Stabilization of nonholonomic systems", ch. 5 of *Autonomous Mobile Robots*,
    S. S. Ge & F. L. Lewis eds., CRC 2006, eqs. (5.24)-(5.27)).  ``v1 = -k x1``;
    along each chain ``xi_j = x_{h+j} / x1^j`` (head unscaled), which turns the
    remaining dynamics into the LTI system ``xi_0' = v_c``,
    ``xi_j' = -k xi_{j-1} + j k xi_j``; it is stabilised by pole placement
    (``v_c = -K xi``).  Then ``x_{h+j} = xi_j x1^j -> 0`` exponentially.  The law is
    discontinuous on ``x1 = 0`` (it divides by ``x1``), a set the closed loop never
    reaches from ``x1 != 0`` (``x1(t) = x1(0) e^{-kt}``).  When ``x1(0) = 0`` the paper
    first applies an open-loop control that moves ``x1`` away from 0.  Here that
    phase (``v1 = +-kick_speed`` away from 0, every other ``v = 0``, for ``kick_time``
    seconds) starts when ``|x1(0)| <= x1_min`` *or* when ``x1(0)`` is small relative to
    the chain, i.e. some sigma-coordinate ``|x_{h+j}| / |x1|^j`` (j >= 1) exceeds
    ``xi_max``: then ``v = -K xi`` starts with huge values.  So ``x1 = 0`` is *not* a
    singular set of the law.  Measured reason for the relative trigger: from the
    thesis car ICs (x1 = 0.3 with x4 = 0.5, i.e. xi_3 = 5.6; x1 = 1 with x3 = 3)
    the feedback starts with ``phi_rate`` = 521 and 2127 rad/s; held over dt = 0.01
    that steps ``phi`` through 90 deg and the run stops ``singular`` (at dt = 1e-3 the
    same law converges, with transients theta ~ 73 deg, phi ~ 87 deg: ``x1 = x`` is
    monotone, so the car must correct y within |x(0)| of travel).  With the
    open-loop phase both converge at dt = 0.01 (tests/test_chained_baselines.py).
    The law divides by ``x1^j`` all the way down: over 60 s ``|x1|`` falls to ~1e-26
    and the inputs stay finite on every vehicle, the car with trailer included (its
    chained ``x1 = x + 2 d sin^2(theta1 / 2)`` has no absolute rounding floor; with the
    former ``x - d cos(theta1) + d`` the law needed an ``x1_floor`` cut-off).  (Far
    later, t > ~150 s, ``x_{h+j} = xi_j x1^j`` drops below the smallest double and the
    sigma-coordinates lose meaning, at |q| < 1e-60; the inputs stay finite to 300 s.)

``homogeneous_tv``  (car)
    A rho-homogeneous time-periodic law designed in this project
    (:class:`HomogeneousTvController` says exactly what it is and is not).  It is NOT a
    published law: no smooth or homogeneous time-varying feedback for the 4-state chained
    form by M'Closkey & Murray (IEEE TAC 42(5), 1997), Samson (IEEE TAC 40(1), 1995),
    Teel-Murray-Walsh, Pomet or Morin-Samson could be retrieved (the stored copies of the
    1997 paper lack every equation), so none is implemented.  It was registered before as
    ``mccloskey_murray``; a smooth variant registered as ``samson`` (which stalled:
    |q| 0.51 -> 0.48 over 100 s) was removed.  Measured (dt = 0.01, thesis car ICs):
    converged, settling 22.2 s and 25.0 s, ``rho`` decaying at 0.2436 /s from both ICs
    (20-60 s); in continuous time, trajectories from dilated initial states are the
    dilated trajectories to 1e-9 (closed loop homogeneous of degree 0).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.chained_base import ChainedGains, ChainedLaw, register_vehicles, require_hurwitz
from nh_mujoco.controllers.kernels import HomogeneousTvTerms
from nh_mujoco.kinematics.base import Array, BoolArray, require_positive


def sigma_process_gains(length: int, k: float, poles: tuple[float, ...]) -> Array:
    """Feedback ``K`` (length,) placing the poles of Astolfi's sigma-process chain.

    The chain ``xi_j = x_{h+j} / x1^j`` under ``v1 = -k x1`` obeys ``xi' = A xi + B v``
    with ``A[j, j-1] = -k``, ``A[j, j] = j k``, ``B = e_0``; ``v = -K xi`` gives
    ``eig(A - B K) = poles`` (Ackermann's formula; controllable because ``k != 0``).
    A scalar computation on the gains, done once.
    """
    A = np.zeros((length, length))
    for j in range(length):
        A[j, j] = j * k
        if j:
            A[j, j - 1] = -k
    B = np.zeros((length, 1))
    B[0, 0] = 1.0
    ctrb = np.hstack([np.linalg.matrix_power(A, i) @ B for i in range(length)])
    coeffs = np.poly(poles)                      # monic, highest power first
    phi = sum(c * np.linalg.matrix_power(A, length - i) for i, c in enumerate(coeffs))
    last = np.zeros(length)
    last[-1] = 1.0
    return last @ np.linalg.solve(ctrb, phi)


def divide_by_power(num: Array, base: Array, j: int) -> Array:
    """``num / base^j`` by ``j`` successive divisions (``base != 0``).

    The laws here divide a chain coordinate by the j-th power of a quantity that decays to 0
    (``x1`` for Astolfi, ``rho`` for ``homogeneous_tv``) while the quotient stays bounded.
    ``base^j`` itself underflows long before ``base`` does (``|x1|^4 < 1e-308`` once
    ``|x1| < 1e-77``), which would turn the bounded quotient into inf or NaN; each partial
    quotient ``num / base^i`` (i <= j) is bounded, and an underflowed numerator gives 0.
    """
    out = num
    for _ in range(j):
        out = out / base
    return out


def _sign_away_from_zero(x: Array) -> Array:
    return np.where(x < 0, -1.0, 1.0)


# --- Astolfi 1996 -----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class AstolfiGains(ChainedGains):
    """Gains of Astolfi's sigma-process law (SCL 27 (1996) 37-45). None come from the thesis.

    ``k``: rate of ``v1 = -k x1`` (> 0).  ``poles`` (chain 1), ``poles_b`` (chain 2 of
    the firetruck): closed-loop eigenvalues of the sigma-process chain, one per
    state of the chain: real, negative, pairwise distinct and distinct from ``-k``
    (the paper asks for poles distinct from the eigenvalues ``j k`` of the open
    chain's coupling; the defaults are faster than ``k``: ``-2k, -3k, ...``).
    ``x1_min`` (>= 0), ``xi_max`` (> 0): the open-loop phase runs when
    ``|x1(0)| <= x1_min`` or some ``|x_{h+j}(0)| > xi_max |x1(0)|^j`` (j >= 1);
    ``kick_time`` [s], ``kick_speed``: its duration and ``|v1|`` (> 0).
    Defaults chosen here: k = 1, poles -2, -3, ..., x1_min = 0.05, xi_max = 1,
    kick 1 s at speed 1.
    """

    k: float = 1.0
    poles: tuple[float, ...] = (-2.0, -3.0, -4.0)
    x1_min: float = 0.05
    xi_max: float = 1.0
    kick_time: float = 1.0
    kick_speed: float = 1.0

    def validate(self) -> None:
        require_positive(self.owner, k=self.k, xi_max=self.xi_max, kick_time=self.kick_time,
                         kick_speed=self.kick_speed)
        if not self.x1_min >= 0:
            raise errors.BadParameterError(f"parameter 'x1_min' of {self.owner} must be >= 0, got {self.x1_min!r}")
        self.check_lengths("poles")
        for nm, poles in zip(self.chain_fields("poles"), self.per_chain("poles"), strict=False):
            p = np.asarray(poles)
            if not np.all(p < 0):
                raise errors.BadParameterError(f"parameter {nm!r} of {self.owner} must be negative, got {poles!r}")
            if len(set(poles)) != len(poles) or np.any(np.isclose(p, -self.k)):
                raise errors.BadParameterError(
                    f"parameter {nm!r} of {self.owner} must be pairwise distinct and distinct from -k = "
                    f"{-self.k!r}, got {poles!r}")


@dataclasses.dataclass(frozen=True)
class UnicycleAstolfiGains(AstolfiGains):
    """Unicycle (chain x2, x3): poles -2, -3."""

    owner: ClassVar[str] = "controller astolfi on unicycle"
    chain_lengths: ClassVar[tuple[int, ...]] = (2,)
    poles: tuple[float, ...] = (-2.0, -3.0)


@dataclasses.dataclass(frozen=True)
class CarAstolfiGains(AstolfiGains):
    """Car (chain x2, x3, x4): poles -2, -3, -4."""

    owner: ClassVar[str] = "controller astolfi on car"
    chain_lengths: ClassVar[tuple[int, ...]] = (3,)


@dataclasses.dataclass(frozen=True)
class CarTrailerAstolfiGains(AstolfiGains):
    """Car with trailer (chain x2..x5): poles -2, -3, -4, -5."""

    owner: ClassVar[str] = "controller astolfi on car_trailer"
    chain_lengths: ClassVar[tuple[int, ...]] = (4,)
    poles: tuple[float, ...] = (-2.0, -3.0, -4.0, -5.0)


@dataclasses.dataclass(frozen=True)
class FiretruckAstolfiGains(AstolfiGains):
    """Firetruck (chains x2, x3, x4 and x5, x6): poles -2, -3, -4 and -2, -3."""

    owner: ClassVar[str] = "controller astolfi on firetruck"
    chain_lengths: ClassVar[tuple[int, ...]] = (3, 2)
    poles_b: tuple[float, ...] = (-2.0, -3.0)


class AstolfiController(ChainedLaw):
    """Astolfi's discontinuous sigma-process law; see the module docstring.

    Internal state ``kick_dir``: the direction (+-1) of the open-loop phase, 0 when
    the run has none (see :class:`AstolfiGains` for the trigger).  The phase lasts
    ``kick_time`` from the run's start; its end time is ``run_info()["open_loop_end_time"]``
    (NaN without one).
    """

    name = "astolfi"
    smooth = False
    Gains = AstolfiGains
    gains: AstolfiGains
    xi_names = ("kick_dir",)

    def __init__(self, gains: Any = None, model_params: Any = None) -> None:
        super().__init__(gains, model_params)
        self.K = [sigma_process_gains(len(chain), self.gains.k, poles)
                  for chain, poles in zip(self.form.chains, self.gains.per_chain("poles"), strict=False)]
        self._kick_end = np.zeros(0)

    def initial_state(self, q0: Array) -> Array:
        x = self.chained(q0)
        x1 = x[:, 0]
        a1 = np.abs(x1)
        kick = a1 <= self.gains.x1_min
        for cols in self.chain_columns(x):
            bound = np.full(len(x), self.gains.xi_max)
            for col in cols[1:]:
                bound = bound * a1
                kick = kick | (np.abs(col) > bound)        # |x_{h+j}| > xi_max |x1|^j
        self._kick_end = np.where(kick, self.t0 + self.gains.kick_time, np.nan)
        return np.where(kick, _sign_away_from_zero(x1), 0.0)[:, None]

    def kicking(self, t: float, xi: Array) -> BoolArray:
        """Mask (N,): the run is in its open-loop phase at time ``t``."""
        has_kick: BoolArray = xi[:, 0] != 0.0
        return has_kick & (t < self.t0 + self.gains.kick_time - 1e-12)

    def chained_inputs(self, t: float, x: Array, xi: Array) -> Array:
        g = self.gains
        kick = self.kicking(t, xi)
        x1 = x[:, 0]
        # Outside the open-loop phase x1 != 0: it starts at |x1| > x1_min (or at |x1| ~
        # kick_speed * kick_time after the kick) and decays as x1(0) (1 - k dt)^n; it is
        # exactly 0 only after underflow (|x1| < 5e-324, t > ~740 / k s) or for k dt = 1.
        # Those rows are at rest (v1 = -k x1 = 0) and get v = 0 as well.  The substitute
        # 1.0 only serves the held rows, whose feedback value is discarded.
        hold = kick | (x1 == 0.0)
        x1s = np.where(hold, 1.0, x1)
        v = np.zeros((len(x), 1 + len(self.form.chains)))
        v[:, 0] = np.where(kick, g.kick_speed * xi[:, 0], -g.k * x1)
        for c, (cols, K) in enumerate(zip(self.chain_columns(x), self.K, strict=False)):
            vc = np.zeros(len(x))
            for j, col in enumerate(cols):
                vc = vc - K[j] * divide_by_power(col, x1s, j)        # xi_j = x_{h+j} / x1^j
            v[:, c + 1] = np.where(hold, 0.0, vc)
        return v

    def run_info(self) -> dict[str, Array]:
        return {"open_loop_end_time": self._kick_end.copy()}


ASTOLFI = register_vehicles(AstolfiController, {
    "unicycle": (UnicycleAstolfiGains, "Astolfi sigma-process discontinuous law on the chained form (6.25)-(6.27) "
                                       "[Astolfi, SCL 27 (1996) 37-45]"),
    "car": (CarAstolfiGains, "Astolfi sigma-process discontinuous law on the chained form (6.32) "
                             "[Astolfi, SCL 27 (1996) 37-45]"),
    "car_trailer": (CarTrailerAstolfiGains, "Astolfi sigma-process discontinuous law on the 5-state chained form "
                                            "[Astolfi, SCL 27 (1996) 37-45]"),
    "firetruck": (FiretruckAstolfiGains, "Astolfi sigma-process discontinuous law on the chained form (6.37) "
                                         "[Astolfi, SCL 27 (1996) 37-45]"),
})


# --- homogeneous_tv: a rho-homogeneous time-periodic law designed here (no published formula) -------

def homogeneous_norm(cols: list[Array], weights: list[int]) -> Array:
    """``rho = (sum_i |x_i|^(p / r_i))^(1/p)``, ``p = lcm(r)``: homogeneous of degree 1 for the dilation
    ``x_i -> lambda^(r_i) x_i``.  Computed scaled by its largest term (no under/overflow); 0 only at 0."""
    return norm_of_sizes(homogeneous_sizes(cols, weights), math.lcm(*weights))


def homogeneous_sizes(cols: list[Array], weights: list[int]) -> list[Array]:
    """``|x_i|^(1 / r_i)``: each coordinate's size of degree 1 (the terms :func:`homogeneous_norm` adds)."""
    return [np.abs(c) ** (1.0 / r) for c, r in zip(cols, weights, strict=True)]


def norm_of_sizes(sizes: list[Array], p: int) -> Array:
    """:func:`homogeneous_norm` from the sizes of :func:`homogeneous_sizes` and ``p = lcm(r)``."""
    m = sizes[0]
    for sz in sizes[1:]:
        m = np.maximum(m, sz)
    ms = np.where(m > 0, m, 1.0)
    acc = (sizes[0] / ms) ** p      # each term >= +0, so 0 + term would be the term itself
    for sz in sizes[1:]:
        acc = acc + (sz / ms) ** p
    return m * acc ** (1.0 / p)


@dataclasses.dataclass(frozen=True)
class HomogeneousTvGains(ChainedGains):
    """Gains of ``homogeneous_tv`` (chosen here; none from the thesis or from a paper).

    ``k1`` (> 0): decay of ``x1``; ``k_h`` (> 0), ``omega`` [rad/s] (> 0): amplitude and
    frequency of the exciting term of ``v1``; ``path``: ``(k2, ..., k_{L+1})``, the gains on
    the chain ``(x2, ..., x_{L+1})``; ``lambda^L + k2 lambda^(L-1) + ... + k_{L+1}`` must be
    Hurwitz.  Car defaults: k1 = 1, k_h = 5, omega = 1, path = (lambda + 2)^3 = (6, 12, 8),
    picked by the previous owner in a sweep of a few values (with path (3, 3, 1) and
    k_h = 1 the law stalls).
    """

    k1: float = 1.0
    k_h: float = 5.0
    omega: float = 1.0
    path: tuple[float, ...] = (6.0, 12.0, 8.0)

    def validate(self) -> None:
        require_positive(self.owner, k1=self.k1, k_h=self.k_h, omega=self.omega)
        self.check_lengths("path")
        require_hurwitz(self.owner, "path", (1.0,) + tuple(self.path))


@dataclasses.dataclass(frozen=True)
class CarHomogeneousTvGains(HomogeneousTvGains):
    """Car (chain x2, x3, x4): k1 = 1, k_h = 5, omega = 1, path (6, 12, 8)."""

    owner: ClassVar[str] = "controller homogeneous_tv on car"
    chain_lengths: ClassVar[tuple[int, ...]] = (3,)


class HomogeneousTvController(ChainedLaw):
    """A rho-homogeneous, time-periodic point stabiliser for a single chain, designed in this project.

    What it is NOT: a published law.  It used to be registered as ``mccloskey_murray``; it is
    not the feedback of R. T. M'Closkey & R. M. Murray, "Exponential stabilization of
    driftless nonlinear control systems using homogeneous feedback", IEEE TAC
    42(5):614-628, 1997, nor C. Samson's (IEEE TAC 40(1):64-77, 1995), nor Morin & Samson's.
    No published formula for the 4-state chained form could be retrieved (the stored copies
    of the 1997 paper have no equations), so no law of those authors is implemented here.

    What it is.  With ``rho`` the homogeneous norm (:func:`homogeneous_norm`) of the whole
    chained state for the dilation ``(x1, x2, ..., x_{L+1}) -> (l x1, l x2, l^2 x3, ..., l^L
    x_{L+1})`` and ``rho~`` that of the chain ``(x2, ..., x_{L+1})`` alone:

        v1 = -k1 x1 + k_h rho~ sin(omega t)
        v2 = -sum_{j=0}^{L-1} k_{j+2} w_j x_{2+j} / rho^(j+1),   w_j = |v1| (j even), v1 (j odd).

    Every term is homogeneous of degree 1, so the closed loop is homogeneous of degree 0
    (``x1' = v1`` and ``x2' = v2``: 1 - 1 = 0; ``x_{i+1}' = x_i v1``: (r_i + 1) - r_{i+1} = 0):
    solutions from dilated initial states are the dilated solutions, and on every level set
    of ``rho`` the dynamics are the same.  Where the loop converges it is therefore rho-exponential: ``rho`` falls by
    the same factor per period whatever its size.

    Design argument (a motivation, not a proof for this law).  For ``rho = 1`` (no
    normalisation) and in the travelled-distance time ``ds = |v1| dt``, the chain is the
    companion system of ``lambda^3 + k2 lambda^2 + k3 lambda + k4`` up to the sign of ``x3``
    when ``v1`` changes sign; ``V = p1 x4^2 + p2 x3^2 + p3 x2^2 + 2 p4 x2 x4`` with
    ``p4 = p3 k4 / k2``, ``p1 = p4 k3``, ``p2 = p3 k3 - p4`` is then a common Lyapunov function
    of both signs (positive definite iff ``k2 k3 > k4``) with
    ``dV/ds = -2 p3 k2 (x2 + (k4 / k2) x4)^2`` (checked symbolically).  The exciting term
    keeps ``v1`` away from 0 while the chain is not at 0.  The normalised law's convergence
    is only measured (tests/test_chained_baselines.py), not proved.

    Continuity: ``v`` is continuous (``|v1|`` has a kink at ``v1 = 0``; the law is not
    Lipschitz at ``x = 0``), so ``smooth = True``: continuous-time simulation works.
    ``rho = 0`` only at ``x = 0``, where every numerator is 0; ``|x_{2+j}| / rho^(j+1) <= 1``,
    computed by successive divisions (:func:`divide_by_power`) so that no power of a small ``rho``
    underflows.  The law runs as one compiled kernel per period
    (:func:`nh_mujoco.controllers.kernels.homogeneous_tv_rows`), which follows the numpy formula of
    :func:`homogeneous_norm` operation by operation.
    """

    name = "homogeneous_tv"
    smooth = True
    Gains = HomogeneousTvGains
    gains: HomogeneousTvGains

    def __init__(self, gains: Any = None, model_params: Any = None) -> None:
        super().__init__(gains, model_params)
        g = self.gains
        self.terms = HomogeneousTvTerms(self.form.chains, (g.path,), g.k1, g.k_h, g.omega)

    def chained_inputs(self, t: float, x: Array, xi: Array) -> Array:
        return self.terms.inputs(t, x)


HOMOGENEOUS_TV = register_vehicles(HomogeneousTvController, {
    "car": (CarHomogeneousTvGains, "rho-homogeneous time-periodic law on the chained form (6.32), designed in "
                                   "this project (not a published law; see HomogeneousTvController)"),
})
