"""The corpus of bad and edge inputs (issue 13): every command of ``nh-mujoco`` and the Python API.

Each CLI case runs in-process through ``nh_mujoco.cli.main`` and asserts: a non-zero exit code (2 for
bad input), stderr of one line naming the bad value (and what is allowed), no traceback, and nothing
left in the output location.  Each API case asserts a typed error (:class:`nh_mujoco.errors.NhMujocoError`)
whose one-line message names the bad value.  The fault tests (a truncated part file on resume, two
sweeps racing on one directory, Ctrl-C on the process group of a sweep) follow the corpus.

Horizons are tiny (``--t-final 0.05``) where a run must start, so the module stays within seconds.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import nh_mujoco
from nh_mujoco import errors
from nh_mujoco.cli import main
from nh_mujoco.studies import spec, store, sweep

REPO = Path(__file__).resolve().parents[1]
LONG = "a" * 300          # one path component longer than any file system's NAME_MAX (255)

UNI = ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,1,0.5", "--t-final", "0.05"]
CAR = ["--vehicle", "car", "--controller", "homogeneous_tv", "--q0-chained=0.3,0.4,0.2,0.5", "--t-final", "0.05"]

STUDY = """{top}
[study]
name = "edge"
[base]
vehicle = "unicycle"
controller = "aicardi"
q0 = [-1.0, 1.0, 2.0]
t_final = 0.05
dt = 0.01
{base}
[grid]
{grid}
{rest}
"""


def study_text(top: str = "", base: str = "", grid: str = "latency = [0, 1]", rest: str = "") -> str:
    return STUDY.format(top=top, base=base, grid=grid, rest=rest)


def cli(capsys, argv: list[str]) -> tuple[int, str, str]:
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:          # argparse
        rc = exc.code if isinstance(exc.code, int) else 2
    out, err = capsys.readouterr()
    return rc, out, err


def assert_refused(rc: int, err: str, needles, *, code: int = 2) -> None:
    assert rc == code, (rc, err)
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("nh-mujoco: error:"), err
    for needle in needles:
        assert needle in err, (needle, err)


def snapshot(root: Path) -> dict[str, int]:
    """Every path under ``root`` with its size (what must not change when a command is refused)."""
    return {str(p.relative_to(root)): (p.stat().st_size if p.is_file() else -1) for p in sorted(root.rglob("*"))}


# --- saved directories the cases use (module scope: made once) -------------------------------------


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A kinematic run, a MuJoCo run without recorded states, a finished tiny sweep and a plain file."""
    import contextlib
    import io
    d = tmp_path_factory.mktemp("saved")
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["run", *UNI, "--out", str(d / "kin")]) == 0
        assert main(["run", *CAR, "--backend", "mujoco", "--out", str(d / "phys")]) == 0
        (d / "edge.toml").write_text(study_text())
        assert main(["sweep", str(d / "edge.toml"), "--out", str(d / "sweep"), "--workers", "0",
                     "--no-progress"]) == 0
    (d / "file.txt").write_text("not a directory\n")
    return d


# --- run ----------------------------------------------------------------------------------------------

