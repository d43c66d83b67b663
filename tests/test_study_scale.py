"""Studies at scale (issue 10 §4): runs counted without expanding them, the run limit, streamed
expansion (one validated RunConfig per setting, the same run-ids), the run digest of study.json,
resume of an extended study, and the compaction of part files (crash-safe).

The sweeps here run the 4-run tiny study of ``test_studies`` (2 s of simulated time per run).
"""

from __future__ import annotations

import glob
import itertools
import json
import time
import tracemalloc
from pathlib import Path

import pandas as pd
import pytest
from study_common import MIXED, TINY, frame, write

from nh_mujoco import errors
from nh_mujoco.runs import RunConfig
from nh_mujoco.studies import cli as studies_cli
from nh_mujoco.studies import expand, spec, store, sweep
from nh_mujoco.studies.keys import run_config

REPO = Path(__file__).resolve().parents[1]



CASES = """
[study]
name = "cases"
[base]
t_final = 1.0
[[case]]
name = "uni"
vehicle = "unicycle"
controller = "aicardi"
[case.initial]
grid = {x = [-1.0, 0.0, 1.0], y = [1.0, 2.0], theta = 0.5}
[[case]]
name = "car"
vehicle = "car"
controller = "homogeneous_tv"
q0_chained = [0.3, 0.4, 0.2, 0.5]
[grid]
latency = [0, 1]
[[zip]]
friction = [0.5, 1.0, 1.5]
"""


def big(n_keys: int) -> str:
    """A unicycle study of 10**n_keys runs: n_keys grid keys of 10 values each."""
    keys = ["friction", "latency", "t_final", "tol", "wheel_kv", "speed", "practical_radius"][:n_keys]
    values = {"friction": [0.1 * i for i in range(1, 11)], "latency": list(range(10)),
              "t_final": [1.0 + i for i in range(10)], "tol": [1e-6 * (i + 1) for i in range(10)],
              "wheel_kv": [2.0 + i for i in range(10)], "speed": [1.0 + 0.1 * i for i in range(10)],
              "practical_radius": [0.01 * (i + 1) for i in range(10)]}
    grid = "\n".join(f"{k} = {json.dumps(values[k])}" for k in keys)
    return f"""
[study]
name = "big"
[base]
vehicle = "unicycle"
controller = "aicardi"
q0 = [-1.0, 1.0, 2.0]
[grid]
{grid}
"""




