"""RunConfig and the run keys: one table, one validation, run-ids of the resolved config, replays.

`nh-mujoco run --config RUN/run.json` replays a recorded run bit for bit (or with --set changes),
`nh-mujoco compare --config OUT/comparison.json` a comparison, and `--config RESULTS --run-id ID` a
sweep row.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import nh_mujoco
from nh_mujoco import api, errors
from nh_mujoco.cli import main
from nh_mujoco.runs import PARTS, RUN_FORMAT, RunConfig, run_keys, simulate
from nh_mujoco.runs.keys import field_doc

CAR = dict(q0_chained=[0.3, 0.4, 0.2, 0.5])
NOISY = ["--set", "latency=2", "--set", "speed=1.5", "--set", "seed=7", "--noise", "theta=0.002"]


def cli(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


# --- the key table -------------------------------------------------------------------------------------


@pytest.mark.parametrize("vehicle, law", [("unicycle", "aicardi"), ("car", "homogeneous_tv"),
                                          ("car_trailer", "sstsmc"), ("firetruck", "astolfi"),
                                          ("example31", "sta")])
def test_every_key_has_one_part_a_type_and_the_owning_default(vehicle, law):
    keys = run_keys(vehicle, law)
    assert {k.part for k in keys.values()} <= set(PARTS)
    assert all(k.name == name and k.type and k.field for name, k in keys.items())
    cls = nh_mujoco.controllers.base.controller_class(law, vehicle)
    for f in dataclasses.fields(cls.Gains):
        name = f.name if f.name in keys else f"gains.{f.name}"
        assert keys[name].part == "gains" and keys[name].default == getattr(cls.Gains(), f.name)


def test_servo_physics_and_option_keys_carry_docs_and_units():
    keys = run_keys("car", "homogeneous_tv")
    for k in keys.values():
        if k.part in ("options", "servo", "physics", "mjcf", "noise", "true_model"):
            assert k.doc, f"{k.name} has no doc"
    assert (keys["speed"].unit, keys["speed"].default) == ("m/s", 2.0)
    assert (keys["acceleration"].unit, keys["timestep"].unit, keys["wheel_kv"].unit) == ("m/s^2", "s", "N m s/rad")
    assert keys["latency"].type == "int" and keys["lag_compensation"].type == "bool"
    assert keys["solref"].default is None and "model file" in keys["solref"].doc


def test_field_docs_come_from_the_owning_docstring():
    from nh_mujoco.servo import ServoLimits
    doc, unit = field_doc(ServoLimits, "steer_rate")
    assert doc.startswith("|phi_rate| limit") and unit == "rad/s"
    assert field_doc(ServoLimits, "no_such_field") == ("", "")


def test_a_field_two_parts_share_is_qualified_by_its_part():
    keys = run_keys("example31", "sta")     # beta: a gain of STA and a parameter of the plant
    assert "beta" not in keys and keys["gains.beta"].part == "gains" and keys["model.beta"].part == "model"
    cfg = RunConfig.build("example31", "sta", q0=[1.0, 0.5], settings={"gains.beta": 2.0, "model.beta": 0.5})
    assert cfg.gains.beta == 2.0 and cfg.model_params.beta == 0.5
    assert RunConfig.from_record(cfg.record(0)).run_id() == cfg.run_id()


def test_list_prints_the_servo_mjcf_and_physics_keys_with_defaults_and_units(capsys):
    rc, out, _ = cli(capsys, "list")
    assert rc == 0
    assert "servo      speed                = 2.0 [m/s]" in out
    assert "mjcf       wheel_kv             = model file [N m s/rad]" in out
    assert "true_model true_l               = 1.0 [m] (car, car_trailer)" in out
    rc, out, _ = cli(capsys, "list", "--json")
    keys = {r["name"]: r for r in json.loads(out)["run_keys"]["firetruck"]}
    assert keys["tiller_rate"]["unit"] == "rad/s" and keys["tiller_rate"]["default"] == 3.0
    assert keys["latency"]["part"] == "physics" and keys["noise.phi1"]["backend"] == "mujoco"


# --- building and validating ---------------------------------------------------------------------------


def test_build_coerces_strings_and_validates_with_the_owners_messages():
    cfg = RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco",
                          settings={"speed": "1.5", "latency": "2", "k1": "0.5", "solref": "0.02,1", "t_final": "3"})
    assert cfg.physics.servo.speed == 1.5 and cfg.physics.latency == 2 and cfg.gains.k1 == 0.5
    assert cfg.physics.model_overrides == {"solref": [0.02, 1.0]} and cfg.options.t_final == 3.0
    with pytest.raises(errors.UnknownNameError, match="unknown parameter of homogeneous_tv on car 'speed'; allowed:"):
        RunConfig.build("car", "homogeneous_tv", **CAR, settings={"speed": 1.0})     # kinematic: no servo
    with pytest.raises(errors.BadParameterError, match="'latency' must be a number, got True"):
        RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco", settings={"latency": True})
    with pytest.raises(errors.BadParameterError, match="'seed' must be a number, got True"):
        RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco", settings={"seed": True})
    with pytest.raises(errors.BadParameterError, match="'t_final' is given twice"):
        RunConfig.build("car", "homogeneous_tv", **CAR, settings={"t_final": 3}, t_final=4)
    with pytest.raises(errors.BadParameterError, match="integer multiple of the physics timestep"):
        RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco", settings={"dt": 0.003, "t_final": 3.0})
    with pytest.raises(errors.BadParameterError, match="servo limit|speed"):
        RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco", settings={"speed": -1})
    with pytest.raises(errors.UnknownNameError, match="unknown simulation option 'horizon'"):
        RunConfig.build("car", "homogeneous_tv", **CAR, horizon=3)


def test_run_id_hashes_the_resolved_config_not_its_spelling():
    base = RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco", t_final=3)
    same = [RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco", t_final=3.0,
                            settings={"speed": 2.0, "friction": 1.0, "noise.theta": 0.0, "true_l": 1.0}),
            RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco", t_final=3,
                            settings={"engine": "loop", "threads": 1}, record_states=30.0, with_reference=True),
            base.replace(speed=2.0), RunConfig.from_record(json.loads(json.dumps(base.record(0))))]
    assert {c.run_id() for c in same} == {base.run_id()}
    differ = [base.replace(speed=1.9), base.replace(t_final=4.0), base.replace(true_l=1.1), base.replace(seed=1),
              RunConfig.build("car", "homogeneous_tv", q0_chained=[0.3, 0.4, 0.2, 0.6], backend="mujoco", t_final=3),
              RunConfig.build("car", "homogeneous_tv", **CAR, t_final=3)]
    assert len({c.run_id() for c in differ} | {base.run_id()}) == len(differ) + 1
    assert len(base.run_id()) == 16 and int(base.run_id(), 16) >= 0


def test_a_batch_config_gives_each_row_its_own_id_and_record():
    q0 = np.array([[1.0, 1.0, 0.5], [-1.0, 0.5, 2.0]])
    cfg = RunConfig.build("unicycle", "aicardi", q0=q0, t_final=2)
    assert cfg.n_runs == 2 and cfg.batch
    assert cfg.record(1)["q0"] == [-1.0, 0.5, 2.0] and cfg.record()["q0"] == q0.tolist()
    single = RunConfig.build("unicycle", "aicardi", q0=q0[1], t_final=2)
    assert cfg.run_id(1) == single.run_id() == cfg.row(1).run_id()


def test_simulate_config_equals_the_keyword_api_bit_for_bit():
    cfg = RunConfig.build("unicycle", "aicardi", q0=[-1.0, 1.0, 2.0], settings={"gamma": 1.5}, t_final=4)
    a = simulate(cfg)
    b = nh_mujoco.simulate("unicycle", "aicardi", q0=[-1, 1, 2], overrides={"gamma": 1.5}, t_final=4)
    c = nh_mujoco.simulate(cfg)
    for other in (b, c):
        assert np.array_equal(a.result.q, other.result.q) and np.array_equal(a.result.u, other.result.u)
    with pytest.raises(errors.BadParameterError, match="takes the RunConfig alone"):
        nh_mujoco.simulate(cfg, t_final=3)


# --- replays -------------------------------------------------------------------------------------------


def test_run_config_replays_a_noisy_latent_servo_limited_mujoco_run_bit_for_bit(tmp_path, capsys):
    first = tmp_path / "first"
    args = ["run", "--vehicle", "car", "--controller", "homogeneous_tv", "--q0-chained=0.3,0.4,0.2,0.5",
            "--backend", "mujoco", "--t-final", "2", *NOISY]
    assert cli(capsys, *args, "--out", str(first))[0] == 0
    rec = json.loads((first / "run.json").read_text())
    assert rec["format"] == RUN_FORMAT == 2 and len(rec["run_id"]) == 16
    phy = rec["config"]["physics"]
    assert (phy["latency"], phy["servo"]["speed"], phy["seed"], phy["noise_std"]) == (2, 1.5, 7, {"theta": 0.002})
    assert cli(capsys, "run", "--config", str(first / "run.json"), "--out", str(tmp_path / "again"))[0] == 0
    assert (tmp_path / "again" / "trajectory.csv").read_bytes() == (first / "trajectory.csv").read_bytes()
    assert json.loads((tmp_path / "again" / "run.json").read_text())["run_id"] == rec["run_id"]
    # with a change: only that key differs
    assert cli(capsys, "run", "--config", str(first), "--set", "speed=1.0", "--out", str(tmp_path / "slow"))[0] == 0
    changed = json.loads((tmp_path / "slow" / "run.json").read_text())
    assert changed["config"]["physics"]["servo"]["speed"] == 1.0 and changed["run_id"] != rec["run_id"]
    assert changed["config"]["physics"]["latency"] == 2
    assert (tmp_path / "slow" / "trajectory.csv").read_bytes() != (first / "trajectory.csv").read_bytes()


def test_a_format_1_run_json_still_replays(tmp_path, capsys):
    out = tmp_path / "r"
    assert cli(capsys, "run", "--vehicle", "unicycle", "--controller", "aicardi", "--q0=-1,1,2", "--t-final", "2",
               "--out", str(out))[0] == 0
    rec = json.loads((out / "run.json").read_text())
    old = {**rec, "format": 1}
    old.pop("run_id")
    old["config"] = {k: v for k, v in rec["config"].items() if k != "recording"}
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert api.load_config(tmp_path / "old.json").run_id() == rec["run_id"]
    (tmp_path / "bad.json").write_text(json.dumps({**old, "format": 9}))
    rc, _, err = cli(capsys, "run", "--config", str(tmp_path / "bad.json"), "--out", str(tmp_path / "x"))
    assert rc == 2 and "format 9" in err and "readable: 1, 2" in err and err.count("\n") == 1


def test_config_refuses_run_flags_and_missing_records(tmp_path, capsys):
    rc, _, err = cli(capsys, "run", "--config", str(tmp_path / "none.json"), "--out", str(tmp_path / "x"))
    assert rc == 2 and "no recorded run" in err
    (tmp_path / "r.json").write_text("{}")
    rc, _, err = cli(capsys, "run", "--config", str(tmp_path / "r.json"), "--t-final", "3",
                     "--out", str(tmp_path / "x"))
    assert rc == 2 and "--t-final cannot be given with it" in err
    rc, _, err = cli(capsys, "run", "--vehicle", "car", "--out", str(tmp_path / "x"))
    assert rc == 2 and "--controller" in err and "required" in err and not (tmp_path / "x").exists()


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_compare_config_replays_a_comparison(tmp_path, capsys):
    first = tmp_path / "c1"
    assert cli(capsys, "compare", "--vehicle", "car", "--controller", "homogeneous_tv",
               "--q0-chained=0.3,0.4,0.2,0.5", "--t-final", "1", "--set", "speed=1.5", "--out", str(first))[0] == 0
    assert cli(capsys, "compare", "--config", str(first / "comparison.json"), "--out", str(tmp_path / "c2"))[0] == 0
    a = json.loads((first / "comparison.json").read_text())
    b = json.loads((tmp_path / "c2" / "comparison.json").read_text())
    assert a["metrics"] == b["metrics"] and a["budget"] == b["budget"]
    assert (first / "trajectory_physics.csv").read_bytes() == (tmp_path / "c2" / "trajectory_physics.csv").read_bytes()
    # a comparison's record replays its MuJoCo run with `run` too
    assert cli(capsys, "run", "--config", str(first), "--out", str(tmp_path / "r"))[0] == 0
    assert (tmp_path / "r" / "trajectory.csv").read_bytes() == (first / "trajectory_physics.csv").read_bytes()


def test_a_sweep_row_replays_by_run_id(tmp_path, capsys):
    from nh_mujoco.studies import spec, store, sweep
    study = spec.parse_study("""
