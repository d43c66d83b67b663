"""The compiled law kernel of homogeneous_tv / homogeneous_tv_stop (nh_mujoco/controllers/kernels.py)
against the numpy formula it replaced (tests/homogeneous_reference.py), and batch == alone bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from homogeneous_reference import chained_inputs as reference

from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.baselines_chained import homogeneous_norm
from nh_mujoco.controllers.kernels import HomogeneousTvTerms, int_power, nan_max, power


def _laws():
    """Every registered law that runs on the kernel: homogeneous_tv (car) and homogeneous_tv_stop (three vehicles)."""
    return [make_controller("homogeneous_tv", "car")] + [
        make_controller("homogeneous_tv_stop", v) for v in ("car", "car_trailer", "firetruck")]


def _states(n_cols: int, rng: np.random.Generator) -> np.ndarray:
    """Chained states of every size: O(1), tiny (powers would underflow), huge, exact zeros, mixed."""
    x = rng.normal(size=(400, n_cols))
    x[100:150] *= 1e-120
    x[150:200] *= 1e100
    x[200:210] = 0.0
    x[210:260, rng.integers(0, n_cols, 50)] = 0.0
    x[260:300] *= rng.choice([1e-8, 1e-3, 1.0, 1e3], size=(40, n_cols))
    return x


def _scale(law, x: np.ndarray) -> np.ndarray:
    """(N, 1): a bound on the size of every term of the inputs, (k1 + k_h) rho (1 + sum |k|): |v1| <= (k1 + k_h)
    rho and each chain term is at most |k_j v1| (|x_{c,j}| / rho^(j+1) <= 1); the terms' rounding errors
    are relative to it (terms of opposite sign can cancel, so relative to the result they are not)."""
    g = law.gains
    cols = [x[:, i] for chain in law.form.chains for i in chain]
    weights = [1] + [j + 1 for chain in law.form.chains for j in range(len(chain))]
    rho = homogeneous_norm([x[:, 0]] + cols, weights)
    gains = sum(abs(k) for path in g.per_chain("path") for k in path)
    return ((g.k1 + g.k_h) * rho * (1.0 + gains))[:, None]


@pytest.mark.parametrize("law", _laws(), ids=lambda c: f"{c.name}-{c.vehicle}")
def test_kernel_agrees_with_the_numpy_law(law):
    """The kernel's inputs equal the numpy law's to 1e-13 of the size of their terms on every size of state
    (its powers are the C library's and repeated squaring, numpy's are SIMD ones: they differ in the last
    bits), and exactly where the reference is 0."""
    g = law.gains
    paths = g.per_chain("path")
    rng = np.random.default_rng(3)
    x = _states(law.form.n, rng)
    scale = _scale(law, x)
    for t in (0.0, 0.37, 5.0, 123.4):
        got = law.terms.inputs(t, x)
        ref = reference(t, x, law.form.chains, paths, g.k1, g.k_h, g.omega)
        assert got.shape == ref.shape == (len(x), 1 + len(law.form.chains))
        assert np.all(np.abs(got - ref) <= 1e-13 * scale)
        assert np.array_equal(got == 0.0, ref == 0.0)


def test_kernel_matches_numpy_nan_and_inf_handling():
    """NaN and inf states give what the numpy formula gives (NaN where it is NaN), never an exception."""
    law = make_controller("homogeneous_tv", "car")
    g = law.gains
    x = np.array([[np.nan, 0.1, 0.2, 0.3], [0.1, np.nan, 0.0, 0.0], [np.inf, 0.1, 0.2, 0.3],
                  [0.1, 0.2, -np.inf, 0.3], [0.0, 0.0, 0.0, 0.0], [1e-300, 0.0, 0.0, 1e-300]])
    with np.errstate(all="ignore"):
        ref = reference(0.3, x, law.form.chains, (g.path,), g.k1, g.k_h, g.omega)
    got = law.terms.inputs(0.3, x)
    assert np.array_equal(np.isnan(got), np.isnan(ref))
    np.testing.assert_allclose(got[~np.isnan(ref)], ref[~np.isnan(ref)], rtol=1e-13, atol=0.0)
    assert np.array_equal(got[4], [0.0, 0.0])          # the origin: every numerator is 0


def test_batch_row_is_the_row_alone_bit_for_bit():
    law = make_controller("homogeneous_tv_stop", "firetruck")
    x = _states(law.form.n, np.random.default_rng(5))
    batch = law.terms.inputs(1.25, x)
    alone = np.vstack([law.terms.inputs(1.25, x[i:i + 1]) for i in range(len(x))])
    assert np.array_equal(batch, alone)


def test_power_and_max_follow_numpy():
    """power(x, e) and int_power(x, n) are numpy's value for the exponents numpy computes exactly (1, 2, 0.5),
    within a few units in the last place for the others; nan_max is np.maximum."""
    x = np.random.default_rng(7).uniform(0, 10, 1000)
    for e in (1.0, 2.0, 0.5):
        assert np.array_equal([power(v, e) for v in x], x ** e)
    np.testing.assert_allclose([power(v, 1 / 3) for v in x], x ** (1 / 3), rtol=2e-16 * 4)
    pairs = [(1.0, 2.0), (2.0, 1.0), (np.nan, 1.0), (1.0, np.nan), (-0.0, 0.0), (np.inf, 1.0)]
    for n in (1, 2):
        assert np.array_equal([int_power(v, n) for v in x], x ** n)
    for n in (3, 6, 12):
        np.testing.assert_allclose([int_power(v, n) for v in x], x ** n, rtol=2e-16 * 2 * n)
    for a, b in pairs:
        assert np.array_equal(nan_max(a, b), np.maximum(a, b), equal_nan=True)


def test_terms_of_the_firetruck_chains():
    """Two chains: each term knows its column, weight (j + 1), chain and gain; p = lcm of the weights."""
    law = make_controller("homogeneous_tv_stop", "firetruck")
    t = law.terms
    assert law.form.chains == ((1, 2, 3), (4, 5))
    assert t.terms.tolist() == [1, 2, 3, 4, 5]
    assert t.weights.tolist() == [1, 2, 3, 1, 2]
    assert t.chain_of.tolist() == [0, 0, 0, 1, 1]
    assert t.gains.tolist() == [*law.gains.path, *law.gains.path_b]
    assert t.p == 6
    with pytest.raises(ValueError):
        HomogeneousTvTerms(((1, 2),), ((1.0,),), 1.0, 1.0, 1.0)    # a gain per column
