"""A law from outside the package (controllers/loading.py): PATH.py:Class and package.module:Class
through the API, `run`, `compare` and `sweep`; pinned by content; broken laws get one-line errors."""

from __future__ import annotations

import json
import shutil
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import nh_mujoco
from nh_mujoco import cli, errors

REPO = Path(__file__).resolve().parents[1]
LAW = REPO / "examples" / "laws" / "polar_posture.py"
SPEC = f"{LAW}:PolarPosture"


def run_cli(capsys, *args):
    rc = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def plain_polar(q0, t_final, dt=0.01, substeps=4, k=(1.0, 8.0 / 3.0, -0.5)):
    """The polar posture law and the unicycle written out here: zero-order hold at dt, RK4 substeps."""
    k_rho, k_alpha, k_beta = k

    def wrap(a):
        return (a + np.pi) % (2.0 * np.pi) - np.pi

    def law(q):
        x, y, th = q
        rho = np.hypot(x, y)
        alpha = wrap(np.arctan2(-y, -x) - th)
        beta = wrap(-th - alpha)
        return np.array([k_rho * rho, k_alpha * alpha + k_beta * beta])

    def f(q, u):
        return np.array([u[0] * np.cos(q[2]), u[0] * np.sin(q[2]), u[1]])

    q = np.array(q0, dtype=float)
    out = [q.copy()]
    h = dt / substeps
    for _ in range(int(round(t_final / dt))):
        u = law(q)
        for _ in range(substeps):
            k1 = f(q, u)
            k2 = f(q + 0.5 * h * k1, u)
            k3 = f(q + 0.5 * h * k2, u)
            k4 = f(q + h * k3, u)
            q = q + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(q.copy())
    return np.array(out)


def test_a_law_file_matches_a_plain_integration_of_the_same_law():
    q0 = [-1.0, 1.0, 0.5]
    run = nh_mujoco.simulate("unicycle", SPEC, q0, t_final=8.0)
    plain = plain_polar(q0, 8.0)
    assert run.result.q[0].shape == plain.shape
    assert np.max(np.abs(run.result.q[0] - plain)) <= 1e-9
    # the law converges there (not a test of nothing): 1.4 m away at t = 0
    assert np.hypot(*plain[-1][:2]) < 0.05


def test_a_class_object_runs_and_is_pinned_to_its_file():
    from nh_mujoco.controllers import loading
    cls = loading.law_class(loading.pin(str(LAW) + ":PolarPosture"))
    run = nh_mujoco.simulate("unicycle", cls, [1.0, 0.5, 0.2], t_final=1.0)
    assert run.config.controller.startswith(f"{LAW}:PolarPosture#sha256=")


def test_cli_run_kinematic_mujoco_replay_and_the_run_id_follows_the_content(tmp_path, capsys):
    rc, out, err = run_cli(capsys, "run", "--vehicle", "unicycle", "--controller", SPEC, "--q0=-1,1,0.5",
                           "--t-final", "2", "--out", tmp_path / "a")
    assert rc == 0, err
    assert out.startswith("PolarPosture (polar_posture.py) on unicycle: ")
    rec = json.loads((tmp_path / "a" / "run.json").read_text())
    assert rec["config"]["controller"].startswith(f"{LAW}:PolarPosture#sha256=")
    # the same file elsewhere: the same run-id (the run-id hashes the content, not the path)
    moved = tmp_path / "elsewhere" / "polar.py"
    moved.parent.mkdir()
    shutil.copy(LAW, moved)
    rc, _, err = run_cli(capsys, "run", "--vehicle", "unicycle", "--controller", f"{moved}:PolarPosture",
                         "--q0=-1,1,0.5", "--t-final", "2", "--out", tmp_path / "b")
    assert rc == 0, err
    assert json.loads((tmp_path / "b" / "run.json").read_text())["run_id"] == rec["run_id"]
    # replay from run.json: bit-identical trajectory
    rc, _, err = run_cli(capsys, "run", "--config", tmp_path / "a" / "run.json", "--out", tmp_path / "c")
    assert rc == 0, err
    assert (tmp_path / "c" / "trajectory.csv").read_text() == (tmp_path / "a" / "trajectory.csv").read_text()
    # in MuJoCo, with the law's own gain set from the command line
    rc, out, err = run_cli(capsys, "run", "--vehicle", "unicycle", "--controller", SPEC, "--q0=1,0.5,0.2",
                           "--backend", "mujoco", "--t-final", "1", "--set", "goal_tolerance=0.005",
                           "--out", tmp_path / "m")
    assert rc == 0, err
    assert json.loads((tmp_path / "m" / "run.json").read_text())["config"]["gains"]["goal_tolerance"] == 0.005


