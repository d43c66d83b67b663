"""The README's replay commands and Python examples run as written (in a temporary directory)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from nh_mujoco.cli import main

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def block_after(heading: str, lang: str) -> str:
    part = README.split(heading, 1)[1]
    m = re.search(rf"```{lang}\n(.*?)```", part, re.S)
    assert m, f"no {lang} block after {heading!r}"
    return m.group(1)


def commands(block: str) -> list[list[str]]:
    joined = block.replace("\\\n", " ")
    return [shlex.split(line.split("  #")[0]) for line in joined.splitlines() if line.strip()]


STATUSES = ("converged", "practical", "not_converged", "singular", "diverged")


def commented_runs(block: str) -> list[tuple[list[str], str]]:
    """``(argv, status)`` of every ``nh-mujoco run`` command of ``block`` whose comment starts with a status."""
    out = []
    for line in block.replace("\\\n", " ").splitlines():
        cmd, _, comment = line.partition("  #")
        word = comment.strip().split(";")[0].split(" ")[0]
        argv = shlex.split(cmd)
        if argv[:2] == ["nh-mujoco", "run"] and word in STATUSES:
            out.append((argv, word))
    return out


@pytest.mark.parametrize("heading", ["## Running", "### Replaying a run",
                                     pytest.param("### Physics runs (MuJoCo)", marks=pytest.mark.slow),
                                     "### Videos (headless)"])
def test_every_run_example_says_the_status_it_ends_in(heading, tmp_path, monkeypatch, capsys):
    """A newcomer reads the status before running: an example ending `singular` or `not_converged` says so."""
    monkeypatch.chdir(tmp_path)
    block = block_after(heading, "bash")
    runs = commented_runs(block)
    fresh = [argv for argv in commands(block) if argv[:2] == ["nh-mujoco", "run"] and "--config" not in argv]
    assert len(runs) == len(fresh) >= 1      # every run but a replay (which ends as what it replays) says it
    for argv, status in runs:
        argv = [a for a in argv if a != "--video"]            # the status, not the video, is tested here
        assert main(argv[1:]) == 0, capsys.readouterr().err
        out = capsys.readouterr().out
        assert out.split(":")[1].split()[0] == status, (argv, out)


def test_the_replay_commands_run_and_replay_bit_for_bit(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for argv in commands(block_after("### Replaying a run", "bash")):
        assert argv[0] == "nh-mujoco"
        assert main(argv[1:]) == 0, capsys.readouterr().err
        assert " not_converged " in capsys.readouterr().out        # as the README says: 5 s is too short
    a = (tmp_path / "runs/car_noisy/trajectory.csv").read_bytes()
    assert a == (tmp_path / "runs/car_again/trajectory.csv").read_bytes()
    assert a != (tmp_path / "runs/car_slow/trajectory.csv").read_bytes()


@pytest.mark.slow   # default suite within 5 minutes; CI runs it in the slow stage
def test_the_python_api_example_ends_as_its_comments_say(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    import nh_mujoco
    scope = {"nh_mujoco": nh_mujoco}
    exec(compile(block_after("### Python API", "python"), "README.md", "exec"), scope)
    status, err, switch = capsys.readouterr().out.split("\n", 1)[0].split()
    assert status == "practical" and f"{float(err):.3g}" == "0.0431" and float(switch) == 8.85
    assert set(scope["batch"].result.status.tolist()) == {"converged"}          # "all 1000 converged"


@pytest.mark.parametrize("heading", ["One run's whole configuration is a `RunConfig`"])
def test_the_python_examples_run(heading, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    import nh_mujoco
    exec(compile(block_after(heading, "python"), "README.md", "exec"), {"nh_mujoco": nh_mujoco})
    out = capsys.readouterr().out.split()
    assert len(out[0]) == 16 and out[1:4] == ["not_converged", "not_converged", "2.0"]
