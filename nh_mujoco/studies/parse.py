"""Study files, parsed: TOML data -> a validated :class:`StudyFile` (tables, keys and values checked;
nothing drawn or expanded yet, see :mod:`nh_mujoco.studies.expand`).

    from nh_mujoco.studies.parse import parse
    sf = parse(tomllib.loads(text), "friction.toml", "friction", text)
    sf.cases, sf.axes, sf.factors

Every error names the file, the table and the key, and what is allowed (typed errors of
:mod:`nh_mujoco.errors`).  The file format: :mod:`nh_mujoco.studies` and ``studies/README.md``.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from nh_mujoco import errors
from nh_mujoco.controllers import loading
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import CHAINED
from nh_mujoco.studies.canon import canonical_json, finite, is_number
from nh_mujoco.studies.keys import IC_KEYS, IDENTITY_KEYS, Namespace, namespace, normalize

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
INITIAL_KEYS = {"coords", "points", "labels", "grid", "sample"}


# --- what a study file describes --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Axis:
    """One swept dimension: ``key`` (a run key, ``seed`` for ``seeds``, ``ic`` for initial-condition
    sets), ``kind`` (grid, zip, sample, seeds, initial) and, for grid/zip/seeds, its values."""

    key: str
    kind: str
    values: tuple[Any, ...] = ()
    group: int | None = None

    def record(self) -> dict[str, Any]:
        return {"key": self.key, "kind": self.kind, "values": list(self.values), "group": self.group}


@dataclasses.dataclass(frozen=True)
class ReportOptions:
    heatmap: tuple[str, ...] = ()
    threshold: float = 0.5
    bins: int = 6


@dataclasses.dataclass(frozen=True)
class InitialSet:
    """The initial states of a case: ``single`` (q0 or q0_chained) and ``points`` list them; ``grid``
    gives each coordinate's values, ``sample`` a box ``[low, high]`` per coordinate, ``n`` and ``seed``.
    ``where`` names the table in messages."""

    coords: str
    kind: str
    where: str
    names: tuple[str, ...]
    points: tuple[tuple[float, ...], ...] = ()
    labels: tuple[str, ...] = ()
    grid: tuple[tuple[float, ...], ...] = ()
    box: tuple[tuple[float, float], ...] = ()
    n: int = 0
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class Case:
    """One variant: its law, its run keys (normalised) and its initial states; ``label`` names its table."""

    name: str
    vehicle: str
    controller: str
    ns: Namespace
    params: Mapping[str, Any]
    initial: InitialSet
    label: str
    robot: str | None = None     # a robot binding, pinned (``/abs/robot.toml#model_sha256=...``), or None


@dataclasses.dataclass(frozen=True)
class Draw:
    """One ``[sample]`` key: distribution ``dist`` with its parameters (validated)."""

    key: str
    dist: str
    params: Mapping[str, Any]


@dataclasses.dataclass(frozen=True)
class Factor:
    """One factor of the product of the axes: the points of a grid key, a zip group or the seeds
    (``values``: one ``{key: raw value}`` each), or ``n`` seeded ``draws`` (sample)."""

    kind: str
    values: tuple[Mapping[str, Any], ...] = ()
    draws: tuple[Draw, ...] = ()
    n: int = 0
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class StudyFile:
    """A validated study file; ``owner``: swept key -> the table that sweeps it."""

    name: str
    description: str
    src: str
    text: str
    cases: tuple[Case, ...]
    axes: tuple[Axis, ...]
    factors: tuple[Factor, ...]
    owner: Mapping[str, str]
    report: ReportOptions


def parse(data: dict[str, Any], src: str, default_name: str, text: str) -> StudyFile:
    """Validate the TOML ``data`` of study file ``src`` (``text``: its source)."""
    return _Parser(data, src, default_name, text).study()


def hashable(v: Any) -> Any:
    """A list as a tuple (axis values)."""
    return tuple(v) if isinstance(v, list) else v


class _Parser:
    def __init__(self, data: dict[str, Any], src: str, default_name: str, text: str):
        self.data, self.src, self.default_name, self.text = data, src, default_name, text
        self.owner: dict[str, str] = {}   # swept key -> the table that sweeps it
        self.cases: list[Case] = []

    def where(self, table: str, key: str | None = None) -> str:
        return f"{self.src}: {table}" + (f" {key}" if key else "")

    def base_dir(self) -> Path | None:
        """The directory of the study file (relative law paths start there), None for a text."""
        path = Path(self.src)
        return path.parent if path.is_file() else None

    # -- tables --------------------------------------------------------------------------------------
    def study(self) -> StudyFile:
        for key in self.data:
            if key not in TOP_LEVEL:
                raise errors.unknown_name(f"top-level key of {self.src}", key, TOP_LEVEL)
        name, description = self._head()
        base = self._flat(self._table("base"), "[base]")
        self.cases = self._cases(base)
        axes: list[Axis] = []
        factors: list[Factor] = []
        for part in (self._grid, self._zips, self._sample, self._seeds):
            part(axes, factors)
        report = self._report()
        self._check_heatmap(report, axes)
        return StudyFile(name, description, self.src, self.text, tuple(self.cases), tuple(axes), tuple(factors),
                         dict(self.owner), report)

    def _head(self) -> tuple[str, str]:
        head = self._table("study", {"name", "description"})
        name = head.get("name", self.default_name)
        if not (isinstance(name, str) and NAME_RE.match(name)):
            raise errors.BadParameterError(f"{self.where('[study]', 'name')} must be letters, digits, '_', '-' "
                                           f"or '.', got {name!r}")
        description = head.get("description", "")
        if not isinstance(description, str):
            raise errors.BadParameterError(f"{self.where('[study]', 'description')} must be a string")
        return name, description

    def _table(self, name: str, allowed: set[str] | None = None) -> dict[str, Any]:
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

    def _report(self) -> ReportOptions:
        rep = self._table("report", {"heatmap", "threshold", "bins"})
        heat = rep.get("heatmap", [])
        if not (isinstance(heat, list) and len(heat) in (0, 2) and all(isinstance(h, str) for h in heat)):
            raise errors.BadParameterError(f"{self.where('[report]', 'heatmap')} must be two axis names, got {heat!r}")
        thr = rep.get("threshold", 0.5)
        if not (is_number(thr) and 0 < thr <= 1):
            raise errors.BadParameterError(f"{self.where('[report]', 'threshold')} must be in (0, 1], got {thr!r}")
        bins = rep.get("bins", 6)
        if not (isinstance(bins, int) and not isinstance(bins, bool) and bins >= 2):
            raise errors.BadParameterError(f"{self.where('[report]', 'bins')} must be an integer >= 2, got {bins!r}")
        return ReportOptions(tuple(heat), float(thr), bins)

    def _check_heatmap(self, report: ReportOptions, axes: list[Axis]) -> None:
        """The heatmap axes must be axes the report draws (``analysis.axis_columns``): a swept key with more
        than one value (not the seeds, which are replicates pooled in every level; of a zip group its
        first key), ``case`` when there are several, or an initial-condition axis; two different ones."""
        if len(report.heatmap) == 2 and report.heatmap[0] == report.heatmap[1]:
            raise errors.BadParameterError(f"{self.where('[report]', 'heatmap')} must be two different axes, got "
                                           f"{list(report.heatmap)!r}")
        drawn: list[str] = []
        groups: set[int | None] = set()
        for ax in axes:
            if ax.kind == "seeds" or (ax.kind in ("grid", "zip") and len(set(ax.values)) < 2):
                continue
            if ax.kind == "zip":
                if ax.group in groups:
                    continue
                groups.add(ax.group)
            drawn.append(ax.key)
        derived = ["ic_label", "q0_norm"] + (["case"] if len(self.cases) > 1 else [])
        for h in report.heatmap:
            if not (h in drawn or h in derived or h.startswith(("q0.", "q0_chained."))):
                raise errors.unknown_name(
                    f"heatmap axis in [report] of {self.src} (a swept axis with more than one value, not the "
                    f"seeds; of a zip group its first key)", h,
                    sorted(drawn) + derived + ["q0.<state>", "q0_chained.<xi>"])

    # -- cases -----------------------------------------------------------------------------------------
    def _cases(self, base: dict[str, Any]) -> list[Case]:
        raw = self.data.get("case")
        if raw is None:
            raw, implicit = [{}], True
        elif isinstance(raw, list) and all(isinstance(c, dict) for c in raw) and raw:
            implicit = False
        else:
            raise errors.BadParameterError(f"{self.src}: case must be an array of tables ([[case]] ... ), "
                                           f"got {raw!r}")
        if self.data.get("initial") is not None and any(k in base for k in IC_KEYS):
            raise errors.BadParameterError(f"{self.src}: [base] sets {' and '.join(k for k in IC_KEYS if k in base)} "
                                           f"and [initial] gives a set: keep one")
        cases: list[Case] = []
        for i, c in enumerate(raw):
            case = self._case(c, f"[[case]] #{i + 1}" if not implicit else "[base]", base, implicit)
            if any(case.name == other.name for other in cases):
                label = f"[[case]] #{i + 1}" if not implicit else "[base]"
                raise errors.BadParameterError(f"{self.where(label, 'name')}: case name {case.name!r} is used twice")
            cases.append(case)
        return cases

    def _case(self, c: dict[str, Any], label: str, base: dict[str, Any], implicit: bool) -> Case:
        merged = {**base, **self._flat(c, label, keep=("name", "initial"))}
        robot = self._robot(merged, label)
        for key in IDENTITY_KEYS:
            if not isinstance(merged.get(key), str):
                raise errors.BadParameterError(
                    f"{self.where(label)}: {key!r} is required (a name; see `nh-mujoco list`), "
                    f"in [base] or in every [[case]]")
        vehicle, controller = merged.pop("vehicle"), merged.pop("controller")
        try:   # a law file: its path relative to the study file, pinned with its content's hash
            controller = loading.pin(controller, base_dir=self.base_dir())
            ns = namespace(vehicle, controller)
        except errors.NhMujocoError as exc:
            raise type(exc)(f"{self.where(label)}: {exc}") from None
        law = loading.parse(controller)
        name = f"{vehicle}_{law.cls or law.target}" if implicit else c.get("name")
        if not (isinstance(name, str) and NAME_RE.match(name)):
            raise errors.BadParameterError(f"{self.where(label, 'name')} is required: letters, digits, '_', "
                                           f"'-' or '.', got {name!r}")
        label = f"[[case]] {name!r}" if not implicit else "[base]"
        ic_given = {k: merged.pop(k) for k in IC_KEYS if k in merged}
        initial = self._case_initial(c, ic_given, vehicle, label)
        params = {k: normalize(ns, k, v, self.where(label)) for k, v in merged.items()}
        return Case(name, vehicle, controller, ns, params, initial, label, robot)

    def _robot(self, merged: dict[str, Any], label: str) -> str | None:
        """The case's robot binding (``robot = "..."``, relative to the study file), loaded, checked and
        pinned; its vehicle is the case's (``vehicle``, if given, must agree). Pops ``robot``."""
        if "robot" not in merged:
            return None
        given = merged.pop("robot")
        if not isinstance(given, str):
            raise errors.BadParameterError(f"{self.where(label, 'robot')} must be a binding file (docs/robots.md), "
                                           f"got {given!r}")
        from nh_mujoco.physics.robots import load_robot
        try:
            robot = load_robot(given, self.base_dir())
        except errors.NhMujocoError as exc:
            raise type(exc)(f"{self.where(label, 'robot')}: {exc}") from None
        vehicle = merged.setdefault("vehicle", robot.vehicle)
        if vehicle != robot.vehicle:
            raise errors.BadParameterError(f"{self.where(label, 'vehicle')}: {vehicle!r} disagrees with the robot "
                                           f"binding {robot.binding}, which binds {robot.vehicle!r}")
        return robot.pinned()

    def _case_initial(self, c: dict[str, Any], ic_given: dict[str, Any], vehicle: str, label: str) -> InitialSet:
        initial = c.get("initial", None if ic_given else self.data.get("initial"))
        if ic_given and initial is not None:
            raise errors.BadParameterError(f"{self.where(label)}: give q0 / q0_chained or an initial set "
                                           f"([initial] or initial in the case), not both")
        if len(ic_given) > 1:
            raise errors.BadParameterError(f"{self.where(label)}: give q0 or q0_chained, not both")
        if ic_given:
            key = next(iter(ic_given))
            coords = "physical" if key == "q0" else "chained"
            names = self._coord_names(vehicle, coords, f"{label} {key}")
            point = self._point(ic_given[key], vehicle, coords, f"{label} {key}")
            return InitialSet(coords, "single", self.where(label), names, (point,), (key,))
        if initial is not None:
            return self._initial(initial, vehicle, f"{label} initial" if "initial" in c else "[initial]")
        raise errors.BadParameterError(f"{self.where(label)}: no initial state: give q0, q0_chained or an "
                                       f"[initial] set")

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
        if not (isinstance(values, list) and all(is_number(v) for v in values)):
            raise errors.BadParameterError(f"{self.where(where)} must be a list of numbers ({', '.join(names)}), "
                                           f"got {values!r}")
        if len(values) != len(names):
            raise errors.BadShapeError(f"{self.where(where)} must have {len(names)} values ({', '.join(names)}) "
                                       f"for {vehicle}, got {len(values)}")
        return tuple(finite(float(v), self.where(where)) for v in values)

    def _initial(self, table: Any, vehicle: str, where: str) -> InitialSet:
        if not isinstance(table, dict):
            raise errors.BadParameterError(f"{self.where(where)} must be a table, got {table!r}")
        for key in table:
            if key not in INITIAL_KEYS:
                raise errors.unknown_name(f"key in {self.where(where)}", key, INITIAL_KEYS)
        coords = table.get("coords", "physical")
        names = self._coord_names(vehicle, coords, where)
        kinds = [k for k in ("points", "grid", "sample") if k in table]
        if len(kinds) != 1:
            raise errors.BadParameterError(f"{self.where(where)} needs exactly one of points, grid, sample; "
                                           f"got {kinds or 'none'}")
        kind = kinds[0]
        if "labels" in table and kind != "points":
            raise errors.BadParameterError(f"{self.where(where, 'labels')} goes with points only")
        base = InitialSet(coords, kind, self.where(where), names)
        if kind == "points":
            return self._initial_points(base, table, vehicle, where)
        if kind == "grid":
            grid = self._coord_table(table["grid"], names, f"{where} grid", pair=False)
            return dataclasses.replace(base, grid=tuple(tuple(v) for v in grid))
        return self._initial_sample(base, table["sample"], where)

    def _initial_points(self, base: InitialSet, table: dict[str, Any], vehicle: str, where: str) -> InitialSet:
        pts = table["points"]
        if not (isinstance(pts, list) and pts):
            raise errors.BadParameterError(f"{self.where(where, 'points')} must be a non-empty list of points")
        labels = table.get("labels", [f"point {i}" for i in range(len(pts))])
        if not (isinstance(labels, list) and len(labels) == len(pts) and all(isinstance(s, str) for s in labels)):
            raise errors.BadShapeError(f"{self.where(where, 'labels')} must be {len(pts)} strings, one per point")
        points = tuple(self._point(p, vehicle, base.coords, f"{where} points[{i}]") for i, p in enumerate(pts))
        return dataclasses.replace(base, points=points, labels=tuple(labels))

    def _initial_sample(self, base: InitialSet, samp: Any, where: str) -> InitialSet:
        if not isinstance(samp, dict):
            raise errors.BadParameterError(f"{self.where(where, 'sample')} must be a table {{n, seed, region}}")
        for key in samp:
            if key not in ("n", "seed", "region"):
                raise errors.unknown_name(f"key in {self.where(where, 'sample')}", key, ("n", "region", "seed"))
        n, seed = self._count(samp, "n", f"{where} sample"), self._seed(samp, f"{where} sample")
        box = self._coord_table(samp.get("region"), base.names, f"{where} sample region", pair=True)
        return dataclasses.replace(base, box=tuple((b[0], b[1]) for b in box), n=n, seed=seed)

    def _coord_table(self, table: Any, names: tuple[str, ...], where: str, *, pair: bool) -> list[list[float]]:
        """One list per coordinate: its values (``pair``: its ``[low, high]``; a number x: ``[x]`` or ``[x, x]``)."""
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
            if is_number(val):
                x = finite(float(val), self.where(where, name))
                out.append([x, x] if pair else [x])
            elif isinstance(val, list) and val and all(is_number(v) for v in val) and (not pair or len(val) == 2):
                vals = [finite(float(v), self.where(where, name)) for v in val]
                if pair and not vals[0] <= vals[1]:
                    raise errors.BadParameterError(f"{self.where(where, name)}: low must be <= high, got {val!r}")
                out.append(vals)
            else:
                raise errors.BadParameterError(f"{self.where(where, name)} must be {shape}, got {val!r}")
        return out

    def _count(self, table: dict[str, Any], key: str, where: str) -> int:
        n = table.get(key)
        if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
            raise errors.BadParameterError(f"{self.where(where, key)} must be an integer >= 1, got {n!r}")
        return n

    def _seed(self, table: dict[str, Any], where: str) -> int:
        seed = table.get("seed", 0)
        if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
            raise errors.BadParameterError(f"{self.where(where, 'seed')} must be an integer >= 0, got {seed!r}")
        return seed

    # -- axes ------------------------------------------------------------------------------------------
    def _claim(self, key: str, table: str) -> None:
        """Record that ``table`` sweeps ``key`` (refused when set elsewhere or swept twice)."""
        if key in IDENTITY_KEYS or key in IC_KEYS:
            raise errors.BadParameterError(f"{self.where(table, key)}: vary vehicles and laws with [[case]] "
                                           f"and initial states with [initial], not as an axis")
        if key in self.owner:
            raise errors.BadParameterError(f"{self.where(table, key)}: key {key!r} is swept twice "
                                           f"({self.owner[key]} and {table})")
        for c in self.cases:
            if key in c.params:
                raise errors.BadParameterError(f"{self.where(table, key)}: key {key!r} is set in "
                                               f"{c.label} and swept in {table}; remove one")
        self.owner[key] = table

    def _grid(self, axes: list[Axis], factors: list[Factor]) -> None:
        for key, vals in self._flat(self._table("grid"), "[grid]").items():
            self._claim(key, "[grid]")
            self._values(vals, f"[grid] {key}")
            axes.append(Axis(key, "grid", tuple(hashable(v) for v in vals)))
            factors.append(Factor("grid", tuple({key: v} for v in vals)))

    def _zips(self, axes: list[Axis], factors: list[Factor]) -> None:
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
                self._claim(key, table)
                axes.append(Axis(key, "zip", tuple(hashable(v) for v in vals), g))
            n = next(iter(lengths.values()))
            factors.append(Factor("zip", tuple({k: v[i] for k, v in flat.items()} for i in range(n))))

    def _sample(self, axes: list[Axis], factors: list[Factor]) -> None:
        if "sample" not in self.data:
            return
        samp = self._table("sample")
        n, seed = self._count(samp, "n", "[sample]"), self._seed(samp, "[sample]")
        flat: dict[str, Any] = {}
        for key, val in samp.items():
            if key in ("n", "seed"):
                continue
            if key == "noise" and isinstance(val, dict) and all(isinstance(v, dict) for v in val.values()):
                flat.update({f"noise.{s}": d for s, d in val.items()})
            else:
                flat[key] = val
        if not flat:
            raise errors.BadParameterError(f"{self.where('[sample]')}: no key to sample (key = {{dist = ...}})")
        draws = []
        for key, d in flat.items():
            self._claim(key, "[sample]")
            draws.append(self._draw(key, d))
            axes.append(Axis(key, "sample"))
        factors.append(Factor("sample", draws=tuple(draws), n=n, seed=seed))

    def _seeds(self, axes: list[Axis], factors: list[Factor]) -> None:
        if "seeds" not in self.data:
            return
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
        self._claim("seed", "seeds")
        if len(set(seeds)) != len(seeds):
            raise errors.BadParameterError(f"{self.src}: seeds lists a seed twice: {seeds}")
        axes.append(Axis("seed", "seeds", tuple(seeds)))
        factors.append(Factor("seeds", tuple({"seed": s} for s in seeds)))

    def _values(self, vals: Any, where: str) -> list[Any]:
        if not (isinstance(vals, list) and vals):
            raise errors.BadParameterError(f"{self.where(where)} must be a non-empty list of values, got {vals!r}")
        flat = [x for v in vals for x in (v if isinstance(v, list) else [v])]
        bad = [x for x in flat if isinstance(x, float) and not math.isfinite(x)]
        if bad:
            raise errors.NonFiniteError(f"{self.where(where)} must list finite values, got {bad[0]!r} in {vals!r}")
        if len({canonical_json(v) for v in vals}) != len(vals):
            raise errors.BadParameterError(f"{self.where(where)} lists a value twice: {vals!r}")
        return vals

    def _draw(self, key: str, d: Any) -> Draw:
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
        _DIST_CHECKS[dist](self.where, where, d)
        return Draw(key, dist, {k: d[k] for k in need})


