"""Dynamic-robustness studies: study files, run-ids, sweeps on Dask, resume, error rows, reports.

Tiny studies (2-6 runs of 1-2 s of simulated time) keep the default part fast; the killed-worker
retry and the default LocalCluster path are marked slow.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from study_common import MIXED, TINY, frame, write

import nh_mujoco
from nh_mujoco import errors
from nh_mujoco.runs import RunConfig
from nh_mujoco.studies import cli as studies_cli
from nh_mujoco.studies import execute, report, spec, store, sweep

REPO = Path(__file__).resolve().parents[1]


UNI = """
[study]
name = "uni"
[base]
vehicle = "unicycle"
controller = "aicardi"
q0 = [-1.0, 1.0, 2.0]
t_final = {t}
dt = 0.01
[grid]
{grid}
"""


def parse(text: str, name: str = "t.toml") -> spec.Study:
    return spec.parse_study(text, source_name=name)




def assert_same_rows(a: pd.DataFrame, b: pd.DataFrame) -> None:
    assert list(a["run_id"]) == list(b["run_id"])
    assert a["run_id"].is_unique and b["run_id"].is_unique
    pd.testing.assert_frame_equal(a, b, check_exact=True, check_dtype=False)


@pytest.fixture(scope="module")
def tiny_ref(tmp_path_factory):
    """The tiny study (2 ICs x 2 frictions, 2 s), run uninterrupted in this process."""
    d = tmp_path_factory.mktemp("tiny")
    path = write(d, TINY, "tiny.toml")
    study = spec.load_study(path)
    res = sweep.run_sweep(study, d / "ref", workers=0, progress=False)
    assert res.written == 4 and res.remaining == 0
    return {"dir": d, "path": path, "study": study, "out": d / "ref", "df": frame(d / "ref")}


# --- validation ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("text, cls, needles", [
    (TINY + "\n[grdi]\nfriction = [1.0]\n", errors.UnknownNameError, ["'grdi'", "allowed:", "grid", "sample"]),
    (TINY.replace("friction = [0.1, 1.0]", "fricton = [0.1, 1.0]"), errors.UnknownNameError,
     ["'fricton'", "[grid]", "allowed:", "friction", "steer_rate", "noise.theta", "wheel_kv"]),
    (TINY.replace("friction = [0.1, 1.0]", "engine = ['batch']"), errors.UnknownNameError,
     ["'engine'", "executor"]),
    (TINY + "\n[sample]\nn = 3\nwheel_kv = {dist = 'gauss', mean = 1, std = 1}\n", errors.UnknownNameError,
     ["'gauss'", "choice", "integers", "loguniform", "normal", "uniform"]),
    (TINY + "\n[sample]\nn = 3\nwheel_kv = {dist = 'uniform', low = 1}\n", errors.BadParameterError,
     ["wheel_kv", "'high' missing"]),
    (TINY.replace("t_final = 2.0", "t_final = 2.0\nfriction = 0.5"), errors.BadParameterError,
     ["'friction'", "[base]", "[grid]"]),
    (TINY.replace("[0.3, 0.4, 0.2, 0.5],", "[0.3, 0.4, 0.2],"), errors.BadShapeError,
     ["points[0]", "4 values", "x1, x2, x3, x4"]),
    (TINY.replace("friction = [0.1, 1.0]", "friction = [-0.1, 1.0]"), errors.BadParameterError,
     ["run 0", "friction=-0.1", "friction must be a finite number >= 0"]),
    (TINY.replace("friction = [0.1, 1.0]", "latency = [0.5, 1]"), errors.BadParameterError,
     ["latency", "integer"]),
    (TINY.replace("friction = [0.1, 1.0]", "noise.psi = [0.1]"), errors.UnknownNameError,
     ["'noise.psi'", "noise.phi", "noise.theta", "noise.x", "noise.y"]),
    (TINY.replace("friction = [0.1, 1.0]", "friction = [0.1]\nseeds = [0, 1]"), errors.BadParameterError,
     ["'seeds' is a top-level key", "above the first [table]"]),
    (TINY.replace('controller = "homogeneous_tv"', 'controller = "aicardi"'), errors.UnknownNameError,
     ["aicardi", "car"]),
    (TINY.replace("dt = 0.01", "dt = 0.003"), errors.BadParameterError, ["dt", "multiple"]),
    (TINY.replace("friction = [0.1, 1.0]", "friction = [0.1, 0.1]"), errors.BadParameterError,
     ["[grid] friction", "twice"]),
    (TINY + "\n[report]\nheatmap = ['friction']\n", errors.BadParameterError, ["heatmap", "two axis names"]),
    (TINY + "\n[report]\nheatmap = ['friction', 'latency']\n", errors.UnknownNameError,
     ["'latency'", "friction", "q0_norm"]),
    ("[study\nname = 'x'", errors.BadParameterError, ["t.toml", "not valid TOML"]),
    (TINY.replace('coords = "chained"', 'coords = "polar"'), errors.UnknownNameError,
     ["'polar'", "chained", "physical"]),
])
def test_validation_errors_name_the_key(text, cls, needles):
    with pytest.raises(cls) as exc:
        parse(text)
    msg = str(exc.value)
    for needle in needles:
        assert needle in msg, (needle, msg)
    assert isinstance(exc.value, errors.NhMujocoError) and isinstance(exc.value, ValueError)


def test_missing_study_file_is_a_typed_error(tmp_path):
    with pytest.raises(errors.BadParameterError, match="not found"):
        spec.load_study(tmp_path / "nope.toml")


# --- expansion and run-ids ----------------------------------------------------------------------------




def test_expansion_counts_axes_and_labels():
    s = parse(MIXED)
    # 2 ICs x (2 latency x 2 friction) x 2 zip x 3 samples x 2 seeds
    assert len(s.runs) == 2 * 4 * 2 * 3 * 2 == 96
    assert len({r.run_id for r in s.runs}) == 96
    assert [a.key for a in s.axes] == ["latency", "friction", "noise.x", "noise.theta", "wheel_kv", "gamma",
                                      "seed", "ic"]
    params = [r.config["params"] for r in s.runs]
    assert {p["seed"] for p in params} == {5, 6}
    assert {p["friction"] for p in params} == {0.3, 1.0} and all(isinstance(p["friction"], float) for p in params)
    assert all(isinstance(p["latency"], int) for p in params)
    # zip: the keys move together
    assert {(p["noise.x"], p["noise.theta"]) for p in params} == {(0.0, 0.0), (0.001, 0.002)}
    # sampled: 3 draws, each within its distribution, the same across the other axes
    kv = sorted({p["wheel_kv"] for p in params})
    assert len(kv) == 3 and all(2.0 <= v <= 6.0 for v in kv)
    assert {r.labels["sample"] for r in s.runs} == {0, 1, 2}
    assert {r.labels["ic"] for r in s.runs} == {0, 1}
    assert s.runs[0].labels["q0_physical"] == [-1.0, 1.0, 2.0]


def test_run_id_is_sha256_of_the_resolved_run_config_and_stable():
    s = parse(TINY)
    r = s.runs[0]
    cfg = RunConfig.build("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.5], backend="mujoco",
                          settings={"friction": 0.1, "t_final": 2.0, "dt": 0.01})
    canon = json.dumps(cfg.identity(), sort_keys=True, separators=(",", ":"))
    assert r.run_id == cfg.run_id() == hashlib.sha256(canon.encode()).hexdigest()[:16]
    # a study that spells out a package default is the same run
    assert parse(TINY.replace("dt = 0.01", "dt = 0.01\nspeed = 2.0\nseed = 0")).runs[0].run_id == r.run_id
    # same config -> same id: key order, integer vs float spelling, case name and file name do not matter
    reordered = """
