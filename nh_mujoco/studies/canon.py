"""Canonical values of a study: canonical JSON, run-ids and the number checks every table shares.

The bottom of :mod:`nh_mujoco.studies` (it imports nothing of the package but :mod:`nh_mujoco.errors`).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from typing import Any

from nh_mujoco import errors


def canonical_json(obj: Any) -> str:
    """Sorted keys, no whitespace, floats as shortest round-trip repr; NaN/inf refused."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def run_id(config: Mapping[str, Any]) -> str:
    """First 16 hex digits of the SHA-256 of ``canonical_json(config)``."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()[:16]


def is_number(v: Any) -> bool:
    """An int or a float, not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def finite(x: float, what: str) -> float:
    """``x``, or NonFiniteError naming ``what``."""
    if not math.isfinite(x):
        raise errors.NonFiniteError(f"{what} must be finite, got {x!r}")
    return x
