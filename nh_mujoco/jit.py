"""The compiled per-row kernels' one numba setting (docs/physics_performance.md, "The compiled kernels").

The servo layer, the physics runner and the singular-set test do their per-period work row by row in
functions compiled by numba (``@kernel``): the same scalar code for every row, so a row of a batch
computes exactly what the same run alone computes, whatever the batch size. What that needs, and this module sets:

* ``error_model="numpy"``: a division by zero gives inf / nan as in numpy (the callers' checks see
  it), not a Python exception;
* no ``fastmath``: IEEE arithmetic, no reassociation, no fused multiply-add;
* Intel SVML off: with SVML, LLVM may vectorise a row loop's ``sin`` / ``atan2`` calls into SIMD
  versions whose last bit differs from the scalar ones, so the rows of the vector body and those of the
  loop's remainder would use different functions. The environment variable must be set before numba
  is first imported; if numba was imported with SVML on, importing this module fails and says so;
* ``cache=True``: compiled code is kept next to the source (``__pycache__``), so a process or a Dask
  worker compiles a kernel once per machine, not once per run.

Math in the kernels goes through the C library (``math.sin`` etc.); numpy's own ``tan`` / ``arctan2``
use SIMD functions that can differ from it in the last bit, so the kernels are not bit-identical to
the numpy formulas they implement (they agree to a few units in the last place; the tests say how
many).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar, cast

os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")   # must precede the first import of numba

import numba  # noqa: E402

if getattr(numba.config, "USING_SVML", False):   # pragma: no cover - only when a user imported numba with SVML first
    raise ImportError("numba was imported with Intel SVML on (numba.config.USING_SVML); nh_mujoco's kernels "
                      "need it off so that a batched run equals the same run alone bit for bit: set the "
                      "environment variable NUMBA_DISABLE_INTEL_SVML=1 before numba is first imported")

F = TypeVar("F", bound=Callable[..., Any])


def kernel(fn: F) -> F:
    """``fn`` compiled by numba with the settings above (lazily, at its first call; then cached)."""
    return cast(F, numba.njit(cache=True, nogil=True, error_model="numpy")(fn))
