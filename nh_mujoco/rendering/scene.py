"""What is drawn into a MuJoCo scene besides the model: the ideal ghost, the two trails, the goal,
and the cameras that frame them.

Colours follow the plots (``nh_mujoco.comparison.plots``): the ideal kinematic run is blue, the
MuJoCo run red; the ghost is the vehicle at its ideal pose, translucent light blue.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike

IDEAL_RGBA = np.array([0.12, 0.47, 0.71, 1.0], dtype=np.float32)      # matplotlib tab:blue
PHYSICS_RGBA = np.array([0.84, 0.15, 0.16, 1.0], dtype=np.float32)    # matplotlib tab:red
GHOST_RGBA = np.array([0.45, 0.75, 1.0, 0.35], dtype=np.float32)
GOAL_RGBA = np.array([1.0, 0.78, 0.05, 1.0], dtype=np.float32)
TRAIL_HEIGHT = 0.01
"""Trails float this far [m] above the floor (no z-fighting)."""
TRAIL_WIDTH = 3.0
"""Trail line width [px] at 480 px frame height (scaled with the height)."""
MAX_TRAIL_POINTS = 300
"""A trail is drawn through at most this many points of its path (evenly spaced in arc length).
Lines, not capsules: 400 capsules quadruple the frame time on software OpenGL, lines cost next to
nothing to draw (the Python that adds them, ~7 us each, is what they cost)."""
CAMERAS = ("tracking", "overhead")
ELEVATION = -35.0
"""Tracking camera elevation [deg]."""


def add_geom(scn: mujoco.MjvScene, gtype: int, size: ArrayLike, pos: ArrayLike, mat: ArrayLike,
             rgba: ArrayLike) -> mujoco.MjvGeom | None:
    """Append one decoration geom; None when the scene is full (it is then silently not drawn)."""
    if scn.ngeom >= scn.maxgeom:
        return None
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, gtype, np.asarray(size, float), np.asarray(pos, float),
                        np.asarray(mat, float).reshape(9), np.asarray(rgba, np.float32))
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    scn.ngeom += 1
    return g


def decimate(t: np.ndarray, xy: np.ndarray, n: int = MAX_TRAIL_POINTS) -> np.ndarray:
    """Indices of at most ~``n`` points of a path, evenly spaced in arc length (a vehicle at rest adds
    none), always with the first and last; sorted."""
    if len(t) <= n:
        return np.arange(len(t))
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    if s[-1] <= 0:
        return np.array([0, len(t) - 1])
    marks = np.searchsorted(s, np.linspace(0.0, s[-1], n), side="left")
    return np.unique(np.concatenate([[0], np.minimum(marks, len(t) - 1), [len(t) - 1]]))


class Trail:
    """A path (t (K,), xy (K, 2)) drawn up to a time as a line on the floor, ``width`` pixels wide,
    through at most :data:`MAX_TRAIL_POINTS` of its points (:func:`decimate`) and the current one."""

    def __init__(self, t: np.ndarray, xy: np.ndarray, rgba: ArrayLike, width: float):
        t, xy = np.asarray(t, float), np.asarray(xy, float)
        keep = decimate(t, xy)
        self.t = t[keep]
        self.pts = np.ascontiguousarray(np.column_stack([xy[keep], np.full(len(keep), TRAIL_HEIGHT)]))
        self.full_t = t
        self.full_pts = np.column_stack([xy, np.full(len(t), TRAIL_HEIGHT)])
        self.rgba, self.width = np.asarray(rgba, np.float32), float(width)

    def point_at(self, t: float) -> np.ndarray:
        j = max(int(np.searchsorted(self.full_t, t, side="right")) - 1, 0)
        return np.asarray(self.full_pts[j])

    def draw(self, scn: mujoco.MjvScene, t: float) -> None:
        n = int(np.searchsorted(self.t, t, side="right"))
        pts = list(self.pts[:n]) + [self.point_at(t)]
        line, zero, eye = mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.eye(3).reshape(9)
        init, connect = mujoco.mjv_initGeom, mujoco.mjv_connector
        room = scn.maxgeom - scn.ngeom
        for a, b in zip(pts[:-1][:room], pts[1:], strict=False):   # ~7 us per segment: the hot loop of a frame
            g = scn.geoms[scn.ngeom]
            init(g, line, zero, zero, eye, self.rgba)
            connect(g, line, self.width, a, b)
            scn.ngeom += 1


def add_goal(scn: mujoco.MjvScene, x: float, y: float, heading: float, scale: float) -> None:
    """The goal pose: a gold disc at (x, y) and an arrow along the goal heading."""
    add_geom(scn, mujoco.mjtGeom.mjGEOM_CYLINDER, [0.15 * scale, 0.003, 0], [x, y, 0.004], np.eye(3), GOAL_RGBA)
    tip = np.array([x + 0.45 * scale * math.cos(heading), y + 0.45 * scale * math.sin(heading), 0.02])
    g = add_geom(scn, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3), GOAL_RGBA)
    if g is not None:
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.03 * scale, np.array([x, y, 0.02]), tip)


def add_ghost(model: mujoco.MjModel, ghost: mujoco.MjData, option: mujoco.MjvOption,
              scn: mujoco.MjvScene, rgba: ArrayLike = GHOST_RGBA) -> int:
    """Append the vehicle's geoms at the pose of ``ghost`` (kinematics computed), translucent;
    returns how many were added."""
    n0 = scn.ngeom
    mujoco.mjv_addGeoms(model, ghost, option, mujoco.MjvPerturb(), mujoco.mjtCatBit.mjCAT_DYNAMIC, scn)
    for j in range(n0, scn.ngeom):
        g = scn.geoms[j]
        g.rgba[:] = rgba
        g.matid = -1            # flat translucent colour, no texture
        g.transparent = 1
        g.castshadow = 0
        g.category = mujoco.mjtCatBit.mjCAT_DECOR
    return int(scn.ngeom - n0)


def vehicle_points(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """World positions (B, 3) of the vehicle's bodies (all but the world)."""
    return np.array(data.xpos[1:])


