"""The progress of a single run: a long run says up front how long it will take; the
bar is drawn on a terminal, quiet otherwise; neither changes anything in the run."""

import io

import numpy as np
import pytest

from fwmr_drake.app.cli import main
from fwmr_drake.app.progress import (ESTIMATE_THRESHOLD, RunProgress, WallTimeEstimate,
                                     run_progress)
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import MultibodyRobotPlant
from fwmr_drake.drake.diagrams import simulate


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("plant", [None, MultibodyRobotPlant()], ids=["planar", "multibody"])
def test_the_bar_follows_the_run_to_its_end_and_changes_nothing(plant):
    config = case_config("case2", duration=1.5,
                         **({} if plant is None else {"plant": plant}))
    stream = _Terminal()
    progress = run_progress(config.duration, stream, delay=0.0)
    assert isinstance(progress, RunProgress)
    watched = simulate(config, progress)
    assert progress.bar.n == pytest.approx(config.duration)
    progress.close()
    assert "simulating" in stream.getvalue()
    unwatched = simulate(config)
    for name in ("t", "eta", "nu", "wheel_torque"):
        assert np.array_equal(getattr(watched, name), getattr(unwatched, name)), name


def test_no_bar_where_the_output_is_not_a_terminal(tmp_path, capsys):
    stream = io.StringIO()
    progress = run_progress(100.0, stream, delay=0.0)
    assert not progress.shown
    progress(50.0)
    progress.close()
    assert stream.getvalue() == ""
    assert main(["case1", "--duration", "1", "--no-animation", "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().err == ""


class _Clock:
    """A wall clock that the test advances."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _estimate(duration, wall_per_second, setup=0.5):
    """Run a WallTimeEstimate over steps of 0.1 simulated seconds that take
    ``wall_per_second`` each, after ``setup`` seconds; return it and what it printed."""
    clock, stream = _Clock(), io.StringIO()
    estimate = WallTimeEstimate(duration, "case2", stream, clock=clock)
    clock.now += setup
    for step in range(int(duration * 10) + 1):
        estimate(step / 10)
        clock.now += wall_per_second / 10
    return estimate, stream.getvalue()


def test_a_long_run_says_up_front_how_long_it_will_take():
    estimate, line = _estimate(duration=600.0, wall_per_second=0.2)
    assert estimate.estimate == pytest.approx(0.5 + 0.2 * 600.0)
    assert line.count("\n") == 1
    assert line.startswith("case2: 600 s to simulate, which will take about 2 min")


def test_a_run_that_slows_down_after_its_first_seconds_says_so_when_it_does():
    clock, stream = _Clock(), io.StringIO()
    estimate = WallTimeEstimate(100.0, "case2", stream, clock=clock)
    for step in range(1001):   # fast for 10 s simulated (2 s of wall time), then slow
        estimate(step / 10)
        clock.now += 0.02 if step < 100 else 1.0
    line = stream.getvalue()
    assert line.count("\n") == 1 and line.startswith("case2: 100 s to simulate")
    assert estimate.estimate > ESTIMATE_THRESHOLD


def test_a_short_run_says_nothing_and_the_estimate_is_made_once():
    estimate, line = _estimate(duration=600.0, wall_per_second=0.01)
    assert estimate.estimate == pytest.approx(0.5 + 0.01 * 600.0)
    assert estimate.estimate < ESTIMATE_THRESHOLD and line == ""


def test_the_cli_announces_a_long_run_on_stderr(tmp_path, capsys, monkeypatch):
    """With the threshold at 0 s every run counts as long: one line, before the results."""
    monkeypatch.setattr("fwmr_drake.app.progress.ESTIMATE_THRESHOLD", 0.0)
    monkeypatch.setattr("fwmr_drake.app.progress.CALIBRATION", 0.0)
    assert main(["case1", "--duration", "1", "--no-animation", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("case1: 1 s to simulate, which will take")
