"""Test-only reference: the numpy chained-form law of ``homogeneous_tv`` / ``homogeneous_tv_stop`` as it
was before the compiled kernel (``HomogeneousTvStopController.chained_inputs`` on main at the time
``nh_mujoco/controllers/kernels.py`` replaced it; on one chain it is ``homogeneous_tv``'s), so
tests/test_law_kernels.py can check the kernel against the formula it implements. numpy's powers are
SIMD functions that may differ from the C library's ``pow`` in the last bits.
"""

from __future__ import annotations

import numpy as np

from nh_mujoco.controllers.baselines_chained import divide_by_power, homogeneous_norm
from nh_mujoco.kinematics.base import Array


def chained_inputs(t: float, x: Array, chains: tuple[tuple[int, ...], ...], paths: tuple[tuple[float, ...], ...],
                   k1: float, k_h: float, omega: float) -> Array:
    """(N, 1 + C): ``v1 = -k1 x1 + k_h rho~ sin(omega t)``, ``v_c = -sum_j k_{c,j} w_j x_{c,j} / rho^(j+1)``."""
    cols_of = [[x[:, i] for i in chain] for chain in chains]
    cols = [c for chain in cols_of for c in chain]
    weights = [j + 1 for chain in cols_of for j in range(len(chain))]
    excite = homogeneous_norm(cols, weights)
    rho = homogeneous_norm([x[:, 0]] + cols, [1] + weights)
    rho = np.where(rho > 0, rho, 1.0)
    v1 = -k1 * x[:, 0] + k_h * excite * np.sin(omega * t)
    a1 = np.abs(v1)
    v = [v1]
    for chain, path in zip(cols_of, paths, strict=True):
        vc = np.zeros(len(x))
        for j, (kj, col) in enumerate(zip(path, chain, strict=True)):
            vc = vc - kj * (a1 if j % 2 == 0 else v1) * divide_by_power(col, rho, j + 1)
        v.append(vc)
    return np.stack(v, axis=-1)
