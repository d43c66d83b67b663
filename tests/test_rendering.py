"""Headless videos (nh_mujoco.rendering, ``nh-mujoco render``, ``run/compare --video``): recorded states
replay the measured run exactly, the mp4 decodes with the expected frames, frames are not blank,
the ghost is drawn where the ideal vehicle is, the overhead camera's orientation, and bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import imageio_ffmpeg
import mujoco
import numpy as np
import pytest

from nh_mujoco import api, cli, errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal import SimOptions
from nh_mujoco.physics import RecordedStates, StateRecorder
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
from nh_mujoco.rendering import (
    FrameRenderer,
    RenderBackendError,
    VideoOptions,
    gl,
    load_replay,
    n_frames,
    render_video,
    replay_of,
)
from nh_mujoco.rendering.scene import decimate, project
from nh_mujoco.runs import RUN_FORMAT

SMALL = ["--width", "160", "--height", "120", "--fps", "10"]
CAR = ["--vehicle", "car", "--controller", "astolfi", "--q0-chained=1,-2,3,-4"]


def _frames(path: Path) -> list[np.ndarray]:
    with imageio.get_reader(path) as r:
        return [np.asarray(f) for f in r]


@pytest.fixture(scope="module")
def physics_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("render") / "car_run"
    code = cli.main(["run", *CAR, "--backend", "mujoco", "--t-final", "3", "--out", str(out), "--video", *SMALL])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def car_replay():
    run = api.simulate("car", "astolfi", q0_chained=(1, -2, 3, -4), backend="mujoco", t_final=6, dt=0.01,
                       record_states=30.0, with_reference=True)
    return replay_of(run, ideal=run.reference, states=run.states(0))


# --- recording --------------------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ["loop", "batch"])
def test_recording_does_not_change_the_run(engine):
    ctrl = make_controller("homogeneous_tv", "car")
    q0 = np.array([[0.3, 0.5, 0.2, 0.36], [0.2, 0.1, 0.0, 0.1]])
    opt, phy = SimOptions(t_final=1.0, dt=0.01), PhysicsOptions(engine=engine)
    plain = simulate_physics(ctrl, q0, options=opt, physics=phy)
    rec = StateRecorder(rate=240.0)     # 0.01 s periods in 3 chunks of 2/2/1 physics steps
    recorded = simulate_physics(ctrl, q0, options=opt, physics=phy, recorder=rec)
    assert np.array_equal(plain.q, recorded.q) and np.array_equal(plain.u, recorded.u)
    assert rec.chunks(5, 0.002) == [2, 2, 1]
    assert rec.qpos.shape[:2] == (2, 1 + 100 * 3)
    assert np.all(np.diff(rec.t) > 0) and np.max(np.diff(rec.t)) <= 1 / 240 + 1e-12
    # the recorded state is the measured one: the reader gives back the trajectory at each period
    from nh_mujoco.physics.state import VehicleState
    model = mujoco.MjModel.from_xml_string(rec.model_xml)
    q_back = VehicleState(model).read(rec.qpos[0, ::3])
    assert np.max(np.abs(q_back - recorded.q[0])) < 1e-9


def test_states_file_round_trip_and_refusals(tmp_path):
    rec = StateRecorder(rate=30.0)
    simulate_physics(make_controller("astolfi", "unicycle"), [0.5, 0.5, 0.1], options=SimOptions(t_final=0.5, dt=0.01),
                     recorder=rec)
    path = rec.save(tmp_path / "states.npz")
    s = RecordedStates.load(path)
    assert s.vehicle == "unicycle" and np.array_equal(s.qpos, rec.qpos[0])
    assert s.versions["mujoco"] == mujoco.__version__
    np.savez(tmp_path / "old.npz", **{k: v for k, v in np.load(path).items()} | {"format": np.int64(0)})
    with pytest.raises(errors.OutputError, match="format 0"):
        RecordedStates.load(tmp_path / "old.npz")
    np.savez(tmp_path / "part.npz", t=s.t)
    with pytest.raises(errors.OutputError, match="incomplete: missing format"):
        RecordedStates.load(tmp_path / "part.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(errors.OutputError, match="not a readable states file"):
        RecordedStates.load(tmp_path / "junk.npz")
    with pytest.raises(errors.BadParameterError, match="rate"):
        StateRecorder(rate=0)


# --- videos -----------------------------------------------------------------------------------------


def test_run_video_decodes_with_expected_frames_and_is_not_blank(physics_dir):
    video = physics_dir / "video.mp4"
    files = {p.name for p in physics_dir.iterdir()}
    assert {"states.npz", "trajectory_ideal.csv", "trajectory.csv", "run.json"} <= files
    n = n_frames(3.0, 10, 1.0)
    assert n == 31
    frames_count, secs = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert frames_count == n and secs == pytest.approx(n / 10, abs=0.05)
    frames = _frames(video)
    assert len(frames) == n and frames[0].shape == (120, 160, 3)
    assert min(float(f.std()) for f in frames) > 10.0          # not blank
    # the vehicle moved (judged without the text overlay, which changes by itself)
    fr = FrameRenderer(load_replay(physics_dir), VideoOptions(width=160, height=120, overlay=False, progress=False))
    try:
        first, last = fr.render(0.0).copy(), fr.render(3.0).copy()
    finally:
        fr.close()
    assert float(np.abs(last.astype(int) - first).mean()) > 1.0
    rec = json.loads((physics_dir / "run.json").read_text())
    ideal = api.simulate("car", "astolfi", q0_chained=(1, -2, 3, -4), t_final=3, dt=0.01)
    assert rec["format"] == RUN_FORMAT and rec["ideal"]["status"] == ideal.status
    assert rec["ideal"]["final_error_norm"] == pytest.approx(ideal.metrics["final_error_norm"], rel=1e-12)


def test_render_replays_the_saved_run(physics_dir, tmp_path, monkeypatch):
    import nh_mujoco.ideal.sim
    import nh_mujoco.physics.runner

    def no_run(*args, **kwargs):
        raise AssertionError("render must replay the recorded run, not run a controller")
    for mod, name in ((api, "simulate"), (nh_mujoco.physics.runner, "simulate_physics"),
                      (nh_mujoco.ideal.sim, "simulate"), (nh_mujoco.ideal.sim, "_run_sampled")):
        if hasattr(mod, name):
            monkeypatch.setattr(mod, name, no_run)
    out = tmp_path / "again.mp4"
    assert cli.main(["render", str(physics_dir), "--out", str(out), *SMALL]) == 0
    a, b = _frames(physics_dir / "video.mp4"), _frames(out)
    assert len(a) == len(b)
    # same states, same renderer: the decoded frames agree up to encoder noise
    assert max(float(np.abs(x.astype(int) - y).mean()) for x, y in zip(a, b, strict=True)) < 1.0
    # speed 2 halves the frames; overhead is a different view
    fast = tmp_path / "fast.mp4"
    assert cli.main(["render", str(physics_dir), "--out", str(fast), "--speed", "2", "--camera", "overhead",
                     *SMALL]) == 0
    assert imageio_ffmpeg.count_frames_and_secs(str(fast))[0] == n_frames(3.0, 10, 2.0) == 16


def test_ghost_is_drawn_where_the_ideal_vehicle_is(car_replay):
    fr = FrameRenderer(car_replay, VideoOptions(width=320, height=240, overlay=False, progress=False))
    try:
        t = 5.0
        with_ghost = fr.render(t, ghost=True).copy()
        ghost_geoms = np.array(fr.ghost.geom_xpos)[fr.model.geom_group == 2]     # the drawn geoms
        without = fr.render(t, ghost=False).copy()
        uv = project(fr.renderer.scene, 320, 240, ghost_geoms)
    finally:
        fr.close()
    diff = np.any(with_ghost != without, axis=2)
    assert diff.sum() > 300                          # the ghost covers a visible area
    rows, cols = np.nonzero(diff)
    # the changed pixels lie where the ghost's geoms project (box around them, 10 px of slack)
    lo, hi = np.nanmin(uv, axis=0) - 10, np.nanmax(uv, axis=0) + 10
    inside = (cols >= lo[0]) & (cols <= hi[0]) & (rows >= lo[1]) & (rows <= hi[1])
    assert inside.mean() > 0.95
    # the physics vehicle is elsewhere at t = 5 (0.86 m away): the ghost is not drawn over it only
    dev = np.hypot(*(fr.trails_xy(car_replay.physics, t) - fr.trails_xy(car_replay.ideal, t)))
    assert dev > 0.5


def test_overhead_camera_orientation_and_goal_marker(car_replay):
    fr = FrameRenderer(car_replay, VideoOptions(width=320, height=240, camera="overhead", overlay=False,
                                                ghost=False, trails=False, progress=False))
    try:
        img = fr.render(0.0).copy()
        uv = project(fr.renderer.scene, 320, 240, np.array([[0, 0, 0.0], [1, 0, 0], [0, 1, 0]]))
    finally:
        fr.close()
    (u0, v0), (u1, v1), (u2, v2) = uv
    assert u1 > u0 + 10 and abs(v1 - v0) < 1          # +x to the right
    assert v2 < v0 - 10 and abs(u2 - u0) < 1          # +y up
    r, g, b = img[int(round(v0)), int(round(u0))].astype(int)
    assert r > 150 and g > 110 and b < 80, (r, g, b)  # the gold goal disc at the origin


def test_trail_decimation_keeps_ends_and_spacing():
    t = np.linspace(0, 10, 5001)
    xy = np.stack([np.cos(t), np.sin(t)], axis=1)
    keep = decimate(t, xy, 100)
    assert keep[0] == 0 and keep[-1] == 5000 and len(keep) <= 102
    steps = np.hypot(*np.diff(xy[keep], axis=0).T)
    assert steps.max() < 1.5 * 10 / 99
    assert list(decimate(t[:50], xy[:50], 100)) == list(range(50))


def test_kinematic_run_video_without_states(tmp_path):
    out = tmp_path / "ideal"
    assert cli.main(["run", "--vehicle", "unicycle", "--controller", "astolfi", "--q0=0.5,0.5,0.3",
                     "--t-final", "1", "--out", str(out), "--video", *SMALL]) == 0
    assert not (out / "states.npz").exists()
    assert imageio_ffmpeg.count_frames_and_secs(str(out / "video.mp4"))[0] == 11


def test_compare_video_and_report(tmp_path):
    out = tmp_path / "cmp"
    assert cli.main(["compare", *CAR, "--t-final", "2", "--out", str(out), "--video", *SMALL]) == 0
    report = (out / "report.md").read_text()
    rec = json.loads((out / "comparison.json").read_text())
    assert "states.npz" in rec["files"] and imageio_ffmpeg.count_frames_and_secs(str(out / "video.mp4"))[0] == 21
    for needle in ("## Error budget", "## Figures", "## Full configuration", "| MuJoCo physics |", "video.mp4",
                   f"**{rec['metrics']['physics_vs_ideal']['max_position_deviation']:.4g} m**"):
        assert needle in report
    for line in report.splitlines():           # every embedded image exists
        if line.startswith("!["):
            assert (out / line.split("](")[1].rstrip(")")).is_file()
    cfg = report.split("```json\n")[1].split("\n```")[0]
    assert json.loads(cfg)["config"]["vehicle"] == "car"


# --- bad input ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("args, message", [
    (["--camera", "drone"], "unknown camera 'drone'"),
    (["--width", "0"], "video width must be a positive integer"),
    (["--height", "-480"], "video height must be a positive integer"),
    (["--fps", "0"], "video fps must be a finite number > 0"),
    (["--fps", "-30"], "video fps must be a finite number > 0"),
    (["--fps", "1e-9"], "video fps must be in [1, 240]"),
    (["--width", "641"], "must be even"),
    (["--width", "4000"], "exceeds the off-screen buffer"),
    (["--speed", "nan"], "video speed must be a finite number > 0"),
])
def test_bad_video_options_exit_2_before_running(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    code = cli.main(["run", *CAR, "--backend", "mujoco", "--out", str(out), "--video", *args])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_unwritable_video_path(tmp_path, capsys, physics_dir):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["render", str(physics_dir), "--out", str(blocker / "v.mp4"), *SMALL]) == 2
    assert "is not a writable directory" in capsys.readouterr().err
    assert cli.main(["render", str(physics_dir), "--out", str(tmp_path / "v.avi"), *SMALL]) == 2
    assert "must end in .mp4" in capsys.readouterr().err
    assert cli.main(["render", str(physics_dir), *SMALL]) == 2      # video.mp4 exists, no --force
    assert "exists" in capsys.readouterr().err


def _as_format_1(rec: dict) -> dict:
    """A format-2 comparison.json record written back as format 1 wrote it: stages lettered a..e."""
    letter = {"ideal_fine": "a", "ideal": "b", "servo_limits": "c", "actuator_lag": "d", "mujoco": "e"}
    old = json.loads(json.dumps(rec))
    old["format"] = 1
    for run in old["config"]["runs"].values():
        run["format"] = 1
    old["config"]["stage_a"] = old["config"].pop("ideal_fine")
    for group in ("budget", "stages"):
        for row in old[group]:
            row["key"] = letter[row["key"]]
            row["label"] = f"({row['key']}) {row['label']}"
            if "vs_ideal_fine" in row:
                row["vs_a"] = row.pop("vs_ideal_fine")
    for entry in ("status", "final_error_norm", "settling_time", "t_stop"):
        old["metrics"][entry] = {letter[k]: v for k, v in old["metrics"][entry].items()}
    return old


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_format_1_comparison_directory_still_reads_and_renders(tmp_path):
    """A comparison directory of format 1 (before the stages were named) is read, reported and
    rendered as its format-2 twin; another format is refused with a message."""
    import shutil

    from nh_mujoco.comparison import compare, report
    from nh_mujoco.comparison.fileformat import read_comparison
    new = compare("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.5], t_final=1.0, dt=0.01,
                  record_states=10.0).save(tmp_path / "new")
    rec = json.loads((new / "comparison.json").read_text())
    assert rec["format"] == RUN_FORMAT == 2
    old = tmp_path / "old"
    shutil.copytree(new, old)
    text = json.dumps(_as_format_1(rec), indent=2)
    assert '"b": "not_converged"' in text and '"vs_a"' in text and '"ideal_fine"' not in text
    (old / "comparison.json").write_text(text)
    # read: the same record, stage by stage (format 1 named the stages' runs differently)
    up = read_comparison(old / "comparison.json")
    assert up["format"] == 2 and up["metrics"] == rec["metrics"] and up["config"]["ideal_fine"] == "continuous"
    drop = {"name"}
    assert ([{k: v for k, v in row.items() if k not in drop} for row in up["budget"]]
            == [{k: v for k, v in row.items() if k not in drop} for row in rec["budget"]])
    a, b = load_replay(old), load_replay(new)
    assert a.status == b.status == {"ideal": rec["metrics"]["status"]["ideal"],
                                    "MuJoCo": rec["metrics"]["status"]["mujoco"]}
    assert a.t_stop == b.t_stop and np.array_equal(a.physics.t, b.physics.t)
    # report: identical to the format-2 directory's up to the configuration dump
    pages = [report.write_report(d, name="cmp").read_text() for d in (old, new)]
    assert pages[0].split("## Full configuration")[0] == pages[1].split("## Full configuration")[0]
    assert "| mujoco | MuJoCo physics |" in pages[0] and "(e)" not in pages[0].split("## Full configuration")[0]
    # render: the video of the old directory
    assert cli.main(["render", str(old), *SMALL]) == 0
    assert imageio_ffmpeg.count_frames_and_secs(str(old / "video.mp4"))[0] == n_frames(1.0, 10, 1.0)
    # another format is refused, by every reader
    (old / "comparison.json").write_text(json.dumps(rec | {"format": 3}))
    for read in (load_replay, report.write_report, lambda d: read_comparison(d / "comparison.json")):
        with pytest.raises(errors.OutputError, match="format 3; this version reads format 1 and 2"):
            read(old)


def test_incomplete_or_foreign_run_directory(tmp_path, capsys, physics_dir):
    import shutil
    broken = tmp_path / "broken"
    shutil.copytree(physics_dir, broken)
    (broken / "video.mp4").unlink()
    (broken / "states.npz").unlink()
    assert cli.main(["render", str(broken), *SMALL]) == 2
    assert "states.npz" in capsys.readouterr().err
    old = tmp_path / "old"
    shutil.copytree(physics_dir, old)
    (old / "video.mp4").unlink()
    rec = json.loads((old / "run.json").read_text())
    del rec["format"]
    (old / "run.json").write_text(json.dumps(rec))
    assert cli.main(["render", str(old), *SMALL]) == 2
    assert "another nh_mujoco version" in capsys.readouterr().err
    assert cli.main(["render", str(tmp_path / "nothing"), *SMALL]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert cli.main(["render", str(tmp_path / "empty"), *SMALL]) == 2
    assert "not an nh-mujoco run directory" in capsys.readouterr().err
    assert not (broken / "video.mp4").exists() and not (old / "video.mp4").exists()


def test_failed_render_leaves_no_partial_mp4(car_replay, tmp_path, monkeypatch):
    calls = {"n": 0}
    real = FrameRenderer.render

    def flaky(self, t, out=None, **kw):
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        return real(self, t, out=out, **kw)

    monkeypatch.setattr(FrameRenderer, "render", flaky)
    with pytest.raises(KeyboardInterrupt):
        render_video(car_replay, tmp_path / "v.mp4", VideoOptions(width=160, height=120, progress=False))
    assert list(tmp_path.iterdir()) == []


def test_missing_gl_backend_gives_the_clear_error(physics_dir, tmp_path, capsys, monkeypatch):
    def broken(backend):
        raise ImportError(f"lib{backend}.so: cannot open shared object file")
    monkeypatch.setattr(gl, "_context_class", broken)
    monkeypatch.setattr(gl, "_working", None)
    with pytest.raises(RenderBackendError, match="MUJOCO_GL=egl: ImportError.*MUJOCO_GL=osmesa: ImportError"):
        gl.check()
    out = tmp_path / "v.mp4"
    assert cli.main(["render", str(physics_dir), "--out", str(out), *SMALL]) == 2
    err = capsys.readouterr().err
    assert "no off-screen OpenGL backend works" in err and "egl" in err and "osmesa" in err
    assert not out.exists()
    # run --video checks OpenGL before running: nothing is written
    run_out = tmp_path / "run"
    assert cli.main(["run", *CAR, "--backend", "mujoco", "--out", str(run_out), "--video", *SMALL]) == 2
    assert not run_out.exists()


def test_real_egl_failure_in_a_fresh_process(tmp_path):
    """EGL broken for real (no such device) in a new interpreter: OSMesa is tried next; where it is
    not installed either (as on these machines), the error names both."""
    env = dict(os.environ, MUJOCO_GL="egl", MUJOCO_EGL_DEVICE_ID="99")
    code = "from nh_mujoco.rendering import gl; print(gl.check())"
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if p.returncode == 0:
        assert p.stdout.strip() == "osmesa"
        pytest.skip("OSMesa works on this machine: the fallback rendered")
    assert "RenderBackendError" in p.stderr
    assert "MUJOCO_GL=egl: RuntimeError: The MUJOCO_EGL_DEVICE_ID" in p.stderr and "MUJOCO_GL=osmesa" in p.stderr


def test_tracking_camera_keeps_tractor_and_trailer_in_view():
    run = api.simulate("car_trailer", "sstsmc", q0=(-1.0, 0.5, -0.3, 0.1, -0.2), gains={"boundary_layer": 0.5},
                       backend="mujoco", t_final=8, dt=0.01, record_states=10.0, with_reference=True)
    replay = replay_of(run, ideal=run.reference, states=run.states(0))
    W, H = 320, 240
    fr = FrameRenderer(replay, VideoOptions(width=W, height=H, fps=10, progress=False))
    try:
        drawn = fr.model.geom_group == 2
        worst = np.inf
        for t in fr.frame_times()[::4]:
            fr.render(float(t))
            uv = project(fr.renderer.scene, W, H, np.array(fr.data.geom_xpos)[drawn])
            worst = min(worst, np.min(uv[:, 0]), np.min(W - uv[:, 0]), np.min(uv[:, 1]), np.min(H - uv[:, 1]))
    finally:
        fr.close()
    assert worst > 5.0      # every drawn geom centre of tractor and trailer at least 5 px inside the frame


def test_text_overlay_is_written_in_the_top_left(car_replay):
    fr = FrameRenderer(car_replay, VideoOptions(width=320, height=240, progress=False))
    try:
        with_text = fr.render(2.0).copy()
        lines = fr.text(2.0)
        fr.opt = VideoOptions(width=320, height=240, overlay=False, progress=False)
        without = fr.render(2.0).copy()
    finally:
        fr.close()
    diff = np.any(with_text != without, axis=2)
    assert diff[:40, :160].mean() > 0.5 and diff[90:180, 200:].mean() == 0.0   # panel only
    assert lines[0].startswith("astolfi on car") and "t =   2.00 s" in lines[0]
    assert lines[1] == "MuJoCo: running (verdict: not_converged)"
    dev = float(lines[3].split(": ")[1].split(" m")[0])
    gap = fr.trails_xy(car_replay.physics, 2.0) - fr.trails_xy(car_replay.ideal, 2.0)
    assert dev == pytest.approx(np.hypot(*gap), abs=5e-4)


def test_a_stopped_run_holds_its_last_valid_state(car_replay):
    import dataclasses
    s = car_replay.states
    qpos = s.qpos.copy()
    t_stop = float(s.t[-31])
    qpos[-30:] = 1e3                          # after the stop: a diverged (or reset) state is not shown
    qpos[-40:-35] = np.nan                    # before it: a non-finite state shows the last finite one
    replay = dataclasses.replace(car_replay, states=dataclasses.replace(s, qpos=qpos),
                                 t_stop={**car_replay.t_stop, "MuJoCo": t_stop})
    fr = FrameRenderer(replay, VideoOptions(width=160, height=120, overlay=False, trails=False, ghost=False,
                                            camera="overhead", progress=False))   # fixed camera: no smoothing
    try:
        at_stop = fr.render(t_stop).copy()
        end = fr.render(replay.duration).copy()
        last_finite = fr.render(float(s.t[-41])).copy()
        in_nan = fr.render(float(s.t[-37])).copy()
    finally:
        fr.close()
    assert np.array_equal(at_stop, end) and float(end.std()) > 10.0
    assert np.array_equal(last_finite, in_nan)
    assert car_replay.model.vis.quality.numslices == 28       # render settings did not leak into the replay


def test_an_encoder_failure_is_an_error_not_an_empty_video(tmp_path):
    from nh_mujoco.rendering.video import _check_written
    empty = tmp_path / "e.mp4"
    empty.write_bytes(b"")
    with pytest.raises(errors.OutputError, match="0 of 5 frames decode"):
        _check_written(empty, 5, tmp_path / "v.mp4")
