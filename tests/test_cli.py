"""`nh-mujoco run` / `list` end to end: outputs, repeatability, bad-input messages."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from nh_mujoco.cli import main


def run_cli(capsys, *args):
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


BASE = ["run", "--vehicle", "unicycle", "--controller", "aicardi", "--t-final", "4", "--dt", "0.01"]


def test_run_writes_trajectory_metadata_plot(tmp_path, capsys):
    out = tmp_path / "r"
    rc, stdout, _ = run_cli(capsys, *BASE, "--q0=-1,1,2", "--set", "gamma=1.5", "--out", str(out))
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == ["plot.png", "run.json", "trajectory.csv"]
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == "t,x,y,theta,v,omega"
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert data.shape == (401, 6) and np.all(np.isfinite(data))
    assert np.allclose(data[0, 1:4], [-1, 1, 2])
    rec = json.loads((out / "run.json").read_text())
    cfg = rec["config"]
    assert cfg["vehicle"] == "unicycle" and cfg["controller"] == "aicardi"
    assert cfg["gains"]["gamma"] == 1.5 and cfg["options"]["dt"] == 0.01
    assert cfg["q0"] == [-1.0, 1.0, 2.0]
    assert {"numpy", "scipy", "mujoco", "nh-mujoco", "python"} <= set(rec["versions"])
    import nh_mujoco
    same = nh_mujoco.simulate("unicycle", "aicardi", q0=[-1, 1, 2], overrides={"gamma": 1.5}, t_final=4, dt=0.01)
    assert rec["status"] == same.status and rec["metrics"]["final_error_norm"] == same.metrics["final_error_norm"]
    assert math.isfinite(rec["metrics"]["final_error_norm"])
    assert set(rec["metrics"]["peak_abs_input"]) == {"v", "omega"}
    png = (out / "plot.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert rec["status"] in stdout


def test_same_inputs_give_identical_csv(tmp_path, capsys):
    for name in ("a", "b"):
        assert run_cli(capsys, *BASE, "--q0=0.5,-0.5,1", "--out", str(tmp_path / name))[0] == 0
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()


def test_q0_chained_matches_physical(tmp_path, capsys):
    from nh_mujoco.kinematics.chained import CHAINED
    q0 = CHAINED["unicycle"].from_chained(np.array([[1.0, 2.0, -4.0]]), None)[0]
    run_cli(capsys, *BASE, "--q0-chained=1,2,-4", "--out", str(tmp_path / "c"))
    rec = json.loads((tmp_path / "c" / "run.json").read_text())
    assert np.allclose(rec["config"]["q0"], q0) and rec["config"]["q0_chained"] == [1.0, 2.0, -4.0]


# (flags replaced in the base command, message expected on stderr)
BAD = [
    ({"--vehicle": "bike"}, "unknown vehicle 'bike'; allowed: backstep310, car, car_trailer"),
    ({"--controller": "pid"}, "unknown controller 'pid'; allowed: adaptive_backstepping, aicardi"),
    ({"--controller": "smc"}, "controller 'smc' does not apply to vehicle 'unicycle'; it applies to: example31"),
    ({"--set": "gain=2"}, "unknown parameter of aicardi on unicycle 'gain'; allowed:"),
    ({"--set": "gamma=fast"}, "parameter 'gamma' of controller aicardi on unicycle must be a number, got 'fast'"),
    ({"--q0": "1,2"}, "q0 for unicycle must have 3 values (x, y, theta), got shape (2,)"),
    ({"--q0": "1,nan,0"}, "q0 must be finite, got nan"),
    ({"--q0": "1,inf,0"}, "q0 must be finite, got inf"),
    ({"--q0": "1,a,0"}, "--q0 must be comma-separated numbers"),
    ({"--dt": "0"}, "dt must be > 0, got 0.0"),
    ({"--dt": "-0.01"}, "dt must be > 0, got -0.01"),
    ({"--t-final": "0"}, "t_final must be > 0, got 0.0"),
    ({"--t-final": "-3"}, "t_final must be > 0, got -3.0"),
    ({"--backend": "gazebo"}, "unknown backend 'gazebo'; allowed: kinematic, mujoco"),
]


@pytest.mark.parametrize("change, message", BAD)
def test_bad_input_exit_2_one_line_no_output(tmp_path, capsys, change, message):
    flags = {"--vehicle": "unicycle", "--controller": "aicardi", "--t-final": "2", "--dt": "0.01",
             "--q0": "1,1,0.5", **change}
    out = tmp_path / "out"
    argv = ["run"] + [f"{k}={v}" for k, v in flags.items()] + ["--out", str(out)]
    rc, stdout, err = run_cli(capsys, *argv)
    assert rc == 2
    assert len(err.strip().splitlines()) == 1, err
    assert message in err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []   # no temporary directory left either


def test_q0_in_singular_set(tmp_path, capsys):
    out = tmp_path / "o"
    rc, _, err = run_cli(capsys, "run", "--vehicle", "car", "--controller", "astolfi",
                         "--q0=1,1,2.0,0.1", "--out", str(out))
    assert rc == 2 and "singular set 'chained'" in err and "|theta| < pi/2" in err
    assert not out.exists()


def test_unwritable_out(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc, _, err = run_cli(capsys, *BASE, "--q0=1,1,0.5", "--out", str(blocker / "sub"))
    assert rc == 2 and "cannot be written" in err and str(blocker / "sub") in err
    rc, _, err = run_cli(capsys, *BASE, "--q0=1,1,0.5", "--out", str(blocker))
    assert rc == 2 and "exists and is not a directory" in err


def test_nonempty_out_needs_force(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep").write_text("x")
    rc, _, err = run_cli(capsys, *BASE, "--q0=1,1,0.5", "--out", str(out))
    assert rc == 2 and "exists and is not empty" in err and (out / "keep").exists()
    assert run_cli(capsys, *BASE, "--q0=1,1,0.5", "--out", str(out), "--force")[0] == 0
    assert not (out / "keep").exists() and (out / "run.json").exists()


def test_list_json_names_everything(capsys):
    rc, out, _ = run_cli(capsys, "list", "--json")
    assert rc == 0
    cat = json.loads(out)
    assert {"unicycle", "car", "car_trailer", "firetruck", "example31", "endi"} <= set(cat["vehicles"])
    assert cat["vehicles"]["firetruck"]["states"] == ["x", "y", "theta0", "phi0", "theta1", "phi1"]
    assert set(cat["controllers"]["aismc"]) == {"unicycle", "car", "car_trailer"}
    assert set(cat["controllers"]["sstsmc"]) == {"unicycle", "car", "car_trailer", "firetruck"}
    assert set(cat["controllers"]["astolfi"]) == {"unicycle", "car", "car_trailer", "firetruck"}
    assert "k_return" in cat["controllers"]["sstsmc"]["car"]["parameters"]


def test_console_script_exit_code(tmp_path):
    exe = [sys.executable, "-m", "nh_mujoco.cli"]
    p = subprocess.run(exe + ["run", "--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,1",
                              "--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "must have 3 values" in p.stderr
    p = subprocess.run(exe + ["run", "--vehicle", "unicycle"], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "required" in p.stderr


def test_mujoco_backend_end_to_end(tmp_path, capsys):
    out = tmp_path / "phys"
    rc, stdout, err = run_cli(capsys, "run", "--vehicle", "car", "--controller", "homogeneous_tv",
                              "--q0-chained=0.3,0.4,0.2,0.5", "--t-final", "2", "--backend", "mujoco",
                              "--friction", "0.8", "--set", "steer_rate=2.5", "--set", "latency=1",
                              "--noise", "x=0.001", "--out", str(out))
    assert rc == 0, err
    rec = json.loads((out / "run.json").read_text())
    phy = rec["config"]["physics"]
    assert rec["config"]["backend"] == "mujoco" and phy["friction"] == 0.8 and phy["latency"] == 1
    assert phy["servo"]["steer_rate"] == 2.5 and phy["noise_std"] == {"x": 0.001}
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:7] == ["t", "x", "y", "theta", "phi", "v", "phi_rate"]
    assert "v_applied" in header and any(h.startswith("slip_") for h in header)
    assert set(rec["metrics"]) >= {"final_error_norm", "settling_time", "peak_abs_input"}


PHYSICS_BAD = [
    (["--friction", "-0.1"], "friction must be a finite number >= 0, got -0.1"),
    (["--dt", "0.015", "--t-final", "0.3"], "must be an integer multiple of the physics timestep"),
    (["--set", "wheel_kvv=3"], "unknown parameter of homogeneous_tv on car 'wheel_kvv'; allowed:"),
    (["--set", "speed=-1"], "speed"),
]


@pytest.mark.parametrize("extra, message", PHYSICS_BAD)
def test_mujoco_bad_input(tmp_path, capsys, extra, message):
    out = tmp_path / "o"
    rc, _, err = run_cli(capsys, "run", "--vehicle", "car", "--controller", "homogeneous_tv",
                         "--q0-chained=0.3,0.4,0.2,0.5", "--t-final", "1", "--backend", "mujoco",
                         *extra, "--out", str(out))
    assert rc == 2 and len(err.strip().splitlines()) == 1 and message in err, err
    assert not out.exists()


def test_friction_needs_mujoco_backend(tmp_path, capsys):
    rc, _, err = run_cli(capsys, *BASE, "--q0=1,1,0.5", "--friction", "0.5", "--out", str(tmp_path / "o"))
    assert rc == 2 and "need --backend mujoco" in err


def test_compare_end_to_end(tmp_path, capsys):
    out = tmp_path / "cmp"
    rc, stdout, err = run_cli(capsys, "compare", "--vehicle", "car", "--controller", "homogeneous_tv",
                              "--q0-chained=0.3,0.4,0.2,0.5", "--t-final", "3", "--out", str(out))
    assert rc == 0, err
    rec = json.loads((out / "comparison.json").read_text())
    assert [row["key"] for row in rec["budget"]] == ["ideal_fine", "ideal", "servo_limits", "actuator_lag", "mujoco"]
    assert rec["metrics"]["physics_vs_ideal"]["max_position_deviation"] >= 0
    for png in ("overlay.png", "states.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    for csv in ("trajectory_ideal.csv", "trajectory_physics.csv"):
        head = (out / csv).read_text().splitlines()[0]
        assert head.startswith("t,x,y,theta,phi,v,phi_rate")
    assert "v_applied" in (out / "trajectory_physics.csv").read_text().splitlines()[0]
    assert "| MuJoCo physics |" in stdout


def test_compare_bad_input(tmp_path, capsys):
    rc, _, err = run_cli(capsys, "compare", "--vehicle", "car", "--controller", "homogeneous_tv",
                         "--q0-chained=0.3,0.4,0.2,0.5", "--friction", "-1", "--out", str(tmp_path / "o"))
    assert rc == 2 and "friction must be a finite number >= 0, got -1.0" in err
    assert not (tmp_path / "o").exists()
