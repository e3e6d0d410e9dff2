"""A user's own controller in the harness: a function (FunctionController) or a
LeafSystem factory (SystemController), the example in examples/, and the ports check."""

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

from fwmr_drake import FunctionController, SystemController, case_config, simulate
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.drake.controllers.finite_time import FiniteTimeController
from fwmr_drake.drake.diagrams import build_closed_loop
from fwmr_drake.drake.systems.motor import DcMotorStage

EXAMPLE = Path(__file__).parents[1] / "examples" / "own_controller.py"


def test_the_example_runs_tracks_case_2_and_writes_its_run_folder(tmp_path):
    example = runpy.run_path(str(EXAMPLE))
    result = example["main"](["--duration", "6", "--out", str(tmp_path)])
    norm_e = np.linalg.norm(result.e, axis=1)
    assert norm_e[-1] < 1e-2 * norm_e[0]     # e'' = -KD e' - KP e: poles at -2
    record = json.loads((tmp_path / "metrics.json").read_text())
    assert (record["controller"], record["law"]) == ("function", "computed_torque_pd")
    assert record["compute_per_step_median"] > 0.0
    assert not (tmp_path / "scenario.yaml").exists()   # code is no scenario
    assert (tmp_path / "timeseries.csv").exists()


def test_a_function_law_gets_the_model_s_minimum_norm_torques_and_its_tau_bar_back():
    tau_bar = np.array([0.3, -0.2, 0.5])
    config = case_config("case1", duration=0.5).with_changes(
        controller=FunctionController(lambda t, *inputs: tau_bar))
    result = simulate(config)
    model = MecanumDynamics(config.model_robot)
    np.testing.assert_allclose(result.wheel_torque_command,
                               np.tile(model.wheel_torques(tau_bar), (len(result.t), 1)))
    np.testing.assert_allclose(result.tau_bar, np.tile(tau_bar, (len(result.t), 1)),
                               atol=1e-14)


def test_a_function_that_returns_nan_stops_the_run_as_a_divergence():
    config = case_config("case1", duration=2.0).with_changes(controller=FunctionController(
        lambda t, *inputs: np.full(3, np.nan) if t > 1.0 else np.zeros(3)))
    with pytest.raises(DivergenceError, match="t = 1.0"):
        simulate(config)


def test_a_function_of_the_wrong_shape_is_refused_naming_it():
    def two_values(t, *inputs):
        return np.zeros(2)
    config = case_config("case1", duration=0.1).with_changes(
        controller=FunctionController(two_values))
    with pytest.raises(ValueError, match=r"two_values must return tau_bar of shape \(3,\)"):
        simulate(config)


def test_a_system_factory_of_the_paper_s_law_reproduces_the_default_run():
    config = case_config("case2", duration=3.0)
    own = config.with_changes(controller=SystemController(
        lambda run: FiniteTimeController(run.gains, run.model_robot, period=run.period)))
    default, mine = simulate(config), simulate(own)
    np.testing.assert_array_equal(mine.eta, default.eta)
    np.testing.assert_array_equal(mine.wheel_torque_command, default.wheel_torque_command)
    assert mine.compute.compute_per_step_median > 0.0


def test_a_system_instance_and_a_system_without_the_ports_are_refused():
    with pytest.raises(ValueError, match="belongs to one diagram"):
        SystemController(FiniteTimeController())
    with pytest.raises(ValueError, match="law must be a function"):
        FunctionController("pid")
    config = case_config("case1").with_changes(
        controller=SystemController(lambda run: DcMotorStage("ideal")))
    with pytest.raises(ValueError, match="needs a port 'state' of size 6"):
        build_closed_loop(config)


def test_the_config_refuses_a_controller_that_is_not_a_spec():
    with pytest.raises(ValueError, match="controller must be a controller spec"):
        case_config("case1", controller=FiniteTimeController())
