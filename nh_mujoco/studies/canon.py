"""Canonical values of a study: canonical JSON (the package's, :func:`nh_mujoco.runs.canonical_json`)
and the number checks every table shares.

The bottom of :mod:`nh_mujoco.studies` (it imports nothing of the studies package).
"""

from __future__ import annotations

import math
from typing import Any

from nh_mujoco import errors
from nh_mujoco.runs import canonical_json

__all__ = ["canonical_json", "finite", "is_number"]


def is_number(v: Any) -> bool:
    """An int or a float, not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def finite(x: float, what: str) -> float:
    """``x``, or NonFiniteError naming ``what``."""
    if not math.isfinite(x):
        raise errors.NonFiniteError(f"{what} must be finite, got {x!r}")
    return x