# (id, flags after `run`, needles); each case also gets --out DIR (must not be created)
RUN_BAD = [
    ("vehicle-unknown", ["--vehicle", "bike", "--controller", "aicardi", "--q0=1,1,0"],
     ["'bike'", "allowed:", "unicycle"]),
    ("vehicle-empty", ["--vehicle", "", "--controller", "aicardi", "--q0=1,1,0"], ["''", "allowed:"]),
    ("controller-unknown", ["--vehicle", "unicycle", "--controller", "pid", "--q0=1,1,0"], ["'pid'", "aicardi"]),
    ("controller-wrong-vehicle", ["--vehicle", "unicycle", "--controller", "smc", "--q0=1,1,0"],
     ["'smc'", "example31"]),
    ("controller-case", ["--vehicle", "unicycle", "--controller", "AICARDI", "--q0=1,1,0"], ["'AICARDI'", "aicardi"]),
    ("missing-vehicle", ["--controller", "aicardi", "--q0=1,1,0"], ["--vehicle", "required"]),
    ("missing-controller", ["--vehicle", "unicycle", "--q0=1,1,0"], ["--controller", "required"]),
    ("missing-q0", ["--vehicle", "unicycle", "--controller", "aicardi"], ["--q0", "--q0-chained"]),
    ("q0-and-chained", [*UNI, "--q0-chained=1,1,0"], ["--q0-chained", "not allowed with"]),
    ("q0-short", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,2"],
     ["3 values", "(x, y, theta)", "(2,)"]),
    ("q0-long", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,2,3,4"], ["3 values", "(4,)"]),
    ("q0-nan", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,nan,0"], ["q0 must be finite", "nan"]),
    ("q0-inf", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,inf,0"], ["q0 must be finite", "inf"]),
    ("q0-minus-inf", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,-inf,0"], ["finite", "-inf"]),
    ("q0-letters", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,a,0"], ["--q0", "'1,a,0'"]),
    ("q0-empty", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0="], ["--q0", "''"]),
    ("q0-double-comma", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,,0"], ["--q0", "'1,,0'"]),
    ("q0-semicolons", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1;1;0"], ["--q0", "'1;1;0'"]),
    ("q0-overflow", ["--vehicle", "unicycle", "--controller", "aicardi", "--q0=1e999,0,0"], ["finite", "inf"]),
    ("q0-singular", ["--vehicle", "car", "--controller", "astolfi", "--q0=1,1,2.0,0.1"],
     ["singular set 'chained'", "|theta| < pi/2"]),
    ("q0-steering-beyond-servo", ["--vehicle", "car", "--controller", "homogeneous_tv", "--q0=0.3,0.4,0.2,1.5",
                                  "--backend", "mujoco"], ["[0.3, 0.4, 0.2, 1.5]", "steer_fl", "ctrlrange"]),
    ("q0-trailer-jackknifed", ["--vehicle", "car_trailer", "--controller", "sstsmc", "--q0=0,0,0,0,3.0"],
     ["singular set 'chained'", "cos(theta1) > 0"]),
    ("q0-chained-short", ["--vehicle", "car", "--controller", "homogeneous_tv", "--q0-chained=1,2"],
     ["4 values", "(2,)"]),
    ("q0-chained-nan", ["--vehicle", "car", "--controller", "homogeneous_tv", "--q0-chained=nan,0,0,0"],
     ["finite", "nan"]),
    ("q0-chained-letters", ["--vehicle", "car", "--controller", "homogeneous_tv", "--q0-chained=x"],
     ["--q0-chained", "'x'"]),
    ("dt-zero", [*UNI, "--dt", "0"], ["dt must be > 0", "0.0"]),
    ("dt-negative", [*UNI, "--dt", "-0.01"], ["dt must be > 0", "-0.01"]),
    ("dt-nan", [*UNI, "--dt", "nan"], ["dt", "nan"]),
    ("dt-inf", [*UNI, "--dt", "inf"], ["dt", "inf"]),
    ("dt-letters", [*UNI, "--dt", "fast"], ["--dt must be a number", "'fast'"]),
    ("dt-above-horizon", [*UNI, "--dt", "1"], ["dt", "t_final"]),
    ("t-final-zero", [*UNI, "--t-final", "0"], ["t_final must be > 0", "0.0"]),
    ("t-final-negative", [*UNI, "--t-final", "-3"], ["t_final must be > 0", "-3.0"]),
    ("t-final-nan", [*UNI, "--t-final", "nan"], ["t_final", "nan"]),
    ("t-final-inf", [*UNI, "--t-final", "inf"], ["t_final", "inf"]),
    ("t-final-letters", [*UNI, "--t-final", "ten"], ["--t-final must be a number", "'ten'"]),
    ("t-final-beyond-cap", [*UNI, "--t-final", "1e300"], ["t_final", "1e+07"]),
    ("t-final-long-needs-flag", [*UNI, "--t-final", "1e5"], ["1e+07 control periods", "--allow-long"]),
    ("substeps-zero", [*UNI, "--substeps", "0"], ["substeps", "0"]),
    ("substeps-negative", [*UNI, "--substeps", "-2"], ["substeps", "-2"]),
    ("substeps-fraction", [*UNI, "--substeps", "1.5"], ["--substeps must be an integer", "'1.5'"]),
    ("substeps-letters", [*UNI, "--substeps", "four"], ["--substeps", "'four'"]),
    ("substeps-nan", [*UNI, "--substeps", "nan"], ["--substeps", "'nan'"]),
    ("tol-zero", [*UNI, "--tol", "0"], ["tol", "0"]),
    ("tol-negative", [*UNI, "--tol", "-1"], ["tol", "-1"]),
    ("tol-nan", [*UNI, "--tol", "nan"], ["tol", "nan"]),
    ("tol-letters", [*UNI, "--tol", "small"], ["--tol must be a number", "'small'"]),
    ("mode-unknown", [*UNI, "--mode", "discrete"], ["'discrete'", "continuous", "sampled"]),
    ("backend-unknown", [*UNI, "--backend", "gazebo"], ["unknown backend 'gazebo'", "kinematic, mujoco"]),
    ("backend-empty", [*UNI, "--backend", ""], ["backend ''", "kinematic, mujoco"]),
    ("set-unknown", [*UNI, "--set", "gain=2"], ["'gain'", "allowed:", "gamma"]),
    ("set-not-number", [*UNI, "--set", "gamma=fast"], ["'gamma'", "must be a number", "'fast'"]),
    ("set-no-equals", [*UNI, "--set", "gamma"], ["--set takes name=value", "'gamma'"]),
    ("set-no-name", [*UNI, "--set", "=3"], ["''", "allowed:"]),
    ("set-empty-value", [*UNI, "--set", "gamma="], ["'gamma'", "''"]),
    ("set-nan", [*UNI, "--set", "gamma=nan"], ["gamma", "nan"]),
    ("set-inf", [*UNI, "--set", "gamma=inf"], ["gamma", "inf"]),
    ("set-twice-dt", [*UNI, "--dt", "0.01", "--set", "dt=0"], ["--dt and --set dt=", "give it once"]),
    ("set-physics-key-kinematic", [*UNI, "--set", "latency=1"], ["'latency'", "allowed:"]),
    ("set-mode-unknown", [*UNI, "--set", "mode=fast"], ["'fast'", "sampled"]),
    ("set-substeps-fraction", [*UNI, "--set", "substeps=2.5"], ["substeps", "2.5"]),
    ("friction-kinematic", [*UNI, "--friction", "0.5"], ["need --backend mujoco"]),
    ("noise-kinematic", [*UNI, "--noise", "x=0.1"], ["need --backend mujoco"]),
    ("record-states-kinematic", [*UNI, "--record-states"], ["--record-states needs --backend mujoco"]),
    ("video-on-plant", ["--vehicle", "example31", "--controller", "smc", "--q0=1,1", "--t-final", "0.05", "--video"],
     ["--video needs a vehicle with a MuJoCo model", "'example31'"]),
    ("video-not-mp4", [*UNI, "--video", "clip.avi"], ["'clip.avi'", ".mp4"]),
    ("video-width-odd", [*UNI, "--video", "--width", "641"], ["width must be even", "641"]),
    ("video-width-zero", [*UNI, "--video", "--width", "0"], ["width", "0"]),
    ("video-width-huge", [*UNI, "--video", "--width", "4000"], ["4000x480", "1280x720"]),
    ("video-height-letters", [*UNI, "--video", "--height", "tall"], ["--height", "'tall'"]),
    ("video-fps-zero", [*UNI, "--video", "--fps", "0"], ["fps", "0"]),
    ("video-fps-huge", [*UNI, "--video", "--fps", "1000"], ["fps must be in [1, 240]", "1000"]),
    ("video-speed-negative", [*UNI, "--video", "--speed", "-1"], ["speed", "-1"]),
    ("video-camera-unknown", [*UNI, "--video", "--camera", "drone"], ["'drone'", "overhead", "tracking"]),
    ("run-id-without-config", [*UNI, "--run-id", "abc"], ["--run-id needs --config"]),
    ("unknown-flag", [*UNI, "--bogus", "1"], ["unrecognized arguments", "--bogus"]),
]

# MuJoCo backend: flags after `run CAR --backend mujoco`
PHYS_BAD = [
    ("friction-negative", ["--friction", "-0.1"], ["friction must be a finite number >= 0", "-0.1"]),
    ("friction-nan", ["--friction", "nan"], ["friction", "nan"]),
    ("friction-letters", ["--friction", "ice"], ["--friction must be a number", "'ice'"]),
    ("dt-not-multiple", ["--dt", "0.015", "--t-final", "0.03"], ["0.015", "integer multiple of the physics timestep"]),
    ("set-unknown", ["--set", "wheel_kvv=3"], ["'wheel_kvv'", "allowed:", "wheel_kv"]),
    ("speed-negative", ["--set", "speed=-1"], ["speed", "-1"]),
    ("speed-nan", ["--set", "speed=nan"], ["speed", "nan"]),
    ("acceleration-zero", ["--set", "acceleration=0"], ["acceleration", "0"]),
    ("steer-rate-letters", ["--set", "steer_rate=quick"], ["steer_rate", "'quick'"]),
    ("latency-negative", ["--set", "latency=-1"], ["latency", "-1"]),
    ("latency-fraction", ["--set", "latency=1.5"], ["latency", "integer", "1.5"]),
    ("latency-letters", ["--set", "latency=two"], ["latency", "'two'"]),
    ("latency-true", ["--set", "latency=true"], ["latency", "'true'"]),
    ("latency-huge", ["--set", "latency=1000000000000"], ["latency", "1000000000000", "at most"]),
    ("latency-beyond-horizon", ["--set", "latency=100"], ["latency", "100", "at most the run's 5"]),
    ("latency-beyond-cap", ["--set", "latency=20000", "--t-final", "1000", "--dt", "0.01"],
     ["latency (20000 control periods) must be at most 10000"]),
    ("seed-fraction", ["--set", "seed=1.5"], ["seed", "1.5"]),
    ("seed-negative", ["--set", "seed=-1"], ["seed", "-1", ">= 0"]),
    ("seed-huge", ["--set", f"seed={2**70}"], ["seed", str(2**70)]),
    ("timestep-zero", ["--set", "timestep=0"], ["timestep must be > 0", "0.0"]),
    ("timestep-negative", ["--set", "timestep=-0.001"], ["timestep", "-0.001"]),
    ("timestep-not-divisor", ["--set", "timestep=0.003"], ["0.003", "integer multiple"]),
    ("integrator-unknown", ["--set", "integrator=verlet"], ["'verlet'", "implicitfast", "rk4"]),
    ("engine-unknown", ["--set", "engine=gpu"], ["'gpu'", "batch", "loop"]),
    ("threads-negative", ["--set", "threads=-1"], ["threads", "-1"]),
    ("solref-letters", ["--set", "solref=a,b"], ["'solref'", "'a,b'"]),
    ("solref-three", ["--set", "solref=0.02,1,3"], ["solref", "2"]),
    ("solref-too-stiff", ["--set", "solref=0.001,1"], ["solref", "0.001"]),
    ("solref-sinks", ["--set", "solref=1e9,1e9"], ["solref", "(1e+09, 1e+09)", "<= 0.1 s", "sink"]),
    ("solref-soft-damping", ["--set", "solref=0.02,50"], ["solref", "(0.02, 50)", "<= 0.1 s"]),
    ("settle-negative", ["--set", "settle_time=-1"], ["settle_time", "-1"]),
    ("settle-nan", ["--set", "settle_time=nan"], ["settle_time", "nan"]),
    ("settle-huge", ["--set", "settle_time=1e9"], ["settle_time", "1e+09", "at most"]),
    ("noise-unknown-state", ["--noise", "psi=0.1"], ["'psi'", "phi", "theta"]),
    ("noise-negative", ["--noise", "x=-1"], ["noise", "-1"]),
    ("noise-nan", ["--noise", "x=nan"], ["noise", "nan"]),
    ("noise-letters", ["--noise", "x=loud"], ["--noise x must be a number", "'loud'"]),
    ("noise-no-equals", ["--noise", "x"], ["--noise takes name=value", "'x'"]),
    ("true-length-zero", ["--set", "true_l=0"], ["true_l", "0"]),
    ("true-length-negative", ["--set", "true_l=-1"], ["true_l", "-1"]),
    ("lag-compensation-word", ["--set", "lag_compensation=maybe"], ["lag_compensation", "'maybe'", "true/false"]),
    ("integrate-from-unknown", ["--set", "integrate_from=future"], ["'future'", "commanded"]),
    ("chassis-mass-negative", ["--set", "chassis_mass=-1"], ["chassis_mass", "-1"]),
    ("payload-negative", ["--set", "payload=-5"], ["payload", "-5"]),
    ("chassis-com-two", ["--set", "chassis_com=0,0"], ["chassis_com", "3"]),
    ("wheel-kv-zero", ["--set", "wheel_kv=0"], ["wheel_kv", "0"]),
    ("command-timeout-negative", ["--set", "command_timeout=-1"], ["command_timeout", "-1"]),
]

COMPARE_BAD = [
    ("friction-negative", [*CAR, "--friction", "-1"], ["friction must be a finite number >= 0", "-1.0"]),
    ("missing-q0", ["--vehicle", "car", "--controller", "homogeneous_tv"], ["--q0"]),
    ("plant-without-model", ["--vehicle", "example31", "--controller", "smc", "--q0=1,1", "--t-final", "0.05"],
     ["example31"]),
    ("backend-flag", [*CAR, "--backend", "kinematic"], ["unrecognized arguments", "--backend"]),
    ("dt-not-multiple", [*CAR, "--dt", "0.015", "--t-final", "0.03"], ["0.015", "integer multiple"]),
    ("controller-unknown", ["--vehicle", "car", "--controller", "lqr", "--q0=0,0,0,0"], ["'lqr'", "homogeneous_tv"]),
    ("latency-huge", [*CAR, "--set", "latency=99999999999"], ["latency", "99999999999", "at most"]),
    ("video-width-odd", [*CAR, "--video", "--width", "3"], ["width must be even", "3"]),
    ("video-camera-unknown", [*CAR, "--video", "--camera", "side"], ["'side'", "overhead"]),
    ("t-final-long-needs-flag", [*CAR, "--t-final", "2e4"], ["control periods", "--allow-long"]),
    ("noise-flag", [*CAR, "--noise", "z=1"], ["unrecognized arguments", "--noise"]),
    ("set-unknown", [*CAR, "--set", "wheelbase=1"], ["'wheelbase'", "allowed:"]),
]


def _argv(cmd: str, flags: list[str], out: Path) -> list[str]:
    return [cmd, *flags, "--out", str(out)]


@pytest.mark.parametrize("flags, needles", [c[1:] for c in RUN_BAD], ids=[c[0] for c in RUN_BAD])
def test_run_refuses(tmp_path, capsys, flags, needles):
    rc, _, err = cli(capsys, _argv("run", flags, tmp_path / "out"))
    assert_refused(rc, err, needles)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flags, needles", [c[1:] for c in PHYS_BAD], ids=[c[0] for c in PHYS_BAD])
def test_run_mujoco_refuses(tmp_path, capsys, flags, needles):
    rc, _, err = cli(capsys, _argv("run", [*CAR, "--backend", "mujoco", *flags], tmp_path / "out"))
    assert_refused(rc, err, needles)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flags, needles", [c[1:] for c in COMPARE_BAD], ids=[c[0] for c in COMPARE_BAD])
def test_compare_refuses(tmp_path, capsys, flags, needles):
    rc, _, err = cli(capsys, _argv("compare", flags, tmp_path / "out"))
    assert_refused(rc, err, needles)
    assert list(tmp_path.iterdir()) == []


# --- output locations: every command (run, compare, render, sweep, sweep-report) -------------------


def _out_cases(tmp: Path, saved: Path) -> dict[str, tuple[list[str], list[str]]]:
    """{id: (argv, needles)} of refused output locations (and unreadable inputs)."""
    blocker = tmp / "blocker"
    blocker.write_text("x")
    full = tmp / "full"
    full.mkdir()
    (full / "keep").write_text("x")
    long = tmp / LONG
    (tmp / "exists.mp4").write_bytes(b"")
    study = saved / "edge.toml"
    return {
        "run-out-too-long": (["run", *UNI, "--out", long], [LONG[:20], "too long"]),
        "run-out-too-long-nested": (["run", *UNI, "--out", long / "x"], [LONG[:20], "too long"]),
        "run-out-is-file": (["run", *UNI, "--out", blocker], ["exists and is not a directory"]),
        "run-out-under-file": (["run", *UNI, "--out", blocker / "sub"], ["cannot be written", str(blocker)]),
        "run-out-not-empty": (["run", *UNI, "--out", full], ["exists and is not empty", "--force"]),
        "run-video-too-long": (["run", *UNI, "--out", tmp / "o", "--video", tmp / f"{LONG}.mp4"], ["too long"]),
        "compare-out-too-long": (["compare", *CAR, "--out", long], [LONG[:20], "too long"]),
        "compare-out-is-file": (["compare", *CAR, "--out", blocker], ["exists and is not a directory"]),
        "compare-out-not-empty": (["compare", *CAR, "--out", full], ["exists and is not empty"]),
        "render-out-too-long": (["render", saved / "kin", "--out", tmp / f"{LONG}.mp4"], [LONG[:20], "too long"]),
        "render-dir-too-long": (["render", long], [LONG[:20], "too long"]),
        "render-out-under-file": (["render", saved / "kin", "--out", blocker / "v.mp4"], ["cannot be written"]),
        "render-out-not-mp4": (["render", saved / "kin", "--out", tmp / "v.gif"], ["'", "v.gif", ".mp4"]),
        "render-out-exists": (["render", saved / "kin", "--out", tmp / "exists.mp4"], ["exists", "--force"]),
        "sweep-out-too-long": (["sweep", study, "--out", long, "--workers", "0"], [LONG[:20], "too long"]),
        "sweep-out-is-file": (["sweep", study, "--out", blocker, "--workers", "0"], ["exists and is not a directory"]),
        "sweep-out-not-empty": (["sweep", study, "--out", full, "--workers", "0"], ["is not empty", "study.json"]),
        "sweep-out-under-file": (["sweep", study, "--out", blocker / "r", "--workers", "0"], ["cannot be written"]),
        "report-out-too-long": (["sweep-report", saved / "sweep", "--out", long], [LONG[:20], "too long"]),
        "report-results-too-long": (["sweep-report", long, "--out", tmp / "r"], [LONG[:20], "too long"]),
        "report-out-not-empty": (["sweep-report", saved / "sweep", "--out", full], ["exists and is not empty"]),
        "report-out-is-file": (["sweep-report", saved / "sweep", "--out", blocker], ["not a directory"]),
        "report-out-inside-results": (["sweep-report", saved / "sweep", "--out", saved / "sweep" / "rep"],
                                      ["inside the results"]),
        "report-out-is-results": (["sweep-report", saved / "sweep", "--out", saved / "sweep", "--force"],
                                  ["would replace"]),
    }


OUT_IDS = [
    "run-out-too-long", "run-out-too-long-nested", "run-out-is-file", "run-out-under-file", "run-out-not-empty",
    "run-video-too-long", "compare-out-too-long", "compare-out-is-file", "compare-out-not-empty",
    "render-out-too-long", "render-dir-too-long", "render-out-under-file", "render-out-not-mp4",
    "render-out-exists", "sweep-out-too-long", "sweep-out-is-file", "sweep-out-not-empty", "sweep-out-under-file",
    "report-out-too-long", "report-results-too-long", "report-out-not-empty", "report-out-is-file",
    "report-out-inside-results", "report-out-is-results"]


@pytest.mark.parametrize("case", OUT_IDS)
def test_output_locations_refused(tmp_path, capsys, saved, case):
    argv, needles = _out_cases(tmp_path, saved)[case]
    before, before_saved = snapshot(tmp_path), snapshot(saved)
    rc, _, err = cli(capsys, argv)
    assert_refused(rc, err, needles)
    assert snapshot(tmp_path) == before and snapshot(saved) == before_saved


# --- render -------------------------------------------------------------------------------------------


def _render_dirs(tmp: Path, saved: Path) -> dict[str, Path]:
    empty = tmp / "empty"
    empty.mkdir()
    bad_json = tmp / "bad_json"
    bad_json.mkdir()
    (bad_json / "run.json").write_text("{not json")
    no_traj = tmp / "no_traj"
    no_traj.mkdir()
    (no_traj / "run.json").write_text((saved / "kin" / "run.json").read_text())
    bad_states = tmp / "bad_states"
    bad_states.mkdir()
    for f in (saved / "phys").iterdir():
        (bad_states / f.name).write_bytes(f.read_bytes())
    (bad_states / "states.npz").write_bytes(b"PK\x03\x04 truncated")
    bad_csv = tmp / "bad_csv"
    bad_csv.mkdir()
    for f in (saved / "kin").iterdir():
        (bad_csv / f.name).write_bytes(f.read_bytes())
    (bad_csv / "trajectory.csv").write_text("t,x\n0,1\n")
    return {"empty": empty, "bad_json": bad_json, "no_traj": no_traj, "bad_states": bad_states, "bad_csv": bad_csv}


RENDER_BAD = [
    ("dir-missing", lambda t, s, d: [t / "nope"], ["'", "nope", "does not exist"]),
    ("dir-is-file", lambda t, s, d: [s / "file.txt"], ["file.txt"]),
    ("dir-empty", lambda t, s, d: [d["empty"]], ["not an nh-mujoco run directory", "run.json"]),
    ("run-json-corrupt", lambda t, s, d: [d["bad_json"]], ["run.json"]),
    ("trajectory-missing", lambda t, s, d: [d["no_traj"]], ["trajectory.csv"]),
    ("trajectory-columns", lambda t, s, d: [d["bad_csv"]], ["trajectory.csv"]),
    ("physics-without-states", lambda t, s, d: [s / "phys"], ["states.npz", "--record-states"]),
    ("states-corrupt", lambda t, s, d: [d["bad_states"]], ["states.npz"]),
    ("width-odd", lambda t, s, d: [s / "kin", "--width", "33"], ["width must be even", "33"]),
    ("width-zero", lambda t, s, d: [s / "kin", "--width", "0"], ["width", "0"]),
    ("width-fraction", lambda t, s, d: [s / "kin", "--width", "64.5"], ["--width must be an integer", "'64.5'"]),
    ("height-huge", lambda t, s, d: [s / "kin", "--height", "10000"], ["640x10000", "1280x720"]),
    ("size-tiny", lambda t, s, d: [s / "kin", "--width", "8", "--height", "8"], ["8x8", "16x16"]),
    ("fps-zero", lambda t, s, d: [s / "kin", "--fps", "0"], ["fps", "0"]),
    ("fps-huge", lambda t, s, d: [s / "kin", "--fps", "1e6"], ["fps must be in [1, 240]"]),
    ("fps-letters", lambda t, s, d: [s / "kin", "--fps", "smooth"], ["--fps must be a number", "'smooth'"]),
    ("speed-zero", lambda t, s, d: [s / "kin", "--speed", "0"], ["speed", "0"]),
    ("speed-nan", lambda t, s, d: [s / "kin", "--speed", "nan"], ["speed", "nan"]),
    ("camera-unknown", lambda t, s, d: [s / "kin", "--camera", "fpv"], ["'fpv'", "overhead", "tracking"]),
    ("no-run-dir", lambda t, s, d: [], ["RUN_DIR", "required"]),
]


@pytest.mark.parametrize("make, needles", [c[1:] for c in RENDER_BAD], ids=[c[0] for c in RENDER_BAD])
def test_render_refuses(tmp_path, capsys, saved, make, needles):
    dirs = _render_dirs(tmp_path, saved)
    before, before_saved = snapshot(tmp_path), snapshot(saved)
    rc, _, err = cli(capsys, ["render", *make(tmp_path, saved, dirs)])
    assert_refused(rc, err, needles)
    assert snapshot(tmp_path) == before and snapshot(saved) == before_saved


# --- replaying a recorded run (--config) ------------------------------------------------------------


CONFIG_BAD = [
    ("config-missing", lambda t, s: ["--config", t / "nope.json"], ["no recorded run", "nope.json"]),
    ("config-not-json", lambda t, s: ["--config", _text(t, "x.json", "{oops")], ["cannot read the recorded run"]),
    ("config-json-list", lambda t, s: ["--config", _text(t, "l.json", "[1, 2]")], ["not a run.json", "format"]),
    ("config-format-9", lambda t, s: ["--config", _text(t, "f.json", '{"format": 9}')], ["format 9", "readable: 1, 2"]),
    ("config-no-config", lambda t, s: ["--config", _text(t, "n.json", '{"format": 2, "config": {}}')],
     ["not a run config record"]),
    ("config-with-vehicle", lambda t, s: ["--config", s / "kin", "--vehicle", "car"], ["--vehicle cannot be given"]),
    ("config-plain-dir", lambda t, s: ["--config", t], ["not a run or comparison directory", "--run-id"]),
    ("config-run-id-on-run", lambda t, s: ["--config", s / "kin", "--run-id", "x"], ["--run-id selects a row"]),
    ("config-sweep-unknown-id", lambda t, s: ["--config", s / "sweep", "--run-id", "deadbeef"],
     ["no run 'deadbeef'", "rows"]),
    ("config-set-bad", lambda t, s: ["--config", s / "kin", "--set", "gamma=-inf"], ["gamma", "inf"]),
    ("config-sweep-truncated-part", lambda t, s: ["--config", _truncated(t, s), "--run-id", "x"],
     ["part file", "cannot be read", "--resume"]),
    ("config-too-long", lambda t, s: ["--config", t / LONG], [LONG[:20], "too long"]),
    ("config-set-unknown", lambda t, s: ["--config", s / "kin", "--set", "nope=1"], ["'nope'", "allowed:"]),
]


def _text(d: Path, name: str, text: str) -> Path:
    p = d / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("make, needles", [c[1:] for c in CONFIG_BAD], ids=[c[0] for c in CONFIG_BAD])
def test_replay_refuses(tmp_path, capsys, saved, make, needles):
    flags = make(tmp_path, saved)
    before = snapshot(tmp_path)
    rc, _, err = cli(capsys, ["run", *flags, "--out", tmp_path / "out"])
    assert_refused(rc, err, needles)
    assert snapshot(tmp_path) == before


# --- list ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("argv, needles", [
    (["list", "--bogus"], ["unrecognized arguments", "--bogus"]),
    (["list", "extra"], ["unrecognized arguments", "extra"]),
    (["lst"], ["invalid choice: 'lst'", "list"]),
    ([], ["required", "command"]),
], ids=["list-unknown-flag", "list-extra-argument", "command-unknown", "command-missing"])
def test_list_and_commands_refuse(capsys, argv, needles):
    rc, _, err = cli(capsys, argv)
    assert_refused(rc, err, needles)


def test_list_json_into_a_closed_pipe():
    """``nh-mujoco list --json | head -c 100``: no BrokenPipeError traceback."""
    code = "import sys; from nh_mujoco.cli import main; sys.exit(main(['list', '--json']))"
    for _ in range(3):      # intermittent before: the pipe may close before or after the first write
        p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})
        assert p.stdout is not None and p.stderr is not None
        p.stdout.read(100)
        p.stdout.close()
        err = p.stderr.read().decode()
        p.wait(timeout=60)
        assert "Traceback" not in err and "BrokenPipe" not in err, err
        assert p.returncode in (0, 1, 141), (p.returncode, err)


# --- sweep: study files ---------------------------------------------------------------------------


SWEEP_STUDY_BAD = [
    ("toml-invalid", "[study\nname = 'x'", ["study.toml", "not valid TOML"]),
    ("empty-file", "", ["vehicle"]),
    ("top-level-unknown", study_text(top="runs = 3"), ["'runs'", "allowed:"]),
    ("table-unknown", study_text(rest="[grdi]\nfriction = [1.0]"), ["'grdi'", "grid", "sample"]),
    ("grid-key-unknown", study_text(grid="fricton = [0.1, 1.0]"), ["'fricton'", "friction"]),
    ("grid-friction-negative", study_text(grid="friction = [-0.1, 1.0]"), ["friction=-0.1", ">= 0"]),
    ("grid-latency-fraction", study_text(grid="latency = [0.5, 1]"), ["latency", "integer"]),
    ("grid-latency-true", study_text(grid="latency = [true, 1]"), ["latency", "True"]),
    ("grid-latency-huge", study_text(grid="latency = [0, 1000000000000]"), ["latency", "1000000000000", "at most"]),
    ("grid-duplicate", study_text(grid="latency = [1, 1]"), ["latency", "twice"]),
    ("grid-empty-list", study_text(grid="latency = []"), ["latency"]),
    ("grid-not-list", study_text(grid="latency = 2"), ["latency", "list"]),
    ("grid-noise-state", study_text(grid="noise.psi = [0.1]"), ["'noise.psi'", "noise.theta"]),
    ("base-seed-true", study_text(base="seed = true"), ["seed", "True"]),
    ("base-seed-negative", study_text(base="seed = -1"), ["seed", "-1"]),
    ("base-friction-and-grid", study_text(base="friction = 0.5", grid="friction = [0.2, 1.0]"),
     ["'friction'", "[base]", "[grid]"]),
    ("base-engine", study_text(base="engine = 'batch'"), ["'engine'", "executor"]),
    ("base-mode", study_text(base="mode = 'continuous'"), ["'mode'", "sampled"]),
    ("base-backend", study_text(base="backend = 'kinematic'"), ["'backend'", "mujoco"]),
    ("base-dt-not-multiple", study_text(base="").replace("dt = 0.01", "dt = 0.003"), ["dt", "multiple"]),
    ("base-t-final-long", study_text().replace("t_final = 0.05", "t_final = 1e5"), ["control periods"]),
    ("vehicle-plant", study_text().replace('"unicycle"', '"example31"').replace('"aicardi"', '"smc"'),
     ["example31", "no MuJoCo model"]),
    ("controller-wrong-vehicle", study_text().replace('"aicardi"', '"homogeneous_tv"'), ["homogeneous_tv", "unicycle"]),
    ("q0-short", study_text().replace("[-1.0, 1.0, 2.0]", "[-1.0, 1.0]"), ["q0", "3 values"]),
    ("gain-pair-half", study_text(base="goal_tolerance = 1e-3"), ["goal_tolerance", "heading_tolerance"]),
    ("seeds-true", study_text(top="seeds = [true]"), ["seeds", "True"]),
    ("seeds-count-zero", study_text(top="seeds = {count = 0}"), ["seeds count", "0"]),
    ("seeds-after-table", study_text(grid="latency = [0, 1]\nseeds = [0, 1]"), ["'seeds' is a top-level key"]),
    ("sample-dist-unknown", study_text(rest="[sample]\nn = 2\nwheel_kv = {dist = 'gauss', mean = 1, std = 1}"),
     ["'gauss'", "uniform"]),
    ("sample-high-missing", study_text(rest="[sample]\nn = 2\nwheel_kv = {dist = 'uniform', low = 1}"),
     ["wheel_kv", "'high' missing"]),
    ("sample-n-zero", study_text(rest="[sample]\nn = 0\nwheel_kv = {dist = 'uniform', low = 1, high = 2}"),
     ["n", "0"]),
    ("zip-unequal", study_text(rest="[[zip]]\nnoise.x = [0.0, 0.1]\nnoise.y = [0.0]"), ["zip", "length"]),
    ("initial-coords", study_text().replace("q0 = [-1.0, 1.0, 2.0]\n", "")
     + "\n[initial]\ncoords = 'polar'\npoints = [[1.0, 1.0, 0.0]]\n", ["'polar'", "chained", "physical"]),
    ("study-name", study_text().replace('name = "edge"', 'name = "a b"'), ["name", "'a b'"]),
    ("report-heatmap-one", study_text(rest="[report]\nheatmap = ['latency']"), ["heatmap", "two axis names"]),
    ("report-heatmap-unknown", study_text(rest="[report]\nheatmap = ['latency', 'friction']"),
     ["'friction'", "latency"]),
    ("report-heatmap-seed", study_text(top="seeds = [0, 1]", grid="latency = [0, 1]\nfriction = [0.5, 1.0]",
                                       rest="[report]\nheatmap = ['latency', 'seed']"), ["'seed'", "friction"]),
    ("report-heatmap-twice", study_text(grid="latency = [0, 1]\nfriction = [0.5, 1.0]",
                                        rest="[report]\nheatmap = ['latency', 'latency']"), ["heatmap", "different"]),
    ("report-heatmap-one-level", study_text(grid="latency = [0, 1]\nfriction = [0.5]",
                                            rest="[report]\nheatmap = ['latency', 'friction']"), ["'friction'"]),
    ("report-heatmap-case-one", study_text(rest="[report]\nheatmap = ['latency', 'case']"), ["'case'", "latency"]),
    ("report-threshold-zero", study_text(rest="[report]\nthreshold = 0"), ["threshold", "(0, 1]", "0"]),
    ("report-threshold-big", study_text(rest="[report]\nthreshold = 1.5"), ["threshold", "1.5"]),
    ("report-bins-one", study_text(rest="[report]\nbins = 1"), ["bins", ">= 2", "1"]),
    ("report-bins-true", study_text(rest="[report]\nbins = true"), ["bins", "True"]),
    ("report-key-unknown", study_text(rest="[report]\ncolour = 'red'"), ["'colour'", "heatmap"]),
]


@pytest.mark.parametrize("text, needles", [c[1:] for c in SWEEP_STUDY_BAD], ids=[c[0] for c in SWEEP_STUDY_BAD])
def test_sweep_refuses_study(tmp_path, capsys, text, needles):
    study = _text(tmp_path, "study.toml", text)
    rc, _, err = cli(capsys, ["sweep", study, "--out", tmp_path / "res", "--workers", "0", "--no-progress"])
    assert_refused(rc, err, needles)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.toml"]


SWEEP_FLAGS_BAD = [
    ("study-missing", lambda t, s: ["sweep", t / "nope.toml", "--out", t / "res"], ["nope.toml", "not found"]),
    ("study-too-long", lambda t, s: ["sweep", t / f"{LONG}.toml", "--out", t / "res"], ["study file", LONG[:20]]),
    ("study-is-dir", lambda t, s: ["sweep", s, "--out", t / "res"], ["saved", "Is a directory"]),
    ("workers-negative", lambda t, s: ["sweep", s / "edge.toml", "--out", t / "res", "--workers", "-1"],
     ["--workers must be an integer >= 0", "'-1'"]),
    ("workers-letters", lambda t, s: ["sweep", s / "edge.toml", "--out", t / "res", "--workers", "two"],
     ["--workers", "'two'"]),
    ("workers-fraction", lambda t, s: ["sweep", s / "edge.toml", "--out", t / "res", "--workers", "1.5"],
     ["--workers", "'1.5'"]),
    ("chunk-size-zero", lambda t, s: ["sweep", s / "edge.toml", "--out", t / "res", "--chunk-size", "0"],
     ["--chunk-size must be an integer >= 1", "'0'"]),
    ("max-runs-zero", lambda t, s: ["sweep", s / "edge.toml", "--out", t / "res", "--max-runs", "0"],
     ["--max-runs", "'0'"]),
    ("workers-and-scheduler", lambda t, s: ["sweep", s / "edge.toml", "--out", t / "res", "--workers", "1",
                                            "--scheduler", "tcp://x:1"], ["not both"]),
    ("scheduler-empty", lambda t, s: ["sweep", s / "edge.toml", "--out", t / "res", "--scheduler", " "],
     ["--scheduler needs an address"]),
    ("results-without-resume", lambda t, s: ["sweep", s / "edge.toml", "--out", s / "sweep"],
     ["already holds results", "--resume"]),
    ("resume-other-study", lambda t, s: ["sweep", _text(t, "other.toml", study_text(grid="latency = [3, 4]")),
                                         "--out", s / "sweep", "--resume", "--workers", "0"],
     ["different study expansion", "--resume"]),
    ("no-out", lambda t, s: ["sweep", s / "edge.toml"], ["--out", "required"]),
]


@pytest.mark.parametrize("make, needles", [c[1:] for c in SWEEP_FLAGS_BAD], ids=[c[0] for c in SWEEP_FLAGS_BAD])
def test_sweep_refuses_flags(tmp_path, capsys, saved, make, needles):
    argv = make(tmp_path, saved)
    before, before_saved = snapshot(tmp_path), snapshot(saved)
    rc, _, err = cli(capsys, [*argv, "--no-progress"])
    assert_refused(rc, err, needles)
    assert snapshot(tmp_path) == before and snapshot(saved) == before_saved


# --- sweep-report ---------------------------------------------------------------------------------


def _copy(src: Path, dst: Path) -> Path:
    import shutil
    shutil.copytree(src, dst)
    return dst


def _truncated(t: Path, s: Path) -> Path:
    d = _copy(s / "sweep", t / "trunc")
    part = store.ResultStore(d).part_files()[-1]
    part.write_bytes(part.read_bytes()[: part.stat().st_size // 2])
    return d


def _foreign(t: Path, s: Path) -> Path:
    d = _copy(s / "sweep", t / "foreign")
    pq.write_table(pa.table({"x": [1, 2]}), d / "parts" / "part-99999999999999999999-1-000000.parquet")
    return d


def _not_parquet(t: Path, s: Path) -> Path:
    d = _copy(s / "sweep", t / "junk")
    (d / "parts" / "part-99999999999999999999-1-000001.parquet").write_text("hello")
    return d


def _no_rows(t: Path, s: Path) -> Path:
    d = t / "norows"
    d.mkdir()
    (d / "study.json").write_text((s / "sweep" / "study.json").read_text())
    return d


def _bad_study_json(t: Path, s: Path) -> Path:
    d = _copy(s / "sweep", t / "badjson")
    (d / "study.json").write_text("{")
    return d


REPORT_BAD = [
    ("results-missing", lambda t, s: [t / "nope"], ["nope", "not found"]),
    ("results-not-sweep", lambda t, s: [s / "kin"], ["no study.json", "not the --out of a sweep"]),
    ("results-is-file", lambda t, s: [s / "file.txt"], ["file.txt"]),
    ("study-json-corrupt", lambda t, s: [_bad_study_json(t, s)], ["study.json", "cannot be read"]),
    ("no-rows", lambda t, s: [_no_rows(t, s)], ["holds no rows yet"]),
    ("part-truncated", lambda t, s: [_truncated(t, s)], ["part-", "cannot be read", "--resume"]),
    ("part-foreign", lambda t, s: [_foreign(t, s)], ["part-99999999999999999999-1-000000.parquet", "run_id"]),
    ("part-not-parquet", lambda t, s: [_not_parquet(t, s)], ["part-99999999999999999999-1-000001.parquet"]),
    ("heatmap-one", lambda t, s: [s / "sweep", "--heatmap", "latency"], ["--heatmap takes two axis names"]),
    ("heatmap-unknown", lambda t, s: [s / "sweep", "--heatmap", "latency,friction"], ["'friction'", "latency"]),
    ("heatmap-twice", lambda t, s: [s / "sweep", "--heatmap", "latency,latency"], ["two different axes"]),
    ("heatmap-empty", lambda t, s: [s / "sweep", "--heatmap", ","], ["--heatmap takes two axis names"]),
    ("threshold-zero", lambda t, s: [s / "sweep", "--threshold", "0"], ["--threshold must be in (0, 1]"]),
    ("threshold-big", lambda t, s: [s / "sweep", "--threshold", "2"], ["--threshold must be in (0, 1]", "2"]),
    ("threshold-nan", lambda t, s: [s / "sweep", "--threshold", "nan"], ["--threshold", "nan"]),
    ("threshold-letters", lambda t, s: [s / "sweep", "--threshold", "half"], ["--threshold must be a number"]),
    ("bins-one", lambda t, s: [s / "sweep", "--bins", "1"], ["--bins must be an integer >= 2", "'1'"]),
    ("bins-letters", lambda t, s: [s / "sweep", "--bins", "six"], ["--bins", "'six'"]),
]


@pytest.mark.parametrize("make, needles", [c[1:] for c in REPORT_BAD], ids=[c[0] for c in REPORT_BAD])
def test_sweep_report_refuses(tmp_path, capsys, saved, make, needles):
    args = make(tmp_path, saved)
    before, before_saved = snapshot(tmp_path), snapshot(saved)
    rc, _, err = cli(capsys, ["sweep-report", *args, "--out", tmp_path / "report"])
    assert_refused(rc, err, needles)
    assert snapshot(tmp_path) == before and snapshot(saved) == before_saved


# --- the Python API -----------------------------------------------------------------------------------


def _car(**kw):
    return nh_mujoco.RunConfig.build("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.5], backend="mujoco",
                                     t_final=0.05, **kw)


API_BAD = [
    ("vehicle-unknown", lambda: nh_mujoco.simulate("bike", "aicardi", q0=[1, 1, 0]), ["'bike'", "unicycle"]),
    ("vehicle-none", lambda: nh_mujoco.simulate(None, "aicardi", q0=[1, 1, 0]), ["None", "unicycle"]),
    ("controller-missing", lambda: nh_mujoco.simulate("unicycle", q0=[1, 1, 0]), ["vehicle and a controller"]),
    ("controller-list", lambda: nh_mujoco.simulate("unicycle", ["aicardi"], q0=[1, 1, 0]), ["['aicardi']", "aicardi"]),
    ("controller-int", lambda: nh_mujoco.simulate("unicycle", 3, q0=[1, 1, 0]), ["3", "aicardi"]),
    ("q0-empty-batch", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=np.zeros((0, 3)), t_final=0.05),
     ["q0", "(0, 3)", "at least one"]),
    ("q0-chained-empty-batch", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0_chained=np.zeros((0, 3))),
     ["q0_chained", "(0, 3)", "at least one"]),
    ("q0-empty-list", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[]), ["q0", "3 values"]),
    ("q0-3d", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=np.zeros((1, 1, 3))), ["q0", "(1, 1, 3)"]),
    ("q0-string", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0="abc"), ["q0", "'abc'"]),
    ("q0-bools", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[True, False, True]), ["q0", "True"]),
    ("q0-none", lambda: nh_mujoco.simulate("unicycle", "aicardi"), ["exactly one of q0 and q0_chained"]),
    ("q0-both", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], q0_chained=[1, 1, 0]),
     ["exactly one of q0 and q0_chained"]),
    ("q0-nan", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[np.nan, 1, 0]), ["finite", "nan"]),
    ("q0-ragged", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[[1, 1, 0], [1, 1]]), ["q0"]),
    ("latency-true", lambda: _car(settings={"latency": True}), ["'latency'", "True"]),
    ("seed-true", lambda: _car(settings={"seed": True}), ["'seed'", "True"]),
    ("seed-true-kw", lambda: nh_mujoco.simulate("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.5],
                                                backend="mujoco", seed=True), ["'seed'", "overrides={'seed'"]),
    ("gain-as-option", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], gamma=2),
     ["'gamma'", "run key (gains)", "overrides"]),
    ("seed-negative", lambda: _car(settings={"seed": -1}), ["seed", "-1", ">= 0"]),
    ("seed-float", lambda: _car(settings={"seed": 1.5}), ["seed", "1.5"]),
    ("friction-true", lambda: _car(friction=True), ["'friction'", "True"]),
    ("noise-true", lambda: _car(noise_std={"x": True}), ["'noise.x'", "True"]),
    ("t-final-true", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], t_final=True), ["t_final"]),
    ("substeps-true", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], substeps=True), ["substeps"]),
    ("latency-huge", lambda: _car(settings={"latency": 10**12}), ["latency", "1000000000000", "at most"]),
    ("latency-beyond-horizon", lambda: _car(settings={"latency": 6}), ["latency", "6", "at most the run's 5"]),
    ("settle-time-huge", lambda: _car(settings={"settle_time": 1e9}), ["settle_time", "at most"]),
    ("record-states-negative", lambda: _car(record_states=-1), ["record_states", "-1"]),
    ("record-states-true", lambda: _car(record_states=True), ["record_states", "True"]),
    ("record-states-kinematic", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], record_states=30),
     ["record_states", "mujoco"]),
    ("overrides-not-mapping", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], overrides="gamma=1"),
     ["overrides", "'gamma=1'"]),
    ("option-unknown", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], tfinal=3),
     ["'tfinal'", "t_final"]),
    ("gain-twice", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], overrides={"gamma": 1},
                                              gains={"gamma": 2}), ["'gamma'", "twice"]),
    ("gain-unknown", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], gains={"gama": 1}),
     ["'gama'", "gamma"]),
    ("backend-unknown", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], backend="bullet"),
     ["'bullet'", "mujoco"]),
    ("config-with-extras", lambda: nh_mujoco.simulate(_car(), q0=[1, 1, 0, 0]), ["RunConfig alone"]),
    ("solref-three", lambda: _car(settings={"solref": [0.02, 1, 3]}), ["solref", "2"]),
    ("solref-sinks", lambda: _car(settings={"solref": [1e9, 1e9]}), ["solref", "sink"]),
    ("long-run", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], t_final=1e5),
     ["control periods", "allow_long"]),
    ("replace-unknown", lambda: _car().replace(nope=1), ["'nope'", "allowed:"]),
    ("replace-latency-true", lambda: _car().replace(latency=True), ["'latency'", "True"]),
    ("load-config-missing", lambda: nh_mujoco.load_config("/nonexistent/run.json"), ["no recorded run"]),
    ("load-config-too-long", lambda: nh_mujoco.load_config("/tmp/" + LONG), [LONG[:20], "too long"]),
    ("from-record-empty", lambda: nh_mujoco.RunConfig.from_record({}), ["not a run config record"]),
    ("save-too-long", lambda: nh_mujoco.simulate("unicycle", "aicardi", q0=[1, 1, 0], t_final=0.05).save(
        "/tmp/" + LONG), [LONG[:20], "too long"]),
]