[grid]
friction = [1, 0.1]
[initial]
points = [[0.2, 0.1, 0.1, 0.3], [0.3, 0.4, 0.2, 0.5]]
coords = "chained"
[base]
dt = 0.01
t_final = 2
controller = "homogeneous_tv"
vehicle = "car"
[study]
name = "other_name"
"""
    s2 = spec.parse_study(reordered, source_name="elsewhere.toml")
    assert {x.run_id for x in s2.runs} == {x.run_id for x in s.runs}
    assert parse(TINY).runs[0].run_id == r.run_id                      # repeatable
    # different -> different
    s3 = parse(TINY.replace("friction = [0.1, 1.0]", "friction = [0.1, 1.0000001]"))
    assert s3.runs[0].run_id == r.run_id and s3.runs[1].run_id != s.runs[1].run_id
    s4 = parse(TINY.replace("t_final = 2.0", "t_final = 3.0"))
    assert not ({x.run_id for x in s4.runs} & {x.run_id for x in s.runs})


def test_sampling_is_seeded_and_per_key():
    a = parse(MIXED)
    b = parse(MIXED.replace('gamma = {dist = "choice", values = [0.5, 1.0]}', ""))
    kv_a = [r.config["params"]["wheel_kv"] for r in a.runs if r.labels["sample"] >= 0][:3]
    kv_b = [r.config["params"]["wheel_kv"] for r in b.runs if r.labels["sample"] >= 0][:3]
    assert kv_a == kv_b                                   # dropping a sampled key leaves the others' draws
    c = parse(MIXED.replace("seed = 11", "seed = 12"))
    assert {r.config["params"]["wheel_kv"] for r in c.runs} != {r.config["params"]["wheel_kv"] for r in a.runs}


def test_initial_grid_and_sample_sets():
    grid = TINY.replace('points = [[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]',
                        'grid = {x1 = [-0.5, 0.5], x2 = 0.0, x3 = [0.0, 0.2, 0.4], x4 = 1.0}')
    s = parse(grid)
    assert len(s.runs) == 2 * 3 * 2
    assert {tuple(r.config["q0_chained"]) for r in s.runs} == {(a, 0.0, c, 1.0) for a in (-0.5, 0.5)
                                                                for c in (0.0, 0.2, 0.4)}
    samp = TINY.replace('points = [[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]',
                        'sample = {n = 5, seed = 3, region = {x1 = [-1, 1], x2 = [0, 0.5], x3 = 0.1, x4 = [-2, 2]}}')
    s = parse(samp)
    pts = np.array([r.config["q0_chained"] for r in s.runs[::2]])
    assert pts.shape == (5, 4) and np.all(pts[:, 2] == 0.1)
    assert np.all((pts[:, 0] >= -1) & (pts[:, 0] <= 1) & (pts[:, 1] >= 0) & (pts[:, 1] <= 0.5))
    expect = np.array([-1, 0, 0.1, -2]) + np.array([2, 0.5, 0, 4]) * np.random.default_rng([3]).uniform(size=(5, 4))
    assert np.array_equal(pts, expect)


# --- execution: rows, errors, batching -----------------------------------------------------------------


def test_sweep_writes_the_expected_rows(tiny_ref):
    df, study = tiny_ref["df"], tiny_ref["study"]
    assert sorted(df["run_id"]) == sorted(r.run_id for r in study.runs)
    assert set(df["status"]) <= {"converged", "practical", "not_converged", "singular", "diverged"}
    assert sorted(df["friction"]) == [0.1, 0.1, 1.0, 1.0]
    for col in ("final_error_norm", "max_position_deviation", "rms_position_deviation", "max_heading_deviation",
                "saturation_any", "saturation_max", "slip_max", "ideal.final_error_norm", "q0_norm",
                "saturation_fraction.speed", "max_slip_speed.wheel_rl", "final_error.theta"):
        assert np.all(np.isfinite(df[col].to_numpy(dtype=float))), col
    assert (df["error"] == "").all() and (df["compared_until"] == 2.0).all()
    # each row is what the api gives for that config: the MuJoCo run and its ideal reference
    row = df[(df["friction"] == 0.1) & (df["ic"] == 0)].iloc[0]
    phys = nh_mujoco.simulate("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.5], backend="mujoco",
                              friction=0.1, t_final=2.0, dt=0.01)
    ideal = nh_mujoco.simulate("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.5], t_final=2.0, dt=0.01)
    assert row["status"] == phys.status
    assert row["final_error_norm"] == phys.metrics["final_error_norm"]
    assert row["ideal.final_error_norm"] == ideal.metrics["final_error_norm"]
    dp = np.hypot(*(phys.run(0).q[:, :2] - ideal.run(0).q[:, :2]).T)
    assert row["max_position_deviation"] == float(dp.max()) and row["max_position_deviation"] > 0.01
    assert row["saturation_fraction.acceleration"] == phys.metrics["saturation_fraction"]["acceleration"]
    cfg = json.loads(row["config_json"])
    assert spec.run_config(cfg).run_id() == row["run_id"] and cfg["params"]["friction"] == 0.1
    resolved = json.loads(row["resolved_json"])
    assert RunConfig.from_record(resolved).run_id() == row["run_id"]
    assert resolved["physics"]["friction"] == 0.1 and resolved["gains"]["k_h"] == 5.0
    assert json.loads(row["versions_json"])["mujoco"] == nh_mujoco.api.versions()["mujoco"]
    # the parts are a plain Parquet dataset
    assert len(pd.read_parquet(tiny_ref["out"] / "parts")) == 4


def test_batched_and_single_execution_give_identical_rows(tiny_ref):
    """The sweep ran the tiny study as one MuJoCo batch of 4 (2 frictions x 2 ICs: one structure); one
    by one, with a cold ideal cache, every row is the same: batching and chunking do not change a value."""
    payloads = [r.payload("tiny") for r in tiny_ref["study"].runs]
    chunks = sweep.make_chunks(list(tiny_ref["study"].runs), 1, True, sweep.MIN_BATCH)
    assert sorted(len(c) for c in chunks) == [4]
    execute.clear_cache()
    single = pd.DataFrame(execute.execute_chunk(payloads, batch=False)).drop(columns=["wall_time_s"])
    single = single[sorted(single.columns)].sort_values("run_id").reset_index(drop=True)
    assert_same_rows(single, tiny_ref["df"])


MODEL_VALUES = """
seeds = {count = 2, first = 3}
[study]
name = "values"
[base]
vehicle = "car"
controller = "homogeneous_tv"
t_final = 1.0
dt = 0.01
noise.theta = 0.01
[initial]
coords = "chained"
points = [[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]
[grid]
friction = [0.4, 1.0]
[[zip]]
chassis_mass = [25.0, 40.0]
chassis_com = [[0.5, 0.0, 0.02], [0.4, 0.02, 0.05]]
wheel_kv = [40.0, 30.0]
"""


def test_runs_differing_in_model_values_and_noise_batch_and_the_rows_do_not_depend_on_it(tmp_path):
    """Friction x payload (+ an MJCF gain) x noise seed x q0: one structure, so one MuJoCo batch in the
    default chunking; chunks of 5 and one run at a time (unbatched) give the same rows, bit for bit."""
    study = parse(MODEL_VALUES)
    assert len(study.runs) == 16
    assert len({sweep.batch_key(r.config) for r in study.runs}) == 1
    assert [len(c) for c in sweep.make_chunks(list(study.runs), 16, True, sweep.MIN_BATCH)] == [16]
    frames = {}
    for label, kw in (("default", {}), ("five", {"chunk_size": 5}), ("single", {"chunk_size": 1, "batch": False})):
        execute.clear_cache()
        res = sweep.run_sweep(study, tmp_path / label, workers=0, progress=False, **kw)
        assert res.written == 16 and not res.failed
        frames[label] = frame(tmp_path / label)
    df = frames["default"]
    assert (df["error"] == "").all() and df["chassis_mass"].nunique() == 2 and df["seed"].nunique() == 2
    assert df["final_error_norm"].nunique() == 16          # every axis changes the run
    assert_same_rows(frames["five"], df)
    assert_same_rows(frames["single"], df)


def test_a_run_that_raises_is_an_error_row(tmp_path, monkeypatch):
    # x2 = 5: phi = atan(5) = 1.37 rad, beyond the steering servos' ctrlrange (1.25 rad)
    text = TINY.replace("[[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]",
                        "[[0.3, 0.4, 0.2, 0.5], [0.0, 5.0, 0.0, 0.0], [0.2, 0.1, 0.1, 0.3]]")
    text = text.replace("friction = [0.1, 1.0]", "friction = [1.0]").replace("t_final = 2.0", "t_final = 1.0")
    study = parse(text)
    rows = execute.execute_chunk([r.payload("err") for r in study.runs])    # one batch: it raises, halves run
    good, bad, good2 = rows
    alone = execute.execute_chunk([study.runs[2].payload("err")])[0]
    assert good2["final_error_norm"] == alone["final_error_norm"] and good2["status"] == alone["status"]
    assert good["status"] != "error" and math.isfinite(good["final_error_norm"])
    assert bad["status"] == "error" and bad["error_type"] == "BadParameterError"
    assert "cannot be realised in MuJoCo" in bad["error"] and "ctrlrange" in bad["error"]
    assert "final_error_norm" not in bad and bad["run_id"] == study.runs[1].run_id and bad["q0_chained.x2"] == 5.0
    # an unexpected exception inside the run: a row with the message and the traceback
    real = execute.simulate

    def boom(config):
        if config.backend == "mujoco":
            raise RuntimeError("solver exploded")
        return real(config)

    def boom_many(configs):
        return [boom(c) for c in configs]

    monkeypatch.setattr(execute, "simulate", boom)
    monkeypatch.setattr(execute, "simulate_many", boom_many)   # the batched path
    (row,) = execute.execute_chunk([study.runs[0].payload("err")])
    assert row["status"] == "error" and row["error"] == "RuntimeError: solver exploded"
    assert "Traceback" in row["error_detail"] and "boom" in row["error_detail"]
    # ... and through a sweep: the error row is written, the sweep goes on
    out = tmp_path / "r"
    res = sweep.run_sweep(study, out, workers=0, progress=False)
    df = store.ResultStore(out).read()
    assert res.written == 3 and res.statuses == {"error": 3} and set(df["status"]) == {"error"}


# --- the store -------------------------------------------------------------------------------------------


def test_store_parts_are_atomic_and_reading_keeps_duplicates(tmp_path, monkeypatch):
    st = store.ResultStore(tmp_path / "r")
    st.write_part([{"run_id": "a", "x": 1.0}, {"run_id": "b", "x": 2.0}])
    import pyarrow.parquet as pq

    def broken(table, where, **kw):
        where.write(b"PAR1 half a file")
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", broken)
    with pytest.raises(OSError):
        st.write_part([{"run_id": "c", "x": 3.0}])
    monkeypatch.undo()
    assert len(st.part_files()) == 1 and not list(st.parts_dir.glob(".tmp-*"))
    assert st.run_ids() == ["a", "b"] and st.duplicates() == {}
    st.write_part([{"run_id": "b", "x": 2.0}, {"run_id": "d", "y": "a column the first row lacks"}])
    df = st.read()
    assert len(df) == 4 and list(df["run_id"]).count("b") == 2      # nothing is de-duplicated on read
    assert df["y"].tolist()[-1] == "a column the first row lacks" and df["y"].isna().sum() == 3
    assert st.duplicates() == {"b": 2}
    (st.root / store.STUDY_FILE).write_text(json.dumps({"name": "x", "axes": []}))
    with pytest.raises(errors.BadParameterError, match="more than once"):
        report.load(st.root)


# --- resume ----------------------------------------------------------------------------------------------


def test_resume_after_a_partial_sweep_gives_the_same_rows(tiny_ref, tmp_path):
    study, out = tiny_ref["study"], tmp_path / "r"
    first = sweep.run_sweep(study, out, workers=0, max_runs=1, progress=False)
    assert first.written == 1 and first.remaining == 3
    with pytest.raises(errors.OutputError, match="--resume"):
        sweep.run_sweep(study, out, workers=0, progress=False)
    second = sweep.run_sweep(study, out, workers=0, resume=True, chunk_size=1, progress=False)
    assert second.already_done == 1 and second.written == 3 and second.remaining == 0
    assert_same_rows(frame(out), tiny_ref["df"])
    third = sweep.run_sweep(study, out, workers=0, resume=True, progress=False)
    assert third.submitted == 0 and third.written == 0
    assert len(store.ResultStore(out).run_ids()) == 4
    other = parse(TINY.replace("friction = [0.1, 1.0]", "friction = [0.1, 0.5]"))
    with pytest.raises(errors.OutputError, match="different study"):
        sweep.run_sweep(other, out, workers=0, resume=True, progress=False)


def test_each_session_records_its_wall_time_and_the_report_sums_them(tiny_ref, tmp_path):
    from nh_mujoco.studies.report.files import write_report
    study, out = tiny_ref["study"], tmp_path / "w"
    first = sweep.run_sweep(study, out, workers=0, max_runs=1, progress=False)
    second = sweep.run_sweep(study, out, workers=0, resume=True, progress=False)
    sessions = store.ResultStore(out).read_study()["sessions"]
    assert [s["runs_written"] for s in sessions] == [1, 3] and not any(s["interrupted"] for s in sessions)
    assert [s["elapsed_s"] for s in sessions] == [round(first.elapsed, 1), round(second.elapsed, 1)]
    write_report(out, tmp_path / "rep")
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert summary["sweep_wall_time_s"] == pytest.approx(sessions[0]["elapsed_s"] + sessions[1]["elapsed_s"])
    wall = f"swept in {summary['sweep_wall_time_s']:.0f} s of wall time (2 session(s), workers 0)"
    assert wall in (tmp_path / "rep" / "report.md").read_text()


def test_resume_after_killing_the_sweep_process(tiny_ref, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "nh_mujoco.studies", "sweep", str(tiny_ref["path"]), "--out", str(out),
           "--workers", "0", "--chunk-size", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    parts = out / "parts"
    deadline = time.time() + 180
    try:
        while time.time() < deadline and proc.poll() is None:
            if parts.is_dir() and any(p.suffix == ".parquet" and not p.name.startswith(".") for p in parts.iterdir()):
                break
            time.sleep(0.01)
        assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.stderr.read()!r}"
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    done = store.ResultStore(out).run_ids()
    assert 1 <= len(done) < 4, done
    assert (out / store.LOCK_FILE).exists()           # the killed sweep's lock: stale, taken over below
    res = sweep.run_sweep(tiny_ref["study"], out, workers=0, resume=True, progress=False)
    assert res.already_done == len(done) and res.written == 4 - len(done)
    assert_same_rows(frame(out), tiny_ref["df"])
    assert not (out / store.LOCK_FILE).exists() and not list(parts.glob(".tmp-*"))


# --- Dask ---------------------------------------------------------------------------------------------


def test_sweep_on_an_existing_cluster_gives_the_same_rows(tiny_ref, tmp_path):
    from distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with pytest.raises(errors.BadParameterError, match="not both"):
            sweep.run_sweep(tiny_ref["study"], tmp_path / "x", workers=1, scheduler=cluster.scheduler_address)
        res = sweep.run_sweep(tiny_ref["study"], tmp_path / "dask", scheduler=cluster.scheduler_address,
                              progress=False)
    assert res.written == 4 and not res.failed
    assert_same_rows(frame(tmp_path / "dask"), tiny_ref["df"])
    rec = json.loads((tmp_path / "dask" / "study.json").read_text())
    assert rec["sessions"][0]["scheduler"] == cluster.scheduler_address and rec["n_runs"] == 4


@pytest.mark.slow
def test_local_cluster_default_path(tiny_ref, tmp_path, capsys):
    p = argparse.ArgumentParser()
    studies_cli.add_parsers(p.add_subparsers(dest="command"))
    out = tmp_path / "lc"
    args = p.parse_args(["sweep", str(tiny_ref["path"]), "--out", str(out), "--workers", "2", "--no-progress"])
    assert studies_cli.cmd_sweep(args) == 0
    assert_same_rows(frame(out), tiny_ref["df"])


@pytest.mark.slow
def test_a_killed_worker_s_task_is_retried(tmp_path):
    """SIGKILL one of two workers mid-sweep: the nanny restarts it, the scheduler reruns its task;
    every run has exactly one row, equal to an in-process sweep."""
    from distributed import Client, LocalCluster
    study = parse(UNI.format(t=3.0, grid="friction = [0.1, 0.2, 0.3, 0.5, 0.7, 1.0]\nlatency = [0, 1]"))
    ref = tmp_path / "ref"
    sweep.run_sweep(study, ref, workers=0, progress=False)
    out = tmp_path / "dask"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            client.wait_for_workers(2)
            pids = client.run(os.getpid)            # {worker address: pid}
            result = {}
            t = threading.Thread(target=lambda: result.update(r=sweep.run_sweep(
                study, out, scheduler=cluster.scheduler_address, chunk_size=1, progress=False)))
            t.start()
            parts = out / "parts"
            victim = None
            while t.is_alive() and victim is None:
                if parts.is_dir() and any(parts.glob("part-*")):
                    busy = [w for w, keys in client.processing().items() if keys and w in pids]
                    victim = busy[0] if busy else None
                time.sleep(0.02)
            assert victim is not None, "the sweep finished before a busy worker could be killed"
            lost = list(client.processing()[victim])
            os.kill(pids[victim], signal.SIGKILL)       # a worker process this test started
            t.join(timeout=600)
            assert lost and pids[victim] not in client.run(os.getpid).values()   # it died; the nanny restarted it
    res = result["r"]
    assert res.written == 12 and not res.failed and res.remaining == 0
    assert_same_rows(frame(out), frame(ref))


# --- reports ------------------------------------------------------------------------------------------


def _synthetic(tmp_path: Path) -> Path:
    """A results dir with known answers: case A fails below friction 0.1, case B fails above 0.3;
    a latency x noise grid where the law works iff latency <= 2 at noise 0 and latency <= 0 at noise 0.01."""
    rows, k = [], 0
    fr = [0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0]
    succ_a = {0.02: 0, 0.05: 1, 0.1: 4, 0.2: 4, 0.3: 4, 0.5: 4, 1.0: 4}
    succ_b = {0.02: 4, 0.05: 4, 0.1: 4, 0.2: 4, 0.3: 3, 0.5: 1, 1.0: 0}
    for case, succ in (("A", succ_a), ("B", succ_b)):
        for f in fr:
            for s in range(4):
                ok = s < succ[f]
                rows.append({"run_id": f"r{k:04d}", "case": case, "vehicle": "car", "controller": "law" + case,
                             "friction": f, "latency": [0, 2, 4, 8][s % 4] if case == "C" else 0,
                             "status": "practical" if ok else "not_converged", "error": "",
                             "final_error_norm": 0.05 if ok else 1.0 + f, "max_position_deviation": 0.1 + f,
                             "max_heading_deviation": 0.01 + f, "saturation_any": 0.1, "slip_max": 0.01})
                k += 1
    for lat in (0, 1, 2, 4, 8):
        for noise in (0.0, 0.01):
            ok = lat <= (2 if noise == 0.0 else 0)
            rows.append({"run_id": f"r{k:04d}", "case": "C", "vehicle": "unicycle", "controller": "lawC",
                         "friction": 1.0, "latency": lat, "noise.theta": noise,
                         "status": "converged" if ok else "diverged", "error": "",
                         "final_error_norm": 0.001 if ok else 5.0,
                         "max_position_deviation": 0.2, "max_heading_deviation": 0.3, "saturation_any": 0.0,
                         "slip_max": 0.02})
            k += 1
    rows.append({"run_id": "rerr", "case": "A", "vehicle": "car", "controller": "lawA", "friction": 0.5,
                 "status": "error", "error": "BadParameterError: q0 cannot be realised"})
    root = tmp_path / "results"
    st = store.ResultStore(root)
    st.write_part(rows[:30])
    st.write_part(rows[30:])
    st.write_study({"name": "synthetic", "path": "synthetic.toml", "n_runs": len(rows), "command": None,
                    "axes": [{"key": "friction", "kind": "grid"}, {"key": "latency", "kind": "grid"},
                             {"key": "noise.theta", "kind": "zip"}],
                    "cases": [], "report": {}, "versions": {"nh-mujoco": "test"}})
    return root


def test_report_boundaries_on_a_synthetic_table(tmp_path):
    root = _synthetic(tmp_path)
    study, df = report.load(root)
    an = report.analyse(df[df["case"].isin(["A", "B"])], study)
    a = an.boundary("A", "friction")
    (t,) = a.transitions
    assert t.kind == "fails_below" and t.lower.level.value == 0.05 and t.upper.level.value == 0.1
    assert (t.lower.succeeded, t.lower.n, t.upper.succeeded, t.upper.n) == (1, 4, 4, 4)   # the error row is not counted
    assert t.at == pytest.approx(math.sqrt(0.05 * 0.1))
    assert t.estimate == pytest.approx(0.05 * 2 ** (1 / 3))     # log-linear crossing of 50 % between 1/4 and 4/4
    (tb,) = an.boundary("B", "friction").transitions
    assert tb.kind == "fails_above" and (tb.lower.level.value, tb.upper.level.value) == (0.3, 0.5)
    assert tb.estimate == pytest.approx(math.exp(math.log(0.3) + (0.5 - 0.75) / (0.25 - 0.75) * math.log(0.5 / 0.3)))
    assert an.heatmap == ("friction", "case")                  # one axis, several cases
    assert "fails below between friction = 0.05 and 0.1" in a.text() and "1/4" in a.text()
    # conditional boundaries on the latency x noise grid
    an_c = report.analyse(df[df["case"] == "C"], study, heatmap=["latency", "noise.theta"])
    assert an_c.boundary("C", "latency", "noise.theta = 0").transitions[0].lower.level.value == 2
    assert an_c.boundary("C", "latency", "noise.theta = 0").transitions[0].upper.level.value == 4
    assert an_c.boundary("C", "latency", "noise.theta = 0.01").transitions[0].upper.level.value == 1
    with pytest.raises(errors.UnknownNameError, match="friction_x"):
        report.analyse(df, study, heatmap=["friction_x", "case"])


def test_report_binned_axis_boundary():
    rng = np.random.default_rng(0)
    x = rng.uniform(0.05, 3.0, 120)
    df = pd.DataFrame({"run_id": [f"r{i}" for i in range(120)], "case": "A", "q0_norm": x,
                       "status": np.where(x < 1.0, "converged", "not_converged")})
    study = {"axes": [{"key": "ic", "kind": "initial"}], "cases": [{"ic_kind": "sample"}]}
    an = report.analyse(df, study, bins=6)
    assert an.levels["q0_norm"].binned and len(an.levels["q0_norm"].levels) == 6
    (t,) = an.boundary("A", "q0_norm").transitions
    edges = np.quantile(x, np.linspace(0, 1, 7))
    assert t.kind == "fails_above" and t.at in edges and 0.5 < t.at < 1.5
    assert t.lower.rate >= 0.5 > t.upper.rate


def test_report_files_and_cli(tmp_path, capsys):
    root = _synthetic(tmp_path)
    p = argparse.ArgumentParser()
    studies_cli.add_parsers(p.add_subparsers(dest="command"))
    out = tmp_path / "rep"
    args = p.parse_args(["sweep-report", str(root), "--out", str(out)])
    assert studies_cli.cmd_sweep_report(args) == 0
    names = sorted(x.name for x in out.iterdir())
    assert names == ["deviations.png", "heatmap.png", "report.md", "results.parquet", "summary.json",
                     "vs_friction.png", "vs_latency.png", "vs_noise.theta.png"]
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    md = (out / "report.md").read_text()
    assert f"nh-mujoco sweep-report {root} --out {out}" in md
    assert "fails below between friction = 0.05 and 0.1" in md and "1 × BadParameterError: q0 cannot be realised" in md
    summary = json.loads((out / "summary.json").read_text())
    b = next(x for x in summary["boundaries"] if x["case"] == "A" and x["axis"] == "friction")
    assert b["transitions"][0]["lower"] == 0.05 and b["transitions"][0]["upper"] == 0.1
    assert len(pd.read_parquet(out / "results.parquet")) == 67
    assert "fails below" in capsys.readouterr().out
    # an existing report is not overwritten without --force; bad flags are typed errors
    with pytest.raises(errors.OutputError, match="--force"):
        studies_cli.cmd_sweep_report(args)
    with pytest.raises(errors.BadParameterError, match="--heatmap"):
        studies_cli.cmd_sweep_report(p.parse_args(["sweep-report", str(root), "--out", str(out), "--force",
                                                   "--heatmap", "latency"]))
    with pytest.raises(errors.BadParameterError, match="no study.json"):
        studies_cli.cmd_sweep_report(p.parse_args(["sweep-report", str(tmp_path), "--out", str(tmp_path / "z")]))


def test_sweep_cli_conventions(tiny_ref, tmp_path, capsys):
    p = argparse.ArgumentParser()
    studies_cli.add_parsers(p.add_subparsers(dest="command"))
    base = ["sweep", str(tiny_ref["path"]), "--no-progress"]
    assert studies_cli.cmd_sweep(p.parse_args(base + ["--out", str(tmp_path / "d"), "--dry-run"])) == 0
    assert "tiny: 4 runs" in capsys.readouterr().out and not (tmp_path / "d").exists()
    for flags, needle in ((["--workers", "-1"], "--workers"), (["--workers", "two"], "--workers"),
                          (["--chunk-size", "0"], "--chunk-size"),
                          (["--workers", "1", "--scheduler", "tcp://x:1"], "not both")):
        with pytest.raises(errors.BadParameterError, match=needle):
            studies_cli.cmd_sweep(p.parse_args(base + ["--out", str(tmp_path / "e")] + flags))
    # resuming a finished sweep writes nothing and exits 0
    out = tmp_path / "copy"
    shutil.copytree(tiny_ref["out"], out)
    assert studies_cli.cmd_sweep(p.parse_args(base + ["--out", str(out), "--resume", "--workers", "0"])) == 0
    assert "0 run(s) written this time" in capsys.readouterr().out
    assert len(store.ResultStore(out).run_ids()) == 4
    # python -m nh_mujoco.studies: exit 2 and one line for bad input
    bad = write(tmp_path, TINY.replace("friction = [0.1, 1.0]", "fricton = [0.1]"), "bad.toml")
    rc = studies_cli.main(["sweep", str(bad), "--out", str(tmp_path / "f")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "'fricton'" in err and err.startswith("nh-mujoco: error:")


def test_model_parameter_error_key_true_length():
    """true_l: the law believes l = 1, the MJCF car has the swept wheelbase; the ideal reference is the
    law's own model, so the deviation from it grows with the error."""
    from nh_mujoco.studies.execute import execute_chunk
    s = parse(TINY.replace("friction = [0.1, 1.0]", "true_l = [1.0, 1.3]").replace(
        "points = [[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]", "points = [[0.3, 0.4, 0.2, 0.5]]").replace(
        "t_final = 2.0", "t_final = 6.0"))
    assert [r.config["params"]["true_l"] for r in s.runs] == [1.0, 1.3]
    rows = execute_chunk([r.payload(s.name) for r in s.runs])
    assert all(r["status"] != "error" for r in rows), rows
    exact, wrong = rows
    # the servo limits dominate the early peak (0.385 m either way); the wrong wheelbase adds to the
    # rest: RMS position and peak heading deviation grow
    assert wrong["rms_position_deviation"] > 1.1 * exact["rms_position_deviation"] > 0
    assert wrong["max_heading_deviation"] > 1.1 * exact["max_heading_deviation"]
    with pytest.raises(errors.UnknownNameError, match="true_q"):
        parse(TINY.replace("friction = [0.1, 1.0]", "true_q = [1.0]"))


def test_review_fixes_report_guard_incomplete_banner_nonfinite_scheduler(tiny_ref, tmp_path, capsys):
    import shutil

    from nh_mujoco import cli
    res = tmp_path / "res"
    shutil.copytree(tiny_ref["out"], res)
    # a report into (or around) the results would destroy them
    for out in (res, res / "parts", tmp_path):
        assert cli.main(["sweep-report", str(res), "--out", str(out), "--force"]) == 2
        assert "results" in capsys.readouterr().err
    assert (res / "study.json").is_file() and any((res / "parts").iterdir())
    # an incomplete sweep says so, at the top of the report and on stderr
    study = json.loads((res / "study.json").read_text())
    study["run_ids"] = list(study["run_ids"]) + ["0" * 16]
    (res / "study.json").write_text(json.dumps(study))
    assert cli.main(["sweep-report", str(res), "--out", str(tmp_path / "rep")]) == 0
    assert "incomplete: 1 of" in capsys.readouterr().err
    assert "**INCOMPLETE: 1 of" in (tmp_path / "rep" / "report.md").read_text().split("\n## ")[0]
    assert json.loads((tmp_path / "rep" / "summary.json").read_text())["missing_runs"] == 1
    # nan in a grid is a typed error naming the key
    with pytest.raises(errors.NonFiniteError, match=r"\[grid\] friction must list finite values"):
        parse(TINY.replace("friction = [0.1, 1.0]", "friction = [nan, 1.0]"))
    # a bad scheduler address is exit 2 with a message
    study_file = write(tmp_path, TINY)
    assert cli.main(["sweep", str(study_file), "--out", str(tmp_path / "x"), "--scheduler", "bogus://x",
                     "--no-progress"]) == 2
    assert "--scheduler 'bogus://x'" in capsys.readouterr().err
