"""``nh-mujoco sweep`` and ``nh-mujoco sweep-report``: parsers and handlers.

``add_parsers(subparsers)`` adds both sub-commands to the ``nh-mujoco`` parser; ``cmd_sweep(args)`` and
``cmd_sweep_report(args)`` return an exit code and raise typed errors (:mod:`nh_mujoco.errors`) for bad
input, which ``nh_mujoco.cli.main`` prints on one line with exit code 2.  ``python -m nh_mujoco.studies``
runs the same two commands through :func:`main` (same conventions).

This module imports nothing heavy at import time (the ``nh-mujoco`` parser is built on every call).
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
from types import FrameType
from typing import Any, NoReturn

from nh_mujoco import errors

EXIT_INTERRUPTED = 130
EXIT_INCOMPLETE = 1


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit code 2 (as nh_mujoco.cli)
        self.exit(2, f"nh-mujoco: error: {message}\n")


def add_parsers(subparsers: Any) -> None:
    """Add ``sweep`` and ``sweep-report`` to an ``argparse`` sub-parsers object."""
    s = subparsers.add_parser(
        "sweep", help="run a study file (TOML): every run in MuJoCo + its ideal reference, rows into a Parquet "
                      "dataset as runs finish",
        description="Expand a study file into runs (run-id = hash of the full config), run them on Dask and append "
                    "one row per run to the Parquet dataset in --out as chunks finish. See studies/README.md.")
    s.add_argument("study", help="study file (TOML)")
    s.add_argument("--out", required=True, help="results directory (new or empty; with --resume: an earlier --out)")
    s.add_argument("--workers", help="local Dask workers (default: the machine's cores; 0: run in this process)")
    s.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786 (instead of "
                                       "--workers)")
    s.add_argument("--resume", action="store_true", help="skip the run-ids already in --out and run the rest")
    s.add_argument("--chunk-size", help="runs per task (default: automatic)")
    s.add_argument("--max-runs", help="run at most this many pending runs, then stop (resume for the rest)")
    s.add_argument("--no-batch", action="store_true", help="never group runs into one mujoco.batch (same results)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("--dry-run", action="store_true", help="validate the study, print its run count and axes (from "
                                                         "the file: no run built) and check every run when the "
                                                         "study is within the run limit; run nothing")
    s.add_argument("--allow-large", action="store_true", help="sweep a study of more runs than the limit "
                                                             "(sweep.RUN_LIMIT, 1000000)")
    r = subparsers.add_parser(
        "sweep-report", help="plots and a Markdown summary (failure boundaries) of a sweep's results",
        description="Read the results of `nh-mujoco sweep` and write report.md, summary.json and PNGs to --out.")
    r.add_argument("results", help="results directory (the --out of a sweep)")
    r.add_argument("--out", required=True, help="report directory (must not exist or be empty, unless --force)")
    r.add_argument("--heatmap", metavar="AXIS,AXIS", help="the two axes of the success heatmap (default: the "
                                                          "study's [report] heatmap, else the first two axes)")
    r.add_argument("--threshold", help="a level works when at least this fraction of its runs succeed "
                                       "(default 0.5, or the study's)")
    r.add_argument("--bins", help="quantile bins of continuous axes (default 6, or the study's)")
    r.add_argument("--force", action="store_true", help="replace a non-empty --out")


def _int(text: str | None, flag: str, low: int) -> int | None:
    if text is None:
        return None
    try:
        val = int(text)
    except ValueError:
        raise errors.BadParameterError(f"{flag} must be an integer >= {low}, got {text!r}") from None
    if val < low:
        raise errors.BadParameterError(f"{flag} must be an integer >= {low}, got {text!r}")
    return val


def _float(text: str | None, flag: str) -> float | None:
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise errors.BadParameterError(f"{flag} must be a number, got {text!r}") from None


def _sweep_command(a: argparse.Namespace) -> str:
    parts = ["nh-mujoco", "sweep", a.study, "--out", a.out]
    if a.scheduler:
        parts += ["--scheduler", a.scheduler]
    elif a.workers is not None:
        parts += ["--workers", str(a.workers)]
    if a.chunk_size is not None:
        parts += ["--chunk-size", str(a.chunk_size)]
    if a.no_batch:
        parts.append("--no-batch")
    if a.allow_large:
        parts.append("--allow-large")
    return " ".join(shlex.quote(p) for p in parts)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled as an interruption (the written parts stay; --resume continues)."""


def _on_sigterm(signum: int, frame: FrameType | None) -> NoReturn:
    raise _Terminated()