@pytest.mark.parametrize("call, needles", [c[1:] for c in API_BAD], ids=[c[0] for c in API_BAD])
def test_api_refuses(call, needles):
    with pytest.raises(errors.NhMujocoError) as exc:
        call()
    msg = str(exc.value)
    assert "\n" not in msg, msg
    for needle in needles:
        assert needle in msg, (needle, msg)


def test_simulate_signature_is_documented():
    """``help(nh_mujoco.simulate)`` shows the real parameters, not ``(*args, **kwargs)``."""
    import inspect
    sig = inspect.signature(nh_mujoco.simulate)
    assert {"vehicle", "controller", "q0", "q0_chained", "overrides", "backend"} <= set(sig.parameters)
    assert nh_mujoco.simulate.__doc__ and "q0_chained" in nh_mujoco.simulate.__doc__
    assert "*args" not in str(sig)


# --- faults -------------------------------------------------------------------------------------------


def test_resume_after_a_truncated_last_part(tmp_path, capsys, saved):
    """(a) A part cut in half (disk full, power cut): --resume moves it aside with a message, re-runs its
    runs and ends with every row exactly once (equal to the uninterrupted sweep)."""
    out = _truncated(tmp_path, saved)
    ref = store.ResultStore(saved / "sweep").read().drop(columns=["elapsed_s"], errors="ignore")
    rc, stdout, err = cli(capsys, ["sweep", saved / "edge.toml", "--out", out, "--resume", "--workers", "0",
                                   "--no-progress"])
    assert rc == 0, err
    assert "Traceback" not in err and "cannot be read" in err and "moved" in err, err
    rows = store.ResultStore(out).read()
    assert rows["run_id"].is_unique and sorted(rows["run_id"]) == sorted(ref["run_id"])
    assert list(out.glob("unreadable/part-*.parquet")), sorted(p.name for p in out.rglob("*"))
    rc, _, err = cli(capsys, ["sweep-report", out, "--out", tmp_path / "report"])
    assert rc == 0, err


