"""Study files: TOML loading, validation and expansion into runs with stable run-ids.

    from nh_mujoco.studies.spec import load_study
    study = load_study("studies/friction.toml")
    len(study.runs), study.runs[0].run_id, study.runs[0].config

The file format is documented in the package docstring (:mod:`nh_mujoco.studies`) and in
``studies/README.md``.  In short: ``[study]`` (name, description), ``[base]`` (run keys shared by every
run), ``[[case]]`` (named variants: vehicle, law, gains, initial states), and the axes: ``[grid]``
(Cartesian product), ``[[zip]]`` (keys varied together), ``[sample]`` (seeded random draws),
``[initial]`` (initial-condition sets: listed, on a grid, or sampled in a box) and ``seeds``.

A *run key* is one of (for the run's vehicle and law; ``nh-mujoco list`` prints the names):

* ``vehicle``, ``controller``, ``q0`` (physical state order) or ``q0_chained``;
* ``friction`` (ground mu);
* :class:`~nh_mujoco.ideal.SimOptions` fields: ``t_final``, ``dt`` (control period, zero-order hold),
  ``substeps``, ``tol``, ``practical_radius``, ``final_window``, ``blowup`` (not ``mode``: MuJoCo runs
  are sampled-data);
* ``noise.<state>``: standard deviation of the seeded sensor noise on that measured state;
* controller gains, kinematic model parameters (lengths: they set the law's model *and* the MJCF),
  ``true_<length>`` (the MJCF's true length where it differs from the law's: a model-parameter
  error, ``PhysicsOptions.true_lengths``), servo limits
  (:class:`~nh_mujoco.servo.ServoLimits` fields), MJCF parameters
  (:func:`nh_mujoco.physics.parameter_names`: ``wheel_kv``, ``steer_kp``, ``solref``, ...) and the
  physics options ``timestep``, ``integrator``, ``latency`` (control periods), ``seed`` (noise seed),
  ``settle_time`` — routed by :func:`nh_mujoco.api.split_overrides` exactly as ``--set``.

The **run config** of a run is ``{"vehicle", "controller", "q0", "q0_chained", "params"}`` where
``params`` holds every run key the study sets for it (base, case and axis values), each value
normalised to the type of its default (``1`` -> ``1.0`` for a float key, tuples as lists).  Its
**run-id** is the first 16 hex digits of the SHA-256 of its canonical JSON (sorted keys, no spaces,
floats as Python's shortest round-trip repr): the same config gives the same id whatever the order of
the keys in the file, the case name or the run's position in the study; package defaults a study does
not set are not part of it (the row records them resolved, see :mod:`nh_mujoco.studies.execute`).

Every error names the file, the table and the key, and what is allowed (typed errors of
:mod:`nh_mujoco.errors`).  Each run's values are checked before anything runs (gains, servo limits,
physics options and the MJCF are built once per distinct setting); an initial state that the vehicle
cannot realise or that lies in a singular set is a run outcome (a row with status ``error``), not a
study error.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from nh_mujoco import api, errors
from nh_mujoco.controllers.base import controller_class
from nh_mujoco.ideal import SimOptions
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import coerce_like, make_params
from nh_mujoco.kinematics.chained import CHAINED

SIM_KEYS = tuple(f.name for f in dataclasses.fields(SimOptions) if f.name != "mode")
"""SimOptions fields a study may set (``mode`` is fixed: the MuJoCo runner is sampled-data)."""
PHYSICS_KEYS = ("timestep", "integrator", "latency", "seed", "settle_time")
"""PhysicsOptions scalars a study may set."""
REFUSED = {
    "mode": "MuJoCo runs are sampled-data only (mode is fixed)",
    "engine": "the sweep executor chooses the MuJoCo engine (results do not depend on it)",
    "threads": "the sweep executor sets the Batch threads (results do not depend on them)",
    "backend": "a sweep runs MuJoCo (backend mujoco) and its ideal sampled reference",
}
IDENTITY_KEYS = ("vehicle", "controller")
IC_KEYS = ("q0", "q0_chained")
TOP_LEVEL = {
    "study": "name and description",
    "base": "run keys shared by every run",
    "case": "[[case]] variants (name, vehicle, controller, gains, initial states, ...)",
    "grid": "axes crossed as a Cartesian product: key = [values]",
    "zip": "[[zip]] groups of keys varied together: key = [values], equal lengths",
    "sample": "seeded random draws: n, seed, key = {dist = ..., ...}",
    "initial": "initial-condition set: coords, and points, grid or sample",
    "seeds": "noise seeds: a list of integers or {count = N, first = 0}",
    "report": "sweep-report settings: heatmap = [axis, axis], threshold, bins",
}
DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "std"),
    "integers": ("low", "high"),
    "choice": ("values",),
}
"""Distributions of ``[sample]`` and their parameters (``integers``: both ends included)."""
NAME_RE = re.compile(r"^[A-Za-z0-9_.-]+$")


# --- canonical JSON and run-ids -----------------------------------------------------------------------


def canonical_json(obj: Any) -> str:
    """Sorted keys, no whitespace, floats as shortest round-trip repr; NaN/inf refused."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def run_id(config: Mapping[str, Any]) -> str:
    """First 16 hex digits of the SHA-256 of ``canonical_json(config)``."""
    return hashlib.sha256(canonical_json(config).encode()).hexdigest()[:16]


