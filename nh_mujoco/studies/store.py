"""The results of a sweep: a Parquet dataset of part files, one per finished chunk, written atomically.

    results/
      study.json             the expanded study (source text, axes, cases, run count and digest, the
                             run-ids of a small study), versions, command
      parts/part-<ns>-<pid>-<n>.parquet   one per finished chunk (pyarrow, zstd)
      parts/part-<ns>-<pid>-<n>-merged.parquet   the parts of a completed sweep, merged (compact)
      .sweep.lock            while a sweep writes (pid and host)
      unreadable/            part files a resumed sweep found unreadable (truncated by a disk-full or power
                             cut, or not a part of a sweep), moved aside; their runs are run again

A part that cannot be read is never deleted: reading the store raises a typed error naming it, and
``sweep --resume`` moves it into ``unreadable/`` with a message (:meth:`ResultStore.set_aside_unreadable`).

A part file is written to a hidden temporary name in ``parts/`` (same file system), flushed and
fsynced, then renamed into place: a kill at any moment leaves either the whole part or none (a
leftover ``.tmp-*`` file is ignored by readers and removed by the next sweep).  Reading concatenates
the parts as they are and removes nothing: a run-id that appears twice is a bug (two sweeps writing at
once, which the lock prevents), so :meth:`ResultStore.read` keeps it and :meth:`ResultStore.duplicates`
reports it; ``sweep-report`` refuses such a dataset.  ``pandas.read_parquet("results/parts")`` or
``pyarrow.dataset.dataset("results/parts")`` read the same rows (except right after a compaction
killed before its last step, see below, until the next sweep finishes it).

Compaction (:meth:`ResultStore.compact`, when a sweep has a row for every run) merges the parts into
one ``*-merged.parquet`` part: written to a temporary name and fsynced, renamed into place, then the
old parts are removed.  The merged part names the parts it replaces (Parquet metadata
:data:`MERGED_FROM`), and readers skip a part a merged part names: killed at any step, the store
shows every row exactly once (the old parts, or the merged part); the next sweep removes what a killed
compaction left (:meth:`ResultStore.finish_compaction`).
"""

from __future__ import annotations

import itertools
import json
import os
import re
import socket
import time
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pyarrow as pa
import pyarrow.parquet as pq

from nh_mujoco import errors

if TYPE_CHECKING:
    import pandas as pd

PARTS = "parts"
STUDY_FILE = "study.json"
LOCK_FILE = ".sweep.lock"
UNREADABLE = "unreadable"
"""Directory (in the results) of the part files a resumed sweep could not read."""
MERGED = "-merged"
"""The name of a merged part ends with this (before ``.parquet``)."""
MERGED_FROM = b"nh_mujoco.merged_from"
"""Parquet key-value metadata of a merged part: the JSON list of the part file names it replaces."""
MERGED_ROW_GROUP = 32768
"""Rows per row group of a merged part (the parts are read one at a time and written in groups)."""
_counter = itertools.count()


