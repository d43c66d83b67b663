"""Compiled per-row kernels of the laws (``nh_mujoco.jit``: one scalar code path for every row).

``homogeneous_tv_rows`` is the chained-form law of ``homogeneous_tv`` and ``homogeneous_tv_stop``
(:mod:`nh_mujoco.controllers.baselines_chained`, :mod:`nh_mujoco.controllers.baselines_stop`): the
homogeneous norms, the exciting term and the chain feedback, in one call per control period instead of
about sixty numpy calls. It follows the numpy formulas operation by operation (the same order of
additions, multiplications and divisions, the same NaN handling). Its fractional powers come from the
C library's ``pow`` and its integer powers from repeated squaring, while numpy's are SIMD ``pow``
functions, so it agrees with the numpy formulas to a few units in the last place, not bit for bit
(docs/physics_performance.md, "The compiled kernels").
"""

from __future__ import annotations

import math

import numpy as np

from nh_mujoco.jit import kernel
from nh_mujoco.kinematics.base import Array, IntArray


@kernel
def power(x: float, e: float) -> float:
    """``x ** e`` as numpy's ``array ** e`` computes it for the exponents it treats exactly (1, 2, 0.5:
    the value itself, ``x * x``, ``sqrt``), else the C library's ``pow``."""
    if e == 1.0:
        return x
    if e == 2.0:
        return x * x
    if e == 0.5:
        return math.sqrt(x)
    return math.pow(x, e)


@kernel
def nan_max(a: float, b: float) -> float:
    """``numpy.maximum(a, b)``: NaN if either is NaN."""
    if a != a or b != b:
        return math.nan
    return a if a >= b else b


@kernel
def int_power(x: float, n: int) -> float:
    """``x ** n`` for an integer ``n >= 1`` by repeated squaring: within a few units in the last place of
    ``pow``, and exactly ``x``, ``x * x`` for n = 1, 2 (as numpy's ``array ** n``)."""
    out = 1.0
    base = x
    while n > 0:
        if n & 1:
            out = out * base
        n >>= 1
        if n:
            base = base * base
    return out


@kernel
def norm_of(sizes: Array, first: int, p: int) -> float:
    """``norm_of_sizes(sizes[first:], p)``: ``m * (sum_i (s_i / m)^p)^(1/p)`` with ``m`` the largest size
    (1 in the quotients where m is not > 0), the terms added in order."""
    m: float = sizes[first]
    for i in range(first + 1, sizes.shape[0]):
        m = nan_max(m, sizes[i])
    ms = m if m > 0 else 1.0
    acc = int_power(sizes[first] / ms, p)
    for i in range(first + 1, sizes.shape[0]):
        acc = acc + int_power(sizes[i] / ms, p)
    return m * power(acc, 1.0 / p)


@kernel
def homogeneous_tv_rows(sin_t: float, x: Array, terms: IntArray, weights: IntArray, chain_of: IntArray, gains: Array,
                        p: int, k1: float, k_h: float, out: Array) -> None:
    """Row by row, the chained inputs ``out`` (N, 1 + C) of ``homogeneous_tv`` on the C chains of ``x`` (N, n):

        v1 = -k1 x1 + k_h rho~ sin(omega t),   v_c = -sum_j k_{c,j} w_j x_{c,j} / rho^(j+1)

    with ``w_j = |v1|`` (j even), ``v1`` (j odd); ``rho`` the homogeneous norm of the whole state and
    ``rho~`` that of the chains (degree ``p`` = lcm of the weights), ``rho`` = 1 where it is not > 0.
    Term ``i`` of the chains is column ``terms[i]`` with weight ``weights[i]`` (= j + 1) in chain
    ``chain_of[i]`` and gain ``gains[i]``; ``sin_t`` is sin(omega t)."""
    n_terms = terms.shape[0]
    sizes = np.empty(n_terms + 1)            # |x1|, then |x_{c,j}|^(1 / (j+1)), the terms of the norms
    for r in range(x.shape[0]):
        sizes[0] = abs(x[r, 0])
        for i in range(n_terms):
            sizes[i + 1] = power(abs(x[r, terms[i]]), 1.0 / weights[i])
        excite = norm_of(sizes, 1, p)
        rho = norm_of(sizes, 0, p)
        rho = rho if rho > 0 else 1.0         # rho = 0 only at x = 0, where every numerator is 0
        v1 = -k1 * x[r, 0] + k_h * excite * sin_t
        a1 = abs(v1)
        out[r, 0] = v1
        for c in range(1, out.shape[1]):
            out[r, c] = 0.0
        for i in range(n_terms):
            scaled = x[r, terms[i]]
            for _ in range(weights[i]):      # x / rho^(j+1) by successive divisions (no underflow of rho^j)
                scaled = scaled / rho
            w = a1 if weights[i] % 2 == 1 else v1
            c = chain_of[i] + 1
            out[r, c] = out[r, c] - gains[i] * w * scaled


class HomogeneousTvTerms:
    """The chains and gains of a ``homogeneous_tv`` law as the arrays :func:`homogeneous_tv_rows` reads.

    ``chains``: per chain its columns of the chained state, head first; ``paths``: per chain its
    gains ``(k_{c,0}, ...)``, one per column."""

    def __init__(self, chains: tuple[tuple[int, ...], ...], paths: tuple[tuple[float, ...], ...],
                 k1: float, k_h: float, omega: float) -> None:
        self.terms = np.array([i for chain in chains for i in chain], dtype=np.int64)
        self.weights = np.array([j + 1 for chain in chains for j in range(len(chain))], dtype=np.int64)
        self.chain_of = np.array([c for c, chain in enumerate(chains) for _ in chain], dtype=np.int64)
        self.gains = np.array([k for path, chain in zip(paths, chains, strict=True)
                               for k, _ in zip(path, chain, strict=True)], dtype=float)
        self.p = math.lcm(*self.weights.tolist())
        self.n_chains = len(chains)
        self.k1, self.k_h, self.omega = float(k1), float(k_h), float(omega)

    def inputs(self, t: float, x: Array) -> Array:
        """The chained inputs (N, 1 + C) at time ``t`` for chained states ``x`` (N, n)."""
        x = np.ascontiguousarray(x, dtype=float)
        out = np.empty((len(x), 1 + self.n_chains))
        homogeneous_tv_rows(math.sin(self.omega * float(t)), x, self.terms, self.weights, self.chain_of,
                            self.gains, self.p, self.k1, self.k_h, out)
        return out
