"""Study expansion: a validated :class:`~nh_mujoco.studies.parse.StudyFile` -> the runs, with their
run-ids (cases x initial states x the product of the axes), the seeded draws, and the keys that group
runs (:func:`batch_key`, :func:`ideal_key`).

    from nh_mujoco.studies.expand import expand
    study = expand(parse(...))
    study.runs[0].run_id, study.runs[0].config

Seeded draws: ``[sample]`` key k from ``default_rng([seed, h(k)])`` (h: the first 4 bytes of the
SHA-256 of the key's name), ``[initial] sample`` the (n, dim) box from ``default_rng([seed])``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.runs import ideal_reference
from nh_mujoco.studies.canon import canonical_json
from nh_mujoco.studies.keys import check_run, normalize, physical_q0, run_config
from nh_mujoco.studies.parse import Axis, Case, Draw, Factor, InitialSet, ReportOptions, StudyFile

InitialState = tuple[tuple[float, ...], str]
"""An initial state and its label."""
AxisPoint = tuple[dict[str, Any], int]
"""One point of the product of the axes: {key: raw value} and its sample index (-1: no sample)."""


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
class Study:
    name: str
    description: str
    path: str | None
    source: str
    axes: tuple[Axis, ...]
    cases: tuple[dict[str, Any], ...]
    runs: tuple[RunSpec, ...]
    report: ReportOptions

    def record(self) -> dict[str, Any]:
        """What ``study.json`` stores (with the run-ids, which identify the study's runs)."""
        return {"name": self.name, "description": self.description, "path": self.path, "source": self.source,
                "axes": [a.record() for a in self.axes], "cases": list(self.cases),
                "report": dataclasses.asdict(self.report), "n_runs": len(self.runs),
                "run_ids": [r.run_id for r in self.runs]}


def expand(sf: StudyFile) -> Study:
    """The runs of ``sf``: typed errors for two runs with the same config or an invalid run."""
    ics = [initial_states(c.initial) for c in sf.cases]
    runs = _Expansion(sf).runs(ics, axis_points(sf.factors))
    case_records = [{"name": c.name, "vehicle": c.vehicle, "controller": c.controller, "params": dict(c.params),
                     "n_ics": len(states), "ic_coords": c.initial.coords, "ic_kind": c.initial.kind}
                    for c, states in zip(sf.cases, ics, strict=True)]
    axes = sf.axes
    if any(c.initial.kind in ("points", "grid", "sample") and len(states) > 1
           for c, states in zip(sf.cases, ics, strict=True)):
        axes = axes + (Axis("ic", "initial"),)
    return Study(sf.name, sf.description, sf.src, sf.text, axes, tuple(case_records), tuple(runs), sf.report)


# --- initial states and axis points ---------------------------------------------------------------------


def initial_states(s: InitialSet) -> list[InitialState]:
    """The initial states of a set, with their labels (BadParameterError if one appears twice)."""
    if s.kind in ("single", "points"):
        ics = list(zip(s.points, s.labels, strict=True))
    elif s.kind == "grid":
        ics = [(tuple(vals), "grid " + ", ".join(f"{n}={v:g}" for n, v in zip(s.names, vals, strict=True)))
               for vals in itertools.product(*s.grid)]
    else:
        lo, hi = np.array([b[0] for b in s.box]), np.array([b[1] for b in s.box])
        u = np.random.default_rng([s.seed]).uniform(size=(s.n, len(s.names)))
        pts = lo + (hi - lo) * u
        ics = [(tuple(float(v) for v in pts[i]), f"sample {i}") for i in range(s.n)]
    if s.kind != "single" and len({p for p, _ in ics}) != len(ics):
        raise errors.BadParameterError(f"{s.where}: the same initial state appears twice")
    return ics


def draw(d: Draw, n: int, seed: int) -> list[Any]:
    """``n`` draws of ``d`` (one stream per key: adding or removing a sampled key does not change the
    others' draws)."""
    rng = np.random.default_rng([seed, int.from_bytes(hashlib.sha256(d.key.encode()).digest()[:4], "big")])
    p = d.params
    if d.dist == "choice":
        vals = p["values"]
        return [vals[int(i)] for i in rng.integers(0, len(vals), n)]
    if d.dist == "normal":
        return [float(x) for x in rng.normal(p["mean"], p["std"], n)]
    a, b = p["low"], p["high"]
    if d.dist == "uniform":
        return [float(x) for x in rng.uniform(a, b, n)]
    if d.dist == "loguniform":
        return [float(x) for x in np.exp(rng.uniform(math.log(a), math.log(b), n))]
    return [int(x) for x in rng.integers(a, b, n, endpoint=True)]


def factor_points(f: Factor) -> list[AxisPoint]:
    """The points of one factor (the draws of a sample, with their index)."""
    if f.kind != "sample":
        return [(dict(v), -1) for v in f.values]
    drawn = {d.key: draw(d, f.n, f.seed) for d in f.draws}
    return [({k: v[i] for k, v in drawn.items()}, i) for i in range(f.n)]


def axis_points(factors: tuple[Factor, ...]) -> list[AxisPoint]:
    """The product of the factors, in order (the last varies fastest)."""
    points = []
    for combo in itertools.product(*(factor_points(f) for f in factors)):
        values: dict[str, Any] = {}
        sample = -1
        for vals, s in combo:
            values.update(vals)
            sample = max(sample, s)
        points.append((values, sample))
    return points


# --- runs ------------------------------------------------------------------------------------------------


class _Expansion:
    def __init__(self, sf: StudyFile):
        self.sf = sf
        self.seen: dict[str, int] = {}
        self.runs_: list[RunSpec] = []

    def runs(self, ics: list[list[InitialState]], points: list[AxisPoint]) -> list[RunSpec]:
        for c, states in zip(self.sf.cases, ics, strict=True):
            norm_cache: dict[tuple[str, str], Any] = {}
            for ic_i, (ic, ic_label) in enumerate(states):
                for values, sample in points:
                    params = dict(c.params)
                    params.update({k: self._norm(c, norm_cache, k, v) for k, v in values.items()})
                    labels = {"case": c.name, "ic": ic_i, "ic_label": ic_label, "sample": sample,
                              "axes": {k: params[k] for k in values}}
                    self._add(c, _config(c, ic, params), labels)
        return self.runs_

    def _norm(self, case: Case, cache: dict[tuple[str, str], Any], key: str, val: Any) -> Any:
        """An axis value normalised for ``case`` (cached per case)."""
        k = (key, canonical_json(val))
        if k not in cache:
            where = f"{self.sf.src}: {self.sf.owner[key]}" + ("" if case.label == "[base]" else f" (for {case.label})")
            cache[k] = normalize(case.ns, key, val, where)
        return cache[k]

    def _add(self, c: Case, config: dict[str, Any], labels: dict[str, Any]) -> None:
        index = len(self.runs_)
        try:
            rid = run_config(config).run_id()
        except errors.NhMujocoError as exc:
            raise type(exc)(f"{self.sf.src}: run {index} ({c.name}; {_describe_axes(labels)}): {exc}") from None
        if rid in self.seen:
            raise errors.BadParameterError(
                f"{self.sf.src}: runs {self.seen[rid]} and {index} have the same configuration "
                f"({_describe(config)}); every run must differ (a [sample] of integers or "
                f"choice draws with replacement and can repeat a value: list the values in "
                f"[grid] instead, or sample a continuous distribution)")
        self.seen[rid] = index
        try:
            check_run(config)
            labels["q0_physical"] = physical_q0(config)
        except errors.NhMujocoError as exc:
            raise type(exc)(f"{self.sf.src}: run {index} ({c.name}; {_describe_axes(labels)}): {exc}") from None
        self.runs_.append(RunSpec(rid, index, config, labels))


def _config(c: Case, ic: tuple[float, ...], params: dict[str, Any]) -> dict[str, Any]:
    return {"vehicle": c.vehicle, "controller": c.controller,
            "q0": list(ic) if c.initial.coords == "physical" else None,
            "q0_chained": list(ic) if c.initial.coords == "chained" else None,
            "params": dict(sorted(params.items()))}


def _describe(config: Mapping[str, Any]) -> str:
    parts = [f"{config['controller']} on {config['vehicle']}"]
    parts += [f"{k}={v}" for k, v in config["params"].items()]
    ic = config["q0"] if config["q0"] is not None else config["q0_chained"]
    parts.append(f"{'q0' if config['q0'] is not None else 'q0_chained'}={ic}")
    return ", ".join(parts)


def _describe_axes(labels: Mapping[str, Any]) -> str:
    bits = [f"{k}={v}" for k, v in labels["axes"].items()] + [f"initial {labels['ic_label']}"]
    return ", ".join(bits)


# --- keys that group runs -----------------------------------------------------------------------------


def batch_key(config: Mapping[str, Any]) -> str | None:
    """Runs with equal keys may share one ``mujoco.batch`` call (:func:`nh_mujoco.runs.simulate_many`):
    the :meth:`~nh_mujoco.runs.RunConfig.structure_key` of their RunConfig, so they differ only in the
    initial state, friction, MJCF and payload parameters, seed and noise (each run draws its own noise
    stream, so a row does not depend on its batch).  Never ``None`` now (kept in the signature for
    callers that treat ``None`` as "run alone")."""
    return run_config(config).structure_key()


def ideal_key(config: Mapping[str, Any]) -> str:
    """Runs with equal keys have the same ideal sampled reference (gains, model parameters, options, q0)."""
    return canonical_json(ideal_reference(run_config(config)).identity())