def parser():
    import argparse
    p = argparse.ArgumentParser()
    studies_cli.add_parsers(p.add_subparsers(dest="command"))
    return p


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny study, swept in this process one run per chunk (4 parts, then compacted into 1)."""
    d = tmp_path_factory.mktemp("tiny")
    path = write(d, TINY, "tiny.toml")
    study = spec.load_study(path)
    res = sweep.run_sweep(study, d / "ref", workers=0, chunk_size=1, progress=False)
    assert res.written == 4 and res.remaining == 0
    return {"dir": d, "path": path, "study": study, "out": d / "ref", "res": res, "df": frame(d / "ref")}


# --- 1. counting, the dry run ------------------------------------------------------------------------


@pytest.mark.parametrize("text, n", [(MIXED, 96), (CASES, 3 * 2 * 2 * 3 + 1 * 2 * 3), (TINY, 4)])
def test_the_count_follows_from_the_parsed_file(text, n):
    study = spec.parse_study(text, check=False)
    assert study.n_runs == n == len(spec.parse_study(text).runs)
    assert [c["n_ics"] for c in study.cases] == ([6, 1] if text is CASES else [2])


def test_dry_run_of_ten_million_runs_builds_no_run(tmp_path, capsys, monkeypatch):
    path = write(tmp_path, big(7), "big.toml")

    def no_run(*args, **kwargs):
        raise AssertionError("a dry run builds no RunConfig")

    monkeypatch.setattr(expand, "run_config", no_run)
    monkeypatch.setattr(RunConfig, "build", no_run)
    t = time.perf_counter()
    rc = studies_cli.main(["sweep", str(path), "--out", str(tmp_path / "out"), "--dry-run"])
    elapsed = time.perf_counter() - t
    out = capsys.readouterr().out
    with capsys.disabled():
        print(f"\ndry run of 10^7 runs: {elapsed:.3f} s")
    assert rc == 0 and elapsed < 5.0, (rc, elapsed)
    assert "big: 10000000 runs" in out and "friction [grid: 10]" in out and "practical_radius [grid: 10]" in out
    assert "limit of 1000000" in out and "--allow-large" in out
    assert not (tmp_path / "out").exists()


def test_dry_run_within_the_limit_checks_every_run(tmp_path, capsys):
    bad = write(tmp_path, TINY.replace("friction = [0.1, 1.0]", "friction = [1.0, -0.1]"))
    assert studies_cli.main(["sweep", str(bad), "--out", str(tmp_path / "o"), "--dry-run"]) == 2
    captured = capsys.readouterr()
    assert "tiny: 4 runs" in captured.out and "run 1" in captured.err and "friction" in captured.err


# --- 2. the run limit --------------------------------------------------------------------------------


def test_a_study_over_the_limit_is_refused_in_one_line(tmp_path, capsys):
    path = write(tmp_path, big(7), "big.toml")
    rc = studies_cli.main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "0"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert "10000000 runs" in err and "limit of 1000000" in err and "--allow-large" in err
    assert not (tmp_path / "out").exists()
    assert sweep.RUN_LIMIT == 10 ** 6
    with pytest.raises(errors.BadParameterError, match="--allow-large"):
        sweep.run_sweep(spec.load_study(path, check=False), tmp_path / "api", workers=0)


def test_allow_large_and_max_runs(tiny, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sweep, "RUN_LIMIT", 3)
    p = parser()
    base = ["sweep", str(tiny["path"]), "--workers", "0", "--no-progress"]
    with pytest.raises(errors.BadParameterError, match=r"4 runs, more than the limit of 3 runs: pass --allow-large"):
        studies_cli.cmd_sweep(p.parse_args(base + ["--out", str(tmp_path / "a"), "--max-runs", "1"]))
    assert not (tmp_path / "a").exists()
    # --max-runs keeps its meaning: at most N of the pending runs
    out = tmp_path / "b"
    assert studies_cli.cmd_sweep(p.parse_args(base + ["--out", str(out), "--allow-large", "--max-runs", "1"])) == 1
    assert "1 run(s) written this time" in capsys.readouterr().out
    rec = json.loads((out / store.STUDY_FILE).read_text())
    assert "--allow-large" in rec["command"]
    assert studies_cli.cmd_sweep(p.parse_args(base + ["--out", str(out), "--allow-large", "--resume"])) == 0
    assert "3 run(s) written this time" in capsys.readouterr().out
    pd.testing.assert_frame_equal(frame(out), tiny["df"], check_exact=True, check_dtype=False)


# --- 3. streamed expansion, run-ids, the digest ----------------------------------------------------------


def test_streaming_yields_the_first_runs_without_expanding_the_rest():
    study = spec.parse_study(big(5), check=False)
    assert study.n_runs == 10 ** 5
    tracemalloc.start()
    t = time.perf_counter()
    first = list(itertools.islice(study.iter_runs(), 10))
    elapsed = time.perf_counter() - t
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"\nfirst 10 of 10^5 runs: {elapsed:.3f} s, peak {peak / 1e6:.1f} MB")
    assert [r.index for r in first] == list(range(10)) and elapsed < 5.0 and peak < 30e6
    assert [r.run_id for r in first] == [run_config(r.config).run_id() for r in first]
    assert "runs" not in study.__dict__            # nothing materialised


@pytest.mark.parametrize("text", [MIXED, CASES, TINY.replace('points = [[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]',
                                                             'grid = {x1 = [-0.5, 0.5], x2 = 0.0, x3 = [0.0, 0.2], '
                                                             'x4 = [1.0, 2.0]}')])
def test_both_orders_give_the_runs_of_a_run_config_each(text, monkeypatch):
    study = spec.parse_study(text, check=False)
    by_index = list(study.iter_runs())
    batched = list(study.iter_runs(order="batch"))
    assert [r.index for r in by_index] == list(range(study.n_runs))
    assert sorted(batched, key=lambda r: r.index) == by_index
    # the run-ids derived from one template per setting are the run-ids of a RunConfig per run
    assert [r.run_id for r in by_index] == [run_config(r.config).run_id() for r in by_index]
    assert [r.labels["q0_physical"] for r in by_index] == [[float(v) for v in run_config(r.config).q0[0]]
                                                            for r in by_index]
    # the index order without templates (a case with more axis points than the cache) gives the same
    monkeypatch.setattr(expand, "TEMPLATE_CACHE", 0)
    assert list(study.iter_runs()) == by_index


@pytest.mark.slow
def test_shipped_studies_run_ids_are_those_of_a_run_config_per_run():
    """Every shipped study (13,000+ runs, a RunConfig built per run: ~9 s, so slow; the same check on
    small studies is in the default suite)."""
    for path in sorted(glob.glob(str(REPO / "studies" / "*.toml"))):
        study = spec.load_study(path)
        assert len(study.runs) == study.n_runs
        assert [r.run_id for r in study.runs] == [run_config(r.config).run_id() for r in study.runs], path


def test_a_template_is_built_once_per_setting(monkeypatch):
    text = TINY.replace('points = [[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]',
                        'grid = {x1 = [-0.5, 0.5], x2 = 0.0, x3 = [0.0, 0.2, 0.4], x4 = 1.0}')
    built = []
    real = expand.run_config
    monkeypatch.setattr(expand, "run_config", lambda config: built.append(1) or real(config))
    for order in ("index", "batch"):
        built.clear()
        assert len(list(spec.parse_study(text, check=False).iter_runs(order=order))) == 12
        assert len(built) == 2, order                   # 2 frictions, 6 initial states each


def test_duplicate_runs_are_still_refused():
    text = TINY.replace("[grid]\nfriction = [0.1, 1.0]", "[sample]\nn = 6\nlatency = {dist = 'integers', low = 0, "
                                                          "high = 1}")
    for order in ("index", "batch"):
        with pytest.raises(errors.BadParameterError, match=r"runs \d+ and \d+ have the same configuration"):
            list(spec.parse_study(text, check=False).iter_runs(order=order))
    twins = """
