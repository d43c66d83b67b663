"""The run keys: every ``name = value`` a run can be given, in one table.

``--set``, study files, :meth:`RunConfig.build <nh_mujoco.runs.config.RunConfig.build>`,
``nh-mujoco list`` and ``docs/run_keys.md`` all read :func:`run_keys`.  A key belongs to exactly one
*part* of a run, owned by the layer that defines its option object:

========== ================================================ ========= =============================
part       option object (layer)                            backend   keys
========== ================================================ ========= =============================
options    :class:`~nh_mujoco.ideal.SimOptions` (ideal)      any       t_final, dt, substeps, tol, ...
gains      the law's frozen ``Gains`` (controllers)          any       k1, k2, rho, ...
model      the kinematic model's parameters (kinematics)     any       l, d, l0, l1 (law and MJCF)
physics    :class:`~nh_mujoco.physics.PhysicsOptions`        mujoco    friction, timestep, latency, seed, ...
noise      ``PhysicsOptions.noise_std``                      mujoco    noise.<state>
servo      :class:`~nh_mujoco.servo.ServoLimits` (servo)     mujoco    speed, acceleration, steer_rate, ...
mjcf       ``load_spec`` parameters (physics)                mujoco    wheel_kv, solref, ...
true_model ``PhysicsOptions.true_lengths`` (physics)         mujoco    true_l, true_d, ...
goal       the goal pose (controllers.goal)                  any       goal (vehicles)
========== ================================================ ========= =============================

The one-line doc and the unit of a key come from the owning dataclass's docstring (its
``Attributes:`` entry or the ``name`` / ````name```` paragraph that describes the field), so the
table cannot drift from the code that defines the option.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import re
from collections.abc import Mapping
from typing import Any

from nh_mujoco import errors
from nh_mujoco.controllers import loading
from nh_mujoco.ideal import SimOptions
from nh_mujoco.kinematics import get_model

PARTS = ("options", "gains", "model", "physics", "noise", "servo", "mjcf", "true_model", "goal")
MUJOCO_PARTS = ("physics", "noise", "servo", "mjcf", "true_model")
TRUE_PREFIX = "true_"
"""``true_l=1.1``: the MJCF vehicle's true length l where it differs from the law's (``l``)."""
NOISE_PREFIX = "noise."
PHYSICS_SCALARS = ("friction", "timestep", "integrator", "latency", "seed", "settle_time", "engine", "threads")
"""The :class:`~nh_mujoco.physics.PhysicsOptions` fields that are run keys of their own."""
EXECUTION_KEYS = ("engine", "threads")
"""Keys that choose how a run executes, never its result: left out of run-ids."""


@dataclasses.dataclass(frozen=True)
class RunKey:
    """One run key: its name, the part of the run it sets, its type, default, unit and one-line doc."""

    name: str
    part: str
    type: str
    default: Any
    unit: str = ""
    doc: str = ""
    field: str = ""
    """The name inside its part (the dataclass field, the state of a ``noise.`` key, the length of a
    ``true_`` key); a field two parts share (a plant parameter named as a gain) is qualified by its part
    in ``name``: ``gains.beta``, ``model.beta``."""

    @property
    def backend(self) -> str:
        return "mujoco" if self.part in MUJOCO_PARTS else "any"

    def record(self) -> dict[str, Any]:
        return {"name": self.name, "part": self.part, "type": self.type, "default": self.default,
                "unit": self.unit, "doc": self.doc, "backend": self.backend}


def type_name(default: Any) -> str:
    """The value type a key takes, named as the docs and messages name it."""
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    if isinstance(default, str):
        return "str"
    if isinstance(default, tuple):
        return "list of floats"
    return "number or list of numbers"


_UNIT = re.compile(r"\[([A-Za-z][A-Za-z0-9 /^.*-]*)\]")


def field_doc(cls: type, name: str) -> tuple[str, str]:
    """``(doc, unit)`` of field ``name`` from the docstring of ``cls`` (or its bases): the first
    sentence of its ``name: ...`` / ````name````: entry, and the first ``[unit]`` in that entry."""
    for klass in inspect.getmro(cls):
        entry = _entry(inspect.cleandoc(klass.__doc__ or ""), name)
        if entry:
            sentence = re.split(r"(?<=\.)\s", entry, maxsplit=1)[0].rstrip(".")
            unit = _UNIT.search(_entry_head(klass.__doc__ or "", name) + " " + entry)
            return sentence, unit.group(1) if unit else ""
    return "", ""


def _paragraphs(text: str) -> list[str]:
    """Paragraphs of a docstring, each joined into one line; an ``Attributes:`` entry is a paragraph."""
    out: list[str] = []
    for block in re.split(r"\n\s*\n", text):
        for item in re.split(r"\n(?=\s{2,}\w+:\s)", block):
            out.append(" ".join(line.strip() for line in item.splitlines()))
    return out


def _head_pattern(name: str) -> re.Pattern[str]:
    return re.compile(rf"(?:^|``){re.escape(name)}(?:``)?(?=[\s:,(\[])")


def _entry_head(text: str, name: str) -> str:
    """The words between the name and its ``:`` (where a unit such as ``[rad/s]`` may stand)."""
    for para in _paragraphs(inspect.cleandoc(text)):
        m = _head_pattern(name).search(para)
        if m:
            return para[m.end():para.find(":", m.end())]
    return ""


def _entry(text: str, name: str) -> str:
    """The description of ``name`` in ``text``: from the ``:`` after its first mention (as
    ``name:`` heading an entry or as ````name````) to the end of its clause."""
    for para in _paragraphs(text):
        m = _head_pattern(name).search(para)
        if not m:
            continue
        colon = para.find(": ", m.end())
        if colon < 0:
            continue
        body = para[colon + 2:]
        cut = re.search(r";\s+``|\.\s+``\w+``", body)
        return (body[:cut.start()] if cut else body).strip()
    return ""


def _dataclass_keys(cls: type, part: str, *, names: tuple[str, ...] | None = None, prefix: str = "",
                    instance: Any = None) -> dict[str, RunKey]:
    obj = cls() if instance is None else instance
    out = {}
    for f in dataclasses.fields(cls):
        if names is not None and f.name not in names:
            continue
        doc, unit = field_doc(cls, f.name)
        default = getattr(obj, f.name)
        out[prefix + f.name] = RunKey(prefix + f.name, part, type_name(default), default, unit, doc, f.name)
    return out


def _physics_keys(vehicle: str) -> dict[str, RunKey]:
    from nh_mujoco.physics import PARAMETER_SIZES, PHYSICS_PARAMETERS, parameter_names
    from nh_mujoco.physics.runner import PhysicsOptions
    from nh_mujoco.servo import ServoLimits
    model = get_model(vehicle)
    lengths = {f.name for f in dataclasses.fields(model.params_cls)}
    out = _dataclass_keys(PhysicsOptions, "physics", names=PHYSICS_SCALARS)
    out["friction"] = dataclasses.replace(out["friction"], type="float", default=1.0, unit="")
    for state in model.state_names:
        name = NOISE_PREFIX + state
        out[name] = RunKey(name, "noise", "float", 0.0, "",
                           f"standard deviation of the seeded Gaussian sensor noise on the measured {state}", state)
    out.update(_dataclass_keys(ServoLimits, "servo"))
    for name in parameter_names(vehicle):
        if name in lengths or name == "friction":
            continue
        doc = PHYSICS_PARAMETERS[name]
        unit = _UNIT.search(doc)
        kind = {1: "float", 2: "pair of floats"}.get(PARAMETER_SIZES[name], f"{PARAMETER_SIZES[name]} floats")
        out[name] = RunKey(name, "mjcf", kind, None,
                           unit.group(1) if unit else "", f"{doc} (default: the model file's value)", name)
    for name, key in _dataclass_keys(model.params_cls, "model").items():
        out[TRUE_PREFIX + name] = RunKey(TRUE_PREFIX + name, "true_model", "float", key.default, key.unit or "m",
                                         f"the MJCF vehicle's true {name} where it differs from the law's "
                                         f"(a model-parameter error)", name)
    return out


GOAL_KEY = RunKey("goal", "goal", "list of floats", (0.0, 0.0, 0.0), "m, m, rad",
                  "the goal pose x, y, heading the law parks at (the law sees the state in its frame)", "goal")
"""Where a vehicle's run parks (``nh_mujoco.controllers.goal``); the origin by default."""