def test_resume_sets_aside_a_foreign_part(tmp_path, capsys, saved):
    out = _foreign(tmp_path, saved)
    rc, _, err = cli(capsys, ["sweep", saved / "edge.toml", "--out", out, "--resume", "--workers", "0",
                              "--no-progress"])
    assert rc == 0, err
    assert "run_id" in err and "moved" in err and "Traceback" not in err, err
    assert len(store.ResultStore(out).run_ids()) == 2


def test_racing_sweeps_keep_each_other_s_directory(tmp_path, saved, monkeypatch):
    """(b) Two sweeps pass the output check before either creates the directory, and the other one
    takes the lock first: the loser must not remove the winner's directory, lock or study.json."""
    out = tmp_path / "race"
    study = spec.load_study(saved / "edge.toml")
    real = store.Lock.acquire

    def winner_first(lock):
        # the winner (a live process on this host) took the lock and wrote its study.json just now
        (out / store.LOCK_FILE).write_text(json.dumps({"pid": os.getppid(), "host": os.uname().nodename}))
        (out / store.STUDY_FILE).write_text(json.dumps({"name": "edge", "winner": True}))
        return real(lock)

    monkeypatch.setattr(store.Lock, "acquire", winner_first)
    with pytest.raises(errors.OutputError, match="being written by another sweep"):
        sweep.run_sweep(study, out, workers=0, progress=False)
    assert (out / store.LOCK_FILE).is_file() and json.loads((out / store.STUDY_FILE).read_text())["winner"]