def test_a_changed_law_file_is_refused_on_replay(tmp_path, capsys):
    law = tmp_path / "polar.py"
    shutil.copy(LAW, law)
    rc, _, err = run_cli(capsys, "run", "--vehicle", "unicycle", "--controller", f"{law}:PolarPosture",
                         "--q0=1,1,0", "--t-final", "0.5", "--out", tmp_path / "a")
    assert rc == 0, err
    law.write_text(law.read_text() + "\n# edited\n")
    from nh_mujoco.controllers import loading
    from nh_mujoco.runs import keys
    loading.clear_cache()          # as a new process: the edited file is all there is
    keys.run_keys.cache_clear()
    rc, out, err = run_cli(capsys, "run", "--config", tmp_path / "a" / "run.json", "--out", tmp_path / "b")
    assert rc == 2 and out == ""
    assert "the file changed" in err and err.count("\n") == 1
    assert not (tmp_path / "b").exists()


def test_a_module_law_and_compare(tmp_path, capsys, monkeypatch):
    pkg = tmp_path / "mylaws"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    shutil.copy(LAW, pkg / "polar.py")
    monkeypatch.syspath_prepend(str(tmp_path))
    rc, out, err = run_cli(capsys, "compare", "--vehicle", "unicycle", "--controller", "mylaws.polar:PolarPosture",
                           "--q0=1,0.5,0.2", "--t-final", "1", "--out", tmp_path / "cmp")
    assert rc == 0, err
    assert out.startswith("PolarPosture (mylaws.polar) on unicycle: ideal ")
    metrics = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert metrics["config"]["controller"].startswith("mylaws.polar:PolarPosture#sha256=")
    sys.modules.pop("mylaws.polar", None)
    sys.modules.pop("mylaws", None)


HEAD = "import dataclasses\nimport numpy as np\nfrom nh_mujoco import Controller\n"
GOOD_BODY = """
class Law(Controller):
    vehicle = "unicycle"
    def output(self, t, q, xi):
        return np.zeros((len(q), 2))
"""
BAD_LAWS = {   # file text, --vehicle, what the one line must say
    "missing class": (HEAD + GOOD_BODY, "unicycle", "Nope", "'Nope' is not defined in law.py; its controller "
                                                            "classes: Law"),
    "not a controller": (HEAD + "class Law:\n    vehicle = 'unicycle'\n", "unicycle", "Law",
                         "must be a subclass of nh_mujoco.Controller"),
    "unknown vehicle": (HEAD + GOOD_BODY.replace('"unicycle"', '"tank"'), "unicycle", "Law",
                        "its vehicle must be one of"),
    "other vehicle": (HEAD + GOOD_BODY, "car", "Law", "is a law for 'unicycle', not for vehicle 'car'"),
    "no output": (HEAD + "class Law(Controller):\n    vehicle = 'unicycle'\n", "unicycle", "Law",
                  "does not implement output(t, q, xi)"),
    "gains not frozen": (HEAD + "@dataclasses.dataclass\nclass G:\n    k: float = 1.0\n    def validate(self): pass\n"
                         + GOOD_BODY.replace('vehicle = "unicycle"', 'vehicle = "unicycle"\n    Gains = G'),
                         "unicycle", "Law", "Gains must be a frozen dataclass"),
    "syntax error": (HEAD + "class Law(Controller)\n", "unicycle", "Law", "failed to load: SyntaxError"),
    "wrong shape": (HEAD + GOOD_BODY.replace("np.zeros((len(q), 2))", "np.zeros((len(q), 3))"), "unicycle", "Law",
                    "Law.output returned shape (1, 3), expected (1, 2) at t = 0 for q = [1, 0.5, 0.2]"),
    "non-finite": (HEAD + GOOD_BODY.replace("np.zeros((len(q), 2))", "np.full((len(q), 2), np.nan if t > 0.05 else 0)"),
                   "unicycle", "Law", "Law.output returned non-finite [nan, nan] at t = 0.06 for q = "),
    "raises": (HEAD + GOOD_BODY.replace("return np.zeros((len(q), 2))", "return 1 / 0"), "unicycle", "Law",
               "Law.output raised ZeroDivisionError: division by zero (law.py:8) at t = 0"),
}


