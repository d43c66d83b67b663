"""Execute runs of a study: the MuJoCo run, its ideal sampled reference, the deviation metrics, one
flat row per run.

    from nh_mujoco.studies.execute import execute_chunk
    rows = execute_chunk([run.payload(study.name) for run in study.runs[:4]])

Each run is :func:`nh_mujoco.runs.simulate` of its RunConfig (``backend="mujoco"``) and, as its reference, the same
law in the ideal sampled-data loop at the same ``dt`` (stage (b) of ``nh-mujoco compare``); the
deviation is :func:`nh_mujoco.comparison.deviation` of the physics run from that reference (reference
point (x, y), heading, whole state, over the time both last).  The ideal reference depends only on the
law, its gains and model parameters, the options and q0, so it is cached per process (least recently
used, :data:`IDEAL_CACHE_SIZE` entries): a friction or servo sweep computes it once per initial state
and worker.

**Batching.** Runs of one chunk with the same :func:`~nh_mujoco.studies.expand.batch_key` (the
:meth:`~nh_mujoco.runs.RunConfig.structure_key`: they differ only in the initial state, friction, MJCF
and payload parameters, seed and sensor noise) go through one :func:`~nh_mujoco.runs.simulate_many`
call: one ``mujoco.batch.Batch`` per chunk of at most :data:`~nh_mujoco.runs.MAX_BATCH_ROWS` runs (one
MjModel per distinct model setting, ``Batch.set_models``; one Batch thread per worker) and the
vectorised controller; the ideal references of runs sharing gains, model and options are one vectorised
ideal batch too.  Both are bit-for-bit equal to single runs (tested in ``tests/test_studies.py`` and
``tests/test_physics_runner.py``), so a row does not depend on how runs were chunked; every run draws
its noise from ``default_rng([seed, 0])`` with ``seed`` its own ``seed`` key (default 0), alone or
batched.  If a batch raises (e.g. one q0 the vehicle cannot realise), each half is run again (down
to single runs), so that the error lands on the right row and the rest stays batched.

**Rows** (one dict per run, plain types): ``run_id``, ``study``, ``run_index``, ``case``, ``vehicle``,
``controller``, ``ic``, ``ic_label``, ``sample``; every run key of the config as its own column
(``friction``, ``latency``, ``noise.theta``, ...; list values as JSON text); ``q0.<state>``
(physical), ``q0_chained.<xi>`` (if given), ``q0_norm`` (``|q0 - q*|``, angles wrapped);
``config_json`` (the hashed config), ``resolved_json`` (the run's full resolved config as run.json
records it: gains, model parameters, options, physics, servo limits), ``versions_json``; ``status``
(converged, practical, not_converged, singular, diverged, or ``error``), ``stop_reason``, ``error``
(``Type: message``, empty if none), ``error_type``, ``error_detail`` (traceback of an error that is
not a typed nh_mujoco error); the physics metrics (``final_error_norm``, ``final_error.<state>``,
``settling_time`` (NaN unless converged), ``final_window_max_error``, ``t_stop``,
``saturation_fraction.<limit>``, ``max_slip_speed.<wheel>``, ``rms_slip_speed.<wheel>``,
``max_normal_force_over_weight``, ``physics_steps``, ``peak_abs_input.<input>``, ...), summaries
``saturation_max`` (largest fraction of periods any one limit acted), ``saturation_any`` (fraction of
periods in which some limit acted), ``slip_max`` and ``slip_rms_max`` (over the wheels, m/s); the
reference's ``ideal.status``, ``ideal.final_error_norm``, ``ideal.settling_time``, ``ideal.t_stop``;
the deviation ``max_position_deviation``, ``rms_position_deviation``, ``final_position_deviation``
[m], ``max_heading_deviation``, ``rms_heading_deviation`` [rad], ``max_state_deviation``,
``compared_until`` [s]; and ``wall_time_s`` (per run; a batch's time divided by its runs), the only
column that is not deterministic.
"""

from __future__ import annotations

