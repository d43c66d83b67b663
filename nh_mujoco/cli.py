"""``nh-mujoco`` command line: ``run``, ``compare``, ``render``, ``list``, ``sweep`` and ``sweep-report``.

Bad input exits with code 2 and one line naming the bad value and what is
allowed; no output directory is left behind.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np

from nh_mujoco import errors

if TYPE_CHECKING:
    from nh_mujoco.runs import RunConfig


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        self.exit(2, f"nh-mujoco: error: {message}\n")


def _floats(text: str, flag: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise errors.BadParameterError(
            f"{flag} must be comma-separated numbers, e.g. {flag}=1,-0.5,0.2; got {text!r}") from None


def _number(text: str, flag: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise errors.BadParameterError(f"{flag} must be a number, got {text!r}") from None


def _overrides(pairs: list[str] | None, flag: str = "--set") -> dict[str, str]:
    out = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise errors.BadParameterError(f"{flag} takes name=value, got {pair!r}")
        key, val = pair.split("=", 1)
        out[key.strip()] = val.strip()
    return out


def _add_run_arguments(r: argparse.ArgumentParser, *, backend: bool) -> None:
    r.add_argument("--config", metavar="RECORD",
                   help="replay a recorded run: RUN/run.json, OUT/comparison.json, or a sweep's results directory "
                        "with --run-id; --set NAME=VALUE changes it")
    r.add_argument("--run-id", help="with --config RESULTS_DIR: the sweep row to replay")
    r.add_argument("--vehicle", help="vehicle or plant (see `nh-mujoco list`; with --robot: the binding's)")
    r.add_argument("--robot", metavar="ROBOT.toml",
                   help="your own MJCF robot, bound to a vehicle by a TOML file (MuJoCo; docs/robots.md)")
    r.add_argument("--controller", help="control law: a name (see `nh-mujoco list`), PATH.py:Class or "
                                        "package.module:Class (docs/writing_a_controller.md)")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--q0", help="initial state in the vehicle's state order, e.g. --q0=-1,1,2")
    g.add_argument("--q0-chained", help="initial state in chained coordinates x1,...,xn")
    r.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="a run key: controller gain, model parameter, servo limit, MJCF or physics parameter "
                        "(repeatable; `nh-mujoco list` prints them)")
    r.add_argument("--goal", help="goal pose x,y,heading [m, m, rad] the law parks at (default the origin; "
                                  "the law sees the state in the goal's frame), e.g. --goal=2,-1,0.5")
    r.add_argument("--t-final", help="horizon [s] (default 20)")
    r.add_argument("--dt", help="control period [s] (default 0.01)")
    r.add_argument("--substeps", help="RK4 plant steps per control period (default 4)")
    r.add_argument("--tol", help="bound on the position error [m] and each angle error [rad] (default 0.01)")
    if backend:
        r.add_argument("--mode", help="sampled (default) or continuous (smooth laws)")
        r.add_argument("--backend", help="kinematic (ideal model, default) or mujoco (physics)")
        r.add_argument("--noise", action="append", metavar="STATE=STD",
                       help="seeded Gaussian sensor noise on a measured state (mujoco backend; repeatable)")
    r.add_argument("--friction", help="ground friction mu (MuJoCo; default: the model's 1.0)")
    r.add_argument("--out", required=True, help="output directory (must not exist or be empty)")
    r.add_argument("--force", action="store_true", help="replace a non-empty --out")
    r.add_argument("--allow-long", action="store_true",
                   help="run more than 10^6 control periods (t_final / dt; refused otherwise: minutes to hours)")
    r.add_argument("--record-states", action="store_true",
                   help="record the full MuJoCo state (states.npz) for `nh-mujoco render` (implied by --video)")


def _add_video_arguments(r: argparse.ArgumentParser) -> None:
    g = r.add_argument_group("video")
    g.add_argument("--camera", default="tracking", help="tracking (follows the vehicle, default) or overhead (fixed)")
    g.add_argument("--width", default="640", help="frame width [px], even (default 640)")
    g.add_argument("--height", default="480", help="frame height [px], even (default 480)")
    g.add_argument("--fps", default="30", help="frames per second (default 30)")
    g.add_argument("--speed", default="1", help="simulated seconds per video second (default 1)")
    g.add_argument("--shadows", action="store_true", help="shadows, reflections, fine tessellation (slower)")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="nh-mujoco", description="Stabilising controllers of nonholonomic vehicles: "
                                             "ideal kinematic runs and MuJoCo physics runs.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("run", help="one closed-loop run; writes trajectory.csv, run.json, plot.png")
    _add_run_arguments(r, backend=True)
    r.add_argument("--video", nargs="?", const="", metavar="FILE.mp4",
                   help="also render an mp4 (default: OUT/video.mp4); a MuJoCo run shows the ideal run as a ghost")
    _add_video_arguments(r)
    c = sub.add_parser("compare", help="MuJoCo run vs the ideal references: comparison.json, error budget, "
                                       "overlay plots, report.md")
    _add_run_arguments(c, backend=False)
    c.add_argument("--video", action="store_true", help="also render OUT/video.mp4 (linked from report.md)")
    _add_video_arguments(c)
    v = sub.add_parser("render", help="render the video of a saved run or comparison directory (replays its "
                                      "recorded MuJoCo states; never re-runs the controller)")
    v.add_argument("run_dir", metavar="RUN_DIR", help="output directory of `nh-mujoco run` or `nh-mujoco compare`")
    v.add_argument("--out", help="mp4 path (default: RUN_DIR/video.mp4)")
    v.add_argument("--force", action="store_true", help="replace an existing video")
    _add_video_arguments(v)
    lst = sub.add_parser("list", help="vehicles and controllers with their parameters")
    lst.add_argument("--json", action="store_true", help="machine-readable output")
    from nh_mujoco.studies import cli as studies_cli  # light: argparse only until a command runs
    studies_cli.add_parsers(sub)
    return p


_RUN_FLAGS = {"vehicle": "--vehicle", "controller": "--controller", "q0": "--q0", "q0_chained": "--q0-chained",
              "t_final": "--t-final", "dt": "--dt", "substeps": "--substeps", "tol": "--tol", "mode": "--mode",
              "backend": "--backend", "noise": "--noise", "friction": "--friction", "goal": "--goal",
              "robot": "--robot"}


def _run_config(a: argparse.Namespace, *, backend: str | None = None) -> RunConfig:
    """The RunConfig of the command: from the flags, or replayed from ``--config`` (changed by ``--set``)."""
    from nh_mujoco import api
    settings: dict[str, Any] = dict(_overrides(a.set))
    if a.config is not None:
        given = [flag for name, flag in _RUN_FLAGS.items() if getattr(a, name, None) is not None]
        if given:
            raise errors.BadParameterError(f"--config replays a recorded run; {', '.join(given)} cannot be given "
                                           f"with it (change a run key with --set NAME=VALUE)")
        config = api.load_config(a.config, run_id=a.run_id, backend=backend)
        return config.replace(**settings) if settings else config
    if a.run_id is not None:
        raise errors.BadParameterError("--run-id needs --config RESULTS_DIR (a sweep's results directory)")
    missing = [flag for flag in ("--vehicle", "--controller") if getattr(a, flag[2:]) is None
               and not (flag == "--vehicle" and a.robot is not None)]
    if a.q0 is None and a.q0_chained is None:
        missing.append("one of --q0 / --q0-chained")
    if missing:
        raise errors.BadParameterError(f"the following arguments are required: {', '.join(missing)} "
                                       f"(or --config RECORD to replay a recorded run)")
    twice = [f"{_RUN_FLAGS[n]} and --set {n}=" for n in ("t_final", "dt", "substeps", "tol", "mode", "friction", "goal")
             if getattr(a, n, None) is not None and n in settings]
    if twice:
        raise errors.BadParameterError(f"{twice[0]} both set the same run key: give it once")
    for name in ("t_final", "dt", "tol"):
        if getattr(a, name) is not None:
            settings[name] = _number(getattr(a, name), _RUN_FLAGS[name])
    if a.substeps is not None:
        substeps = _number(a.substeps, "--substeps")
        if not math.isfinite(substeps) or substeps != int(substeps):
            raise errors.BadParameterError(f"--substeps must be an integer >= 1, got {a.substeps!r}")
        settings["substeps"] = int(substeps)
    if getattr(a, "mode", None) is not None:
        settings["mode"] = a.mode
    if getattr(a, "goal", None) is not None:
        settings["goal"] = _floats(a.goal, "--goal")
    if backend is None:
        backend = a.backend if getattr(a, "backend", None) is not None else (
            "kinematic" if a.robot is None else "mujoco")
    noise = {k: _number(v, f"--noise {k}") for k, v in _overrides(getattr(a, "noise", None), "--noise").items()}
    return api.RunConfig.build(
        a.vehicle, a.controller, q0=None if a.q0 is None else _floats(a.q0, "--q0"),
        q0_chained=None if a.q0_chained is None else _floats(a.q0_chained, "--q0-chained"), backend=backend,
        settings=settings, friction=None if a.friction is None else _number(a.friction, "--friction"),
        noise_std=noise, robot=a.robot)


def _integer(text: str, flag: str) -> int:
    x = _number(text, flag)
    if not math.isfinite(x) or x != int(x):
        raise errors.BadParameterError(f"{flag} must be an integer, got {text!r}")
    return int(x)


def _video_options(a):
    """VideoOptions from the video flags, validated (before anything runs)."""
    from nh_mujoco.rendering import VideoOptions
    opt = VideoOptions(width=_integer(a.width, "--width"), height=_integer(a.height, "--height"),
                       fps=_number(a.fps, "--fps"), speed=_number(a.speed, "--speed"), camera=a.camera,
                       shadows=a.shadows, progress=True)
    opt.validate()
    return opt


def _preflight_video(vehicle: str, opt) -> None:
    """Fail before the run, not after it: a vehicle with a MuJoCo model and a working OpenGL."""
    from nh_mujoco.physics import LAYOUTS
    from nh_mujoco.rendering import gl
    if vehicle not in LAYOUTS:
        raise errors.BadParameterError(f"--video needs a vehicle with a MuJoCo model ({', '.join(LAYOUTS)}); "
                                       f"{vehicle!r} is a kinematic plant")
    gl.check()


def _record_rate(a, opt) -> float | None:
    from nh_mujoco.physics.record import DEFAULT_RATE
    if opt is not None:
        return opt.fps * opt.speed
    return DEFAULT_RATE if a.record_states else None


def _render_saved(run_dir, video, opt, *, force: bool = False, after_run: bool = True) -> int:
    """Render the video of a saved directory; a failure keeps the saved results and, after a run, says
    how to retry without running again (``nh-mujoco render`` itself only names the failure)."""
    from pathlib import Path

    from nh_mujoco.rendering import load_replay, render_video
    try:
        info = render_video(load_replay(run_dir), video, opt, force=force)
    except errors.NhMujocoError as exc:
        msg = str(exc).replace("\n", " ")
        if after_run:
            print(f"nh-mujoco: error: the results are saved in {run_dir}/, but the video failed: {msg}; "
                  f"once that is fixed, render it without running again: nh-mujoco render {run_dir}",
                  file=sys.stderr)
        else:
            print(f"nh-mujoco: error: the video of {run_dir}/ failed: {msg}", file=sys.stderr)
        return 2
    default_video = (Path(run_dir) / "video.mp4").resolve()
    if (Path(run_dir) / "comparison.json").is_file() and Path(video).resolve() == default_video:
        from nh_mujoco.comparison.report import write_report
        write_report(run_dir)
    print(f"wrote {info['path']}: {info['frames']} frames, {info['duration']:.2f} s at {info['fps']:g} fps "
          f"({info['seconds']:.1f} s to render)")
    return 0


NOTE_PERIODS = 100_000
"""A run of more control periods gets a note of its size on stderr before it starts."""


def _check_length(config: RunConfig, allow_long: bool, stages: int = 1) -> None:
    """Refuse a run beyond the limit (unless --allow-long); note the size of a long one before it starts
    (the simulators print no progress within a run)."""
    from nh_mujoco.runs.config import check_length, periods
    check_length(config, allow_long)
    n = periods(config.options)
    if n > NOTE_PERIODS:
        steps = ""
        if config.physics is not None:
            steps = f", {n * round(config.options.dt / config.physics.timestep):.3g} MuJoCo steps"
        within = "progress lines follow" if stages == 1 else "no progress is shown within a stage"
        print(f"note: {stages} run(s) of {n:.3g} control periods{steps}: this takes a while ({within})",
              file=sys.stderr, flush=True)


def _simulate_showing_progress(config: RunConfig) -> Any:
    """The run of ``config`` (its length checked by :func:`_check_length`); one longer than
    :data:`NOTE_PERIODS` control periods reports its progress on stderr (a bar on a terminal, a line
    every few seconds in a log)."""
    from nh_mujoco.progress import Progress
    from nh_mujoco.runs import simulate
    from nh_mujoco.runs.config import periods
    n = periods(config.options)
    if n <= NOTE_PERIODS:
        return simulate(config)
    with Progress(total=n, desc="run", unit="period") as progress:
        run = simulate(config, progress=progress.update)
        progress.update(n - progress.done)      # the last block, and the periods after a stop
        return run


def _cmd_run(a) -> int:
    from pathlib import Path

    from nh_mujoco.rendering import check_video_path
    from nh_mujoco.runs import files
    config = _run_config(a)
    # check the output location (and the video's) before spending time on the run
    final = files.check_out(a.out, force=a.force)
    opt = video = None
    if a.video is not None:
        opt = _video_options(a)
        video = check_video_path(a.video, force=a.force) if a.video else final / "video.mp4"
        _preflight_video(config.vehicle, opt)
    mujoco_backend = config.backend == "mujoco"
    if a.record_states and not mujoco_backend:
        raise errors.BadParameterError("--record-states needs --backend mujoco (an ideal run's trajectory is its "
                                       "whole state)")
    if mujoco_backend:
        config = config.with_recording(_record_rate(a, opt), with_reference=opt is not None)
    _check_length(config, a.allow_long)
    run = _simulate_showing_progress(config)
    path = run.save(final, force=a.force)
    r = run.run(0)
    print(f"{_law_name(config.controller)} on {config.vehicle}: {r.status} ({r.stop_reason}); "
          f"final |q - q*| = {r.metrics['final_error_norm']:.4g}; wrote {path}/")
    if opt is not None and video is not None:
        return _render_saved(path, Path(video), opt, force=a.force)
    return 0


def _cmd_compare(a) -> int:
    from nh_mujoco.comparison import compare
    from nh_mujoco.runs import files
    config = _run_config(a, backend="mujoco")
    final = files.check_out(a.out, force=a.force)
    opt = _video_options(a) if a.video else None
    if opt is not None:
        _preflight_video(config.vehicle, opt)
    _check_length(config, a.allow_long, stages=5)
    cmp = compare(config.with_recording(_record_rate(a, opt)))
    path = cmp.save(final, force=a.force)
    m = cmp.metrics
    print(f"{_law_name(config.controller)} on {config.vehicle}: ideal {m['status']['ideal']}, "
          f"MuJoCo {m['status']['mujoco']}; "
          f"max position deviation {m['physics_vs_ideal']['max_position_deviation']:.4g} m; wrote {path}/")
    print(cmp.budget_table())
    if opt is not None:
        return _render_saved(path, path / "video.mp4", opt)
    return 0


def _cmd_render(a) -> int:
    from pathlib import Path

    from nh_mujoco.rendering import check_video_path, load_replay
    opt = _video_options(a)
    replay = load_replay(a.run_dir)        # checks the directory before any OpenGL
    out = Path(a.out) if a.out else Path(a.run_dir) / "video.mp4"
    check_video_path(out, force=a.force)
    if replay.states is not None and len(replay.states.t) > 1:
        rate = 1.0 / float(np.median(np.diff(replay.states.t)))
        if rate < opt.fps * opt.speed * (1 - 1e-6):
            print(f"note: the states were recorded at {rate:.4g} Hz, below fps x speed = {opt.fps * opt.speed:g} Hz: "
                  f"some frames repeat a state", file=sys.stderr)
    return _render_saved(a.run_dir, out, opt, force=a.force, after_run=False)


def _law_name(spec: str) -> str:
    from nh_mujoco.controllers import loading
    return loading.display(spec)


def _cmd_list(a) -> int:
    from nh_mujoco import api
    cat = api.catalogue()
    if a.json:
        print(json.dumps(cat, indent=2))
        return 0
    print("vehicles and plants:")
    for name, v in cat["vehicles"].items():
        params = ", ".join(f"{k}={val}" for k, val in v["parameters"].items()) or "-"
        print(f"  {name:12s} states ({', '.join(v['states'])}) inputs ({', '.join(v['inputs'])}) "
              f"params {params}{'  [chained form]' if v['chained_form'] else ''}")
    print("  your own robot: --robot ROBOT.toml binds an MJCF robot to a vehicle (docs/robots.md)")
    print("controllers:")
    for name, per in cat["controllers"].items():
        print(f"  {name}: {', '.join(per)}")
        for veh, c in per.items():
            params = ", ".join(f"{k}={val}" for k, val in c["parameters"].items()) or "-"
            print(f"      {veh}: {params}")
    for name, c in cat["installed_controllers"].items():
        print(f"  {name} (installed: {c['source']}): {c.get('vehicle') or c.get('error')}")
    print("  your own: --controller PATH.py:Class or package.module:Class (docs/writing_a_controller.md)")
    _print_run_keys(cat["run_keys"])
    return 0


def _print_run_keys(per_vehicle: dict) -> None:
    """The run keys besides gains and model parameters (``--set NAME=VALUE``, study keys), each with
    the MuJoCo vehicles that have it when not all do."""
    rows: dict[str, dict] = {}
    owners: dict[str, list[str]] = {}
    for vehicle, keys in per_vehicle.items():
        for r in keys:
            rows.setdefault(r["name"], r)
            owners.setdefault(r["name"], []).append(vehicle)
    print("run keys (--set NAME=VALUE; study keys), besides the gains and model parameters above:")
    for name, r in rows.items():
        default = "model file" if r["default"] is None else r["default"]
        unit = f" [{r['unit']}]" if r["unit"] else ""
        where = "" if len(owners[name]) == len(per_vehicle) else f" ({', '.join(owners[name])})"
        print(f"  {r['part']:10s} {name:20s} = {default}{unit}{where}: {r['doc']}")


def main(argv: list[str] | None = None) -> int:
    """The command line; the package's own warnings (e.g. a robot binding's geometry) as one line on stderr."""
    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if category.__module__.startswith("nh_mujoco"):
            print(f"nh-mujoco: warning: {message}", file=sys.stderr if file is None else file)
        else:
            previous(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    try:
        return _main(argv)
    finally:
        warnings.showwarning = previous


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from nh_mujoco.studies import cli as studies_cli
        rc = {"run": _cmd_run, "compare": _cmd_compare, "render": _cmd_render, "list": _cmd_list,
              "sweep": studies_cli.cmd_sweep, "sweep-report": studies_cli.cmd_sweep_report}[args.command](args)
        sys.stdout.flush()      # a closed pipe (`| head`) raises here, not at exit
        return rc
    except errors.NhMujocoError as exc:
        msg = str(exc).replace("\n", " ")
        print(f"nh-mujoco: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("nh-mujoco: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:     # the reader went away (`nh-mujoco list --json | head -c 100`): not an error
        _silence_stdout()
        return 1
    except OSError as exc:      # the file system refused (disk full, permissions, ...): one line, no traceback
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"nh-mujoco: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1


def _silence_stdout() -> None:
    """Point stdout at /dev/null so that the interpreter's final flush does not raise again."""
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