# --- the key namespace of one (vehicle, law) -----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Namespace:
    """The run keys of ``controller`` on ``vehicle``: group -> {key: default} (``mjcf`` defaults None)."""

    vehicle: str
    controller: str
    groups: Mapping[str, Mapping[str, Any]]

    def allowed(self) -> list[str]:
        return sorted(set(IDENTITY_KEYS) | set(IC_KEYS) | {k for g in self.groups.values() for k in g})

    def lookup(self, key: str, where: str) -> tuple[str, Any]:
        if key in REFUSED:
            raise errors.UnknownNameError(f"{where}: key {key!r} cannot be set in a study: {REFUSED[key]}")
        for group, names in self.groups.items():
            if key in names:
                return group, names[key]
        raise errors.unknown_name(f"run key in {where} (for {self.controller} on {self.vehicle})", key,
                                  self.allowed())


@functools.cache
def namespace(vehicle: str, controller: str) -> Namespace:
    """:class:`Namespace` of ``controller`` on ``vehicle`` (UnknownNameError for unknown names)."""
    from nh_mujoco.physics import LAYOUTS, parameter_names
    from nh_mujoco.physics.runner import PhysicsOptions
    from nh_mujoco.servo import ServoLimits
    model = get_model(vehicle)
    if vehicle not in LAYOUTS:
        raise errors.UnknownNameError(f"vehicle {vehicle!r} has no MuJoCo model; a sweep needs one of: "
                                      f"{', '.join(sorted(LAYOUTS))}")
    cls = controller_class(controller, vehicle)
    model_names = {f.name for f in dataclasses.fields(model.params_cls)}
    groups: dict[str, dict[str, Any]] = {
        "option": {k: getattr(SimOptions(), k) for k in SIM_KEYS},
        "friction": {"friction": 1.0},
        "noise": {f"noise.{s}": 0.0 for s in model.state_names},
        "gain": {f.name: getattr(cls.Gains(), f.name) for f in dataclasses.fields(cls.Gains)},
        "model": {f.name: getattr(model.params_cls(), f.name) for f in dataclasses.fields(model.params_cls)},
        "servo": {f.name: getattr(ServoLimits(), f.name) for f in dataclasses.fields(ServoLimits)},
        "mjcf": {k: None for k in parameter_names(vehicle) if k not in model_names and k != "friction"},
        "physics": {k: getattr(PhysicsOptions(), k) for k in PHYSICS_KEYS},
        # a model-parameter error: the MJCF's true length differs from the law's (api.TRUE_PREFIX)
        "true_model": {api.TRUE_PREFIX + f.name: getattr(model.params_cls(), f.name)
                       for f in dataclasses.fields(model.params_cls)},
    }
    seen: dict[str, str] = {}
    for group, names in groups.items():
        for key in names:
            if key in seen or key in IDENTITY_KEYS or key in IC_KEYS:
                raise errors.UnknownNameError(f"run key {key!r} of {controller} on {vehicle} is ambiguous "
                                              f"({seen.get(key, 'run identity')} and {group}); this is a bug of nh_mujoco")
            seen[key] = group
    return Namespace(vehicle, controller, groups)