class ResultStore:
    """The Parquet dataset of one sweep, in directory ``root``."""

    def __init__(self, root: str | os.PathLike[str]):
        self.root = Path(root)
        self.parts_dir = self.root / PARTS

    # -- files -------------------------------------------------------------------------------------------
    def part_files(self) -> list[Path]:
        """The part files that hold the rows, in name order (without those a merged part replaces)."""
        files = self._all_parts()
        replaced = _replaced(files)
        return [p for p in files if p.name not in replaced]

    def unreadable(self) -> dict[Path, str]:
        """{part file: why} of the part files that cannot be read as rows of a sweep (a truncated file,
        not Parquet, no ``run_id`` column)."""
        out = {}
        for p in self.part_files():
            why = part_problem(p)
            if why is not None:
                out[p] = why
        return out

    def set_aside_unreadable(self) -> list[tuple[Path, Path, str]]:
        """Move every unreadable part into ``unreadable/`` (never deleted); ``[(part, new path, why)]``.
        A sweep calls it under its lock, before it reads the run-ids."""
        moved = []
        for p, why in self.unreadable().items():
            dest_dir = self.root / UNREADABLE
            dest_dir.mkdir(exist_ok=True)
            dest = dest_dir / p.name
            n = 0
            while dest.exists():
                n += 1
                dest = dest_dir / f"{p.stem}.{n}{p.suffix}"
            os.replace(p, dest)
            moved.append((p, dest, why))
        if moved:
            _fsync_dir(self.parts_dir)
        return moved

    def _all_parts(self) -> list[Path]:
        if not self.parts_dir.is_dir():
            return []
        return sorted(p for p in self.parts_dir.iterdir() if p.suffix == ".parquet" and not p.name.startswith("."))

    def _part_name(self, tag: str = "") -> str:
        return f"part-{time.time_ns():020d}-{os.getpid()}-{next(_counter):06d}{tag}.parquet"

    def clean_tmp(self) -> int:
        """Remove temporary files left by a killed writer; their number."""
        n = 0
        if self.parts_dir.is_dir():
            for p in self.parts_dir.glob(".tmp-*"):
                p.unlink(missing_ok=True)
                n += 1
        return n

    def write_part(self, rows: list[dict[str, Any]]) -> Path:
        """Write ``rows`` as one new part file, atomically (tmp + fsync + rename); its path."""
        if not rows:
            raise ValueError("write_part needs at least one row")
        self.parts_dir.mkdir(parents=True, exist_ok=True)
        # every key of every row (pyarrow's from_pylist would take the columns of the first row only)
        names = list(dict.fromkeys(k for r in rows for k in r))
        table = pa.table({k: pa.array([r.get(k) for r in rows]) for k in names})
        name = self._part_name()
        tmp = self.parts_dir / f".tmp-{uuid.uuid4().hex}.parquet"
        try:
            with open(tmp, "wb") as fh:
                pq.write_table(table, fh, compression="zstd")
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self.parts_dir / name)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        _fsync_dir(self.parts_dir)
        return self.parts_dir / name

    # -- compaction ---------------------------------------------------------------------------------------
    def compact(self) -> int:
        """Merge the part files into one part (rows in part order, columns unified as :meth:`read_table`
        unifies them); the number of parts merged (0: there was at most one).  Crash-safe (module
        docstring); a sweep calls it under its lock."""
        self.finish_compaction()
        parts = self.part_files()
        if len(parts) <= 1:
            return 0
        schema = pa.unify_schemas([pq.read_schema(p).remove_metadata() for p in parts],
                                  promote_options="permissive")
        schema = schema.with_metadata({MERGED_FROM: json.dumps([p.name for p in parts]).encode()})
        name = self._part_name(MERGED)
        tmp = self.parts_dir / f".tmp-{uuid.uuid4().hex}.parquet"
        try:
            with pq.ParquetWriter(tmp, schema, compression="zstd") as writer:
                block: list[pa.Table] = []
                for p in parts:
                    block.append(_conform(pq.read_table(p), schema))
                    if sum(t.num_rows for t in block) >= MERGED_ROW_GROUP:
                        writer.write_table(pa.concat_tables(block), row_group_size=MERGED_ROW_GROUP)
                        block = []
                if block:
                    writer.write_table(pa.concat_tables(block), row_group_size=MERGED_ROW_GROUP)
            _fsync_file(tmp)
            os.replace(tmp, self.parts_dir / name)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        _fsync_dir(self.parts_dir)
        self._remove_parts(parts)
        return len(parts)

    def finish_compaction(self) -> int:
        """Remove the parts a merged part replaces (left by a compaction killed before it removed
        them); their number."""
        files = self._all_parts()
        replaced = _replaced(files)
        stale = [p for p in files if p.name in replaced]
        self._remove_parts(stale)
        return len(stale)

    def _remove_parts(self, parts: list[Path]) -> None:
        for p in parts:
            p.unlink(missing_ok=True)
        if parts:
            _fsync_dir(self.parts_dir)

    # -- reading ----------------------------------------------------------------------------------------
    def run_ids(self, *, skip_unreadable: bool = False) -> list[str]:
        """Run-ids of every row, in part order (only the ``run_id`` column is read).  An unreadable part
        raises OutputError naming it (``skip_unreadable``: its rows are left out)."""
        out: list[str] = []
        for p in self.part_files():
            if skip_unreadable and part_problem(p) is not None:
                continue
            out.extend(self._read(p, columns=["run_id"]).column("run_id").to_pylist())
        return out

    def _read(self, p: Path, columns: list[str] | None = None) -> pa.Table:
        """One part (``pq.read_table``), or OutputError naming it and what to do."""
        why = part_problem(p)
        if why is None:
            try:
                return pq.read_table(p, columns=columns)
            except (OSError, pa.ArrowException) as exc:
                why = _short(exc)
        raise errors.OutputError(
            f"part file {str(p)!r} cannot be read ({why}): resume the sweep (nh-mujoco sweep STUDY --out "
            f"{str(self.root)} --resume) to move it into {UNREADABLE}/ and run its runs again")

    def read_table(self) -> pa.Table:
        """All rows (columns unified across parts: a column a part lacks is null there)."""
        tables = [self._read(p).replace_schema_metadata(None) for p in self.part_files()]
        if not tables:
            return pa.table({"run_id": pa.array([], pa.string())})
        return pa.concat_tables(tables, promote_options="permissive")

    def read(self) -> pd.DataFrame:
        """All rows as a pandas DataFrame (no de-duplication, see the module docstring)."""
        df: pd.DataFrame = self.read_table().to_pandas()
        return df

    def duplicates(self) -> dict[str, int]:
        """{run_id: count} of run-ids that appear more than once (should be empty)."""
        counts: dict[str, int] = {}
        for rid in self.run_ids():
            counts[rid] = counts.get(rid, 0) + 1
        return {k: v for k, v in counts.items() if v > 1}

    # -- study record and lock --------------------------------------------------------------------------
    def read_study(self) -> dict[str, Any] | None:
        path = self.root / STUDY_FILE
        if not path.is_file():
            return None
        try:
            record: dict[str, Any] = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise errors.OutputError(f"{str(path)!r} cannot be read: {exc}") from None
        return record

    def write_study(self, record: dict[str, Any]) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = self.root / f".tmp-{uuid.uuid4().hex}.json"
        tmp.write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
        os.replace(tmp, self.root / STUDY_FILE)

    def lock(self) -> Lock:
        return Lock(self.root / LOCK_FILE)


