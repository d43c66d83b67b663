"""A robot binding shipped by content (docs/robots.md): what a sweep sends its Dask workers, so that they
run the robot the study was configured with, wherever its files are, or after they are gone."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.ideal.sim import SimOptions
from nh_mujoco.physics import robots
from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics

ROOT = Path(__file__).resolve().parents[1]
DIFFBOT = ROOT / "examples" / "robots" / "diffbot"
STUDY = """[study]
name = "moved"
[base]
robot = "robot/diffbot.toml"
controller = "aicardi_stop"
t_final = {t_final}
[initial]
points = [[-1.0, 0.5, 0.3], [0.8, -0.6, 2.0]]
[grid]
friction = [0.6, 1.0]
"""


@pytest.fixture(autouse=True)
def _fresh_process():
    robots.clear_provided()
    yield
    robots.clear_provided()


def _split_robot(where: Path) -> Path:
    """diffbot with its defaults in an included file of a sub-directory: robot/diffbot.toml, robot/diffbot.xml,
    robot/parts/tyre.xml."""
    xml = (DIFFBOT / "diffbot.xml").read_text()
    start, end = xml.index("\n  <default>") + 1, xml.index("\n  </default>") + len("\n  </default>")
    (where / "robot" / "parts").mkdir(parents=True)
    (where / "robot" / "parts" / "tyre.xml").write_text(f"<mujoco>\n{xml[start:end]}\n</mujoco>\n")
    (where / "robot" / "diffbot.xml").write_text(xml[:start] + '  <include file="parts/tyre.xml"/>' + xml[end:])
    shutil.copy(DIFFBOT / "diffbot.toml", where / "robot" / "diffbot.toml")
    return where / "robot" / "diffbot.toml"


def _run(robot):
    ctrl = make_controller("aicardi_stop", "unicycle")
    return simulate_physics(ctrl, [-1.0, 0.5, 0.3], options=SimOptions(t_final=1.0, dt=0.01),
                            physics=PhysicsOptions(robot=robot))


def test_a_bundle_holds_the_files_and_loads_after_they_are_gone(tmp_path):
    robot = robots.load_robot(_split_robot(tmp_path))
    assert robot.model_sha256 == robots.load_robot(DIFFBOT / "diffbot.toml").model_sha256   # the same model
    bundle = robots.robot_bundle(robot)
    assert sorted(rel for rel, _ in bundle.files) == ["diffbot.toml", "diffbot.xml", "parts/tyre.xml"]
    before = _run(robot)
    shutil.rmtree(tmp_path / "robot")
    assert robots.load_robot(robot.pinned()) == robot         # this process kept the content it loaded
    robots.clear_provided()                                   # a new process: only the files, and they are gone
    with pytest.raises(errors.BadParameterError, match="file not found"):
        robots.load_robot(robot.pinned())
    robots.provide_robot(bundle)                              # what a worker does with the sent bundle
    again = robots.load_robot(robot.pinned())
    assert again == robot and again.record() == robot.record()   # the original paths, the same model
    assert again.read_from != robot.mjcf and Path(again.read_from).is_file()
    assert np.array_equal(_run(again).q, before.q)


def test_a_chunk_runs_a_deleted_robot_from_its_bundle(tmp_path, monkeypatch):
    from nh_mujoco.studies import execute, spec
    _split_robot(tmp_path)
    (tmp_path / "study.toml").write_text(STUDY.format(t_final=1.0))
    study = spec.load_study(tmp_path / "study.toml")
    bundles = robots.robot_bundles(c.get("robot") for c in study.cases)
    assert len(bundles) == 1
    payloads = [r.payload(study.name) for r in study.runs]
    shutil.rmtree(tmp_path / "robot")
    robots.clear_provided()      # as a worker: the files gone, run from another directory, only the bundle
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)
    rows = execute.execute_chunk(payloads, robots=bundles)
    assert not any(r["error"] for r in rows) and {r["status"] for r in rows} == {"not_converged"}   # 1 s runs


@pytest.mark.slow
def test_a_dask_sweep_runs_a_robot_whose_files_are_deleted(tmp_path):
    import pandas as pd

    from nh_mujoco.studies import spec, sweep
    _split_robot(tmp_path)
    (tmp_path / "study.toml").write_text(STUDY.format(t_final=3.0))
    study = spec.load_study(tmp_path / "study.toml")
    here = sweep.run_sweep(study, tmp_path / "here", workers=0, progress=False)
    shutil.rmtree(tmp_path / "robot")
    dask = sweep.run_sweep(study, tmp_path / "dask", workers=2, chunk_size=1, progress=False)
    assert here.written == dask.written == 4 and not dask.failed
    a = pd.read_parquet(tmp_path / "here" / "parts").sort_values("run_id").reset_index(drop=True)
    b = pd.read_parquet(tmp_path / "dask" / "parts").sort_values("run_id").reset_index(drop=True)
    assert a["run_id"].tolist() == b["run_id"].tolist() and set(b["error"]) == {""}
    assert a["final_error_norm"].tolist() == b["final_error_norm"].tolist()