def normalize(ns: Namespace, key: str, value: Any, where: str) -> Any:
    """``value`` of run key ``key`` as the canonical JSON type of its default, or a typed error."""
    group, default = ns.lookup(key, where)
    what = f"{where}: {key}"
    if group == "mjcf":
        if _is_number(value):
            return _finite(float(value), what)
        if isinstance(value, list) and value and all(_is_number(v) for v in value):
            return [_finite(float(v), what) for v in value]
        raise errors.BadParameterError(f"{what} must be a number or a list of numbers, got {value!r}")
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise errors.BadParameterError(f"{what} must be true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise errors.BadParameterError(f"{what} must be a string, got {value!r}")
        return value
    if isinstance(default, tuple):
        if not (isinstance(value, list) and all(_is_number(v) for v in value)):
            raise errors.BadParameterError(f"{what} must be a list of numbers, got {value!r}")
        return list(coerce_like(default, value, name=key, owner=where))
    if isinstance(default, (int, float)):
        if not _is_number(value):
            raise errors.BadParameterError(f"{what} must be a number, got {value!r}")
        return coerce_like(default, value, name=key, owner=where)
    raise errors.BadParameterError(f"{what}: values of this key cannot be set in a study")   # pragma: no cover


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(x: float, what: str) -> float:
    if not math.isfinite(x):
        raise errors.NonFiniteError(f"{what} must be finite, got {x!r}")
    return x


# --- the study ----------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Axis:
    """One swept dimension: ``key`` (a run key, ``seed`` for ``seeds``, ``ic`` for initial-condition
    sets), ``kind`` (grid, zip, sample, seeds, initial) and, for grid/zip/seeds, its values."""

    key: str
    kind: str
    values: tuple = ()
    group: int | None = None

    def record(self) -> dict[str, Any]:
        return {"key": self.key, "kind": self.kind, "values": list(self.values), "group": self.group}


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run: ``config`` (hashed into ``run_id``) and ``labels`` (case, ic index and label, sample
    index, physical q0; not hashed)."""

    run_id: str
    index: int
    config: Mapping[str, Any]
    labels: Mapping[str, Any]

    def payload(self, study: str) -> dict[str, Any]:
        """Plain-data form sent to a worker."""
        return {"run_id": self.run_id, "index": self.index, "study": study, "config": dict(self.config),
                "labels": dict(self.labels)}


@dataclasses.dataclass(frozen=True)
class ReportOptions:
    heatmap: tuple[str, ...] = ()
    threshold: float = 0.5
    bins: int = 6


@dataclasses.dataclass(frozen=True)
class Study:
    name: str
    description: str
    path: str | None
    source: str
    axes: tuple[Axis, ...]
    cases: tuple[dict, ...]
    runs: tuple[RunSpec, ...]
    report: ReportOptions

    def record(self) -> dict[str, Any]:
        """What ``study.json`` stores (with the run-ids, which identify the study's runs)."""
        return {"name": self.name, "description": self.description, "path": self.path, "source": self.source,
                "axes": [a.record() for a in self.axes], "cases": list(self.cases),
                "report": dataclasses.asdict(self.report), "n_runs": len(self.runs),
                "run_ids": [r.run_id for r in self.runs]}


def load_study(path: str | Path) -> Study:
    """Read and expand a study file; typed errors name the file, the table and the key."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise errors.BadParameterError(f"study file {str(p)!r} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise errors.BadParameterError(f"study file {str(p)!r} cannot be read: {exc}") from None
    return parse_study(text, source_name=str(p), default_name=p.stem)


def parse_study(text: str, *, source_name: str = "<study>", default_name: str = "study") -> Study:
    """Parse TOML ``text`` into a :class:`Study` (see the module docstring)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise errors.BadParameterError(f"{source_name}: not valid TOML: {exc}") from None
    return _Parser(data, source_name, default_name, text).study()


class _Parser:
    def __init__(self, data: dict, src: str, default_name: str, text: str):
        self.data, self.src, self.default_name, self.text = data, src, default_name, text
        self.owner: dict[str, str] = {}   # swept key -> the table that sweeps it

    def where(self, table: str, key: str | None = None) -> str:
        return f"{self.src}: {table}" + (f" {key}" if key else "")

    # -- tables --------------------------------------------------------------------------------------
    def study(self) -> Study:
        for key in self.data:
            if key not in TOP_LEVEL:
                raise errors.unknown_name(f"top-level key of {self.src}", key, TOP_LEVEL)
        head = self._table("study", {"name", "description"})
        name = head.get("name", self.default_name)
        if not (isinstance(name, str) and NAME_RE.match(name)):
            raise errors.BadParameterError(f"{self.where('[study]', 'name')} must be letters, digits, '_', '-' "
                                           f"or '.', got {name!r}")
        description = head.get("description", "")
        if not isinstance(description, str):
            raise errors.BadParameterError(f"{self.where('[study]', 'description')} must be a string")
        base = self._flat(self._table("base"), "[base]")
        cases = self._cases(base)
        axes, points = self._axes(base, cases)
        report = self._report()
        derived = {"case", "ic_label", "q0_norm"}
        for h in report.heatmap:
            if not (h in self.owner or h in derived or h.startswith(("q0.", "q0_chained."))):
                raise errors.unknown_name(f"heatmap axis in [report] of {self.src}", h,
                                          sorted(set(self.owner) | derived) + ["q0.<state>", "q0_chained.<xi>"])
        runs = self._expand(cases, axes, points)
        case_records = [{"name": c["name"], "vehicle": c["vehicle"], "controller": c["controller"],
                         "params": c["params"], "n_ics": len(c["ics"]), "ic_coords": c["ic_coords"],
                         "ic_kind": c["ic_kind"]} for c in cases]
        if any(c["ic_kind"] in ("points", "grid", "sample") and len(c["ics"]) > 1 for c in cases):
            axes = axes + (Axis("ic", "initial"),)
        return Study(name, description, self.src, self.text, axes, tuple(case_records), tuple(runs), report)

    def _table(self, name: str, allowed: set[str] | None = None) -> dict:
        val = self.data.get(name, {})
        if not isinstance(val, dict):
            raise errors.BadParameterError(f"{self.src}: {name} must be a table ([{name}]), got {val!r}")
        if allowed is not None:
            for key in val:
                if key not in allowed:
                    raise errors.unknown_name(f"key in [{name}] of {self.src}", key, allowed)
        return val

    def _flat(self, table: Mapping[str, Any], where: str, *, keep: tuple[str, ...] = ()) -> dict[str, Any]:
        """Run keys of a table; ``noise = {state = std}`` (or ``noise.state = std``) -> ``noise.state``."""
        out: dict[str, Any] = {}
        for key, val in table.items():
            if key in keep:
                continue
            if key in TOP_LEVEL:
                raise errors.BadParameterError(
                    f"{self.where(where, key)}: {key!r} is a top-level key, but in TOML every key after a [table] "
                    f"header belongs to that table: move `{key} = ...` above the first [table]")
            if key == "noise":
                if not isinstance(val, dict):
                    raise errors.BadParameterError(f"{self.where(where, 'noise')} must be a table of "
                                                   f"state = standard deviation, got {val!r}")
                for state, std in val.items():
                    out[f"noise.{state}"] = std
            elif isinstance(val, dict):
                raise errors.BadParameterError(f"{self.where(where, key)}: only 'noise' (and 'initial' in a "
                                               f"[[case]]) may be a table here, got a table for {key!r}")
            else:
                out[key] = val
        return out

    def _cases(self, base: dict) -> list[dict]:
        raw = self.data.get("case")
        if raw is None:
            raw = [{}]
            implicit = True
        elif isinstance(raw, list) and all(isinstance(c, dict) for c in raw) and raw:
            implicit = False
        else:
            raise errors.BadParameterError(f"{self.src}: case must be an array of tables ([[case]] ... ), "
                                           f"got {raw!r}")
        top_initial = self.data.get("initial")
        if top_initial is not None and any(k in base for k in IC_KEYS):
            raise errors.BadParameterError(f"{self.src}: [base] sets {' and '.join(k for k in IC_KEYS if k in base)} "
                                           f"and [initial] gives a set: keep one")
        cases, names = [], set()
        for i, c in enumerate(raw):
            label = f"[[case]] #{i + 1}" if not implicit else "[base]"
            name = c.get("name")
            flat = self._flat(c, label, keep=("name", "initial"))
            merged = {**base, **flat}
            for key in IDENTITY_KEYS:
                if not isinstance(merged.get(key), str):
                    raise errors.BadParameterError(
                        f"{self.where(label)}: {key!r} is required (a name; see `nh-mujoco list`), "
                        f"in [base] or in every [[case]]")
            vehicle, controller = merged.pop("vehicle"), merged.pop("controller")
            try:
                ns = namespace(vehicle, controller)
            except errors.NhMujocoError as exc:
                raise type(exc)(f"{self.where(label)}: {exc}") from None
            if implicit:
                name = f"{vehicle}_{controller}"
            if not (isinstance(name, str) and NAME_RE.match(name)):
                raise errors.BadParameterError(f"{self.where(label, 'name')} is required: letters, digits, '_', "
                                               f"'-' or '.', got {name!r}")
            if name in names:
                raise errors.BadParameterError(f"{self.where(label, 'name')}: case name {name!r} is used twice")
            names.add(name)
            label = f"[[case]] {name!r}" if not implicit else "[base]"
            ic_given = {k: merged.pop(k) for k in IC_KEYS if k in merged}
            initial = c.get("initial", None if ic_given else top_initial)
            if ic_given and initial is not None:
                raise errors.BadParameterError(f"{self.where(label)}: give q0 / q0_chained or an initial set "
                                               f"([initial] or initial in the case), not both")
            if len(ic_given) > 1:
                raise errors.BadParameterError(f"{self.where(label)}: give q0 or q0_chained, not both")
            if ic_given:
                coords, values = ("physical", ic_given["q0"]) if "q0" in ic_given else ("chained", ic_given["q0_chained"])
                ics = [(self._point(values, vehicle, coords, f"{label} {'q0' if coords == 'physical' else 'q0_chained'}"),
                        "q0" if coords == "physical" else "q0_chained")]
                kind = "single"
            elif initial is not None:
                where_i = f"{label} initial" if "initial" in c else "[initial]"
                coords, kind, ics = self._initial(initial, vehicle, where_i)
            else:
                raise errors.BadParameterError(f"{self.where(label)}: no initial state: give q0, q0_chained or an "
                                               f"[initial] set")
            params = {k: normalize(ns, k, v, self.where(label)) for k, v in merged.items()}
            cases.append({"name": name, "vehicle": vehicle, "controller": controller, "ns": ns,
                          "params": params, "ics": ics, "ic_coords": coords, "ic_kind": kind, "label": label})
        return cases

    # -- initial states --------------------------------------------------------------------------------
    def _coord_names(self, vehicle: str, coords: str, where: str) -> tuple[str, ...]:
        if coords == "physical":
            return get_model(vehicle).state_names
        if coords == "chained":
            if vehicle not in CHAINED:
                raise errors.BadParameterError(f"{self.where(where, 'coords')}: {vehicle} has no chained form")
            return tuple(f"x{i + 1}" for i in range(CHAINED[vehicle].n))
        raise errors.unknown_name(f"coords in {self.where(where)}", coords, ("chained", "physical"))

    def _point(self, values: Any, vehicle: str, coords: str, where: str) -> tuple[float, ...]:
        names = self._coord_names(vehicle, coords, where)
        if not (isinstance(values, list) and all(_is_number(v) for v in values)):
            raise errors.BadParameterError(f"{self.where(where)} must be a list of numbers ({', '.join(names)}), "
                                           f"got {values!r}")
        if len(values) != len(names):
            raise errors.BadShapeError(f"{self.where(where)} must have {len(names)} values ({', '.join(names)}) "
                                       f"for {vehicle}, got {len(values)}")
        return tuple(_finite(float(v), self.where(where)) for v in values)

    def _initial(self, table: Any, vehicle: str, where: str) -> tuple[str, str, list]:
        if not isinstance(table, dict):
            raise errors.BadParameterError(f"{self.where(where)} must be a table, got {table!r}")
        allowed = {"coords", "points", "labels", "grid", "sample"}
        for key in table:
            if key not in allowed:
                raise errors.unknown_name(f"key in {self.where(where)}", key, allowed)
        coords = table.get("coords", "physical")
        names = self._coord_names(vehicle, coords, where)
        kinds = [k for k in ("points", "grid", "sample") if k in table]
        if len(kinds) != 1:
            raise errors.BadParameterError(f"{self.where(where)} needs exactly one of points, grid, sample; "
                                           f"got {kinds or 'none'}")
        kind = kinds[0]
        if "labels" in table and kind != "points":
            raise errors.BadParameterError(f"{self.where(where, 'labels')} goes with points only")
        if kind == "points":
            pts = table["points"]
            if not (isinstance(pts, list) and pts):
                raise errors.BadParameterError(f"{self.where(where, 'points')} must be a non-empty list of points")
            labels = table.get("labels", [f"point {i}" for i in range(len(pts))])
            if not (isinstance(labels, list) and len(labels) == len(pts) and all(isinstance(s, str) for s in labels)):
                raise errors.BadShapeError(f"{self.where(where, 'labels')} must be {len(pts)} strings, one per point")
            ics = [(self._point(p, vehicle, coords, f"{where} points[{i}]"), labels[i]) for i, p in enumerate(pts)]
        elif kind == "grid":
            grid = table["grid"]
            axes = self._coord_table(grid, names, f"{where} grid", pair=False)
            ics = [(tuple(vals), "grid " + ", ".join(f"{n}={v:g}" for n, v in zip(names, vals, strict=False)))
                   for vals in itertools.product(*axes)]
        else:
            samp = table["sample"]
            if not isinstance(samp, dict):
                raise errors.BadParameterError(f"{self.where(where, 'sample')} must be a table {{n, seed, region}}")
            for key in samp:
                if key not in ("n", "seed", "region"):
                    raise errors.unknown_name(f"key in {self.where(where, 'sample')}", key, ("n", "region", "seed"))
            n, seed = self._count(samp, "n", f"{where} sample"), self._seed(samp, f"{where} sample")
            box = self._coord_table(samp.get("region"), names, f"{where} sample region", pair=True)
            lo, hi = np.array([b[0] for b in box]), np.array([b[1] for b in box])
            u = np.random.default_rng([seed]).uniform(size=(n, len(names)))
            pts = lo + (hi - lo) * u
            ics = [(tuple(float(v) for v in pts[i]), f"sample {i}") for i in range(n)]
        if len({p for p, _ in ics}) != len(ics):
            raise errors.BadParameterError(f"{self.where(where)}: the same initial state appears twice")
        return coords, kind, ics

    def _coord_table(self, table: Any, names: tuple[str, ...], where: str, *, pair: bool) -> list:
        shape = "[low, high] or a number" if pair else "a list of numbers or a number"
        if not isinstance(table, dict):
            raise errors.BadParameterError(f"{self.where(where)} must be a table: coordinate = {shape} "
                                           f"for each of {', '.join(names)}")
        for key in table:
            if key not in names:
                raise errors.unknown_name(f"coordinate in {self.where(where)}", key, names)
        out = []
        for name in names:
            if name not in table:
                raise errors.BadParameterError(f"{self.where(where)}: coordinate {name!r} is missing "
                                               f"(give all of {', '.join(names)}; a number fixes one)")
            val = table[name]
            if _is_number(val):
                x = _finite(float(val), self.where(where, name))
                out.append((x, x) if pair else [x])
            elif isinstance(val, list) and val and all(_is_number(v) for v in val) and (not pair or len(val) == 2):
                vals = [_finite(float(v), self.where(where, name)) for v in val]
                if pair and not vals[0] <= vals[1]:
                    raise errors.BadParameterError(f"{self.where(where, name)}: low must be <= high, got {val!r}")
                out.append(tuple(vals) if pair else vals)
            else:
                raise errors.BadParameterError(f"{self.where(where, name)} must be {shape}, got {val!r}")
        return out

    def _count(self, table: dict, key: str, where: str) -> int:
        n = table.get(key)
        if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
            raise errors.BadParameterError(f"{self.where(where, key)} must be an integer >= 1, got {n!r}")
        return n

    def _seed(self, table: dict, where: str) -> int:
        seed = table.get("seed", 0)
        if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
            raise errors.BadParameterError(f"{self.where(where, 'seed')} must be an integer >= 0, got {seed!r}")
        return seed

    # -- axes ------------------------------------------------------------------------------------------
    def _axes(self, base: dict, cases: list[dict]) -> tuple[tuple[Axis, ...], list[tuple[dict, int]]]:
        """The axes and the list of axis points ({key: raw value}, sample index)."""
        axes: list[Axis] = []
        factors: list[list[tuple[dict, int]]] = []
        owner: dict[str, str] = self.owner

        def claim(key: str, table: str) -> None:
            if key in IDENTITY_KEYS or key in IC_KEYS:
                raise errors.BadParameterError(f"{self.where(table, key)}: vary vehicles and laws with [[case]] "
                                               f"and initial states with [initial], not as an axis")
            if key in owner:
                raise errors.BadParameterError(f"{self.where(table, key)}: key {key!r} is swept twice "
                                               f"({owner[key]} and {table})")
            for c in cases:
                if key in c["params"]:
                    raise errors.BadParameterError(f"{self.where(table, key)}: key {key!r} is set in "
                                                   f"{c['label']} and swept in {table}; remove one")
            owner[key] = table

        grid = self._flat(self._table("grid"), "[grid]")
        for key, vals in grid.items():
            claim(key, "[grid]")
            self._values(vals, f"[grid] {key}")
            axes.append(Axis(key, "grid", tuple(_hashable(v) for v in vals)))
            factors.append([({key: v}, -1) for v in vals])
        zips = self.data.get("zip", [])
        if not (isinstance(zips, list) and all(isinstance(z, dict) for z in zips)):
            raise errors.BadParameterError(f"{self.src}: zip must be an array of tables ([[zip]]), got {zips!r}")
        for g, z in enumerate(zips):
            table = f"[[zip]] #{g + 1}"
            flat = self._flat(z, table)
            if not flat:
                raise errors.BadParameterError(f"{self.where(table)} is empty")
            lengths = {k: len(self._values(v, f"{table} {k}")) for k, v in flat.items()}
            if len(set(lengths.values())) != 1:
                raise errors.BadShapeError(f"{self.where(table)}: the lists of a zip group must have equal lengths, "
                                           f"got {lengths}")
            for key, vals in flat.items():
                claim(key, table)
                axes.append(Axis(key, "zip", tuple(_hashable(v) for v in vals), g))
            n = next(iter(lengths.values()))
            factors.append([({k: v[i] for k, v in flat.items()}, -1) for i in range(n)])
        if "sample" in self.data:
            samp = self._table("sample")
            n, seed = self._count(samp, "n", "[sample]"), self._seed(samp, "[sample]")
            dists = {k: v for k, v in samp.items() if k not in ("n", "seed")}
            flat: dict[str, Any] = {}
            for key, val in dists.items():
                if key == "noise" and isinstance(val, dict) and all(isinstance(v, dict) for v in val.values()):
                    flat.update({f"noise.{s}": d for s, d in val.items()})
                else:
                    flat[key] = val
            if not flat:
                raise errors.BadParameterError(f"{self.where('[sample]')}: no key to sample (key = {{dist = ...}})")
            drawn = {}
            for key, d in flat.items():
                claim(key, "[sample]")
                drawn[key] = self._draw(key, d, n, seed)
                axes.append(Axis(key, "sample"))
            factors.append([({k: v[i] for k, v in drawn.items()}, i) for i in range(n)])
        if "seeds" in self.data:
            seeds = self.data["seeds"]
            if isinstance(seeds, dict):
                for key in seeds:
                    if key not in ("count", "first"):
                        raise errors.unknown_name(f"key in seeds of {self.src}", key, ("count", "first"))
                count = self._count(seeds, "count", "seeds")
                first = seeds.get("first", 0)
                if not (isinstance(first, int) and not isinstance(first, bool) and first >= 0):
                    raise errors.BadParameterError(f"{self.where('seeds', 'first')} must be an integer >= 0")
                seeds = list(range(first, first + count))
            if not (isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool)
                                                              for s in seeds)):
                raise errors.BadParameterError(f"{self.src}: seeds must be a non-empty list of integers or "
                                               f"{{count = N, first = 0}}, got {seeds!r}")
            claim("seed", "seeds")
            if len(set(seeds)) != len(seeds):
                raise errors.BadParameterError(f"{self.src}: seeds lists a seed twice: {seeds}")
            axes.append(Axis("seed", "seeds", tuple(seeds)))
            factors.append([({"seed": s}, -1) for s in seeds])
        points = []
        for combo in itertools.product(*factors):
            values, sample = {}, -1
            for vals, s in combo:
                values.update(vals)
                sample = max(sample, s)
            points.append((values, sample))
        return tuple(axes), points

    def _values(self, vals: Any, where: str) -> list:
        if not (isinstance(vals, list) and vals):
            raise errors.BadParameterError(f"{self.where(where)} must be a non-empty list of values, got {vals!r}")
        flat = [x for v in vals for x in (v if isinstance(v, list) else [v])]
        bad = [x for x in flat if isinstance(x, float) and not math.isfinite(x)]
        if bad:
            raise errors.NonFiniteError(f"{self.where(where)} must list finite values, got {bad[0]!r} in {vals!r}")
        if len({canonical_json(v) for v in vals}) != len(vals):
            raise errors.BadParameterError(f"{self.where(where)} lists a value twice: {vals!r}")
        return vals

    def _draw(self, key: str, d: Any, n: int, seed: int) -> list:
        where = f"[sample] {key}"
        if not isinstance(d, dict) or "dist" not in d:
            raise errors.BadParameterError(f"{self.where(where)} must be a table {{dist = ..., ...}} with dist one "
                                           f"of {', '.join(DISTRIBUTIONS)}, got {d!r}")
        dist = d["dist"]
        if dist not in DISTRIBUTIONS:
            raise errors.unknown_name(f"distribution in {self.where(where)}", str(dist), DISTRIBUTIONS)
        need = DISTRIBUTIONS[dist]
        for k in d:
            if k != "dist" and k not in need:
                raise errors.unknown_name(f"parameter of {dist} in {self.where(where)}", k, need)
        for k in need:
            if k not in d:
                raise errors.BadParameterError(f"{self.where(where)}: {dist} needs {', '.join(need)}; {k!r} missing")
        # one stream per key: adding or removing a sampled key does not change the others' draws
        rng = np.random.default_rng([seed, int.from_bytes(hashlib.sha256(key.encode()).digest()[:4], "big")])
        if dist == "choice":
            vals = d["values"]
            if not (isinstance(vals, list) and vals):
                raise errors.BadParameterError(f"{self.where(where, 'values')} must be a non-empty list")
            return [vals[int(i)] for i in rng.integers(0, len(vals), n)]
        a, b = d[need[0]], d[need[1]]
        if not (_is_number(a) and _is_number(b) and math.isfinite(a) and math.isfinite(b)):
            raise errors.BadParameterError(f"{self.where(where)}: {need[0]} and {need[1]} must be finite numbers")
        if dist == "normal":
            if not b > 0:
                raise errors.BadParameterError(f"{self.where(where, 'std')} must be > 0, got {b!r}")
            return [float(x) for x in rng.normal(a, b, n)]
        if not a < b:
            raise errors.BadParameterError(f"{self.where(where)}: low must be < high, got {a!r}, {b!r}")
        if dist == "uniform":
            return [float(x) for x in rng.uniform(a, b, n)]
        if dist == "loguniform":
            if not a > 0:
                raise errors.BadParameterError(f"{self.where(where, 'low')} must be > 0 for loguniform, got {a!r}")
            return [float(x) for x in np.exp(rng.uniform(math.log(a), math.log(b), n))]
        if not (isinstance(a, int) and isinstance(b, int)):
            raise errors.BadParameterError(f"{self.where(where)}: integers needs integer low and high")
        return [int(x) for x in rng.integers(a, b, n, endpoint=True)]

    def _report(self) -> ReportOptions:
        rep = self._table("report", {"heatmap", "threshold", "bins"})
        heat = rep.get("heatmap", [])
        if not (isinstance(heat, list) and len(heat) in (0, 2) and all(isinstance(h, str) for h in heat)):
            raise errors.BadParameterError(f"{self.where('[report]', 'heatmap')} must be two axis names, got {heat!r}")
        thr = rep.get("threshold", 0.5)
        if not (_is_number(thr) and 0 < thr <= 1):
            raise errors.BadParameterError(f"{self.where('[report]', 'threshold')} must be in (0, 1], got {thr!r}")
        bins = rep.get("bins", 6)
        if not (isinstance(bins, int) and not isinstance(bins, bool) and bins >= 2):
            raise errors.BadParameterError(f"{self.where('[report]', 'bins')} must be an integer >= 2, got {bins!r}")
        return ReportOptions(tuple(heat), float(thr), bins)

    # -- expansion -------------------------------------------------------------------------------------
    def _norm(self, case: dict, cache: dict, key: str, val: Any) -> Any:
        """An axis value normalised for ``case`` (cached per case)."""
        k = (key, canonical_json(val))
        if k not in cache:
            where = self.where(self.owner[key]) + ("" if case["label"] == "[base]" else f" (for {case['label']})")
            cache[k] = normalize(case["ns"], key, val, where)
        return cache[k]

    def _expand(self, cases: list[dict], axes: tuple[Axis, ...], points: list[tuple[dict, int]]) -> list[RunSpec]:
        runs: list[RunSpec] = []
        seen: dict[str, int] = {}
        for c in cases:
            norm_cache: dict[tuple[str, str], Any] = {}
            for ic_i, (ic, ic_label) in enumerate(c["ics"]):
                for values, sample in points:
                    params = dict(c["params"])
                    params.update({k: self._norm(c, norm_cache, k, v) for k, v in values.items()})
                    config = {"vehicle": c["vehicle"], "controller": c["controller"],
                              "q0": list(ic) if c["ic_coords"] == "physical" else None,
                              "q0_chained": list(ic) if c["ic_coords"] == "chained" else None,
                              "params": dict(sorted(params.items()))}
                    rid = run_id(config)
                    index = len(runs)
                    if rid in seen:
                        raise errors.BadParameterError(
                            f"{self.src}: runs {seen[rid]} and {index} have the same configuration "
                            f"({_describe(config)}); every run must differ (a [sample] of integers or "
                            f"choice draws with replacement and can repeat a value: list the values in "
                            f"[grid] instead, or sample a continuous distribution)")
                    seen[rid] = index
                    labels = {"case": c["name"], "ic": ic_i, "ic_label": ic_label, "sample": sample,
                              "axes": {k: params[k] for k in values}}
                    try:
                        check_run(config)
                        labels["q0_physical"] = physical_q0(config)
                    except errors.NhMujocoError as exc:
                        raise type(exc)(f"{self.src}: run {index} ({c['name']}; {_describe_axes(labels)}): {exc}") from None
                    runs.append(RunSpec(rid, index, config, labels))
        return runs


