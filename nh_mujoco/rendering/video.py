"""Headless videos of runs: the MuJoCo vehicle replayed from its recorded states, the ideal
kinematic run beside it as a translucent ghost and a trail, the goal marked, a text overlay.

    from nh_mujoco.rendering import VideoOptions, load_replay, render_video
    replay = load_replay("runs/car_compare")            # a `run` or `compare` output directory
    render_video(replay, "runs/car_compare/video.mp4", VideoOptions(camera="overhead"))

Nothing is re-simulated: the physics vehicle is drawn from ``states.npz`` (qpos recorded by the
runner at >= the frame rate, with the compiled model as MJCF text), so the video shows exactly the
run that was measured; the ghost is the vehicle placed at the ideal run's state (from its
trajectory CSV) with ``VehicleState.initial_qpos``. A kinematic-only run is drawn as the vehicle at
its ideal poses (no ghost). Frame ``i`` shows simulated time ``min(i * speed / fps, T)``; a video of a
run of length ``T`` has ``round(T * fps / speed) + 1`` frames (the last shows the final state).

The mp4 (h264, yuv420p, through imageio-ffmpeg) is written to a temporary file beside the target and
renamed into place when complete: an error or interrupt never leaves a half-written video.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import mujoco
import numpy as np

from nh_mujoco import errors
from nh_mujoco.comparison import fileformat
from nh_mujoco.kinematics import get_model
from nh_mujoco.physics.record import RecordedStates
from nh_mujoco.physics.state import VehicleState
from nh_mujoco.progress import Progress
from nh_mujoco.rendering import scene as sc
from nh_mujoco.rendering.gl import make_renderer

if TYPE_CHECKING:
    from nh_mujoco.runs import Run

RGB = tuple[int, int, int]

X264_PRESET = "veryfast"
"""x264 speed preset: encoding ~3x cheaper than the default "medium" for these simple scenes (files
~20 % larger); the encoder runs in its own process, beside the renderer."""
QUALITY_SLICES, QUALITY_STACKS = 16, 8
"""Tessellation of round geoms in a fast (``shadows=False``) video."""
FPS_RANGE = (1.0, 240.0)
"""Frame rates the encoder is asked for [1/s]."""
MAX_SIZE = (1280, 720)
"""Largest frame (width, height): the models' off-screen buffer (common/floor.xml)."""


