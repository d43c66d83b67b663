"""Checking that a composed robot rests on the floor, and measuring its geometry (warning on disagreement)."""

from __future__ import annotations

import math
import warnings
from typing import Any

import mujoco
import numpy as np

from nh_mujoco.physics.models import MjcfError, geometry, layout
from nh_mujoco.physics.robots.roles import (
    GEOMETRY_KEYS_OF,
    GEOMETRY_TOLERANCE,
    KINEMATIC_LENGTHS,
    REST_TOLERANCE,
    ROLE_TABLE,
    Robot,
    RobotGeometryWarning,
    binding_error,
)

# --- checking and measuring -----------------------------------------------------------------------


def _level(model: mujoco.MjModel) -> mujoco.MjData:
    """The model at qpos0 with the chassis at the origin, level (its frame = the world's)."""
    data = mujoco.MjData(model)
    free = model.joint("chassis")
    adr = int(free.qposadr[0])
    data.qpos[adr:adr + 7] = [0, 0, 0, 1, 0, 0, 0]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return data


def _lowest(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> float:
    """World z of the lowest point of geom ``g``."""
    rz = data.geom_xmat[g].reshape(3, 3)[2]
    z = float(data.geom_xpos[g][2])
    size = model.geom_size[g]
    kind = int(model.geom_type[g])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return z - float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return z - float(np.sqrt(np.sum((rz * size) ** 2)))
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return z - abs(float(rz[2])) * float(size[1]) - float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return z - abs(float(rz[2])) * float(size[1]) - float(size[0]) * math.sqrt(max(0.0, 1 - float(rz[2]) ** 2))
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return z - float(np.sum(np.abs(rz) * size))
    aabb = model.geom_aabb[g]                       # meshes and the rest: their bounding box
    return z + float(rz @ aabb[:3]) - float(np.sum(np.abs(rz) * aabb[3:]))


def drive_roles(vehicle: str) -> tuple[str, ...]:
    return tuple(r.key for r in ROLE_TABLE[vehicle] if r.kind == "drive")


def check_rest(model: mujoco.MjModel, robot: Robot) -> None:
    """Refuse a robot that does not rest on the floor on its wheels (and caster), level (module docstring)."""
    data = _level(model)
    lay = layout(robot.vehicle)
    fail = lambda what: binding_error(robot.binding, f"the robot does not rest on the floor: {what}")  # noqa: E731
    roles = {r.target: r.key for r in ROLE_TABLE[robot.vehicle] if r.kind in ("drive", "wheel")}
    bottoms = {w: _lowest(model, data, model.geom(w).id) for w in lay.wheels}
    ground = min(bottoms.values())
    for w, z in bottoms.items():
        if z - ground > REST_TOLERANCE:
            raise fail(f"role {roles[w]}: wheel {robot.role(roles[w])!r} is {1e3 * (z - ground):.3g} mm above the "
                       f"lowest wheel's contact point")
    floor = model.geom("floor").id
    supports = set(lay.wheels) | {"caster"}
    for g in range(model.ngeom):
        name = model.geom(g).name
        if g == floor or name in supports or not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        if _lowest(model, data, g) - ground < REST_TOLERANCE:
            raise fail(f"collision geom {name or g!r} reaches the floor when the wheels touch it "
                       f"({1e3 * (_lowest(model, data, g) - ground):.3g} mm above it; a support geom is role caster)")
    points = [data.geom_xpos[model.geom(w).id][:2] for w in lay.wheels]
    if robot.vehicle == "unicycle":
        points.append(_caster_point(model, data, robot, ground, fail))
    com = data.subtree_com[model.body("chassis").id][:2]
    if not _inside(com, np.array(points)):
        supports_text = "wheels' and the caster's" if robot.vehicle == "unicycle" else "wheels'"
        raise fail(f"its centre of mass {np.round(com, 4).tolist()} (chassis frame) is outside the polygon of "
                   f"the {supports_text} contact points")


def _caster_point(model: mujoco.MjModel, data: mujoco.MjData, robot: Robot, ground: float, fail: Any) -> np.ndarray:
    """The caster's contact point (x, y), checked to touch the floor when the wheels do."""
    if robot.role("caster") is None:
        raise fail("two wheels and no role caster: it would tip over (name its support geom as caster)")
    c = model.geom("caster").id
    gap = _lowest(model, data, c) - ground
    if abs(gap) > REST_TOLERANCE:
        where = "above the floor" if gap > 0 else "into the floor"
        raise fail(f"role caster: geom {robot.role('caster')!r} is {1e3 * abs(gap):.3g} mm {where} when the "
                   f"wheels touch it")
    point: np.ndarray = data.geom_xpos[c][:2]
    return point


def _inside(p: np.ndarray, points: np.ndarray) -> bool:
    """``p`` strictly inside the convex hull of ``points`` (M, 2)."""
    hull = _hull(points)
    signs = []
    for i in range(len(hull)):
        a, b = hull[i], hull[(i + 1) % len(hull)]
        signs.append(float((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])))
    return len(hull) >= 3 and all(s > 0 for s in signs)


def _hull(points: np.ndarray) -> list[np.ndarray]:
    """Convex hull, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(map(tuple, np.round(points, 12)))

    def half(seq: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return [np.array(q) for q in lower[:-1] + upper[:-1]]


def measure(model: mujoco.MjModel, robot: Robot) -> tuple[tuple[str, float], ...]:
    """The lengths of :data:`GEOMETRY_KEYS_OF` (and ``hitch_offset``) measured from the composed model
    (:func:`nh_mujoco.physics.models.geometry`); warns where ``[geometry]`` disagrees."""
    try:
        geo = geometry(model)
    except MjcfError as exc:
        raise binding_error(robot.binding, f"roles {', '.join(drive_roles(robot.vehicle))}: {exc}") from None
    measured = {KINEMATIC_LENGTHS.get(k, k): v for k, v in geo.items()}
    for key, value in robot.geometry:
        if abs(value - measured[key]) > GEOMETRY_TOLERANCE * measured[key]:
            warnings.warn(f"robot binding {robot.binding}: [geometry] {key} = {value:g} m differs from the model's "
                          f"{measured[key]:.6g} m by {100 * abs(value / measured[key] - 1):.3g} % (more than "
                          f"{100 * GEOMETRY_TOLERANCE:g} %); the testbed uses the model's", RobotGeometryWarning,
                          stacklevel=3)
    keys = GEOMETRY_KEYS_OF[robot.vehicle] + (("hitch_offset",) if "hitch_offset" in measured else ())
    return tuple((k, measured[k]) for k in keys)


