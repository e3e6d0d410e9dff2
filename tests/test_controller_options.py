"""The controllers at the command line and in scenario files: every registered
controller's options, one line and exit 2 for another controller's options or an
unknown controller, and a run folder of a baseline that loads back."""

import json

import pytest
from test_cli_errors import _run

from fwmr_drake.app.cli import main
from fwmr_drake.app.run_options import CONTROLLER_OPTIONS
from fwmr_drake.app.scenario import SCENARIO_FILE, ScenarioError, parse_scenario
from fwmr_drake.drake.controllers import CONTROLLERS
from fwmr_drake.drake.controllers.pid import Pid
from fwmr_drake.drake.controllers.tvlqr import Tvlqr


def test_every_registered_controller_and_its_options_are_in_the_help(capsys):
    with pytest.raises(SystemExit):
        main(["case1", "--help"])
    text = capsys.readouterr().out
    for name, spec_type in CONTROLLERS.items():
        assert name in text
        for option in CONTROLLER_OPTIONS[spec_type]:
            assert option.flag in text
    assert "--pid-kp" in text and "--tvlqr-pose-weight" in text


def test_a_baseline_s_options_reach_metrics_json_and_its_scenario_loads_back(tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    assert main(["case2", "--controller", "pid", "--pid-kp", "2", "3", "1",
                 "--pid-saturation-torque", "0.8", "--duration", "1", "--no-animation",
                 "--out", str(first)]) == 0
    record = json.loads((first / "metrics.json").read_text())
    assert (record["controller"], record["kp"], record["saturation_torque"]) == (
        "pid", [2.0, 3.0, 1.0], 0.8)
    assert record["compute_per_step_median"] > 0.0
    text = (first / SCENARIO_FILE).read_text()
    assert "controller: !Pid" in text
    assert parse_scenario(text).controller == Pid(kp=(2.0, 3.0, 1.0), saturation_torque=0.8)
    assert main(["run", str(first / SCENARIO_FILE), "--no-animation",
                 "--out", str(second)]) == 0
    assert (first / "timeseries.csv").read_bytes() == (second / "timeseries.csv").read_bytes()


@pytest.mark.parametrize("arguments, fragment", [
    (["--pid-kp", "1", "1", "1"], "--pid-kp needs --controller pid"),
    (["--controller", "pid", "--observer", "dob"],
     "--observer applies to --controller finite-time, not pid"),
    (["--controller", "tvlqr", "--pid-saturation-torque", "1"],
     "--pid-saturation-torque needs --controller pid"),
    (["--controller", "lqg"], "invalid choice: 'lqg'"),
    (["--controller", "pid", "--pid-kp", "1", "0", "1"], "--pid-kp must be 3 gains > 0"),
])
def test_another_controller_s_options_or_an_unknown_one_get_one_line_and_exit_2(
        capsys, tmp_path, arguments, fragment):
    code, lines = _run(capsys, "case1", *arguments, "--out", str(tmp_path / "run"))
    assert code == 2 and len(lines) == 1 and fragment in lines[0], lines


def test_scenario_files_take_a_controller_by_its_tag():
    config = parse_scenario("case: case1\ncontroller: !Tvlqr\n  torque_weight: 2.0\n")
    assert config.controller == Tvlqr(torque_weight=2.0)
    assert parse_scenario("case: case1\n").controller.name == "finite-time"
    with pytest.raises(ScenarioError, match="controller: unknown type !Lqg"):
        parse_scenario("case: case1\ncontroller: !Lqg {}\n")
    with pytest.raises(ScenarioError, match="controller.kq: unknown key"):
        parse_scenario("case: case1\ncontroller: !Pid\n  kq: [1, 1, 1]\n")
    with pytest.raises(ScenarioError, match="controller.kp: kp must be 3 gains > 0"):
        parse_scenario("case: case1\ncontroller: !Pid\n  kp: [1, -1, 1]\n")