class TrackingCamera:
    """A free camera following the centre of the vehicle's bodies (tractor and trailer) at a fixed
    azimuth and elevation, far enough that the whole vehicle stays in view; its motion is smoothed
    with a first-order filter of time constant ``smoothing`` [s] (no jitter from wheel bounce). The
    filter makes a frame depend on the frames before it: a video renders its frames in time order."""

    def __init__(self, model: mujoco.MjModel, span: float, aspect: float, smoothing: float = 0.3):
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.cam.azimuth = float(model.vis.global_.azimuth)
        self.cam.elevation = ELEVATION
        fovy = math.radians(float(model.vis.global_.fovy))
        # the vehicle spans `span` m: fit 2.2 spans (the vehicle, its ghost nearby and some path) in
        # the narrower of the two field-of-view directions
        half = math.tan(fovy / 2) * min(1.0, aspect)
        self.cam.distance = max(2.0, 1.1 * span / half)
        self.smoothing = smoothing
        self._last_t: float | None = None

    def update(self, centre: np.ndarray, t: float) -> mujoco.MjvCamera:
        if self._last_t is None:
            self.cam.lookat[:] = centre
        else:
            a = 1.0 - math.exp(-max(t - self._last_t, 0.0) / self.smoothing) if self.smoothing > 0 else 1.0
            self.cam.lookat[:] = (1 - a) * np.array(self.cam.lookat) + a * centre
        self._last_t = t
        return self.cam


class OverheadCamera:
    """A fixed camera looking straight down on the box that holds ``points`` (N, 2) (both paths, the
    goal and the vehicle), +x to the right and +y up in the image."""

    def __init__(self, model: mujoco.MjModel, points: np.ndarray, aspect: float, margin: float = 0.6):
        lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
        centre, size = (lo + hi) / 2, hi - lo
        fovy = math.radians(float(model.vis.global_.fovy))
        t = math.tan(fovy / 2)
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.cam.lookat[:] = [centre[0], centre[1], 0.0]
        self.cam.distance = max(size[1] / 2 / t, size[0] / 2 / (t * aspect), 1.0)
        self.cam.azimuth = 90.0
        self.cam.elevation = -90.0

    def update(self, centre: np.ndarray, t: float) -> mujoco.MjvCamera:
        return self.cam


def project(scn: mujoco.MjvScene, width: int, height: int, points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N, 2) (column right, row down) of world ``points`` (N, 3) in the last image
    of ``scn`` (its OpenGL camera after ``update_scene``); points behind the camera give NaN."""
    cam = scn.camera[0]
    pos, fwd, up = (np.array(cam.pos, float), np.array(cam.forward, float), np.array(cam.up, float))
    right = np.cross(fwd, up)
    rel = np.atleast_2d(points) - pos
    z = rel @ fwd
    with np.errstate(divide="ignore", invalid="ignore"):
        xn = (rel @ right) / z * cam.frustum_near
        yn = (rel @ up) / z * cam.frustum_near
    half_h = (cam.frustum_top - cam.frustum_bottom) / 2
    half_w = cam.frustum_width if cam.frustum_width else half_h * width / height
    u = ((xn - cam.frustum_center) / half_w + 1) / 2 * width
    v = (1 - (yn - (cam.frustum_top + cam.frustum_bottom) / 2) / half_h) / 2 * height
    out = np.stack([u, v], axis=1)
    out[z <= 0] = np.nan
    return out