def test_a_failed_sweep_removes_only_what_it_created(tmp_path, saved):
    """The creator of a directory that fails before any row removes it, and only it."""
    out = tmp_path / "fail"
    study = spec.load_study(saved / "edge.toml")
    with pytest.raises(errors.BadParameterError, match="cannot connect"):
        sweep.run_sweep(study, out, scheduler="bogus://nowhere", progress=False)
    assert not out.exists()


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_ctrl_c_on_the_process_group_prints_one_line(tmp_path, saved):
    """(c) SIGINT to the process group of a running `sweep` (Dask workers included): one line, exit 130."""
    study = _text(tmp_path, "slow.toml", study_text(grid="latency = [0, 1, 2, 3, 4, 5, 6, 7]")
                  .replace("t_final = 0.05", "t_final = 3.0"))
    out = tmp_path / "res"
    cmd = [sys.executable, "-m", "nh_mujoco.cli", "sweep", str(study), "--out", str(out), "--workers", "1",
           "--chunk-size", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        deadline = time.time() + 60
        while time.time() < deadline and proc.poll() is None and not (out / "parts").is_dir():
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    text = err.decode()
    assert proc.returncode == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted" in lines[0], text


# --- the documentation's study example --------------------------------------------------------------


def test_the_studies_readme_example_is_accepted(tmp_path, capsys):
    """The example study of studies/README.md passes `sweep --dry-run` (parsed, every run checked)."""
    text = (REPO / "studies" / "README.md").read_text().split("## The study file", 1)[1]
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    study = _text(tmp_path, "example.toml", block)
    rc, out, err = cli(capsys, ["sweep", study, "--out", tmp_path / "res", "--dry-run"])
    assert rc == 0, err
    assert "every run checked" in out and not (tmp_path / "res").exists()


def test_a_failed_render_does_not_suggest_the_same_command(tmp_path, capsys, saved, monkeypatch):
    """`nh-mujoco render` that fails names the failure, not "render it again with: nh-mujoco render"."""
    from nh_mujoco import rendering

    def fail(*args, **kwargs):
        raise errors.BadParameterError("no OpenGL (EGL: none; OSMesa: none)")

    monkeypatch.setattr(rendering, "render_video", fail)
    rc, _, err = cli(capsys, ["render", saved / "kin", "--out", tmp_path / "v.mp4"])
    assert_refused(rc, err, ["no OpenGL"])
    assert "nh-mujoco render" not in err and not (tmp_path / "v.mp4").exists()


def test_a_long_run_is_noted_before_it_starts(tmp_path, capsys, monkeypatch):
    """--allow-long runs beyond the limit; a run of many periods says so on stderr before it starts."""
    from nh_mujoco import cli as cli_module
    monkeypatch.setattr(cli_module, "NOTE_PERIODS", 3)
    rc, _, err = cli(capsys, ["run", *UNI, "--out", tmp_path / "o"])
    assert rc == 0 and "note: 1 run(s) of 5 control periods" in err, err
    from nh_mujoco.runs import config as run_config
    monkeypatch.setattr(run_config, "LONG_RUN_PERIODS", 3)
    rc, _, err = cli(capsys, ["run", *UNI, "--out", tmp_path / "p"])
    assert_refused(rc, err, ["5 control periods", "--allow-long"])
    rc, _, err = cli(capsys, ["run", *UNI, "--out", tmp_path / "p", "--allow-long"])
    assert rc == 0, err


def _documented_commands() -> list[tuple[str, list[str]]]:
    """Every ``nh-mujoco ...`` command of the bash blocks of README.md and studies/README.md, as argv
    (continuation lines joined, trailing comments removed), with its file and line."""
    import shlex
    out = []
    for doc in ("README.md", "studies/README.md"):
        text = (REPO / doc).read_text()
        for block in text.split("```bash\n")[1:]:
            lines = block.split("```", 1)[0].replace("\\\n", " ").splitlines()
            for line in lines:
                if line.startswith("nh-mujoco "):
                    out.append((f"{doc}: {line[:60]}", shlex.split(line, comments=True)[1:]))
    return out


def _tiny(argv: list[str], tmp: Path, saved: Path) -> list[str] | None:
    """A documented command made cheap: paths under runs/ and reports/ moved into ``tmp``, horizons
    0.05 s, a video replaced by recorded states, a sweep a --dry-run, a report of the tiny sweep."""
    args = [str(tmp / a) if a.startswith(("runs/", "reports/")) else a for a in argv]
    cmd = args[0]
    if cmd in ("run", "compare"):
        if "--t-final" in args:
            args[args.index("--t-final") + 1] = "0.05"
        elif "--config" not in args:
            args += ["--t-final", "0.05"]
        if "--video" in args:
            i = args.index("--video")
            args[i:i + 1 + (i + 1 < len(args) and args[i + 1].endswith(".mp4"))] = \
                ["--record-states"] if cmd == "run" else []
    elif cmd == "sweep":
        if not (REPO / args[1]).is_file():
            return None              # an example name (big.toml)
        args = ["sweep", str(REPO / args[1]), *args[2:]] + ([] if "--dry-run" in args else ["--dry-run"])
    elif cmd == "sweep-report":
        args[1] = str(saved / "sweep")
    return args


@pytest.mark.slow
def test_every_documented_command_runs(tmp_path, capsys, saved, monkeypatch):
    """Each `nh-mujoco` command of the READMEs runs as written, made cheap by :func:`_tiny` (the README's
    Replaying and Videos sequences run in order: a later command reads an earlier one's output)."""
    monkeypatch.chdir(REPO)
    ran, seen = 0, set()
    for where, argv in _documented_commands():
        args = _tiny(argv, tmp_path, saved)
        if args is None or tuple(argv) in seen:     # studies/README.md repeats the README's sweep commands
            continue
        seen.add(tuple(argv))
        rc, _, err = cli(capsys, args)
        assert rc == 0, (where, args, err)
        assert "Traceback" not in err, (where, err)
        ran += 1
    assert ran >= 12