@pytest.mark.parametrize("case", list(BAD_LAWS))
@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_a_broken_law_gets_one_line_naming_it(case, backend, tmp_path, capsys):
    text, vehicle, cls, message = BAD_LAWS[case]
    law = tmp_path / "law.py"
    law.write_text(text)
    q0 = "--q0=1,0.5,0.2" if vehicle == "unicycle" else "--q0=1,0.5,0.2,0.1"
    rc, out, err = run_cli(capsys, "run", "--vehicle", vehicle, "--controller", f"{law}:{cls}", q0,
                           "--t-final", "0.2", "--backend", backend, "--out", tmp_path / "out")
    assert rc == 2 and out == ""
    assert err.startswith("nh-mujoco: error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_missing_law_file_and_malformed_specs(tmp_path):
    with pytest.raises(errors.BadParameterError, match="controller file nope.py not found"):
        nh_mujoco.simulate("unicycle", "nope.py:Law", [1, 0, 0])
    with pytest.raises(errors.BadParameterError, match="Class a Python name"):
        nh_mujoco.simulate("unicycle", "law.py:1x", [1, 0, 0])
    with pytest.raises(errors.BadParameterError, match="cannot be imported"):
        nh_mujoco.simulate("unicycle", "no_such_pkg.mod:Law", [1, 0, 0])
    with pytest.raises(errors.UnknownNameError, match="unknown controller 'nope'"):
        nh_mujoco.simulate("unicycle", "nope", [1, 0, 0])


ROW_BY_ROW = HEAD + """
class Law(Controller):
    vehicle = "unicycle"
    batched = False
    def output(self, t, q, xi):
        assert len(q) == 1, "called with a batch"
        x, y, th = q[0]
        return np.array([[-0.5 * x, -th]])
"""


def test_a_law_that_is_not_vectorised_is_called_row_by_row(tmp_path):
    law = tmp_path / "rows.py"
    law.write_text(ROW_BY_ROW)
    q0 = np.array([[1.0, 0.5, 0.2], [-0.5, 0.2, 0.1], [0.3, -0.4, -0.2]])
    batch = nh_mujoco.simulate("unicycle", f"{law}:Law", q0, t_final=1.0)
    for i in range(3):
        alone = nh_mujoco.simulate("unicycle", f"{law}:Law", q0[i], t_final=1.0)
        assert np.array_equal(batch.result.q[i], alone.result.q[0])


def polar_study(tmp_path: Path) -> Path:
    """A 4-run study of the polar law, its file in laws/ beside the study file."""
    (tmp_path / "laws").mkdir()
    shutil.copy(LAW, tmp_path / "laws" / "polar.py")
    study = tmp_path / "polar.toml"
    study.write_text(textwrap.dedent("""
        [study]
        name = "polar"
        [base]
        vehicle = "unicycle"
        controller = "laws/polar.py:PolarPosture"
        t_final = 1.0
        [initial]
        points = [[1.0, 0.5, 0.2], [-0.5, 0.5, 0.1]]
        [grid]
        k_rho = [0.8, 1.0]
    """))
    return study


def test_a_study_names_its_law_file_relative_to_itself_and_sweeps_it(tmp_path, capsys):
    from nh_mujoco.studies import spec
    study = polar_study(tmp_path)
    parsed = spec.load_study(study)
    assert parsed.n_runs == 4
    assert parsed.cases[0]["controller"].startswith(f"{tmp_path / 'laws' / 'polar.py'}:PolarPosture#sha256=")
    rc, out, err = run_cli(capsys, "sweep", study, "--out", tmp_path / "res", "--workers", "0", "--no-progress")
    assert rc == 0, err
    import pandas as pd
    rows = pd.read_parquet(tmp_path / "res" / "parts")
    assert len(rows) == 4 and set(rows["status"]) <= {"converged", "practical", "not_converged"}


@pytest.mark.slow
def test_a_dask_sweep_runs_the_law_file_by_its_content(tmp_path, capsys):
    """Two Dask workers run the study's law file from the source the sweep sends them: the rows equal
    the in-process sweep's, and the file on disk is not read by the workers (it is gone)."""
    study = polar_study(tmp_path)
    from nh_mujoco.studies import spec, sweep
    rc, _, err = run_cli(capsys, "sweep", study, "--out", tmp_path / "here", "--workers", "0", "--no-progress")
    assert rc == 0, err
    parsed = spec.load_study(study)
    (tmp_path / "laws" / "polar.py").unlink()        # the workers can only have it from the sweep
    res = sweep.run_sweep(parsed, tmp_path / "dask", workers=2, chunk_size=1, progress=False)
    assert res.written == 4 and not res.failed
    import pandas as pd
    a = pd.read_parquet(tmp_path / "here" / "parts").sort_values("run_id").reset_index(drop=True)
    b = pd.read_parquet(tmp_path / "dask" / "parts").sort_values("run_id").reset_index(drop=True)
    for col in ("run_id", "status", "final_error_norm"):
        assert a[col].tolist() == b[col].tolist()


def test_an_installed_package_registers_a_law_by_entry_point(tmp_path, capsys, monkeypatch):
    """A law an installed package registers in the entry-point group nh_mujoco.controllers runs by its
    name, and `list` shows it with its source (the entry points are faked: no package is installed)."""
    from nh_mujoco.controllers import loading
    pkg = tmp_path / "entrylaws"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    shutil.copy(LAW, pkg / "polar.py")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(loading, "entry_points", lambda: {"polar_posture": "entrylaws.polar:PolarPosture"})
    rc, out, err = run_cli(capsys, "run", "--vehicle", "unicycle", "--controller", "polar_posture", "--q0=1,0.5,0.2",
                           "--t-final", "1", "--out", tmp_path / "a")
    assert rc == 0, err
    recorded = json.loads((tmp_path / "a" / "run.json").read_text())["config"]["controller"]
    assert recorded.startswith("entrylaws.polar:PolarPosture#sha256=")      # pinned to its source
    rc, out, _ = run_cli(capsys, "list")
    assert rc == 0 and "polar_posture (installed: entrylaws.polar:PolarPosture): unicycle" in out
    sys.modules.pop("entrylaws.polar", None)
    sys.modules.pop("entrylaws", None)