def _hashable(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _describe(config: Mapping[str, Any]) -> str:
    parts = [f"{config['controller']} on {config['vehicle']}"]
    parts += [f"{k}={v}" for k, v in config["params"].items()]
    ic = config["q0"] if config["q0"] is not None else config["q0_chained"]
    parts.append(f"{'q0' if config['q0'] is not None else 'q0_chained'}={ic}")
    return ", ".join(parts)


def _describe_axes(labels: Mapping[str, Any]) -> str:
    bits = [f"{k}={v}" for k, v in labels["axes"].items()] + [f"initial {labels['ic_label']}"]
    return ", ".join(bits)


# --- routing and checks of one run config ----------------------------------------------------------------


def route(config: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword arguments of :func:`nh_mujoco.api.simulate` for the MuJoCo run of ``config``:
    ``{"vehicle", "controller", "q0", "q0_chained", "friction", "noise_std", "options", "overrides",
    "groups"}`` (``groups``: :func:`~nh_mujoco.api.split_overrides` of the overrides)."""
    params = dict(config["params"])
    friction = params.pop("friction", None)
    noise = {k.split(".", 1)[1]: params.pop(k) for k in list(params) if k.startswith("noise.")}
    options = {k: params.pop(k) for k in SIM_KEYS if k in params}
    groups = api.split_overrides(config["controller"], config["vehicle"], params, backend="mujoco")
    return {"vehicle": config["vehicle"], "controller": config["controller"], "q0": config["q0"],
            "q0_chained": config["q0_chained"], "friction": friction, "noise_std": noise, "options": options,
            "overrides": params, "groups": groups}


def check_run(config: Mapping[str, Any]) -> None:
    """Typed error unless every value of ``config`` is valid for its run (everything
    :func:`nh_mujoco.api.simulate` checks before stepping, and the MJCF compiles); the initial state is
    checked by the run itself."""
    key = canonical_json({k: v for k, v in config.items() if k not in IC_KEYS})
    _check_cached(key)


@functools.lru_cache(maxsize=4096)
def _check_cached(key: str) -> None:
    from nh_mujoco.physics.runner import steps_per_period
    cfg = json.loads(key)
    cfg.update({"q0": None, "q0_chained": None})
    r = route(cfg)
    cls = controller_class(r["controller"], r["vehicle"])
    g, mp = r["groups"]["gains"], r["groups"]["model"]
    gains = make_params(cls.Gains, g, owner=f"controller {r['controller']} on {r['vehicle']}")
    params = get_model(r["vehicle"]).params(**mp)
    cls(gains=gains, model_params=params)
    opt = SimOptions.from_kwargs(**r["options"])
    opt.validate()
    phy = api.physics_options(r["vehicle"], r["groups"], friction=r["friction"], noise_std=r["noise_std"])
    steps_per_period(opt.dt, phy.timestep)
    _check_model(r["vehicle"], canonical_json({"mjcf": r["groups"]["mjcf"], "friction": r["friction"],
                                               "model": mp, "timestep": phy.timestep,
                                               "integrator": phy.integrator,
                                               "true_lengths": dict(phy.true_lengths)}))


@functools.lru_cache(maxsize=1024)
def _check_model(vehicle: str, key: str) -> None:
    """The MJCF of these parameters compiles (and its contact time constant suits the timestep)."""
    import dataclasses as dc

    from nh_mujoco.physics.runner import PhysicsOptions, build_model
    k = json.loads(key)
    phy = dc.replace(PhysicsOptions(), model_overrides=k["mjcf"], friction=k["friction"], timestep=k["timestep"],
                     integrator=k["integrator"], true_lengths=k.get("true_lengths", {}))
    build_model(vehicle, phy, get_model(vehicle).params(**k["model"]))


def physical_q0(config: Mapping[str, Any]) -> list[float]:
    """The run's initial state in physical coordinates (``q0_chained`` converted with the run's lengths)."""
    if config["q0"] is not None:
        return [float(v) for v in config["q0"]]
    r = route(config)
    params = get_model(config["vehicle"]).params(**r["groups"]["model"])
    xc = np.asarray([config["q0_chained"]], dtype=float)
    return [float(v) for v in CHAINED[config["vehicle"]].from_chained(xc, params)[0]]


def batch_key(config: Mapping[str, Any]) -> str | None:
    """Runs with equal keys differ only in their initial state and may share one ``mujoco.batch`` call;
    ``None`` for a run with sensor noise (its draws would depend on its row in the batch, see
    :mod:`nh_mujoco.studies.execute`)."""
    if any(k.startswith("noise.") and v != 0 for k, v in config["params"].items()):
        return None
    return canonical_json({"vehicle": config["vehicle"], "controller": config["controller"],
                           "form": "q0" if config["q0"] is not None else "q0_chained", "params": config["params"]})


def ideal_key(config: Mapping[str, Any]) -> str:
    """Runs with equal keys have the same ideal sampled reference (gains, model parameters, options, q0)."""
    r = route(config)
    return canonical_json({"vehicle": config["vehicle"], "controller": config["controller"], "q0": config["q0"],
                           "q0_chained": config["q0_chained"], "gains": r["groups"]["gains"],
                           "model": r["groups"]["model"], "options": r["options"]})