@functools.cache
def run_keys(vehicle: str, controller: str, backend: str = "mujoco") -> dict[str, RunKey]:
    """Every run key of ``controller`` on ``vehicle`` (``backend="kinematic"``: without the MuJoCo parts).

    Unknown names raise :class:`~nh_mujoco.errors.UnknownNameError` (listing the allowed); a name in
    two parts is a bug of nh_mujoco and raises too."""
    model = get_model(vehicle)
    cls = loading.law_class(controller, vehicle)
    groups = [_dataclass_keys(SimOptions, "options"), _dataclass_keys(cls.Gains, "gains"),
              _dataclass_keys(model.params_cls, "model")]
    if model.vehicle:
        groups.append({"goal": GOAL_KEY})
    if backend == "mujoco":
        from nh_mujoco.physics import LAYOUTS
        if vehicle in LAYOUTS:
            groups.append(_physics_keys(vehicle))
    every = [key for group in groups for key in group.values()]
    counts: dict[str, int] = {}
    for key in every:
        counts[key.name] = counts.get(key.name, 0) + 1
    out: dict[str, RunKey] = {}
    for key in every:
        if counts[key.name] > 1:
            key = dataclasses.replace(key, name=f"{key.part}.{key.name}")
        if key.name in out:
            raise errors.UnknownNameError(f"run key {key.name!r} of {controller} on {vehicle} is ambiguous "
                                          f"({out[key.name].part} and {key.part}); this is a bug of nh_mujoco")
        out[key.name] = key
    return out