[study]
name = "twins"
[base]
vehicle = "car"
controller = "homogeneous_tv"
q0_chained = [0.3, 0.4, 0.2, 0.5]
[[case]]
name = "a"
[[case]]
name = "b"
friction = 1.0
"""
    with pytest.raises(errors.BadParameterError, match="runs 0 and 1 have the same configuration"):
        spec.parse_study(twins)


def test_study_json_records_a_digest_and_lists_the_ids_of_small_studies(monkeypatch):
    study = spec.parse_study(MIXED)
    rec = study.record()
    ids = [r.run_id for r in study.runs]
    assert rec["n_runs"] == 96 and rec["run_ids"] == ids
    import hashlib
    assert rec["run_ids_sha256"] == hashlib.sha256("".join(f"{i}\n" for i in ids).encode()).hexdigest()
    monkeypatch.setattr(expand, "RECORD_RUN_IDS", 10)
    large = spec.parse_study(MIXED).record()
    assert "run_ids" not in large and large["run_ids_sha256"] == rec["run_ids_sha256"]


def test_a_sweep_streams_its_runs(tiny, tmp_path, monkeypatch):
    def materialised(self):
        raise AssertionError("a sweep does not hold every run")
    monkeypatch.setattr(expand.Study, "runs", property(materialised))
    study = spec.load_study(tiny["path"], check=False)
    res = sweep.run_sweep(study, tmp_path / "s", workers=0, chunk_size=2, progress=False)
    assert res.written == 4 and res.compacted == 2      # two chunks of 2 runs: 2 parts, merged
    pd.testing.assert_frame_equal(frame(tmp_path / "s"), tiny["df"], check_exact=True, check_dtype=False)


# --- 4. compaction and resume ----------------------------------------------------------------------------


def test_a_completed_sweep_is_compacted_and_resumes(tiny, tmp_path, monkeypatch):
    assert tiny["res"].compacted == 4
    parts = store.ResultStore(tiny["out"]).part_files()
    assert len(parts) == 1 and parts[0].name.endswith("-merged.parquet")
    out = tmp_path / "r"
    import shutil
    shutil.copytree(tiny["out"], out)
    (before,) = store.ResultStore(out).part_files()
    # a resumed complete sweep writes nothing
    res = sweep.run_sweep(tiny["study"], out, workers=0, resume=True, progress=False)
    assert res.written == 0 and res.already_done == 4 and res.compacted == 0
    assert store.ResultStore(out).part_files() == [before]
    # a study extended with new runs resumes with those only, without listing its run-ids
    monkeypatch.setattr(expand, "RECORD_RUN_IDS", 1)
    extended = spec.parse_study(TINY.replace("friction = [0.1, 1.0]", "friction = [0.1, 1.0, 0.5]"),
                                source_name="ext.toml")
    res = sweep.run_sweep(extended, out, workers=0, resume=True, chunk_size=1, progress=False)
    assert (res.already_done, res.written, res.remaining, res.compacted) == (4, 2, 0, 3)
    df = frame(out)
    assert df["run_id"].is_unique and sorted(df["run_id"]) == sorted(r.run_id for r in extended.runs)
    old = df[df["run_id"].isin(tiny["df"]["run_id"])].reset_index(drop=True)
    pd.testing.assert_frame_equal(old, tiny["df"], check_exact=True, check_dtype=False)
    rec = json.loads((out / store.STUDY_FILE).read_text())
    assert rec["n_runs"] == 6 and "run_ids" not in rec
    # a study whose runs miss some rows is another study
    other = spec.parse_study(TINY.replace("friction = [0.1, 1.0]", "friction = [0.1, 2.0]"), source_name="o.toml")
    with pytest.raises(errors.OutputError, match="different study expansion.*4 of its 6 row"):
        sweep.run_sweep(other, out, workers=0, resume=True, progress=False)


def test_an_incomplete_sweep_is_not_compacted(tiny, tmp_path):
    res = sweep.run_sweep(tiny["study"], tmp_path / "p", workers=0, chunk_size=1, max_runs=3, progress=False)
    assert res.written == 3 and res.compacted == 0 and len(store.ResultStore(tmp_path / "p").part_files()) == 3


def _synthetic(root: Path) -> store.ResultStore:
    st = store.ResultStore(root)
    st.write_part([{"run_id": "a", "x": 1.0, "status": "ok"}, {"run_id": "b", "x": 2.0, "status": "ok"}])
    st.write_part([{"run_id": "c", "x": None, "status": "error", "error": "boom"}])
    st.write_part([{"run_id": "d", "x": 4.0, "status": "ok", "n": 3}])
    return st


def test_compaction_keeps_rows_and_columns(tmp_path):
    st = _synthetic(tmp_path / "r")
    before = st.read()
    assert st.compact() == 3
    (merged,) = st.part_files()
    assert merged.name.endswith("-merged.parquet") and not list(st.parts_dir.glob(".tmp-*"))
    pd.testing.assert_frame_equal(st.read(), before)
    assert pd.read_parquet(st.parts_dir).sort_values("run_id").reset_index(drop=True).equals(
        before.reset_index(drop=True))
    assert st.compact() == 0 and st.part_files() == [merged]
    st.write_part([{"run_id": "e", "x": 5.0, "status": "ok"}])
    assert st.compact() == 2 and list(st.read()["run_id"]) == ["a", "b", "c", "d", "e"]


@pytest.mark.parametrize("step", ["write", "rename", "remove-some", "remove-none"])
def test_a_crash_in_compaction_loses_and_doubles_no_row(tmp_path, monkeypatch, step):
    st = _synthetic(tmp_path / "r")
    before = st.read()
    real_remove = store.ResultStore._remove_parts
    if step == "write":
        def broken_write(self, table, *args, **kwargs):
            raise OSError("disk full")
        monkeypatch.setattr(store.pq.ParquetWriter, "write_table", broken_write)
    elif step == "rename":
        def broken_replace(src, dst):
            raise OSError("killed before the rename")
        monkeypatch.setattr(store.os, "replace", broken_replace)
    else:
        def broken_remove(self, parts):
            if not parts:                          # finish_compaction before the merge: nothing to remove
                return
            if step == "remove-some":
                real_remove(self, parts[:1])
            raise OSError("killed while removing the old parts")
        monkeypatch.setattr(store.ResultStore, "_remove_parts", broken_remove)
    with pytest.raises(OSError):
        st.compact()
    monkeypatch.undo()
    after = store.ResultStore(st.root)
    pd.testing.assert_frame_equal(after.read(), before)
    assert after.duplicates() == {} and sorted(after.run_ids()) == ["a", "b", "c", "d"]
    assert not list(st.parts_dir.glob(".tmp-*"))
    files = after._all_parts()
    if step in ("write", "rename"):
        assert len(files) == 3 and after.finish_compaction() == 0
    else:
        assert any(p.name.endswith("-merged.parquet") for p in files)
        assert after.finish_compaction() == (2 if step == "remove-some" else 3)
        (merged,) = after._all_parts()
        assert merged.name.endswith("-merged.parquet")
    pd.testing.assert_frame_equal(after.read(), before)


class Killed(BaseException):
    """The sweep process killed (no handler runs)."""


def test_a_sweep_resumes_after_a_crashed_compaction(tiny, tmp_path, monkeypatch, capsys):
    out = tmp_path / "c"

    def broken_remove(self, parts):
        if len(parts) > 1:
            raise Killed()

    monkeypatch.setattr(store.ResultStore, "_remove_parts", broken_remove)
    with pytest.raises(Killed):
        sweep.run_sweep(tiny["study"], out, workers=0, chunk_size=1, progress=False)
    monkeypatch.undo()
    st = store.ResultStore(out)
    assert len(st._all_parts()) == 5 and len(st.part_files()) == 1 and st.duplicates() == {}
    pd.testing.assert_frame_equal(frame(out), tiny["df"], check_exact=True, check_dtype=False)
    res = sweep.run_sweep(tiny["study"], out, workers=0, resume=True, progress=False)
    assert res.written == 0 and res.already_done == 4 and len(st._all_parts()) == 1
    pd.testing.assert_frame_equal(frame(out), tiny["df"], check_exact=True, check_dtype=False)
    # a compaction that fails (disk full) leaves the parts and the completed sweep succeeds

    def full(table, schema):
        raise OSError("disk full")

    monkeypatch.setattr(store, "_conform", full)
    res = sweep.run_sweep(tiny["study"], tmp_path / "full", workers=0, chunk_size=2, progress=False)
    assert res.remaining == 0 and res.compacted == 0 and "were not merged: disk full" in capsys.readouterr().err
    assert len(store.ResultStore(tmp_path / "full").part_files()) == 2


def test_a_report_counts_missing_runs_of_a_study_too_large_to_list_them():
    from nh_mujoco.studies.report.analysis import missing_runs
    df = pd.DataFrame({"run_id": ["a", "b", "b"]})
    assert missing_runs({"n_runs": 5}, df) == 3 and missing_runs({"n_runs": 2}, df) == 0
    assert missing_runs({"run_ids": ["a", "c"], "n_runs": 2}, df) == 1


def test_the_shipped_10k_study_counts_ten_thousand_runs_without_expanding():
    path = Path(__file__).resolve().parents[1] / "studies" / "robustness_10k.toml"
    t0 = time.perf_counter()
    study = spec.load_study(path, check=False)
    assert study.n_runs == 10_000 and time.perf_counter() - t0 < 5.0
    first = next(iter(study.iter_runs()))
    assert first.config["params"]["t_final"] == 40.0 and "payload" in first.config["params"]
