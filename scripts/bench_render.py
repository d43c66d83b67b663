"""Cost of a video against bare ``mujoco.Renderer.render()`` calls for the same frames (one run).

    python scripts/bench_render.py                   # car, 5 s of simulated time (150 frames): ~1.5 min
    python scripts/bench_render.py --full            # 10 s (300 frames): ~3 min
    python scripts/bench_render.py [--vehicle car] [--seconds 10] [--width 640 --height 480] [--repeat 2]

One MuJoCo run of the vehicle's headline law is recorded, then, for the same frame times, measured in
this one process (interleaved, best of ``--repeat``, so machine noise hits both alike):

  bare:   set qpos, mj_kinematics, Renderer.update_scene + Renderer.render() (the model only);
  render: Renderer.render() alone for the video's own scenes (model + ghost + trails + goal);
  frames: the video's frames without encoding (scene building, render, text overlay);
  video:  render_video: frames + h264 encoding through imageio-ffmpeg + atomic write.

Prints frames/s of each and the ratio video / render (goal <= 1.5: building the scene, writing the
overlay and encoding should cost at most half again what rendering the frames costs), and, for
reference, video / bare (what the ghost and trails cost on top). The default is 5 s of simulated time;
the video's fixed costs (starting ffmpeg, writing the file) weigh twice as much there as in ``--full``'s
10 s, so compare with earlier 10 s numbers under ``--full`` (measured here: video / render 1.41 at 5 s,
1.01 at 10 s, on a differently loaded machine). A progress line goes to stderr every few seconds.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from nh_mujoco import api
from nh_mujoco.progress import Ticker
from nh_mujoco.rendering import FrameRenderer, VideoOptions, render_video, replay_of
from nh_mujoco.rendering.gl import make_renderer

CASES = {  # vehicle: (law, overrides, q0_chained)
    "unicycle": ("aicardi", {"goal_tolerance": 1e-3}, (1.0, 2.0, -4.0)),
    "car": ("homogeneous_tv", {}, (0.3, 0.4, 0.2, 0.5)),
    "car_trailer": ("sstsmc", {"boundary_layer": 0.5}, None),
    "firetruck": ("sstsmc", {"boundary_layer": 0.5}, (0.8, 0.5, 0.7, 0.3, 0.6, 0.4)),
}
SECONDS, SECONDS_FULL = 5.0, 10.0   # simulated seconds by default (~1.5 min in all) and with --full (~3 min)



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="car", choices=sorted(CASES))
    ap.add_argument("--seconds", type=float, default=None,
                    help=f"simulated seconds (frames = 30 per second; default {SECONDS:g}, --full {SECONDS_FULL:g})")
    ap.add_argument("--full", action="store_true", help=f"the long version: {SECONDS_FULL:g} s (300 frames)")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    if a.seconds is None:
        a.seconds = SECONDS_FULL if a.full else SECONDS
    tick = Ticker()
    tick(f"{a.vehicle}: MuJoCo run of {a.seconds:g} s")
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

    def clocks() -> np.ndarray:
        """(wall, CPU of this process incl. llvmpipe's threads + finished children such as ffmpeg) [s]"""
        ch = resource.getrusage(resource.RUSAGE_CHILDREN)
        return np.array([time.perf_counter(), time.process_time() + ch.ru_utime + ch.ru_stime])

    def per_frame(label: str) -> dict[str, np.ndarray]:
        """bare / render / frames interleaved frame by frame, so load changes hit all three alike."""
        spent = {"bare": np.zeros(2), "render": np.zeros(2), "frames": np.zeros(2)}
        for k, t in enumerate(times):
            tick(f"{label}: frame {k + 1}/{len(times)}")
            c0 = clocks()
            data.qpos[:] = replay.states.qpos[fr._index(replay.states.t, float(t))]
            mujoco.mj_kinematics(m, data)
            mujoco.mj_camlight(m, data)
            bare_r.update_scene(data, camera=cam.cam)
            bare_r.render(out=buf)
            c1 = clocks()
            fr.update_scene(float(t))
            c2 = clocks()
            fr.renderer.render(out=buf)
            c3 = clocks()
            fr.render(float(t), out=buf)
            c4 = clocks()
            spent["bare"] += c1 - c0
            spent["render"] += c3 - c2
            spent["frames"] += c4 - c3
        return spent

    with tempfile.TemporaryDirectory() as tmp:
        best = {k: np.full(2, np.inf) for k in ("bare", "render", "frames", "video")}
        per_frame("warm-up")   # GL compile, first upload
        for rep in range(a.repeat):
            for k, v in per_frame(f"repeat {rep + 1}/{a.repeat}, bare/render/frames").items():
                best[k] = np.minimum(best[k], v)
            tick(f"repeat {rep + 1}/{a.repeat}: video")
            c0 = clocks()
            render_video(replay, Path(tmp) / "v.mp4", opt, force=True)
            best["video"] = np.minimum(best["video"], clocks() - c0)
    fr.close()
    bare_r.close()
    n = len(times)
    print(f"{a.vehicle} {law}: {n} frames at {a.width}x{a.height} ({a.seconds:g} s of simulated time at 30 fps), "
          f"best of {a.repeat}; wall and CPU (this process with OpenGL's threads, plus ffmpeg)")
    for name, (wall, cpu) in best.items():
        print(f"  {name:7s} wall {wall:7.2f} s ({n / wall:6.1f} frames/s, {wall / n * 1e3:6.1f} ms/frame)   "
              f"CPU {cpu:7.2f} s ({cpu / n * 1e3:6.1f} ms/frame)")
    for i, clock in enumerate(("wall", "CPU")):
        v, r, f, b = best["video"][i], best["render"][i], best["frames"][i], best["bare"][i]
        print(f"{clock:4s}: video / bare Renderer.render() of the same frames = {v / r:.2f} "
              f"(goal <= 1.5: {'met' if v / r <= 1.5 else 'NOT met'}; scene building + text overlay "
              f"{(f - r) / r:.2f}, encoding + writing {(v - f) / r:.2f}); video / render of the model alone "
              f"= {v / b:.2f} (ghost and trails make a render {r / b:.2f}x the model's)")

if __name__ == "__main__":
    main()