def key_name(keys: Mapping[str, RunKey], part: str, field: str, *, what: str) -> str:
    """The run-key name of ``field`` of ``part`` (qualified where two parts share the field); an
    :class:`~nh_mujoco.errors.UnknownNameError` naming ``what`` and listing the keys if there is none."""
    for name, key in keys.items():
        if key.part == part and key.field == field:
            return name
    raise errors.unknown_name(what, field, keys)


def keys_markdown() -> str:
    """``docs/run_keys.md``: every run key besides the gains and model parameters, per MuJoCo vehicle
    (written by ``scripts/run_keys_table.py``, checked by ``tests/test_run_config.py``)."""
    from nh_mujoco.controllers import REGISTRY
    from nh_mujoco.physics import LAYOUTS
    rows: dict[str, RunKey] = {}
    owners: dict[str, list[str]] = {}
    for vehicle in LAYOUTS:
        law = next(name for name, per in sorted(REGISTRY.items()) if vehicle in per)
        for key in run_keys(vehicle, law).values():
            if key.part not in ("gains", "model"):
                rows.setdefault(key.name, key)
                owners.setdefault(key.name, []).append(vehicle)
    lines = ["# Run keys", "",
             "<!-- generated by scripts/run_keys_table.py from nh_mujoco.runs.keys; do not edit -->", "",
             "Every `name = value` a run takes besides the law's gains and the model's parameters (which "
             "`nh-mujoco list` prints per law and vehicle): `--set NAME=VALUE`, study keys, "
             "`RunConfig.build(settings={...})`. Each doc is the owning dataclass's own.", "",
             "| part | key | type | default | unit | vehicles | doc |", "|---|---|---|---|---|---|---|"]
    for name, key in rows.items():
        default = "model file" if key.default is None else f"`{key.default}`"
        where = "all" if len(owners[name]) == len(LAYOUTS) else ", ".join(owners[name])
        doc = key.doc.replace("|", "\\|")
        lines.append(f"| {key.part} | `{name}` | {key.type} | {default} | {key.unit} | {where} | {doc} |")
    return "\n".join(lines) + "\n"
