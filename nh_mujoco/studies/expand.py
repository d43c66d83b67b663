"""Study expansion: a validated :class:`~nh_mujoco.studies.parse.StudyFile` -> the runs, with their
run-ids (cases x initial states x the product of the axes), the seeded draws, and the keys that group
runs (:func:`batch_key`, :func:`ideal_key`).

    from nh_mujoco.studies.expand import expand
    study = expand(parse(...))
    study.n_runs                              # counted from the parsed file: nothing built
    for run in study.iter_runs(): ...         # a generator, in run-index order (or order="batch")
    study.runs[0].run_id, study.runs[0].config   # all the runs in memory (small studies)

Each distinct setting of a case (its run keys, without the initial state) is built and validated once
(one :class:`~nh_mujoco.runs.RunConfig`); its runs are that config from their initial states
(``RunConfig.with_initial``), with the same run-ids as a RunConfig built for each run.

Seeded draws: ``[sample]`` key k from ``default_rng([seed, h(k)])`` (h: the first 4 bytes of the
SHA-256 of the key's name), ``[initial] sample`` the (n, dim) box from ``default_rng([seed])``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import math
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.runs import RunConfig, ideal_reference
from nh_mujoco.runs.config import hash_id
from nh_mujoco.studies.canon import canonical_json
from nh_mujoco.studies.keys import check_run, normalize, run_config
from nh_mujoco.studies.parse import Axis, Case, Draw, Factor, InitialSet, ReportOptions, StudyFile

InitialState = tuple[tuple[float, ...], str]
"""An initial state and its label."""
AxisPoint = tuple[dict[str, Any], int]
"""One point of the product of the axes: {key: raw value} and its sample index (-1: no sample)."""
TEMPLATE_CACHE = 4096
"""In run-index order (initial states outside the axis points), a case with at most this many axis
points keeps each point's validated RunConfig for its other initial states; a larger one builds one
per run (``order="batch"`` needs one at a time)."""
RECORD_RUN_IDS = 100_000
"""``study.json`` lists the run-ids of a study of at most this many runs; a larger study records its
run count and the SHA-256 of its run-ids (:class:`RunDigest`)."""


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
class RunDigest:
    """What identifies a study's runs without listing them: their count and the SHA-256 of their
    run-ids in index order (one per line); ``run_ids`` lists them for a study of at most
    :data:`RECORD_RUN_IDS` runs (else None)."""

    n_runs: int
    sha256: str
    run_ids: tuple[str, ...] | None


@dataclasses.dataclass(frozen=True)
class Study:
    """An expanded study: its description and run count (``n_runs``, from the parsed file, no run
    built); the runs come from :meth:`iter_runs` (a generator) or :attr:`runs` (all of them, in memory);
    :meth:`check` validates every run once (streaming)."""

    name: str
    description: str
    path: str | None
    source: str
    axes: tuple[Axis, ...]
    cases: tuple[dict[str, Any], ...]
    report: ReportOptions
    n_runs: int
    file: StudyFile = dataclasses.field(repr=False, compare=False)

    def iter_runs(self, *, order: str = "index") -> Iterator[RunSpec]:
        """The runs, one at a time (typed errors, as :func:`expand` documents, when reached).

        ``order="index"``: by run index (cases, then initial states, then the points of the axes);
        ``order="batch"``: the same runs with the initial states innermost (the runs of one axis
        point, which differ only in their initial state, are neighbours: one validated RunConfig each)."""
        if order not in ("index", "batch"):
            raise ValueError(f"order must be 'index' or 'batch', got {order!r}")
        return _Expansion(self.file).runs(batched=order == "batch")

    @functools.cached_property
    def runs(self) -> tuple[RunSpec, ...]:
        """Every run, in index order, held in memory (a sweep streams :meth:`iter_runs` instead)."""
        return tuple(self.iter_runs())

    def check(self) -> RunDigest:
        """Validate every run (duplicates included) without holding them; their :class:`RunDigest`
        (computed once)."""
        return self._digest

    @functools.cached_property
    def _digest(self) -> RunDigest:
        ids: list[str] = [""] * self.n_runs
        runs = self.__dict__.get("runs")
        for r in runs if runs is not None else self.iter_runs(order="batch"):
            ids[r.index] = r.run_id
        sha = hashlib.sha256("".join(f"{i}\n" for i in ids).encode()).hexdigest()
        return RunDigest(self.n_runs, sha, tuple(ids) if self.n_runs <= RECORD_RUN_IDS else None)

    def record(self) -> dict[str, Any]:
        """What ``study.json`` stores: the study, its run count and :class:`RunDigest` (``run_ids_sha256``),
        and the run-ids themselves (``run_ids``) for a study of at most :data:`RECORD_RUN_IDS` runs."""
        digest = self.check()
        rec: dict[str, Any] = {
            "name": self.name, "description": self.description, "path": self.path, "source": self.source,
            "axes": [a.record() for a in self.axes], "cases": list(self.cases),
            "report": dataclasses.asdict(self.report), "n_runs": self.n_runs, "run_ids_sha256": digest.sha256}
        if digest.run_ids is not None:
            rec["run_ids"] = list(digest.run_ids)
        return rec


def expand(sf: StudyFile) -> Study:
    """The :class:`Study` of ``sf``, its runs counted, not built: iterating them raises typed errors
    for two runs with the same config or an invalid run (:meth:`Study.check` iterates them all)."""
    n_ics = [initial_count(c.initial) for c in sf.cases]
    case_records = [{"name": c.name, "vehicle": c.vehicle, "controller": c.controller, "params": dict(c.params),
                     "n_ics": n, "ic_coords": c.initial.coords, "ic_kind": c.initial.kind,
                     **({} if c.robot is None else {"robot": c.robot})}
                    for c, n in zip(sf.cases, n_ics, strict=True)]
    axes = sf.axes
    if any(c.initial.kind in ("points", "grid", "sample") and n > 1 for c, n in zip(sf.cases, n_ics, strict=True)):
        axes = axes + (Axis("ic", "initial"),)
    return Study(sf.name, sf.description, sf.src, sf.text, axes, tuple(case_records), sf.report,
                 count_runs(sf), sf)


# --- counts -------------------------------------------------------------------------------------------


def initial_count(s: InitialSet) -> int:
    """The number of initial states of a set (without listing them)."""
    if s.kind in ("single", "points"):
        return len(s.points)
    if s.kind == "grid":
        return math.prod(len(g) for g in s.grid)
    return s.n


def factor_size(f: Factor) -> int:
    """The number of points of one factor of the product of the axes."""
    return f.n if f.kind == "sample" else len(f.values)


def count_runs(sf: StudyFile) -> int:
    """Runs of ``sf``: cases x initial states x grid x zip groups x samples x seeds, from the parsed
    file (nothing expanded)."""
    return sum(initial_count(c.initial) for c in sf.cases) * math.prod(factor_size(f) for f in sf.factors)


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


def axis_points(factors: tuple[Factor, ...] | list[list[AxisPoint]]) -> Iterator[AxisPoint]:
    """The product of the factors (or of their points), in order (the last varies fastest), one point
    at a time."""
    points = [factor_points(f) if isinstance(f, Factor) else f for f in factors]
    for combo in itertools.product(*points):
        values: dict[str, Any] = {}
        sample = -1
        for vals, s in combo:
            values.update(vals)
            sample = max(sample, s)
        yield values, sample


# --- runs ------------------------------------------------------------------------------------------------


@dataclasses.dataclass
class _Template:
    """The validated RunConfig of one axis point of a case (built from its first initial state), its
    run identity and params; the other initial states are derived from it (``with_initial``)."""

    config: RunConfig
    identity: dict[str, Any]
    params: dict[str, Any]


class _Expansion:
    """One pass over the runs of ``sf``: each distinct non-initial-state setting (case, axis point) is
    built and validated once, as a :class:`_Template`; its runs' ids follow from the template's identity
    with their initial state (checked by ``RunConfig.with_initial``).  ``unique``: refuse two runs with
    the same run-id (a set of the run-ids seen)."""

    def __init__(self, sf: StudyFile, *, unique: bool = True):
        self.sf = sf
        self.points = [factor_points(f) for f in sf.factors]
        self.n_points = math.prod(len(p) for p in self.points)
        self.seen: set[str] | None = set() if unique else None
        self.batched = False
        self.derive = True        # the run-id of a derived run from the template's identity (checked once)
        self.checked = False

    def runs(self, *, batched: bool) -> Iterator[RunSpec]:
        self.batched = batched
        offset = 0
        for c in self.sf.cases:
            states = initial_states(c.initial)
            norm: dict[tuple[str, str], Any] = {}
            if batched:
                for p_i, (values, sample) in enumerate(axis_points(self.points)):
                    tpl = None
                    for ic_i, state in enumerate(states):
                        run, tpl = self._run(c, offset + ic_i * self.n_points + p_i, ic_i, state, values, sample,
                                             tpl, norm)
                        yield run
            else:
                cache: dict[int, _Template] | None = {} if len(states) > 1 and self.n_points <= TEMPLATE_CACHE \
                    else None
                for ic_i, state in enumerate(states):
                    for p_i, (values, sample) in enumerate(axis_points(self.points)):
                        run, tpl = self._run(c, offset + ic_i * self.n_points + p_i, ic_i, state, values, sample,
                                             None if cache is None else cache.get(p_i), norm)
                        if cache is not None:
                            cache[p_i] = tpl
                        yield run
            offset += len(states) * self.n_points

    def _run(self, c: Case, index: int, ic_i: int, state: InitialState, values: dict[str, Any], sample: int,
             tpl: _Template | None, norm: dict[tuple[str, str], Any]) -> tuple[RunSpec, _Template]:
        ic, ic_label = state
        if tpl is None:
            params = dict(c.params)
            params.update({k: self._norm(c, norm, k, v) for k, v in values.items()})
        else:
            params = tpl.params
        labels: dict[str, Any] = {"case": c.name, "ic": ic_i, "ic_label": ic_label, "sample": sample,
                                  "axes": {k: params[k] for k in values}}
        config = _config(c, ic, params)
        try:
            if tpl is None:
                cfg = run_config(config)
                tpl = _Template(cfg, cfg.identity(), params)
                rid = hash_id(tpl.identity)
            else:
                cfg = tpl.config.with_initial(**{"q0" if c.initial.coords == "physical" else "q0_chained": list(ic)})
                rid = self._derived_id(tpl, cfg)
        except errors.NhMujocoError as exc:
            raise type(exc)(f"{self.sf.src}: run {index} ({c.name}; {_describe_axes(labels)}): {exc}") from None
        if self.seen is not None:
            if rid in self.seen:
                other = self._first_index(rid, index)
                raise errors.BadParameterError(
                    f"{self.sf.src}: runs {min(other, index)} and {max(other, index)} have the same configuration "
                    f"({_describe(config)}); every run must differ (a [sample] of integers or "
                    f"choice draws with replacement and can repeat a value: list the values in "
                    f"[grid] instead, or sample a continuous distribution)")
            self.seen.add(rid)
        if cfg is tpl.config:
            try:
                check_run(config)
            except errors.NhMujocoError as exc:
                raise type(exc)(f"{self.sf.src}: run {index} ({c.name}; {_describe_axes(labels)}): {exc}") from None
        labels["q0_physical"] = [float(v) for v in cfg.q0[0]]
        return RunSpec(rid, index, config, labels), tpl

    def _derived_id(self, tpl: _Template, cfg: RunConfig) -> str:
        """The run-id of ``cfg`` (``tpl``'s config from another initial state): ``tpl``'s identity with
        the initial state replaced, checked once against ``cfg.run_id()`` (which it must equal)."""
        if not self.derive:
            return cfg.run_id()
        rid = hash_id({**tpl.identity, "q0": cfg.q0[0].tolist(),
                       "q0_chained": None if cfg.q0_chained is None else cfg.q0_chained[0].tolist()})
        if not self.checked:
            self.checked = True
            full = cfg.run_id()
            if full != rid:        # RunConfig.identity hashes more of the initial state: derive nothing
                self.derive = False
                return full
        return rid

    def _first_index(self, rid: str, index: int) -> int:
        """The index of the other run with run-id ``rid`` (a second pass, on the error path only)."""
        for r in _Expansion(self.sf, unique=False).runs(batched=self.batched):
            if r.run_id == rid and r.index != index:
                return r.index
        return index   # pragma: no cover (the run was seen)

    def _norm(self, case: Case, cache: dict[tuple[str, str], Any], key: str, val: Any) -> Any:
        """An axis value normalised for ``case`` (cached per case)."""
        k = (key, canonical_json(val))
        if k not in cache:
            where = f"{self.sf.src}: {self.sf.owner[key]}" + ("" if case.label == "[base]" else f" (for {case.label})")
            cache[k] = normalize(case.ns, key, val, where)
        return cache[k]


def _config(c: Case, ic: tuple[float, ...], params: dict[str, Any]) -> dict[str, Any]:
    robot = {} if c.robot is None else {"robot": c.robot}   # only a case on a robot binding has the key
    return {"vehicle": c.vehicle, "controller": c.controller, **robot,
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
