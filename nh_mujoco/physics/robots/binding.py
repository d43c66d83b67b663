"""Loading a robot binding (docs/robots.md): parse and check the TOML, compose, compile, check and measure the model."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
from collections.abc import Iterable
from pathlib import Path

import mujoco
import numpy as np

from nh_mujoco import errors
from nh_mujoco.physics.robots.bundles import (
    CAPTURED,
    PROVIDED,
    RobotBundle,
    bundle_from_files,
    provide_robot,
    robot_bundle,
)
from nh_mujoco.physics.robots.compose import compile_robot, compose
from nh_mujoco.physics.robots.measure import check_rest, drive_roles, measure
from nh_mujoco.physics.robots.roles import (
    GEOMETRY_KEYS_OF,
    OPTIONAL_ROLES,
    ROLES,
    SERVO_KEYS,
    SUPPORTED,
    TOP_KEYS,
    Robot,
    binding_error,
)


def load_robot(path: str | Path, base_dir: str | Path | None = None) -> Robot:
    """Parse and check the binding ``path`` (a pinned ``path#model_sha256=...`` is refused if the
    model changed since), compose and compile its model, measure it (warning on disagreement)."""
    text = str(path)
    text, _, pinned = text.partition("#model_sha256=")
    file = Path(text).expanduser()
    if not file.is_absolute():
        file = Path(base_dir or Path.cwd()) / file
    file = file.resolve()
    if pinned and pinned not in PROVIDED and pinned in CAPTURED and not file.is_file():
        provide_robot(CAPTURED[pinned])       # its files gone since this process loaded it: their content
    copy = PROVIDED.get(pinned) if pinned else None     # a worker's copy of the files a sweep sent
    read = copy.path_of(file) if copy is not None else file
    if not read.is_file():
        raise binding_error(file, "file not found")
    raw = read.read_bytes()
    try:
        table = tomllib.loads(raw.decode())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise binding_error(file, f"not valid TOML: {exc}") from None
    for key in table:
        if key not in TOP_KEYS:
            raise binding_error(file, str(errors.unknown_name("key", key, TOP_KEYS)))
    vehicle = table.get("vehicle")
    if vehicle not in SUPPORTED:
        raise binding_error(file, f"vehicle must be one of {', '.join(SUPPORTED)}, got {vehicle!r}")
    if not isinstance(table.get("mjcf"), str):
        raise binding_error(file, "mjcf must be the robot's MJCF file (a path relative to the binding)")
    mjcf = (file.parent / table["mjcf"]).resolve()
    mjcf_read = copy.path_of(mjcf) if copy is not None else mjcf
    if not mjcf_read.is_file():
        raise binding_error(file, f"mjcf file {mjcf} not found")
    roles = table.get("roles")
    if not isinstance(roles, dict):
        raise binding_error(file, f"needs a [roles] table ({', '.join(ROLES[vehicle])}; docs/robots.md)")
    allowed = ROLES[vehicle]
    for role, name in roles.items():
        if role not in allowed:
            raise binding_error(file, str(errors.unknown_name(f"role of a {vehicle} binding", role, allowed)))
        if not isinstance(name, str) or not name:
            raise binding_error(file, f"role {role} must name an element of {mjcf.name}, got {name!r}")
    for role in allowed:
        if role not in roles and role not in OPTIONAL_ROLES:
            raise binding_error(file, f"role {role} is missing from [roles]")
    numbers: dict[str, tuple[tuple[str, float], ...]] = {}
    for part, keys in (("geometry", GEOMETRY_KEYS_OF[vehicle]), ("servo", SERVO_KEYS)):
        given = table.get(part, {})
        if not isinstance(given, dict):
            raise binding_error(file, f"[{part}] must be a table")
        for key, val in given.items():
            if key not in keys:
                raise binding_error(file, str(errors.unknown_name(f"key of [{part}]", key, keys)))
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not (math.isfinite(val) and val > 0):
                raise binding_error(file, f"[{part}] {key} must be a finite number > 0, got {val!r}")
        numbers[part] = tuple((k, float(given[k])) for k in keys if k in given)
    robot = Robot(str(file), hashlib.sha256(raw).hexdigest(), vehicle, str(mjcf),
                  hashlib.sha256(mjcf_read.read_bytes()).hexdigest(),
                  tuple((r, roles[r]) for r in allowed if r in roles), numbers["geometry"], numbers["servo"],
                  read_from="" if copy is None else str(mjcf_read))
    spec, composed = compose(robot)
    kinds = composed.kinds
    model = compile_robot(spec, robot)
    check_rest(model, robot)
    measured = measure(model, robot)
    drive = next(k for r, k in kinds.items() if r in drive_roles(vehicle)).replace("added ", "")
    robot = dataclasses.replace(robot, model_sha256=model_hash(model), measured=measured, actuation=drive,
                                actuators=tuple(kinds.items()), flipped=composed.flipped, held=composed.held,
                                added=composed.added)
    if pinned and pinned != robot.model_sha256:
        raise binding_error(file, f"the robot changed since it was pinned (model sha256 {pinned[:12]}..., now "
                          f"{robot.model_sha256[:12]}...)")
    if copy is None and robot.model_sha256 not in CAPTURED:    # the files' content, for sweeps to send
        CAPTURED[robot.model_sha256] = bundle_from_files(robot)
    return robot


def robot_spec(robot: Robot, friction: float | None = None) -> mujoco.MjSpec:
    """The robot on the testbed's floor, its roles under the testbed's names (module docstring);
    ``friction``: the floor's mu (None: the floor file's)."""
    spec, *_ = compose(robot)
    if friction is not None:
        spec.geom("floor").friction[0] = friction
    return spec


def model_hash(model: mujoco.MjModel) -> str:
    """SHA-256 of the compiled model's MJB bytes."""
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return hashlib.sha256(buf.tobytes()).hexdigest()



def robot_bundles(pinned: Iterable[str | None]) -> list[RobotBundle]:
    """The bundles of the pinned bindings among ``pinned`` (None: a shipped model), each once."""
    out = []
    for p in dict.fromkeys(p for p in pinned if p):
        sha = p.partition("#model_sha256=")[2]
        out.append(CAPTURED[sha] if sha in CAPTURED else robot_bundle(load_robot(p)))
    return out
