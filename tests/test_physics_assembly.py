"""The physics runner's result assembly (nh_mujoco.physics.runner): the vectorised series and per-run
metrics are the per-run loops they replace, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from nh_mujoco.physics import runner


def _held_loop(first, rec, still, done, K):
    out = np.zeros((len(first), K + 1) + first.shape[1:])
    out[:, 0] = first
    for k in range(done):
        mask = still[k].reshape((-1,) + (1,) * (first.ndim - 1))
        out[:, k + 1] = np.where(mask, rec[k], out[:, k])
    return out


@pytest.mark.parametrize("seed", range(8))
def test_held_series_are_the_period_loop(seed):
    rng = np.random.default_rng(seed)
    n, K = int(rng.integers(1, 7)), int(rng.integers(1, 30))
    done = int(rng.integers(0, K + 1))
    tail = ((), (3,), (2, 2))[seed % 3]
    first, rec = rng.standard_normal((n,) + tail), rng.standard_normal((K, n) + tail)
    if seed % 2:   # stops: still is True up to each run's stop
        stop = rng.integers(0, K + 1, n)
        still = np.arange(K)[:, None] < stop[None, :]
    else:          # any pattern, as the docstring allows
        still = rng.random((K, n)) < [1.0, 0.7, 0.2, 0.0][seed // 2 % 4]
    got = runner._held(first, rec, still, done, K)
    assert got.shape == (n, K + 1) + tail and got.tobytes() == _held_loop(first, rec, still, done, K).tobytes()


def _maxima_loop(slip, normal, stop):
    smax, srms, nmax = [], [], []
    for i, j in enumerate(stop):
        s = slip[i, 1:j + 1] if j > 0 else slip[i, :1]
        smax.append([float(s[:, c].max()) for c in range(slip.shape[2])])
        srms.append([float(np.sqrt(np.mean(s[:, c] ** 2))) for c in range(slip.shape[2])])
        nmax.append(normal[i, :j + 1].max())
    return smax, srms, nmax


@pytest.mark.parametrize("K", [1, 2, 7, 8, 9, 16, 127, 128, 129, 255, 1000, 1001, 3000])
def test_run_maxima_are_the_run_by_run_reductions(K):
    """Maxima are order-free (slips are >= +0); the rms sums one contiguous row per run and wheel, so
    numpy's pairwise summation adds the same numbers in the same order as ``np.mean`` of the column."""
    rng = np.random.default_rng(K)
    n, w = 9, 4
    slip = np.abs(rng.standard_normal((n, K + 1, w))) * 10.0 ** rng.uniform(-6, 2, (n, K + 1, w))
    slip[rng.random(slip.shape) < 0.05] = 0.0
    normal = rng.uniform(0, 300, (n, K + 1, w))
    for stop in (np.full(n, K), rng.integers(0, K + 1, n), np.zeros(n, dtype=int)):
        smax, srms, top = runner._run_maxima(slip, normal.max(axis=2), stop)
        emax, erms, etop = _maxima_loop(slip, normal, stop)
        assert smax == emax and srms == erms
        assert np.asarray(etop).tobytes() == top.tobytes()
        assert all(type(v) is float for row in smax + srms for v in row)


@pytest.mark.parametrize("seed", range(4))
def test_the_row_maximum_of_held_forces_is_the_held_row_maximum(seed):
    """result() takes each row's largest wheel force before holding the rows: the same reduction of
    the same four numbers, then copies."""
    rng = np.random.default_rng(seed)
    n, K, done = 5, 40, [40, 25, 0, 1][seed]
    first, rec = rng.uniform(0, 300, (n, 4)), rng.uniform(0, 300, (K, n, 4))
    rec[rng.random(rec.shape) < 0.2] = 0.0
    still = np.arange(K)[:, None] < rng.integers(0, K + 1, n)[None, :]
    held_then_max = runner._held(first, rec, still, done, K).max(axis=2)
    max_then_held = runner._held(first.max(axis=1), rec.max(axis=2), still, done, K)
    assert held_then_max.tobytes() == max_then_held.tobytes()