@dataclasses.dataclass(frozen=True)
class VideoOptions:
    """How a video is rendered.

    Attributes:
      width, height: frame size [px], even (h264 yuv420p), at most :data:`MAX_SIZE`.
      fps: frames per second of the video (> 0).
      speed: simulated seconds per video second (> 0; 3 plays a 30 s run in 10 s).
      camera: ``tracking`` (follows the vehicle and its trailer) or ``overhead`` (fixed, top-down on
        both paths and the goal).
      ghost: draw the ideal run's vehicle as a translucent ghost.
      trails: draw the reference point's ideal (blue) and physics (red) paths.
      overlay: write time, status and the current deviation into the frame.
      shadows: shadows, floor reflection and MuJoCo's full tessellation of round geoms (prettier,
        about 3x slower on software OpenGL); off: flat shading with coarser wheels.
      quality: imageio-ffmpeg quality 0-10 (10 best).
      progress: progress on stderr (a bar on a terminal, a line every few seconds elsewhere).
    """

    width: int = 640
    height: int = 480
    fps: float = 30.0
    speed: float = 1.0
    camera: str = "tracking"
    ghost: bool = True
    trails: bool = True
    overlay: bool = True
    shadows: bool = False
    quality: int = 7
    progress: bool = True

    def validate(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool)) or v <= 0:
                raise errors.BadParameterError(f"video {name} must be a positive integer number of pixels, got {v!r}")
            if v % 2:
                raise errors.BadParameterError(f"video {name} must be even (h264 with yuv420p), got {v}")
        if self.width > MAX_SIZE[0] or self.height > MAX_SIZE[1]:
            raise errors.BadParameterError(
                f"video size {self.width}x{self.height} exceeds the off-screen buffer {MAX_SIZE[0]}x{MAX_SIZE[1]}")
        if self.width < 16 or self.height < 16:
            raise errors.BadParameterError(f"video size {self.width}x{self.height} is below 16x16")
        for name in ("fps", "speed"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise errors.BadParameterError(f"video {name} must be a finite number > 0, got {v!r}")
        if not FPS_RANGE[0] <= self.fps <= FPS_RANGE[1]:
            raise errors.BadParameterError(f"video fps must be in [{FPS_RANGE[0]:g}, {FPS_RANGE[1]:g}], "
                                           f"got {self.fps!r}")
        if self.camera not in sc.CAMERAS:
            raise errors.unknown_name("camera", self.camera, sc.CAMERAS)
        if not (isinstance(self.quality, int) and 0 <= self.quality <= 10):
            raise errors.BadParameterError(f"video quality must be an integer 0-10, got {self.quality!r}")


@dataclasses.dataclass
class Path2:
    """A run's trajectory: times (K,) [s] and kinematic states (K, n)."""

    t: np.ndarray
    q: np.ndarray


@dataclasses.dataclass
class Replay:
    """Everything a video needs, read from a run directory (:func:`load_replay`) or made in memory
    (:func:`replay_of`)."""

    vehicle: str
    title: str
    model: mujoco.MjModel
    ideal: Path2 | None
    physics: Path2 | None
    states: RecordedStates | None
    status: dict[str, str]           # {"ideal": ..., "MuJoCo": ...}
    t_stop: dict[str, float]
    goal: np.ndarray

    @property
    def duration(self) -> float:
        ends = [p.t[-1] for p in (self.ideal, self.physics) if p is not None]
        if self.states is not None:
            ends.append(float(self.states.t[-1]))
        return float(max(ends))


def n_frames(duration: float, fps: float, speed: float) -> int:
    """Frames of a video of ``duration`` simulated seconds (module docstring)."""
    return int(round(duration * fps / speed)) + 1


# --- reading run directories --------------------------------------------------------------------


def _read_json(path: Path, what: str) -> dict[str, Any]:
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise errors.OutputError(f"{str(path)!r} is not a readable {what}: {exc}") from None
    if not isinstance(rec, dict):
        raise errors.OutputError(f"{str(path)!r} is not a readable {what}: not a JSON object")
    fileformat.check_format(rec, path)
    return rec


def _read_csv(path: Path, state_names: list[str]) -> Path2:
    if not path.is_file():
        raise errors.OutputError(f"the run directory is incomplete: {str(path)!r} is missing")
    try:
        with open(path) as fh:
            header = fh.readline().strip().split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise errors.OutputError(f"{str(path)!r} is not a readable trajectory: {exc}") from None
    missing = [n for n in ["t", *state_names] if n not in header]
    if missing or data.shape[1] != len(header) or len(data) < 1:
        raise errors.OutputError(f"{str(path)!r} is incomplete: columns {', '.join(missing) or '(rows)'} missing")
    col = {n: i for i, n in enumerate(header)}
    return Path2(data[:, col["t"]], np.stack([data[:, col[n]] for n in state_names], axis=1))


def load_replay(run_dir: os.PathLike[str] | str) -> Replay:
    """The replay of an ``nh-mujoco run`` or ``nh-mujoco compare`` output directory.

    Raises :class:`~nh_mujoco.errors.OutputError` naming the problem when the directory is missing,
    incomplete (no run.json / comparison.json, no trajectory, a physics run without states.npz) or
    written by another version."""
    from nh_mujoco.runs.files import check_path_name
    d = check_path_name(run_dir, "run directory")
    if d.exists() and not d.is_dir():
        raise errors.OutputError(f"run directory {str(d)!r} is not a directory (give the output directory of "
                                 f"`nh-mujoco run` or `nh-mujoco compare`)")
    if not d.is_dir():
        raise errors.OutputError(f"run directory {str(d)!r} does not exist")
    ideal: Path2 | None
    physics: Path2 | None
    if (d / "comparison.json").is_file():
        rec = fileformat.upgrade_comparison(_read_json(d / "comparison.json", "comparison record"))
        cfg = rec["config"]
        names = cfg["runs"]["ideal"]["config"]["state_names"]
        ideal = _read_csv(d / "trajectory_ideal.csv", names)
        physics = _read_csv(d / "trajectory_physics.csv", names)
        status = {"ideal": rec["metrics"]["status"]["ideal"], "MuJoCo": rec["metrics"]["status"]["mujoco"]}
        t_stop = {"ideal": rec["metrics"]["t_stop"]["ideal"], "MuJoCo": rec["metrics"]["t_stop"]["mujoco"]}
        model_params = cfg["runs"]["ideal"]["config"]["model_params"]
        backend = "mujoco"
    elif (d / "run.json").is_file():
        rec = _read_json(d / "run.json", "run record")
        cfg = rec["config"]
        names, backend = cfg["state_names"], cfg["backend"]
        model_params = cfg["model_params"]
        main = _read_csv(d / "trajectory.csv", names)
        if backend == "mujoco":
            physics = main
            ideal = _read_csv(d / "trajectory_ideal.csv", names) if (d / "trajectory_ideal.csv").is_file() else None
            status = {"MuJoCo": rec["status"]}
            t_stop = {"MuJoCo": rec["t_stop"]}
            if ideal is not None and "ideal" in rec:
                status["ideal"], t_stop["ideal"] = rec["ideal"]["status"], rec["ideal"]["t_stop"]
        else:
            physics, ideal = None, main
            status, t_stop = {"ideal": rec["status"]}, {"ideal": rec["t_stop"]}
    else:
        raise errors.OutputError(f"{str(d)!r} is not an nh-mujoco run directory (no run.json or comparison.json)")
    vehicle = cfg["vehicle"]
    states = RecordedStates.load(d / "states.npz") if backend == "mujoco" else None
    if states is not None and states.vehicle != vehicle:
        raise errors.OutputError(f"{str(d / 'states.npz')!r} holds a {states.vehicle} run, run.json a {vehicle} run")
    model = _model(vehicle, states, model_params)
    kin = get_model(vehicle)
    return Replay(vehicle, f"{cfg['controller']} on {vehicle}", model, ideal, physics, states, status, t_stop,
                  _goal(kin, cfg, model_params))


def _goal(kin: Any, cfg: Mapping[str, Any], model_params: Mapping[str, Any]) -> np.ndarray:
    """The state the recorded run parks at: its goal pose's (``goal`` in the config), else the model's goal."""
    if cfg.get("goal") is not None:
        goal: np.ndarray = kin.goal_state(cfg["goal"])
        return goal
    return np.asarray(kin.goal(kin.params(**model_params)), dtype=float)


def _model(vehicle: str, states: RecordedStates | None, model_params: dict[str, Any]) -> mujoco.MjModel:
    from nh_mujoco.physics.models import LAYOUTS, load_model
    if vehicle not in LAYOUTS:
        raise errors.BadParameterError(f"only vehicles with a MuJoCo model can be rendered ({', '.join(LAYOUTS)}); "
                                       f"got {vehicle!r}")
    if states is not None:
        try:
            return mujoco.MjModel.from_xml_string(states.model_xml)
        except ValueError as exc:
            raise errors.OutputError(f"the model recorded in states.npz does not compile: {exc}") from None
    return load_model(vehicle, **model_params)


def replay_of(run: Run, *, ideal: Run | None = None, states: RecordedStates | None = None) -> Replay:
    """The replay of an in-memory :class:`nh_mujoco.runs.Run` (run 0), with its ideal reference run
    ``ideal`` (a ``Run``) for the ghost and, for a MuJoCo run, its recorded ``states``."""
    cfg = run.config.record(0)
    vehicle = cfg["vehicle"]
    r = run.run(0)
    main = Path2(r.t, r.q)
    kin = get_model(vehicle)
    physics: Path2 | None
    ideal_path: Path2 | None
    if cfg["backend"] == "mujoco":
        if states is None:
            raise errors.BadParameterError("a MuJoCo run is rendered from its recorded states: pass states=")
        physics, ideal_path = main, None
        status, t_stop = {"MuJoCo": r.status}, {"MuJoCo": r.t_stop}
        if ideal is not None:
            ri = ideal.run(0)
            ideal_path = Path2(ri.t, ri.q)
            status["ideal"], t_stop["ideal"] = ri.status, ri.t_stop
    else:
        physics, ideal_path = None, main
        status, t_stop = {"ideal": r.status}, {"ideal": r.t_stop}
    model = _model(vehicle, states, cfg["model_params"])
    return Replay(vehicle, f"{cfg['controller']} on {vehicle}", model, ideal_path, physics, states, status, t_stop,
                  _goal(kin, cfg, cfg["model_params"]))


# --- rendering ----------------------------------------------------------------------------------


def check_video_path(path: os.PathLike[str] | str, *, force: bool = False) -> Path:
    """Check, creating nothing, that an mp4 can be written at ``path``; OutputError naming it if not."""
    from nh_mujoco.runs.files import check_path_name, unwritable_ancestor
    p = check_path_name(path, "video path")
    if p.suffix.lower() != ".mp4":
        raise errors.OutputError(f"video path {str(p)!r} must end in .mp4")
    if p.exists() and (p.is_dir() or not force):
        raise errors.OutputError(f"video {str(p)!r} exists{' and is a directory' if p.is_dir() else ''}; "
                                 f"choose another path or pass --force")
    anc = unwritable_ancestor(p)
    if anc is not None:
        raise errors.OutputError(f"video {str(p)!r} cannot be written: {str(anc)!r} is not a writable directory")
    return p


class FrameRenderer:
    """Draws the frames of one replay (shared by :func:`render_video` and the benchmark)."""

    def __init__(self, replay: Replay, options: VideoOptions):
        options.validate()
        self.replay, self.opt = replay, options
        m = copy.copy(replay.model)     # the render settings below must not leak into the replay
        if not options.shadows:
            # coarser tessellation of the wheels (default 28 x 16): frame time 150 -> 60 ms on llvmpipe
            m.vis.quality.numslices = min(int(m.vis.quality.numslices), QUALITY_SLICES)
            m.vis.quality.numstacks = min(int(m.vis.quality.numstacks), QUALITY_STACKS)
        self.model = m
        self.kin = get_model(replay.vehicle)
        self.reader = VehicleState(m)
        self.data = mujoco.MjData(m)
        self.ghost = mujoco.MjData(m)
        self.option = mujoco.MjvOption()
        self.renderer = make_renderer(m, options.height, options.width)
        try:
            self._setup(replay, options)
        except BaseException:
            self.renderer.close()     # the GL context is not left behind
            raise

    def _setup(self, replay: Replay, options: VideoOptions) -> None:
        m = self.model
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = options.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = options.shadows
        self.drawn_ghost = options.ghost and replay.ideal is not None and replay.states is not None
        if replay.states is not None:   # index of the last finite recorded state at or before each one
            ok = np.all(np.isfinite(replay.states.qpos), axis=1)
            ok[0] = True
            self._last_valid = np.maximum.accumulate(np.where(ok, np.arange(len(ok)), 0))
        self._ideal_qpos = None
        if replay.ideal is not None:
            self._ideal_qpos = self.reader.initial_qpos(replay.ideal.q, m.qpos0)
        # the extent of the vehicle: its bodies at the start, plus a wheel
        self._set_pose(0.0)
        pts = sc.vehicle_points(m, self.data)[:, :2]
        span = float(np.ptp(pts, axis=0).max()) + 0.6
        aspect = options.width / options.height
        paths = [p for p in (replay.ideal, replay.physics) if p is not None]
        self.scale = max(1.0, span / 1.5)
        width = sc.TRAIL_WIDTH * options.height / 480
        self.camera: sc.OverheadCamera | sc.TrackingCamera
        if options.camera == "overhead":
            xy = np.concatenate([np.stack([self.kin.get(p.q, "x"), self.kin.get(p.q, "y")], axis=1) for p in paths]
                                + [pts, self.goal_xy()[None]])
            self.camera = sc.OverheadCamera(m, xy, aspect, margin=span / 2 + 0.3)
        else:
            self.camera = sc.TrackingCamera(m, span, aspect)
        self.trails = []
        if options.trails:
            if replay.ideal is not None:
                self.trails.append(sc.Trail(replay.ideal.t, self._xy(replay.ideal.q), sc.IDEAL_RGBA, width))
            if replay.physics is not None:
                self.trails.append(sc.Trail(replay.physics.t, self._xy(replay.physics.q), sc.PHYSICS_RGBA, width))
        self._font = _font(max(12, options.height // 32))

    def goal_xy(self) -> np.ndarray:
        g = self.replay.goal
        return np.array([float(self.kin.get(g, "x")), float(self.kin.get(g, "y"))])

    def _xy(self, q: np.ndarray) -> np.ndarray:
        return np.stack([self.kin.get(q, "x"), self.kin.get(q, "y")], axis=1)

    @staticmethod
    def _index(t: np.ndarray, at: float) -> int:
        return max(int(np.searchsorted(t, at + 1e-9, side="right")) - 1, 0)

    def _set_pose(self, t: float) -> None:
        rp, m = self.replay, self.model
        if rp.states is not None:
            # after a stop the vehicle holds its last valid state (a diverged step's state is not shown)
            j = self._index(rp.states.t, min(t, rp.t_stop.get("MuJoCo", t)))
            self.data.qpos[:] = rp.states.qpos[self._last_valid[j]]
        else:
            assert rp.ideal is not None and self._ideal_qpos is not None    # a replay has one or the other
            self.data.qpos[:] = self._ideal_qpos[self._index(rp.ideal.t, t)]
        mujoco.mj_kinematics(m, self.data)
        mujoco.mj_camlight(m, self.data)

    def frame_times(self) -> np.ndarray:
        n = n_frames(self.replay.duration, self.opt.fps, self.opt.speed)
        return np.asarray(np.minimum(np.arange(n) * self.opt.speed / self.opt.fps, self.replay.duration))

    def update_scene(self, t: float, *, ghost: bool | None = None) -> None:
        """Build the scene of time ``t`` (the model, then the decorations)."""
        rp, m = self.replay, self.model
        self._set_pose(t)
        centre = sc.vehicle_points(m, self.data).mean(axis=0)
        self.renderer.update_scene(self.data, camera=self.camera.update(centre, t), scene_option=self.option)
        scn = self.renderer.scene
        draw_ghost = self.drawn_ghost if ghost is None else (ghost and self._ideal_qpos is not None)
        if draw_ghost:
            assert rp.ideal is not None and self._ideal_qpos is not None
            self.ghost.qpos[:] = self._ideal_qpos[self._index(rp.ideal.t, t)]
            mujoco.mj_kinematics(m, self.ghost)
            sc.add_ghost(m, self.ghost, self.option, scn)
        gx, gy = self.goal_xy()
        sc.add_goal(scn, gx, gy, float(self.kin.get(rp.goal, self.kin.state_names[2])), self.scale)
        for trail in self.trails:
            trail.draw(scn, t)

    def text(self, t: float) -> list[str]:
        rp = self.replay
        lines = [f"{rp.title}   t = {t:6.2f} s"]
        for who in ("MuJoCo", "ideal"):
            if who in rp.status:
                stop = rp.t_stop[who]
                end = rp.duration
                if t < stop - 1e-9:
                    lines.append(f"{who}: running (verdict: {rp.status[who]})")
                elif stop < end - 1e-9:
                    lines.append(f"{who}: {rp.status[who]} (stopped at {stop:.2f} s)")
                else:
                    lines.append(f"{who}: {rp.status[who]}")
        if rp.ideal is not None and rp.physics is not None:
            dev = float(np.hypot(*(self.trails_xy(rp.physics, t) - self.trails_xy(rp.ideal, t))))
            lines.append(f"deviation from ideal: {dev:.3f} m")
        return lines

    def trails_xy(self, p: Path2, t: float) -> np.ndarray:
        q = p.q[self._index(p.t, t)]
        return np.array([float(self.kin.get(q, "x")), float(self.kin.get(q, "y"))])

    def render(self, t: float, out: np.ndarray | None = None, *, ghost: bool | None = None) -> np.ndarray:
        self.update_scene(t, ghost=ghost)
        frame: np.ndarray = self.renderer.render(out=out)
        if self.opt.overlay:
            frame = _draw_text(frame, self.text(t), self._font, legend=self._legend())
        return frame

    def _legend(self) -> list[tuple[str, RGB]]:
        items = []
        if self.replay.ideal is not None and self.opt.trails:
            items.append(("ideal kinematic path" + (" + ghost" if self.drawn_ghost else ""), _rgb(sc.IDEAL_RGBA)))
        if self.replay.physics is not None and self.opt.trails:
            items.append(("MuJoCo path", _rgb(sc.PHYSICS_RGBA)))
        items.append(("goal", _rgb(sc.GOAL_RGBA)))
        return items

    def close(self) -> None:
        self.renderer.close()


def _rgb(rgba: np.ndarray) -> RGB:
    """0-255 RGB of an RGBA colour in [0, 1]."""
    return int(255 * rgba[0]), int(255 * rgba[1]), int(255 * rgba[2])


def _font(size: int) -> Any:
    from PIL import ImageFont
    try:
        return ImageFont.load_default(size=size)
    except TypeError:   # Pillow without FreeType sizing
        return ImageFont.load_default()


def _panel(frame: np.ndarray, top: int, lines: Sequence[tuple[str, RGB | None]], font: Any) -> None:
    """Draw a translucent text panel into ``frame`` (in place) at its left edge, from row ``top``
    (negative: from the bottom); only the panel's pixels go through PIL."""
    from PIL import Image, ImageDraw
    size = getattr(font, "size", 12)
    pad, step = 6, int(size * 1.25)
    swatch = any(rgb is not None for _, rgb in lines)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    w = int(max(probe.textlength(s, font=font) for s, _ in lines) + 2 * pad + (size + pad) * swatch)
    h = pad + step * len(lines) + pad // 2
    H, W = frame.shape[:2]
    w, h = min(w, W), min(h, H)
    y0 = top if top >= 0 else H - h
    region = frame[y0:y0 + h, :w]
    shaded = (region.astype(np.uint16) * 115 // 255).astype(np.uint8)   # black at alpha 140/255
    img = Image.fromarray(shaded)
    draw = ImageDraw.Draw(img)
    for i, (s, rgb) in enumerate(lines):
        y, x = pad + i * step - (pad // 2 if top < 0 else 0), pad
        if rgb is not None:
            draw.rectangle([x, y + size // 4, x + size, y + size * 3 // 4], fill=rgb)
        draw.text((x + (size + pad) * swatch, y), s, font=font, fill=(255, 255, 255))
    region[...] = np.asarray(img)


def _draw_text(frame: np.ndarray, lines: list[str], font: Any, legend: Sequence[tuple[str, RGB]] = ()) -> np.ndarray:
    _panel(frame, 0, [(s, None) for s in lines], font)
    if legend:
        _panel(frame, -1, list(legend), font)
    return frame


def render_video(replay: Replay, path: os.PathLike[str] | str, options: VideoOptions | None = None, *,
                 force: bool = False) -> dict[str, Any]:
    """Render ``replay`` to the mp4 ``path`` (atomically). Returns a record: path, frames, fps,
    duration [s] of the video, seconds spent, options."""
    import imageio.v2 as imageio
    opt = VideoOptions() if options is None else options
    opt.validate()
    final = check_video_path(path, force=force)
    try:
        final.absolute().parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{final.stem}.", suffix=".mp4", dir=final.absolute().parent)
    except OSError as exc:
        raise errors.OutputError(f"video {str(final)!r} cannot be written: {exc.strerror or exc}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    start = time.perf_counter()
    fr = None
    try:
        fr = FrameRenderer(replay, opt)
        times = fr.frame_times()
        writer = imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=opt.fps, codec="libx264",
                                    quality=opt.quality, pixelformat="yuv420p", macro_block_size=2,
                                    ffmpeg_log_level="error", output_params=["-preset", X264_PRESET])
        try:
            buf = np.empty((opt.height, opt.width, 3), dtype=np.uint8)
            with Progress(len(times), f"render {final.name}", "frame", enabled=opt.progress) as bar:
                for t in times:
                    writer.append_data(fr.render(float(t), out=buf))
                    bar.update()
        finally:
            writer.close()
        _check_written(tmp, len(times), final)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        if fr is not None:
            fr.close()
    return {"path": str(final), "frames": len(times), "fps": opt.fps,
            "duration": len(times) / opt.fps, "seconds": time.perf_counter() - start,
            "options": dataclasses.asdict(opt)}


def _check_written(tmp: Path, frames: int, final: Path) -> None:
    """The encoder's file decodes with the frames written (ffmpeg can fail without an exception)."""
    import imageio_ffmpeg
    try:
        n, _ = imageio_ffmpeg.count_frames_and_secs(str(tmp)) if tmp.stat().st_size > 0 else (0, 0.0)
    except (OSError, RuntimeError):
        n = 0
    if n != frames:
        raise errors.OutputError(f"the encoder did not write video {str(final)!r}: {n} of {frames} frames decode "
                                 f"(ffmpeg failed; see its message above)")


def _umask() -> int:
    u = os.umask(0)
    os.umask(u)
    return u
