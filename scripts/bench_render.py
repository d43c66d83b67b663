"""Cost of a video against bare ``mujoco.Renderer.render()`` calls for the same frames (one run).

    python scripts/bench_render.py [--vehicle car] [--seconds 10] [--width 640 --height 480] [--repeat 2]

One MuJoCo run of the vehicle's headline law is recorded, then, for the same frame times, measured in
this one process (interleaved, best of ``--repeat``, so machine noise hits both alike):

  bare:   set qpos, mj_kinematics, Renderer.update_scene + Renderer.render() (the model only);
  render: Renderer.render() alone for the video's own scenes (model + ghost + trails + goal);
  frames: the video's frames without encoding (scene building, render, text overlay);
  video:  render_video: frames + h264 encoding through imageio-ffmpeg + atomic write.

Prints frames/s of each and the ratio video / render (goal <= 1.5: building the scene, writing the
overlay and encoding should cost at most half again what rendering the frames costs), and, for
reference, video / bare (what the ghost and trails cost on top).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from nh_mujoco import api
from nh_mujoco.rendering import FrameRenderer, VideoOptions, render_video, replay_of
from nh_mujoco.rendering.gl import make_renderer

CASES = {  # vehicle: (law, overrides, q0_chained)
    "unicycle": ("aicardi", {"goal_tolerance": 1e-3}, (1.0, 2.0, -4.0)),
    "car": ("homogeneous_tv", {}, (0.3, 0.4, 0.2, 0.5)),
    "car_trailer": ("sstsmc", {"boundary_layer": 0.5}, None),
    "firetruck": ("sstsmc", {"boundary_layer": 0.5}, (0.8, 0.5, 0.7, 0.3, 0.6, 0.4)),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="car", choices=sorted(CASES))
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds (frames = 30 per second)")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    law, overrides, q0c = CASES[a.vehicle]
    kw = dict(q0_chained=q0c) if q0c is not None else dict(q0=(0.5, 0.3, 0.2, 0.0, 0.1))
    run = api.simulate(a.vehicle, law, overrides=overrides, backend="mujoco", t_final=a.seconds, dt=0.01,
                       record_states=30.0, with_reference=True, **kw)
    replay = replay_of(run, ideal=run.reference, states=run.states(0))
    opt = VideoOptions(width=a.width, height=a.height, progress=False)
    fr = FrameRenderer(replay, opt)
    times = fr.frame_times()
    m = replay.model
    data = mujoco.MjData(m)
    bare_r = make_renderer(m, a.height, a.width)
    flags = bare_r.scene.flags
    flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
    cam = fr.camera
    buf = np.empty((a.height, a.width, 3), np.uint8)

    def bare() -> None:
        for t in times:
            data.qpos[:] = replay.states.qpos[fr._index(replay.states.t, float(t))]
            mujoco.mj_kinematics(m, data)
            mujoco.mj_camlight(m, data)
            bare_r.update_scene(data, camera=cam.cam)
            bare_r.render(out=buf)

    def frames() -> None:
        for t in times:
            fr.render(float(t), out=buf)

    def same_scene() -> float:
        """Seconds inside Renderer.render() alone for the video's own scenes (built untimed)."""
        spent = 0.0
        for t in times:
            fr.update_scene(float(t))
            t0 = time.perf_counter()
            fr.renderer.render(out=buf)
            spent += time.perf_counter() - t0
        return spent

    with tempfile.TemporaryDirectory() as tmp:
        def video() -> None:
            render_video(replay, Path(tmp) / "v.mp4", opt, force=True)

        best = {"bare": np.inf, "render": np.inf, "frames": np.inf, "video": np.inf}
        bare()   # warm-up (GL compile, first upload)
        for _ in range(a.repeat):
            for name, fn in (("bare", bare), ("frames", frames), ("video", video)):
                t0 = time.perf_counter()
                fn()
                best[name] = min(best[name], time.perf_counter() - t0)
            best["render"] = min(best["render"], same_scene())
    n = len(times)
    print(f"{a.vehicle} {law}: {n} frames at {a.width}x{a.height} ({a.seconds:g} s of simulated time at 30 fps), "
          f"best of {a.repeat}")
    for name, sec in best.items():
        print(f"  {name:7s} {sec:7.2f} s  {n / sec:7.1f} frames/s  {sec / n * 1e3:6.1f} ms/frame")
    ratio = best["video"] / best["render"]
    print(f"ratio video / bare Renderer.render() of the same frames: {ratio:.2f} "
          f"(goal <= 1.5: {'met' if ratio <= 1.5 else 'NOT met'}): scene building + text overlay "
          f"{(best['frames'] - best['render']) / best['render']:.2f}, encoding + writing "
          f"{(best['video'] - best['frames']) / best['render']:.2f}")
    print(f"ratio video / bare render of the model alone (no ghost, trails, goal): {best['video'] / best['bare']:.2f}; "
          f"the ghost and trails make each Renderer.render() {best['render'] / best['bare']:.2f}x the model's")


if __name__ == "__main__":
    main()