def _check_choice(at: Callable[..., str], where: str, d: Mapping[str, Any]) -> None:
    vals = d["values"]
    if not (isinstance(vals, list) and vals):
        raise errors.BadParameterError(f"{at(where, 'values')} must be a non-empty list")


def _check_pair(at: Callable[..., str], where: str, d: Mapping[str, Any]) -> tuple[Any, Any]:
    need = DISTRIBUTIONS[d["dist"]]
    a, b = d[need[0]], d[need[1]]
    if not (is_number(a) and is_number(b) and math.isfinite(a) and math.isfinite(b)):
        raise errors.BadParameterError(f"{at(where)}: {need[0]} and {need[1]} must be finite numbers")
    return a, b


def _check_normal(at: Callable[..., str], where: str, d: Mapping[str, Any]) -> None:
    _, std = _check_pair(at, where, d)
    if not std > 0:
        raise errors.BadParameterError(f"{at(where, 'std')} must be > 0, got {std!r}")


def _check_range(at: Callable[..., str], where: str, d: Mapping[str, Any]) -> None:
    a, b = _check_pair(at, where, d)
    if not a < b:
        raise errors.BadParameterError(f"{at(where)}: low must be < high, got {a!r}, {b!r}")
    if d["dist"] == "loguniform" and not a > 0:
        raise errors.BadParameterError(f"{at(where, 'low')} must be > 0 for loguniform, got {a!r}")
    if d["dist"] == "integers" and not (isinstance(a, int) and isinstance(b, int)):
        raise errors.BadParameterError(f"{at(where)}: integers needs integer low and high")


_DIST_CHECKS: dict[str, Callable[[Callable[..., str], str, Mapping[str, Any]], Any]] = {
    "choice": _check_choice, "normal": _check_normal, "uniform": _check_range, "loguniform": _check_range,
    "integers": _check_range,
}
