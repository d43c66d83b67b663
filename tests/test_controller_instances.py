"""Controller *objects* in the Python API (issue 12 §1): ``nh_mujoco.simulate(vehicle, ctrl, q0)`` runs a
Controller instance in this process, ideal and MuJoCo, with its own gains and state (each run a copy);
its run.json says it cannot be replayed, and ``nh-mujoco run --config`` of it refuses with one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

import nh_mujoco
from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.aicardi import Aicardi

Q0 = [-1.0, 0.5, 0.3]


class Slowed(Aicardi):
    """aicardi with its speed scaled by ``factor``: a law whose constructor takes more than gains (its
    class alone could not rebuild it)."""

    def __init__(self, factor: float, **kwargs):
        super().__init__(**kwargs)
        self.factor = factor

    def output(self, t, q, xi):
        u = np.array(super().output(t, q, xi), dtype=float)
        u[:, 0] *= self.factor
        return u


def test_an_instance_runs_as_the_named_law_with_its_gains(tmp_path):
    ctrl = make_controller("aicardi", "unicycle", gains={"k": 2.0})
    run = nh_mujoco.simulate("unicycle", ctrl, Q0, t_final=5.0)
    named = nh_mujoco.simulate("unicycle", "aicardi", Q0, gains={"k": 2.0}, t_final=5.0)
    assert np.array_equal(run.result.q, named.result.q) and run.status == named.status
    assert run.config.gains == ctrl.gains and not run.config.replayable
    assert "output" not in vars(ctrl)                      # the object itself is not wrapped nor run
    config = run.record()["config"]
    assert config["replayable"] is False and "given as a Python object (Aicardi instance)" in config["not_replayable"]
    assert "replayable" not in named.record()["config"]   # named laws: records (and run-ids) as before


def test_an_instance_runs_in_mujoco():
    ctrl = make_controller("aicardi_stop", "unicycle")
    run = nh_mujoco.simulate("unicycle", ctrl, Q0, backend="mujoco", t_final=1.0)
    named = nh_mujoco.simulate("unicycle", "aicardi_stop", Q0, backend="mujoco", t_final=1.0)
    assert np.array_equal(run.result.q, named.result.q)


def test_an_instance_of_a_law_with_its_own_constructor():
    slow = Slowed(0.5, gains=Aicardi.Gains(k=2.0))
    run = nh_mujoco.simulate("unicycle", slow, Q0, t_final=2.0)
    full = nh_mujoco.simulate("unicycle", Slowed(1.0, gains=Aicardi.Gains(k=2.0)), Q0, t_final=2.0)
    v = run.result.u[0, :, 0]
    assert np.allclose(v[0], 0.5 * full.result.u[0, 0, 0])   # the same state at t = 0, half the speed
    assert run.config.replace(t_final=1.0).options.t_final == 1.0   # a changed copy keeps the object
    with pytest.raises(errors.BadParameterError, match=r"Slowed \(instance\): a Controller object runs with "
                                                       r"its own gains"):
        nh_mujoco.simulate("unicycle", slow, Q0, gains={"k": 3.0}, t_final=1.0)
    with pytest.raises(errors.UserLawError, match=r"a law for 'unicycle', not for vehicle 'car'"):
        nh_mujoco.simulate("car", slow, [0.3, 0.2, 0.1, 0.0], t_final=1.0)


def test_its_record_is_refused_as_a_replay(tmp_path, capsys):
    from nh_mujoco import cli
    run = nh_mujoco.simulate("unicycle", make_controller("aicardi", "unicycle"), Q0, t_final=1.0)
    run.save(tmp_path / "run")
    rec = json.loads((tmp_path / "run" / "run.json").read_text())
    assert rec["config"]["replayable"] is False
    with pytest.raises(errors.BadParameterError, match=r"this run cannot be replayed: its controller was given as "
                                                       r"a Python object"):
        nh_mujoco.load_config(tmp_path / "run")
    rc = cli.main(["run", "--config", str(tmp_path / "run" / "run.json"), "--out", str(tmp_path / "again")])
    _, err = capsys.readouterr()
    assert rc == 2 and "this run cannot be replayed" in err and err.count("\n") == 1
    assert not (tmp_path / "again").exists()


def test_a_comparison_of_an_instance_records_it_cannot_be_replayed(tmp_path):
    from nh_mujoco.comparison.compare import compare
    config = nh_mujoco.RunConfig.build("unicycle", make_controller("aicardi_stop", "unicycle"), q0=Q0,
                                       backend="mujoco", t_final=1.0)
    result = compare(config)
    result.save(tmp_path / "cmp")
    rec = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert rec["config"]["runs"]["physics"]["config"]["replayable"] is False
    with pytest.raises(errors.BadParameterError, match=r"this run cannot be replayed"):
        nh_mujoco.load_config(tmp_path / "cmp")