import collections
import json
import math
import time
import traceback
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.comparison import Stage, deviation
from nh_mujoco.controllers import loading
from nh_mujoco.ideal import BatchResult, RunResult
from nh_mujoco.kinematics import get_model
from nh_mujoco.runs import Run, RunConfig, ideal_reference, simulate, simulate_many
from nh_mujoco.runs import versions as runs_versions
from nh_mujoco.runs.files import to_jsonable
from nh_mujoco.studies.canon import canonical_json
from nh_mujoco.studies.expand import batch_key, ideal_key
from nh_mujoco.studies.keys import run_config

IDEAL_CACHE_SIZE = 256
_IDEAL: collections.OrderedDict[str, RunResult] = collections.OrderedDict()
_VERSIONS: str | None = None
RESERVED = ("run_id", "study", "run_index", "case", "vehicle", "controller", "ic", "ic_label", "sample",
            "q0_norm", "config_json", "resolved_json", "versions_json", "status", "stop_reason", "error",
            "error_type", "error_detail", "wall_time_s")
NONDETERMINISTIC = ("wall_time_s",)
"""Row columns that differ between two executions of the same run."""
SKIP_METRICS = ("saturation_count",)   # the fractions carry the same information


def law_sources(controllers: Iterable[str]) -> list[tuple[str, str]]:
    """(source text, file name) of every law file among ``controllers`` (pinned specs), for the workers."""
    out = []
    for spec in dict.fromkeys(controllers):
        src = loading.source_of(spec)
        if src is not None:
            out.append(src)
    return out


def clear_cache() -> None:
    """Forget the cached ideal references (tests, benchmarks)."""
    _IDEAL.clear()


def execute_chunk(payloads: list[Mapping[str, Any]], batch: bool = True,
                  sources: Sequence[tuple[str, str]] = (), robots: Sequence[Any] = ()) -> list[dict[str, Any]]:
    """Rows of the runs ``payloads`` (:meth:`~nh_mujoco.studies.expand.RunSpec.payload`), in their order.

    Never raises for a run: a run that raises gives a row with status ``error`` and the message.
    ``batch``: group runs of one structure (:func:`~nh_mujoco.studies.expand.batch_key`) into MuJoCo
    batches (no effect on the values). ``sources``: (source text, file name) of the study's law files
    (:func:`law_sources`): a worker runs the code the study was configured with, by its content.
    ``robots``: the :class:`~nh_mujoco.physics.robots.RobotBundle` of the study's robot bindings
    (:func:`~nh_mujoco.physics.robots.robot_bundles`): a worker runs the robot the study was configured
    with, by its content, wherever the files are (or were).
    """
    for text, filename in sources:
        loading.provide(text, filename)
    if robots:
        from nh_mujoco.physics.robots import provide_robot
        for bundle in robots:
            provide_robot(bundle)
    groups: collections.OrderedDict[Any, list[Mapping[str, Any]]] = collections.OrderedDict()
    for p in payloads:
        key = batch_key(p["config"]) if batch else None
        groups.setdefault(key if key is not None else ("single", p["run_id"]), []).append(p)
    rows: dict[str, dict[str, Any]] = {}
    for group in groups.values():
        out = _run_batch(group) if len(group) > 1 else [_run_single(group[0])]
        rows.update({r["run_id"]: r for r in out})
    return [rows[p["run_id"]] for p in payloads]


# --- running -------------------------------------------------------------------------------------------


def _run_single(p: Mapping[str, Any]) -> dict[str, Any]:
    t0 = time.perf_counter()
    try:
        cfg = p["config"]
        ideal = _ideal_runs([p])[0]
        if isinstance(ideal, BaseException):
            raise ideal
        run = simulate(run_config(cfg))
        return _row(p, run, 0, ideal, time.perf_counter() - t0)
    except Exception as exc:   # a run that raises is a row, not a dead sweep
        return _error_row(p, exc, time.perf_counter() - t0)