class Lock:
    """An exclusive lock file (pid, host); a stale lock of a dead process on this host is taken over."""

    def __init__(self, path: Path):
        self.path = path
        self.held = False

    def acquire(self) -> None:
        me = {"pid": os.getpid(), "host": socket.gethostname()}
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    other = json.loads(self.path.read_text())
                except (OSError, ValueError):
                    other = {}
                if other.get("host") == me["host"] and not _alive(other.get("pid")):
                    self.path.unlink(missing_ok=True)   # the writer was killed: stale
                    continue
                raise errors.OutputError(
                    f"{str(self.path.parent)!r} is being written by another sweep (pid {other.get('pid')} on "
                    f"{other.get('host')}); wait for it, or remove {str(self.path)!r} if that process is "
                    f"gone") from None
            with os.fdopen(fd, "w") as fh:
                fh.write(json.dumps(me))
            self.held = True
            return
        raise errors.OutputError(f"cannot take the lock {str(self.path)!r}")   # pragma: no cover

    def release(self) -> None:
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False

    def __enter__(self) -> Lock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _alive(pid: Any) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _replaced(files: list[Path]) -> set[str]:
    """Names of the part files that the merged parts among ``files`` replace (an unreadable merged part
    replaces nothing: the parts it names, if still there, hold the rows)."""
    out: set[str] = set()
    for p in files:
        if p.stem.endswith(MERGED):
            try:
                meta = pq.read_schema(p).metadata or {}
                out.update(json.loads(meta.get(MERGED_FROM, b"[]")))
            except (OSError, ValueError, pa.ArrowException):
                continue
    return out


def part_problem(p: Path) -> str | None:
    """Why the part file ``p`` cannot be read as rows of a sweep, or None."""
    try:
        schema = pq.read_schema(p)
    except (OSError, pa.ArrowException) as exc:
        return _short(exc)
    if "run_id" not in schema.names:
        return f"no run_id column (columns: {', '.join(schema.names[:5]) or 'none'}): not a part of a sweep"
    return None


def _short(exc: BaseException) -> str:
    """One line of a pyarrow error, without the path it repeats."""
    msg = re.sub(r"^Could not open Parquet input source '[^']*': ", "", " ".join(str(exc).split()))
    return f"{type(exc).__name__}: {msg.split('. ')[0].rstrip('.')}"


def _conform(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """``table`` with the columns of ``schema`` (cast to its types; a missing column: nulls)."""
    cols = []
    names = set(table.column_names)
    for field in schema:
        if field.name in names:
            col = table.column(field.name)
            cols.append(col if col.type == field.type else col.cast(field.type))
        else:
            cols.append(pa.nulls(table.num_rows, field.type))
    return pa.Table.from_arrays(cols, schema=schema)


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def row_config(root: str | os.PathLike[str], run_id: str) -> dict[str, Any]:
    """The resolved run config (run.json ``config``) of the row ``run_id`` of the sweep results in
    ``root``: its part files, or the ``results.parquet`` a study report ships."""
    store = ResultStore(root)
    sources = store.part_files() or [p for p in [Path(root) / "results.parquet"] if p.is_file()]
    if not sources:
        raise errors.BadParameterError(f"{str(root)!r} holds no sweep results (no part files, no results.parquet)")
    rows = 0
    for p in sources:
        table = store._read(p, columns=["run_id", "status", "resolved_json", "error"])
        ids = table.column("run_id").to_pylist()
        rows += len(ids)
        if run_id in ids:
            row = {k: table.column(k)[ids.index(run_id)].as_py() for k in ("status", "resolved_json", "error")}
            if not row["resolved_json"]:
                raise errors.BadParameterError(f"run {run_id} of {str(root)!r} ended as {row['status']!r} before "
                                               f"it ran ({row['error']}); there is nothing to replay")
            return dict(json.loads(row["resolved_json"]))
    raise errors.BadParameterError(f"no run {run_id!r} in {str(root)!r} ({rows} rows)")
