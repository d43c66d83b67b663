"""Laws from outside the package: ``PATH.py:Class``, ``package.module:Class`` and entry points.

    cls = law_class("aicardi", "unicycle")                       # a shipped law, by registry name
    spec = pin("laws/mine.py:MyLaw", base_dir=study_dir)          # '/abs/laws/mine.py:MyLaw#sha256=3f0c...'
    cls = law_class(spec, "unicycle")                             # loaded from that file (or by content)
    ctrl = checked(cls(gains=..., model_params=...))              # outputs checked every call

A law *spec* names a law in one of five ways:

* a registry name (``aicardi``; ``nh-mujoco list`` prints them), including the laws that installed
  packages register through the entry-point group :data:`ENTRY_POINT_GROUP` (``name = "pkg.mod:Class"``);
* ``package.module:Class``: imported (the module must be importable where the run executes);
* ``PATH.py:Class``: the class ``Class`` of the Python file ``PATH`` (relative to the current directory,
  or to the study file in a study), executed as a module of its own;
* ``instance:Class#id=<token>``: a :class:`~nh_mujoco.controllers.base.Controller` *object* given to
  the Python API (:func:`pin_instance`), for runs in this process only: the object's code and state are
  not in the spec, so a run of it cannot be replayed (:data:`NOT_REPLAYABLE`).

:func:`pin` turns a spec into its *pinned* form, which is what run configs, run.json and study rows
hold: file laws become ``/absolute/path.py:Class#sha256=<hex of the file's bytes>`` and module laws
``package.module:Class#sha256=<hex of the module's source file>``.  A pinned file law is loaded by its
content where the content is known (:func:`provide`, which Dask workers call with the source the
sweep sends them), else from its path, refusing a file whose content no longer has the pinned hash;
so a study on a cluster runs the code the user wrote, and a replayed run.json the code it ran.

The contract a law must meet is the package's own (``nh_mujoco.controllers.base``, documented in
docs/writing_a_controller.md): a subclass of :class:`~nh_mujoco.controllers.base.Controller` with
``vehicle`` one of the kinematic models, optionally a frozen dataclass ``Gains`` with ``validate()``,
and ``output(t, q, xi) -> u`` on a leading batch axis; ``batched = False`` asks to be called row by row.
:func:`checked` wraps an instance so that a wrong output shape, a non-finite output or an exception
inside the law become one :class:`~nh_mujoco.errors.UserLawError` naming the class, the time and the
state (and for an exception its type, message and the law's ``file:line``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.metadata
import inspect
import sys
import traceback
import types
from pathlib import Path
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import REGISTRY, Controller, controller_class
from nh_mujoco.kinematics import MODELS

ENTRY_POINT_GROUP = "nh_mujoco.controllers"
"""Entry-point group through which an installed package registers laws: ``name = "pkg.mod:Class"``."""

_SOURCES: dict[str, tuple[str, str]] = {}          # sha256 -> (source text, file name it came from)
_MODULES: dict[str, types.ModuleType] = {}         # sha256 -> the module executed from that source
_INSTANCES: dict[str, Controller] = {}             # token -> a Controller object given to the Python API
NOT_REPLAYABLE = ("its controller was given as a Python object ({cls} instance), whose code and state the record "
                  "does not hold: give the law as a registry name, PATH.py:Class, package.module:Class or a class "
                  "to record a run that replays")
"""Why a run of a Controller instance cannot be replayed (``{cls}``: its class name)."""


@dataclasses.dataclass(frozen=True)
class LawSpec:
    """A parsed law spec: ``kind`` is ``registry``, ``module``, ``file`` or ``instance``; ``target`` the
    registry name, module name, absolute file path or the instance's token; ``cls`` the class name;
    ``sha256`` the pinned hash (or None)."""

    kind: str
    target: str
    cls: str = ""
    sha256: str | None = None

    def text(self) -> str:
        if self.kind == "registry":
            return self.target
        if self.kind == "instance":
            return f"instance:{self.cls}#id={self.target}"
        return f"{self.target}:{self.cls}" + (f"#sha256={self.sha256}" if self.sha256 else "")

    def identity(self) -> str:
        """What a run-id hashes of the law: the name, or the class and the source's hash (not the path,
        so that a run-id does not depend on where the file lies)."""
        if self.kind == "file":
            return f"file:{self.cls}#sha256={self.sha256}"
        return self.text()


def parse(spec: str) -> LawSpec:
    """The :class:`LawSpec` of ``spec`` (BadParameterError for a malformed one)."""
    if not isinstance(spec, str) or not spec.strip():
        raise errors.BadParameterError(f"a controller must be a registry name, PATH.py:Class or "
                                       f"package.module:Class, got {spec!r}")
    if spec.startswith("instance:"):
        cls, _, token = spec[len("instance:"):].partition("#id=")
        if not (cls.isidentifier() and token):
            raise errors.BadParameterError(f"controller {spec!r} must be instance:Class#id=TOKEN")
        return LawSpec("instance", token, cls)
    body, _, pinned = spec.partition("#sha256=")
    if ":" not in body:
        if pinned:
            raise errors.BadParameterError(f"controller {spec!r}: a registry name has no hash")
        return LawSpec("registry", body)
    target, _, cls = body.rpartition(":")
    if not cls.isidentifier() or not target:
        raise errors.BadParameterError(f"controller {spec!r} must be PATH.py:Class or package.module:Class "
                                       f"(Class a Python name), got class {cls!r}")
    kind = "file" if target.endswith(".py") else "module"
    if kind == "module" and not all(part.isidentifier() for part in target.split(".")):
        raise errors.BadParameterError(f"controller {spec!r}: {target!r} is neither a .py file nor a module name")
    return LawSpec(kind, target, cls, pinned or None)


def pin(spec: str | type | Controller, base_dir: str | Path | None = None) -> str:
    """The pinned spec of ``spec`` (module docstring): a file path made absolute (relative to
    ``base_dir``, default the current directory) with its content's hash; a module law with its
    source's hash; a class object by where it was defined; a Controller object by :func:`pin_instance`.
    Registry names stay as they are."""
    if isinstance(spec, type):
        return _spec_of_class(spec)
    if isinstance(spec, Controller):
        return pin_instance(spec)
    law = parse(spec)
    if law.kind == "instance":
        instance_of(spec)                   # held here, else refused
        return law.text()
    if law.kind == "registry":
        if law.target not in REGISTRY and law.target in entry_points():   # an installed law: by its source
            return pin(entry_points()[law.target])
        return law.text()
    if law.kind == "file":
        if law.sha256 and law.sha256 in _SOURCES and Path(law.target).is_absolute():
            return law.text()     # pinned, and its content is known here (this process loaded it, or was sent it)
        path = Path(law.target).expanduser()
        if not path.is_absolute():
            path = Path(base_dir or Path.cwd()) / path
        path = path.resolve()
        sha = _file_sha(path, law)
        if law.sha256 and law.sha256 != sha:
            raise errors.BadParameterError(
                f"controller {law.cls} in {path}: the file changed since it was pinned (sha256 {law.sha256[:12]}..., "
                f"now {sha[:12]}...)")
        return LawSpec("file", str(path), law.cls, sha).text()
    module = _import(law)
    return LawSpec("module", law.target, law.cls, law.sha256 or _module_sha(module)).text()


def pin_instance(ctrl: Controller) -> str:
    """The spec ``instance:Class#id=<token>`` of a Controller object for runs in this process (the
    object is kept here; its class checked against the contract). Not replayable (module docstring)."""
    check_class(type(ctrl), f"{type(ctrl).__name__} (an instance)")
    token = f"{id(ctrl):x}"              # unique while the object lives, and it lives here
    _INSTANCES[token] = ctrl
    return LawSpec("instance", token, type(ctrl).__name__).text()


def instance_of(spec: str) -> Controller | None:
    """The Controller object of an ``instance:`` spec (None for other laws); BadParameterError if this
    process does not hold it (a record of another process: not replayable)."""
    law = parse(spec)
    if law.kind != "instance":
        return None
    if law.target not in _INSTANCES:
        raise errors.BadParameterError(f"controller {law.text()}: this run cannot be replayed: "
                                       f"{NOT_REPLAYABLE.format(cls=law.cls)}")
    return _INSTANCES[law.target]


def provide(source: str, filename: str = "<law>") -> str:
    """Make a law file's ``source`` known by its content (a Dask worker's copy of the user's file);
    returns its sha256. Pinned file laws with that hash are then loaded from it, not from disk."""
    sha = hashlib.sha256(source.encode()).hexdigest()
    _SOURCES.setdefault(sha, (source, filename))
    return sha


def clear_cache() -> None:
    """Forget the law files loaded or provided and the instances given in this process (as a new
    process would; tests)."""
    for module in _MODULES.values():
        sys.modules.pop(module.__name__, None)
    _MODULES.clear()
    _SOURCES.clear()
    _INSTANCES.clear()


def source_of(spec: str) -> tuple[str, str] | None:
    """(source text, file name) of a pinned file law (None for other laws): what a sweep sends to its
    workers so that they run this very code."""
    law = parse(spec)
    if law.kind != "file" or not law.sha256:
        return None
    _load_file(law)
    return _SOURCES[law.sha256]


def law_class(spec: str, vehicle: str | None = None) -> type[Controller]:
    """The law class of ``spec`` for ``vehicle`` (None: the law's own), checked against the contract;
    UnknownNameError / BadParameterError / UserLawError name the spec and what is wrong."""
    law = parse(spec)
    instance = instance_of(spec)
    if instance is not None:
        check_class(type(instance), f"{law.cls} (an instance)", vehicle)
        return type(instance)
    if law.kind == "registry":
        if law.target not in REGISTRY and law.target in entry_points():
            return law_class(entry_points()[law.target], vehicle)
        if vehicle is None:
            per = REGISTRY.get(law.target)
            if not per or len(per) != 1:
                raise errors.BadParameterError(f"controller {law.target!r}: give the vehicle")
            vehicle = next(iter(per))
        return controller_class(law.target, vehicle)
    module = _load_file(law) if law.kind == "file" else _import(law)
    if law.kind == "module" and law.sha256 and _module_sha(module) != law.sha256:
        raise errors.BadParameterError(f"controller {law.text()}: the installed module's source differs from "
                                       f"the pinned one (sha256 {law.sha256[:12]}...)")
    cls = getattr(module, law.cls, None)
    where = law.target if law.kind == "module" else Path(law.target).name
    if cls is None:
        names = sorted(n for n, v in vars(module).items() if isinstance(v, type) and issubclass(v, Controller)
                       and v is not Controller)
        raise errors.UnknownNameError(f"controller class {law.cls!r} is not defined in {where}; its controller "
                                      f"classes: {', '.join(names) or 'none'}")
    check_class(cls, f"{law.cls} ({where})", vehicle)
    law_cls: type[Controller] = cls
    return law_cls


def check_class(cls: Any, what: str, vehicle: str | None = None) -> None:
    """Typed error unless ``cls`` meets the controller contract (for ``vehicle``, if given)."""
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise errors.UserLawError(f"controller {what} must be a subclass of nh_mujoco.Controller, got {cls!r}")
    if cls.vehicle not in MODELS:
        raise errors.UserLawError(f"controller {what}: its vehicle must be one of {', '.join(MODELS)}, "
                                  f"got {cls.vehicle!r}")
    if vehicle is not None and cls.vehicle != vehicle:
        raise errors.UserLawError(f"controller {what} is a law for {cls.vehicle!r}, not for vehicle {vehicle!r}")
    gains = cls.Gains
    if not (dataclasses.is_dataclass(gains) and isinstance(gains, type)
            and gains.__dataclass_params__.frozen):  # type: ignore[attr-defined]
        raise errors.UserLawError(f"controller {what}: Gains must be a frozen dataclass, got {gains!r}")
    if not callable(getattr(gains, "validate", None)):
        raise errors.UserLawError(f"controller {what}: Gains must have a validate() method")
    if cls.output is Controller.output:
        raise errors.UserLawError(f"controller {what} does not implement output(t, q, xi)")


def entry_points() -> dict[str, str]:
    """{name: "pkg.mod:Class"} of the laws installed packages register (:data:`ENTRY_POINT_GROUP`)."""
    return {ep.name: ep.value for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def display(spec: str) -> str:
    """A short name of the law for messages: the registry name, or ``Class (file.py)`` /
    ``Class (package.module)``."""
    law = parse(spec)
    if law.kind == "registry":
        return law.target
    if law.kind == "instance":
        return f"{law.cls} (instance)"
    return f"{law.cls} ({Path(law.target).name if law.kind == 'file' else law.target})"


def is_shipped(spec: str) -> bool:
    """True for the laws of this package (registry names of ``nh_mujoco.controllers``)."""
    law = parse(spec)
    return law.kind == "registry" and law.target in REGISTRY


# --- checking a user's law while it runs ---------------------------------------------------------------


def checked(ctrl: Controller) -> Controller:
    """``ctrl`` with its ``initial_state``, ``output``, ``xi_rate`` and ``update`` checked on every call
    (shape, finiteness of the output; an exception becomes a UserLawError naming the law's file:line);
    a law with ``batched = False`` is called row by row."""
    what = type(ctrl).__name__
    n, m = ctrl.model.n, ctrl.model.m
    row_by_row = getattr(ctrl, "batched", True) is False
    for name, width in (("output", m), ("initial_state", None), ("xi_rate", None), ("update", None)):
        method = getattr(ctrl, name)
        setattr(ctrl, name, _checked_method(method, name, what, n, width, row_by_row))
    return ctrl


def _checked_method(method: Any, name: str, what: str, n: int, width: int | None, row_by_row: bool) -> Any:
    def call(*args: Any) -> np.ndarray:
        q = args[0] if name == "initial_state" else args[1]
        t = None if name == "initial_state" else args[0]
        rows = len(np.atleast_2d(q))
        try:
            if row_by_row and rows > 1:
                parts = [method(*(a[i:i + 1] if isinstance(a, np.ndarray) and a.ndim == 2 else a for a in args))
                         for i in range(rows)]
                out = np.concatenate([np.atleast_2d(np.asarray(p, dtype=float)) for p in parts])
            else:
                out = np.asarray(method(*args), dtype=float)
        except errors.NhMujocoError:
            raise
        except Exception as exc:   # the user's code: one line with its type, message and file:line
            raise errors.UserLawError(f"controller {what}.{name} raised {type(exc).__name__}: {exc} "
                                      f"({_user_frame(exc)}){_at(t, q)}") from exc
        expect = (rows, width) if width is not None else None
        if (expect and out.shape != expect) or out.ndim != 2 or out.shape[0] != rows:
            shape = expect or (rows, "k")
            raise errors.UserLawError(f"controller {what}.{name} returned shape {out.shape}, expected "
                                      f"{tuple(shape)}{_at(t, q)}")
        if name == "output" and not np.all(np.isfinite(out)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(out), axis=1))[0])
            values = ", ".join(f"{v:.6g}" for v in out[bad])
            raise errors.UserLawError(f"controller {what}.output returned non-finite [{values}]"
                                      f"{_at(t, np.atleast_2d(q)[bad:bad + 1])}")
        return out
    return call


def _at(t: float | None, q: Any) -> str:
    q = np.atleast_2d(np.asarray(q, dtype=float))
    where = f" at t = {t:.6g}" if t is not None else ""
    state = ", ".join(f"{v:.6g}" for v in q[0])
    return f"{where} for q = [{state}]" + (f" (first of {len(q)} rows)" if len(q) > 1 else "")


def _user_frame(exc: BaseException) -> str:
    """``file:line`` of the innermost frame of the traceback outside nh_mujoco and numpy (the user's)."""
    frames = traceback.extract_tb(exc.__traceback__)
    inside = str(Path(__file__).resolve().parents[1])
    for fr in reversed(frames):
        if not fr.filename.startswith(inside) and "numpy" not in fr.filename:
            return f"{Path(fr.filename).name}:{fr.lineno}"
    last = frames[-1] if frames else None
    return f"{Path(last.filename).name}:{last.lineno}" if last else "unknown location"


# --- loading ----------------------------------------------------------------------------------------------


def _file_sha(path: Path, law: LawSpec) -> str:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise errors.BadParameterError(f"controller file {law.target} not found (looked for {path})") from None
    except OSError as exc:
        raise errors.BadParameterError(f"controller file {path} cannot be read: {exc.strerror}") from None
    return hashlib.sha256(data).hexdigest()


def _load_file(law: LawSpec) -> types.ModuleType:
    """The module of a file law: from the content known by its hash, else from the file (hash checked)."""
    if law.sha256 and law.sha256 in _MODULES:
        return _MODULES[law.sha256]
    if not (law.sha256 and law.sha256 in _SOURCES):
        path = Path(law.target)
        if not path.is_absolute():
            raise errors.BadParameterError(f"controller file {law.target}: pin() it first (relative path)")
        sha = _file_sha(path, law)
        if law.sha256 and sha != law.sha256:
            raise errors.BadParameterError(
                f"controller {law.cls} in {path}: the file changed since the run was configured (sha256 "
                f"{law.sha256[:12]}..., now {sha[:12]}...); run it again to configure the new code")
        provide(path.read_text(encoding="utf-8"), str(path))
        law = dataclasses.replace(law, sha256=sha)
    assert law.sha256 is not None
    source, filename = _SOURCES[law.sha256]
    module = types.ModuleType(f"nh_mujoco_user_law_{law.sha256[:16]}")
    module.__file__ = filename
    sys.modules[module.__name__] = module     # dataclasses and pickling look the module up by name
    try:
        exec(compile(source, filename, "exec"), module.__dict__)
    except Exception as exc:
        sys.modules.pop(module.__name__, None)
        raise errors.UserLawError(f"controller file {Path(filename).name} failed to load: "
                                  f"{type(exc).__name__}: {exc} ({_user_frame(exc)})") from exc
    _MODULES[law.sha256] = module
    return module


def _import(law: LawSpec) -> types.ModuleType:
    try:
        return importlib.import_module(law.target)
    except ImportError as exc:
        raise errors.BadParameterError(f"controller module {law.target!r} cannot be imported: {exc}") from None


def _module_sha(module: types.ModuleType) -> str:
    try:
        return hashlib.sha256(Path(inspect.getfile(module)).read_bytes()).hexdigest()
    except (OSError, TypeError):
        return hashlib.sha256(module.__name__.encode()).hexdigest()


def _spec_of_class(cls: type) -> str:
    """The pinned spec of a class object: its registry name, its module, or the file it was defined in."""
    for name, per in REGISTRY.items():
        if cls in per.values():
            return name
    module = sys.modules.get(cls.__module__)
    for sha, mod in _MODULES.items():
        if mod is module:
            return LawSpec("file", _SOURCES[sha][1], cls.__name__, sha).text()
    if module is None or cls.__module__ == "__main__" or cls.__qualname__ != cls.__name__:
        try:
            path = Path(inspect.getfile(cls)).resolve()
        except (OSError, TypeError):
            raise errors.BadParameterError(
                f"controller class {cls.__qualname__} has no source file (defined interactively?): "
                f"write it in a .py file and pass PATH.py:{cls.__name__}") from None
        if cls.__qualname__ != cls.__name__:
            raise errors.BadParameterError(f"controller class {cls.__qualname__} must be defined at the top level "
                                           f"of its file to be replayed")
        return pin(f"{path}:{cls.__name__}")
    return pin(f"{cls.__module__}:{cls.__name__}")
