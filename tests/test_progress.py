"""Long commands say how far they are on stderr also when it is not a terminal (logs, CI)."""

import io

from nh_mujoco.progress import Progress


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_not_a_terminal_gets_a_plain_line_every_few_seconds_and_a_last_line():
    out = io.StringIO()
    with Progress(10, "study", "run", stream=out, every=0.0) as p:
        p.update(3)
        p.update(7)
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("study: 3/10 runs (30 %) after ") and "runs/s" in lines[0]
    assert lines[-1].startswith("study: 10/10 runs (100 %)") and "left" not in lines[-1]
    assert "\r" not in out.getvalue()


def test_lines_are_rate_limited_and_disabled_progress_is_silent():
    out = io.StringIO()
    with Progress(1000, "render x.mp4", "frame", stream=out, every=3600.0) as p:
        for _ in range(1000):
            p.update()
    assert len(out.getvalue().splitlines()) == 1          # only the closing line within the hour
    quiet = io.StringIO()
    with Progress(5, "s", "run", stream=quiet, enabled=False) as p:
        p.update(5)
    assert quiet.getvalue() == ""


def test_a_terminal_gets_the_tqdm_bar():
    out = Tty()
    with Progress(4, "study", "run", stream=out, initial=1) as p:
        p.update(3)
    assert "4/4" in out.getvalue() and "\r" in out.getvalue()


def test_ticker_lines_are_rate_limited():
    from nh_mujoco.progress import Ticker
    out = io.StringIO()
    tick = Ticker(every=3600.0, stream=out)
    for i in range(100):
        tick(f"case {i}")
    assert out.getvalue().splitlines() == [out.getvalue().splitlines()[0]] and "case 0" in out.getvalue()


def test_a_long_run_reports_its_progress_in_a_log(tmp_path, monkeypatch, capsys):
    """`run` of more than NOTE_PERIODS control periods: a note up front, then progress lines on stderr
    (not a terminal here), the last at 100 %; the simulators call progress every PERIOD_BLOCK periods."""
    from nh_mujoco import cli, progress
    monkeypatch.setattr(cli, "NOTE_PERIODS", 2000)
    calls: list[int] = []
    real = progress.Progress.update

    def counted(self, n=1):
        calls.append(n)
        real(self, n)
    monkeypatch.setattr(progress.Progress, "update", counted)
    rc = cli.main(["run", "--vehicle", "unicycle", "--controller", "aicardi", "--q0=1,1,0.3", "--t-final", "35",
                   "--out", str(tmp_path / "a")])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert err.startswith("note: 1 run(s) of 3.5e+03 control periods: this takes a while (progress lines follow)")
    assert calls[:3] == [1000, 1000, 1000] and sum(calls) == 3500
    assert "run: 3500/3500 periods (100 %)" in err
