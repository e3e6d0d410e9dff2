"""The progress bar of a single run: drawn on a terminal, quiet otherwise, and it
changes nothing in the run."""

import io

import numpy as np
import pytest

from fwmr_drake.cases import case_config
from fwmr_drake.cli import main
from fwmr_drake.config import MultibodyRobotPlant
from fwmr_drake.diagrams import simulate
from fwmr_drake.progress import RunProgress, run_progress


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
    assert run_progress(100.0, stream, delay=0.0) is None
    assert stream.getvalue() == ""
    assert main(["case1", "--duration", "1", "--no-animation", "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().err == ""