def cmd_sweep(a: argparse.Namespace) -> int:
    """``nh-mujoco sweep``: 0 when every run of the study has a row, 1 when some stay pending (failed
    tasks or --max-runs), 130 when interrupted (Ctrl-C, SIGTERM)."""
    from nh_mujoco.studies import spec
    workers = _int(a.workers, "--workers", 0)
    chunk = _int(a.chunk_size, "--chunk-size", 1)
    max_runs = _int(a.max_runs, "--max-runs", 1)
    if a.scheduler is not None and workers is not None:
        raise errors.BadParameterError("give --workers (a local cluster) or --scheduler (an existing one), not both")
    if a.scheduler is not None and not a.scheduler.strip():
        raise errors.BadParameterError("--scheduler needs an address, e.g. tcp://HOST:8786")
    study = spec.load_study(a.study, check=False)    # parsed and counted: no run built yet
    from nh_mujoco.studies import sweep
    if a.dry_run:
        return _dry_run(study, sweep.RUN_LIMIT)
    sweep.check_size(study, a.allow_large)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        res = sweep.run_sweep(study, a.out, workers=workers, scheduler=a.scheduler, resume=a.resume,
                              chunk_size=chunk, batch=not a.no_batch, max_runs=max_runs,
                              progress=not a.no_progress, command=_sweep_command(a), allow_large=a.allow_large)
    finally:
        signal.signal(signal.SIGTERM, previous)
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(res.statuses.items())) or "none"
    merged = f"; {res.compacted} part files merged into one" if res.compacted else ""
    print(f"{res.study}: {res.written} run(s) written this time ({statuses}); {res.already_done} were already done; "
          f"{res.remaining} of {res.total} pending; {res.elapsed:.1f} s; results in {res.out}/{merged}")
    for msg in res.failed:
        print(f"nh-mujoco: task failed: {msg}", file=sys.stderr)
    if res.interrupted:
        print("nh-mujoco: interrupted; the finished runs are written: continue with --resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    if res.remaining:
        print(f"nh-mujoco: {res.remaining} run(s) have no row yet: continue with --resume", file=sys.stderr)
        return EXIT_INCOMPLETE
    return 0


def _dry_run(study: Any, limit: int) -> int:
    """Print the run count, cases and axes of ``study`` (from the parsed file), then check every run
    if the study is within ``limit`` runs."""
    cases = ", ".join(f"{c['name']} ({c['controller']} on {c['vehicle']}, {c['n_ics']} initial state(s))"
                      for c in study.cases)
    axes = ", ".join(f"{ax.key} [{ax.kind}{'' if not ax.values else ': ' + str(len(ax.values))}]"
                     for ax in study.axes) or "none"
    print(f"{study.name}: {study.n_runs} runs; cases: {cases}; axes: {axes}", flush=True)
    if study.n_runs > limit:
        print(f"{study.name}: more than the limit of {limit} runs: a sweep needs --allow-large; the runs are not "
              f"checked one by one here")
        return 0
    study.check()
    print(f"{study.name}: every run checked")
    return 0


def cmd_sweep_report(a: argparse.Namespace) -> int:
    """``nh-mujoco sweep-report``: 0 on success."""
    from nh_mujoco.studies import report
    heat = None
    if a.heatmap is not None:
        heat = [h.strip() for h in a.heatmap.split(",")]
        if len(heat) != 2 or not all(heat):
            raise errors.BadParameterError(f"--heatmap takes two axis names, e.g. --heatmap latency,noise.theta; "
                                           f"got {a.heatmap!r}")
    threshold = _float(a.threshold, "--threshold")
    bins = _int(a.bins, "--bins", 2)
    parts = ["nh-mujoco", "sweep-report", a.results, "--out", a.out] + (["--force"] if a.force else [])
    if a.heatmap is not None:
        parts += ["--heatmap", a.heatmap]
    if a.threshold is not None:
        parts += ["--threshold", a.threshold]
    if a.bins is not None:
        parts += ["--bins", a.bins]
    path, an = report.write_report(a.results, a.out, heatmap=heat, threshold=threshold, bins=bins, force=a.force,
                                   command=" ".join(shlex.quote(p) for p in parts))
    print(f"{an.study.get('name')}: report of {len(an.df)} runs written to {path}/ (report.md, "
          f"{len(list(path.glob('*.png')))} plots)")
    for b in an.boundaries:
        print(f"  {b.case} / {b.axis}: {b.text()}")
    return 0


HANDLERS = {"sweep": cmd_sweep, "sweep-report": cmd_sweep_report}


def main(argv: list[str] | None = None) -> int:
    """``python -m nh_mujoco.studies sweep|sweep-report ...`` (the conventions of ``nh-mujoco``)."""
    p = _Parser(prog="python -m nh_mujoco.studies", description="Dynamic-robustness studies: sweep and report.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_parsers(sub)
    args = p.parse_args(argv)
    try:
        return HANDLERS[args.command](args)
    except errors.NhMujocoError as exc:
        msg = str(exc).replace("\n", " ")
        print(f"nh-mujoco: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