[study]
name = "replay"
[base]
vehicle = "car"
controller = "homogeneous_tv"
t_final = 1.0
[initial]
coords = "chained"
points = [[0.3, 0.4, 0.2, 0.5], [0.2, 0.1, 0.1, 0.3]]
[grid]
latency = [0, 2]
""", source_name="replay.toml")
    sweep.run_sweep(study, tmp_path / "res", workers=0, progress=False)
    df = store.ResultStore(tmp_path / "res").read().sort_values("run_id")
    row = df[df["param.latency" if "param.latency" in df else "latency"] == 2].iloc[0]
    out = tmp_path / "replayed"
    rc, _, err = cli(capsys, "run", "--config", str(tmp_path / "res"), "--run-id", row["run_id"], "--out", str(out))
    assert rc == 0, err
    rec = json.loads((out / "run.json").read_text())
    assert rec["run_id"] == row["run_id"] and rec["status"] == row["status"]
    assert rec["metrics"]["final_error_norm"] == row["final_error_norm"]
    rc, _, err = cli(capsys, "run", "--config", str(tmp_path / "res"), "--run-id", "0" * 16, "--out", str(out / "x"))
    assert rc == 2 and "no run '0000000000000000'" in err
    rc, _, err = cli(capsys, "run", "--config", str(tmp_path / "res"), "--out", str(out / "x"))
    assert rc == 2 and "--run-id" in err


def test_docs_run_keys_is_the_generated_table():
    from pathlib import Path

    from nh_mujoco.runs.keys import keys_markdown
    path = Path(__file__).resolve().parents[1] / "docs" / "run_keys.md"
    assert path.read_text() == keys_markdown(), "docs/run_keys.md is stale: python scripts/run_keys_table.py"


def test_a_shipped_study_report_row_gives_its_run_config():
    """reports/studies/*/results.parquet rows (format-1 configs, written before the RunConfig) replay:
    the recorded settings come back as run keys."""
    from pathlib import Path

    import pandas as pd
    root = Path(__file__).resolve().parents[1] / "reports" / "studies" / "friction"
    row = pd.read_parquet(root / "results.parquet").iloc[5]
    cfg = api.load_config(root, run_id=row["run_id"], backend="mujoco")
    assert cfg.physics.friction == row["friction"] and cfg.vehicle == row["vehicle"]
    assert cfg.options.t_final == json.loads(row["resolved_json"])["options"]["t_final"]
    assert np.allclose(cfg.q0[0], [row[f"q0.{s}"] for s in cfg.record(0)["state_names"]])


def test_with_initial_equals_a_fresh_build():
    base = RunConfig.build("car", "homogeneous_tv", **CAR, backend="mujoco", settings={"speed": 1.5}, t_final=2)
    other = base.with_initial(q0_chained=[[0.1, 0.2, 0.3, 0.4], [0.2, 0.1, 0.0, 0.3]])
    fresh = RunConfig.build("car", "homogeneous_tv", q0_chained=[[0.1, 0.2, 0.3, 0.4], [0.2, 0.1, 0.0, 0.3]],
                            backend="mujoco", settings={"speed": 1.5}, t_final=2)
    assert other.batch and [other.run_id(i) for i in range(2)] == [fresh.run_id(i) for i in range(2)]
    assert np.array_equal(other.q0, fresh.q0)
    with pytest.raises(errors.BadShapeError, match="must have 4 values"):
        base.with_initial(q0=[1.0, 2.0])


# --- structure keys and simulate_many ----------------------------------------------------------------

def _car(settings=None, q0_chained=(0.3, 0.4, 0.2, 0.5), backend="mujoco", **kw):
    return RunConfig.build("car", "homogeneous_tv", q0_chained=list(q0_chained), backend=backend,
                           settings=settings or {}, t_final=1.0, dt=0.01, **kw)


def test_structure_key_leaves_out_what_a_row_of_a_batch_may_have_of_its_own():
    base = _car().structure_key()
    for same in (_car(q0_chained=(0.1, 0.2, 0.1, 0.2)), _car({"friction": 0.4}), _car({"wheel_kv": 30.0}),
                 _car({"chassis_mass": 40.0, "chassis_com": "0.4,0,0.05", "chassis_inertia": [0.5, 5, 5.2]}),
                 _car({"seed": 3, "noise.theta": 0.01}), _car({"solref": "0.01,1"}), _car({"latency": 1}),
                 _car({"speed": 1.0, "steer_rate": 2.0}), _car({"k_h": 4.0}), _car({"true_l": 1.1})):
        assert same.structure_key() == base
    for other in (_car({"integrate_from": "measured"}), _car({"lag_compensation": False}), _car({"l": 1.2}),
                  _car({"timestep": 0.001}), _car({"integrator": "rk4"}),
                  _car({"settle_time": 0.1}), _car({"tol": 0.02}), _car({"threads": 1}),
                  _car(record_states=50.0), _car(backend="kinematic")):
        assert other.structure_key() != base
    assert _car(backend="kinematic").structure_key() == _car(q0_chained=(0.1, 0, 0, 0.1),
                                                             backend="kinematic").structure_key()
    continuous = dict(backend="kinematic", mode="continuous")   # solved run by run: gains stay in the key
    assert _car(**continuous).structure_key() != _car({"k_h": 4.0}, **continuous).structure_key()


def test_simulate_many_batches_by_structure_and_equals_each_run_alone(monkeypatch):
    """Runs of different friction, MJCF, payload, seed and noise (and a batch config of two q0) share one
    simulate_physics call per structure and chunk; every Run is simulate(config)'s, bit for bit."""
    from nh_mujoco.physics import runner
    configs = [_car({"friction": 0.4}),
               _car({"wheel_kv": 30.0, "seed": 2, "noise.theta": 0.01}, q0_chained=(0.2, 0.1, 0.1, 0.3)),
               _car({"latency": 1, "speed": 1.2, "k_h": 4.0}),
               _car({"integrate_from": "measured"}),                                    # a structure of its own
               _car({"chassis_mass": 40.0, "noise.x": 0.01}, q0_chained=(0.1, 0.2, -0.1, 0.2)),
               RunConfig.build("car", "homogeneous_tv", q0_chained=[[0.3, 0.4, 0.2, 0.5], [0.25, -0.1, 0.1, 0.4]],
                               backend="mujoco", settings={"solref": "0.01,1"}, t_final=1.0, dt=0.01),
               _car(backend="kinematic"), _car({"k1": 0.7}, backend="kinematic", q0_chained=(0.2, 0.1, 0.1, 0.3))]
    alone = [simulate(c) for c in configs]
    calls = []
    real = runner.simulate_physics

    def counting(ctrl, q0, **kw):
        calls.append(len(q0))
        return real(ctrl, q0, **kw)

    monkeypatch.setattr(runner, "simulate_physics", counting)
    for max_rows, expect in ((64, [6, 1]), (2, [2, 2, 2, 1])):
        calls.clear()
        runs = nh_mujoco.runs.simulate_many(configs, max_rows=max_rows)
        assert sorted(calls) == sorted(expect)
        assert [r.config for r in runs] == configs
        for run, ref in zip(runs, alone, strict=True):
            res, exp = run.result, ref.result
            assert len(res) == len(exp) == run.config.n_runs
            assert np.array_equal(res.t, exp.t) and np.array_equal(res.q, exp.q) and np.array_equal(res.u, exp.u)
            assert res.extra.keys() == exp.extra.keys()
            assert all(np.array_equal(res.extra[k], exp.extra[k]) for k in res.extra)
            assert list(res.status) == list(exp.status) and res.stop_reason == exp.stop_reason
            assert json.dumps(res.metrics) == json.dumps(exp.metrics)
            assert run.record(0)["run_id"] == ref.record(0)["run_id"]