def _run_batch(group: list[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """MuJoCo batches (:func:`~nh_mujoco.runs.simulate_many`) for runs of one structure key; if it
    raises (e.g. one q0 the vehicle cannot realise: the runner refuses it before stepping), each half
    again, down to single runs, so that the error lands on its own row and the other runs stay batched."""
    t0 = time.perf_counter()
    try:
        ideals = [x for x in _ideal_runs(group) if not isinstance(x, BaseException)]
        if len(ideals) != len(group):
            raise RuntimeError("an ideal reference raised")
        runs = simulate_many([run_config(p["config"]) for p in group])
        wall = (time.perf_counter() - t0) / len(group)
        return [_row(p, runs[i], 0, ideals[i], wall) for i, p in enumerate(group)]
    except Exception:
        if len(group) <= 2:
            return [_run_single(p) for p in group]
        mid = len(group) // 2
        return _run_batch(group[:mid]) + _run_batch(group[mid:])


def _ideal_runs(group: list[Mapping[str, Any]]) -> list[RunResult | BaseException]:
    """The ideal sampled reference of each run (cached; the missing ones run as few vectorised batches
    as :func:`~nh_mujoco.runs.simulate_many` makes of them -- rows with their own gains included --, or
    one by one if that raises)."""
    keys = [ideal_key(p["config"]) for p in group]
    out: dict[str, RunResult | BaseException] = {}
    for k in keys:
        if k in _IDEAL:
            _IDEAL.move_to_end(k)
            out[k] = _IDEAL[k]
    missing: collections.OrderedDict[str, Mapping[str, Any]] = collections.OrderedDict()
    for k, p in zip(keys, group, strict=False):
        if k not in out:
            missing.setdefault(k, p)
    try:   # one vectorised ideal batch per structure (rows on their own gains: grouped), as each alone
        refs = simulate_many([ideal_reference(run_config(p["config"])) for p in missing.values()])
        out.update({k: run.result.run(0) for k, run in zip(missing, refs, strict=True)})
    except Exception:
        for k, p in missing.items():
            try:
                out[k] = _ideal_simulate([p]).run(0)
            except Exception as exc:
                out[k] = exc
    for k, v in out.items():
        if not isinstance(v, BaseException) and k not in _IDEAL:
            _IDEAL[k] = v
            while len(_IDEAL) > IDEAL_CACHE_SIZE:
                _IDEAL.popitem(last=False)
    return [out[k] for k in keys]


def _batch_config(group: list[Mapping[str, Any]]) -> RunConfig:
    """One RunConfig for runs that differ only in their initial state (stacked in group order)."""
    cfg = group[0]["config"]
    form = "q0" if cfg["q0"] is not None else "q0_chained"
    stacked = np.array([p["config"][form] for p in group], dtype=float)
    return run_config(cfg, **{form: stacked})


def _ideal_simulate(group: list[Mapping[str, Any]]) -> BatchResult:
    return simulate(ideal_reference(_batch_config(group))).result


# --- rows ----------------------------------------------------------------------------------------------


def versions() -> dict[str, str]:
    """The versions a row records (:func:`nh_mujoco.runs.versions`)."""
    return runs_versions()


def versions_json() -> str:
    global _VERSIONS
    if _VERSIONS is None:
        _VERSIONS = canonical_json(runs_versions())
    return _VERSIONS


def column_name(key: str) -> str:
    """The row column of run key ``key`` (``param.<key>`` where it would clash with a reserved column)."""
    return f"param.{key}" if key in RESERVED else key


def base_row(p: Mapping[str, Any]) -> dict[str, Any]:
    """The columns every row has, error or not: identity, labels, config values, initial state."""
    cfg, lab = p["config"], p["labels"]
    row: dict[str, Any] = {"run_id": p["run_id"], "study": p["study"], "run_index": int(p["index"]),
                           "case": lab["case"], "vehicle": cfg["vehicle"], "controller": cfg["controller"],
                           "ic": int(lab["ic"]), "ic_label": lab["ic_label"], "sample": int(lab["sample"])}
    for key, val in cfg["params"].items():
        row[column_name(key)] = json.dumps(val) if isinstance(val, list) else val
    model = get_model(cfg["vehicle"])
    q0 = np.asarray(lab["q0_physical"], dtype=float)
    for name, v in zip(model.state_names, q0, strict=False):
        row[f"q0.{name}"] = float(v)
    if cfg["q0_chained"] is not None:
        for i, v in enumerate(cfg["q0_chained"]):
            row[f"q0_chained.x{i + 1}"] = float(v)
    rc = run_config(cfg)       # the origin (the model's goal), or the run's goal pose: no law built per row
    goal = model.goal(rc.model_params) if rc.goal is None else model.goal_state(rc.goal)
    row["q0_norm"] = float(np.linalg.norm(model.state_error(q0[None], goal)[0]))
    row["config_json"] = canonical_json(cfg)
    row["versions_json"] = versions_json()
    return row


def _error_row(p: Mapping[str, Any], exc: BaseException, wall: float) -> dict[str, Any]:
    try:
        row = base_row(p)
    except Exception:   # the labels themselves are broken: keep the identity at least
        row = {"run_id": p["run_id"], "study": p["study"], "run_index": int(p["index"]),
               "config_json": canonical_json(p["config"])}
    message = " ".join(f"{type(exc).__name__}: {exc}".split())
    detail = "" if isinstance(exc, errors.NhMujocoError) else traceback.format_exc()[-4000:]
    row.update({"resolved_json": "", "status": "error", "stop_reason": "", "error": message,
                "error_type": type(exc).__name__, "error_detail": detail, "wall_time_s": float(wall)})
    return row


def _num(v: Any) -> float:
    return float(v) if v is not None else math.nan


def _resolved(run: Run, i: int) -> dict[str, Any]:
    """The config part of run ``i``'s run.json record (:meth:`nh_mujoco.runs.Run.record`)."""
    return run.config.record(i)


def _row(p: Mapping[str, Any], run: Run, i: int, ideal: RunResult, wall: float) -> dict[str, Any]:
    res = run.run(i)
    model = res.model
    row = base_row(p)
    row.update({"status": res.status, "stop_reason": res.stop_reason, "error": "", "error_type": "",
                "error_detail": ""})
    for key, val in res.metrics.items():
        if key in SKIP_METRICS:
            continue
        if isinstance(val, Mapping):
            for k, v in val.items():
                row[f"{key}.{k}"] = _num(v)
        else:
            row[key] = _num(val)
    sat = res.metrics.get("saturation_fraction", {})
    row["saturation_max"] = float(max(sat.values())) if sat else 0.0
    cfg = run.config
    nstep = max(int(round(cfg.options.dt / cfg.physics.timestep)), 1)
    stepped = int(res.metrics["physics_steps"]) // nstep
    flags = [v for k, v in res.extra.items() if k.startswith("sat_")]
    if flags and stepped > 0:
        row["saturation_any"] = float(np.any(np.stack(flags)[:, :stepped] > 0, axis=0).sum() / stepped)
    else:
        row["saturation_any"] = 0.0
    row["slip_max"] = float(max(res.metrics["max_slip_speed"].values()))
    row["slip_rms_max"] = float(max(res.metrics["rms_slip_speed"].values()))
    row.update({"ideal.status": ideal.status, "ideal.stop_reason": ideal.stop_reason,
                "ideal.final_error_norm": _num(ideal.metrics["final_error_norm"]),
                "ideal.settling_time": _num(ideal.metrics["settling_time"]),
                "ideal.final_window_max_error": _num(ideal.metrics["final_window_max_error"]),
                "ideal.t_stop": float(ideal.t_stop)})
    heading = model.state_names[2]
    st_e = Stage("mujoco", "mujoco", "MuJoCo physics", "", res, res.t, res.q, res.u, {})
    st_b = Stage("ideal", "ideal", "ideal sampled at dt (reference)", "", ideal, ideal.t, ideal.q, ideal.u, {})
    row.update({k: float(v) for k, v in deviation(st_e, st_b, heading, model).items()})
    row["resolved_json"] = json.dumps(to_jsonable(_resolved(run, i)), sort_keys=True, allow_nan=False)
    row["wall_time_s"] = float(wall)
    return row
