"""The layout of ``comparison.json`` across versions, and reading it.

``format`` (:data:`nh_mujoco.runs.RUN_FORMAT`, also in run.json) is the layout version of an output
directory.  Format 2 names the error budget's stages (``ideal_fine``, ``ideal``, ``servo_limits``,
``actuator_lag``, ``mujoco``: :data:`nh_mujoco.comparison.compare.STAGE_KEYS`) where format 1
lettered them ``a`` .. ``e``; otherwise the two are the same (run.json did not change).  Readers take
both: :func:`upgrade_comparison` maps a format-1 record to format 2 (the stage keys of
``budget`` / ``stages`` rows and of ``metrics.status`` / ``final_error_norm`` / ``settling_time`` /
``t_stop``, ``vs_a`` -> ``vs_ideal_fine``, ``config.stage_a`` -> ``config.ideal_fine``, and the
``(a)`` .. ``(e)`` prefixes of the stage labels); any other format is refused with a message.

Light (the standard library, :mod:`nh_mujoco.errors` and the format constants of
:mod:`nh_mujoco.runs`): the rendering reads comparison directories through this module.
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any

from nh_mujoco import errors
from nh_mujoco.runs.execute import READABLE_FORMATS

LEGACY_STAGE_KEYS = {"a": "ideal_fine", "b": "ideal", "c": "servo_limits", "d": "actuator_lag", "e": "mujoco"}
"""Format 1's stage letters -> the stage names of format 2, in budget order."""
STAGE_KEYED_METRICS = ("status", "final_error_norm", "settling_time", "t_stop")
"""``metrics`` entries of comparison.json that are ``{stage: value}``."""
VS_FIRST = "vs_ideal_fine"
"""Budget rows' deviation from the first stage (format 1: ``vs_a``)."""

_LETTER_PREFIX = re.compile(r"^\([a-e]\) ")


def check_format(rec: dict[str, Any], path: Path | str) -> int:
    """The ``format`` of record ``rec`` (read from ``path``); :class:`~nh_mujoco.errors.OutputError`
    unless it is one of :data:`READABLE_FORMATS`."""
    fmt = rec.get("format")
    if isinstance(fmt, bool) or fmt not in READABLE_FORMATS:
        raise errors.OutputError(
            f"{str(path)!r} was written by another nh_mujoco version (format {fmt!r}; this version reads "
            f"format {' and '.join(str(f) for f in READABLE_FORMATS)}): re-run it with this version")
    return int(fmt)


def upgrade_comparison(rec: dict[str, Any]) -> dict[str, Any]:
    """A comparison.json record in format 2 (a format-1 record mapped, module docstring; a format-2
    record returned as it is).  Does not check the format (:func:`check_format`)."""
    if rec.get("format") != 1:
        return rec
    out = copy.deepcopy(rec)

    def name(key: Any) -> Any:
        return LEGACY_STAGE_KEYS.get(key, key) if isinstance(key, str) else key

    for group in ("budget", "stages"):
        for row in out.get(group) or []:
            if "key" in row:
                row["key"] = name(row["key"])
            if isinstance(row.get("label"), str):
                row["label"] = _LETTER_PREFIX.sub("", row["label"])
            if "vs_a" in row:
                row[VS_FIRST] = row.pop("vs_a")
    metrics = out.get("metrics") or {}
    for entry in STAGE_KEYED_METRICS:
        if isinstance(metrics.get(entry), dict):
            metrics[entry] = {name(k): v for k, v in metrics[entry].items()}
    cfg = out.get("config") or {}
    if "stage_a" in cfg:
        cfg["ideal_fine"] = cfg.pop("stage_a")
    out["format"] = 2
    return out


def read_comparison(path: Path | str) -> dict[str, Any]:
    """comparison.json at ``path`` in format 2 (:func:`upgrade_comparison`); an unreadable file or
    an unknown format raises :class:`~nh_mujoco.errors.OutputError`."""
    try:
        rec = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise errors.OutputError(f"{str(path)!r} is not a readable comparison record: {exc}") from None
    if not isinstance(rec, dict):
        raise errors.OutputError(f"{str(path)!r} is not a readable comparison record: not a JSON object")
    check_format(rec, path)
    return upgrade_comparison(rec)
