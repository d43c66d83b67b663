"""Run outputs: ``trajectory.csv``, ``run.json`` and ``plot.png`` (and, for a MuJoCo run that recorded
them, ``states.npz`` and the ideal reference ``trajectory_ideal.csv``), written atomically.

Files are written into a temporary sibling directory and renamed into place at
the end, so a failed run never leaves a partial output directory.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers import loading


def to_jsonable(obj: Any) -> Any:
    """Plain JSON types; NaN and inf become ``null`` (strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def check_path_name(path: os.PathLike[str] | str, what: str) -> Path:
    """``path`` as a Path, or OutputError naming it when a component or the whole is longer than the
    file system allows (ENAMETOOLONG: every later stat or mkdir would raise it)."""
    p = Path(path)
    anc = p.absolute()
    while True:
        try:
            if anc.exists():
                break
        except OSError:
            pass
        if anc.parent == anc:
            break
        anc = anc.parent
    try:
        name_max = os.pathconf(anc, "PC_NAME_MAX")
        path_max = os.pathconf(anc, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    for part in p.absolute().parts:
        if len(os.fsencode(part)) > name_max:
            raise errors.OutputError(f"{what} {str(p)!r} cannot be used: its component {part[:40]!r}... is "
                                     f"{len(os.fsencode(part))} bytes, too long for the file system (at most "
                                     f"{name_max})")
    if len(os.fsencode(str(p.absolute()))) >= path_max:
        raise errors.OutputError(f"{what} {str(p)[:60]!r}... cannot be used: the path is too long for the file "
                                 f"system (at most {path_max - 1} bytes)")
    return p


def unwritable_ancestor(path: Path) -> Path | None:
    """The nearest existing ancestor of ``path`` when it is not a writable directory (None: writable)."""
    anc = Path(path).absolute().parent
    while not anc.exists():
        anc = anc.parent
    return None if anc.is_dir() and os.access(anc, os.W_OK | os.X_OK) else anc


def check_out(out: os.PathLike | str, *, force: bool = False) -> Path:
    """Check, without creating anything, that run outputs can be written to ``out``.

    Raises :class:`~nh_mujoco.errors.OutputError` naming the directory when it
    exists and is not a directory, exists and is not empty (unless ``force``), or
    its nearest existing ancestor is not a writable directory.
    """
    final = check_path_name(out, "--out")
    if final.exists() and not final.is_dir():
        raise errors.OutputError(f"--out {str(final)!r} exists and is not a directory")
    if final.is_dir() and any(final.iterdir()) and not force:
        raise errors.OutputError(f"--out {str(final)!r} exists and is not empty; "
                                 f"choose another directory or pass --force")
    anc = unwritable_ancestor(final)
    if anc is not None:
        raise errors.OutputError(f"--out {str(final)!r} cannot be written: {str(anc)!r} is not a "
                                 f"writable directory")
    return final


def prepare_out(out: os.PathLike | str, *, force: bool = False) -> tuple[Path, Path]:
    """:func:`check_out`, then create the parent and a temporary sibling; ``(final, tmp)``."""
    final = check_out(out, force=force)
    parent = final.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=parent))
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)   # mkdtemp makes it private (0700); outputs get the usual mode
    except OSError as exc:
        raise errors.OutputError(f"--out {str(final)!r} cannot be written: {exc.strerror or exc}") from None
    return final, tmp


def commit_out(final: Path, tmp: Path) -> Path:
    """Move the finished ``tmp`` into place; a replaced (``--force``) output is removed only after."""
    old = None
    if final.exists():
        old = final.with_name(tmp.name + ".old")
        os.replace(final, old)
    try:
        os.replace(tmp, final)
    except OSError:
        if old is not None:
            os.replace(old, final)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return final


def write_trajectory_csv(path: Path, run_result) -> None:
    """Columns ``t``, the state names, the input names, then any extra columns (physics runs);
    full float precision (repeatable)."""
    m = run_result.model
    extra = run_result.extra
    data = np.column_stack([run_result.t, run_result.q, run_result.u, *extra.values()])
    header = ",".join(("t",) + m.state_names + m.input_names + tuple(extra))
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")


def write_run(out, run, i: int = 0, *, force: bool = False) -> Path:
    """Write run ``i`` of ``run`` (a :class:`nh_mujoco.runs.Run`) to directory ``out``."""
    from nh_mujoco.runs import plotting
    final, tmp = prepare_out(out, force=force)
    try:
        r = run.run(i)
        write_trajectory_csv(tmp / "trajectory.csv", r)
        files = ["trajectory.csv", "run.json", "plot.png"]
        if run.reference is not None:
            write_trajectory_csv(tmp / "trajectory_ideal.csv", run.reference.run(i))
            files.append("trajectory_ideal.csv")
        if run.recorder is not None:
            run.states(i).save(tmp / "states.npz")
            files.append("states.npz")
        record = run.record(i)
        record["files"] = files
        (tmp / "run.json").write_text(json.dumps(to_jsonable(record), indent=2, allow_nan=False) + "\n")
        plotting.plot_run(r, tmp / "plot.png", goal=run.config.goal,
                          title=f"{loading.display(run.config.controller)} on {run.config.vehicle}")
        return commit_out(final, tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
