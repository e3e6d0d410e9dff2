"""Scenario files: the config dataclasses as Drake typed YAML, bit-identical reruns,
one-line errors that name the file and the key, and the example files."""

import dataclasses
import json
import math
import subprocess
import sys
import typing
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from fwmr_drake.app.cli import main
from fwmr_drake.app.scenario import (SCENARIO_FILE, ScenarioError, dump_scenario,
                                     from_schema, load_scenario, parse_scenario, schema_of,
                                     to_schema)
from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import (FiniteTimeBackstepping, GazeboPlant, Hump,
                                    MultibodyRobotPlant, SimulationConfig)
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.core.model import RobotParameters
from fwmr_drake.core.results import initial_state
from fwmr_drake.core.trajectories import (FigureEightReference, LissajousReference,
                                          WaypointReference)
from fwmr_drake.drake.diagrams import simulate

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.yaml"))
WAYPOINTS = WaypointReference(times=(0.0, 1.5, 4.0), x=(0.0, 0.5, 1.2), y=(0.0, 0.3, 0.1),
                              theta=(0.0, 0.2, -0.1), heading="file", heading_angle=0.1)
CONFIGS = {
    **{case: case_config(case) for case in CASES},
    "everything": SimulationConfig(
        case="everything", trajectory=WAYPOINTS, initial_error=(0.1, -0.2, 0.3),
        initial_z2=(0.0, 0.1, 0.0), duration=3.5,
        gains=ControlGains(0.6, ((2.0, 0.1, 0.0), (0.1, 2.0, 0.0), (0.0, 0.0, 1.0)), (3, 3, 1)),
        period=0.0, motor="limited", robot=RobotParameters(mass=5.0),
        controller_robot=RobotParameters(mass=4.0), disturbance_torque=(0.1, 0, 0, -0.1)),
    "gazebo": case_config("case2", plant=GazeboPlant(clipped=True),
                          trajectory=LissajousReference(frequencies=(1, 2), phase=0.3)),
    "multibody": case_config("case1", trajectory=FigureEightReference(heading="fixed"),
                             plant=MultibodyRobotPlant(contact_approximation="sap",
                                                       time_step=2e-3)),
    "flat_case3": case_config("case3", plant=MultibodyRobotPlant(wheels="rollers", rollers=8),
                              velocity_noise=0.01, noise_seed=3,
                              controller=FiniteTimeBackstepping(observer="dob")),
    "case3_matched_none": case_config("case3", controller_robot=RobotParameters(mass=4.0)),
}


@pytest.mark.parametrize("name", CONFIGS)
def test_a_config_survives_its_scenario_file(name):
    config = CONFIGS[name]
    again = parse_scenario(dump_scenario(config))
    assert again == config
    assert dump_scenario(again) == dump_scenario(config)


def _each_class_once(start, neighbours):
    """Every class reachable from ``start`` through ``neighbours(cls)``, each once."""
    pending, seen = [start], set()
    while pending:
        cls = pending.pop()
        if cls not in seen:
            seen.add(cls)
            pending += neighbours(cls)
            yield cls


def test_the_schema_is_the_config_dataclasses_themselves():
    """Every field of every config dataclass is a key of its schema twin, so a field
    that someone adds to a config shows up in scenario files with no second copy."""
    def nested_configs(cls):
        defaults = schema_of(cls)()
        return [type(value).config_type for value in
                (getattr(defaults, field.name) for field in dataclasses.fields(defaults))
                if dataclasses.is_dataclass(value)]

    seen = set(_each_class_once(SimulationConfig, nested_configs))
    for cls in seen:
        twin = schema_of(cls)
        assert twin.__name__ == cls.__name__ and twin.config_type is cls
        assert [f.name for f in dataclasses.fields(twin)] == \
            [f.name for f in dataclasses.fields(cls)]
    assert {"SimulationConfig", "ControlGains", "RobotParameters", "PlanarPlant"} <= \
        {cls.__name__ for cls in seen}


def test_every_optional_field_of_the_configs_defaults_to_none():
    """Drake's dump leaves out a field that is None; inside a key, the loader then gives
    it the class's default, which must be None too for the file to reproduce the run."""
    def subclasses_and_field_types(cls):
        found = cls.__subclasses__()
        if dataclasses.is_dataclass(cls):
            hints = typing.get_type_hints(cls)
            for field in dataclasses.fields(cls):
                found += [arg for arg in (hints[field.name], *typing.get_args(hints[field.name]))
                          if isinstance(arg, type) and arg.__module__.startswith("fwmr_drake")]
        return found

    seen = set(_each_class_once(SimulationConfig, subclasses_and_field_types))
    for cls in filter(dataclasses.is_dataclass, seen):
        hints = typing.get_type_hints(cls)
        for field in dataclasses.fields(cls):
            if type(None) in typing.get_args(hints[field.name]):
                assert field.default is None, f"{cls.__name__}.{field.name}"
    assert {"Hump", "ObserverOptions", "MultibodyRobotPlant", "WaypointReference"} <= \
        {cls.__name__ for cls in seen}


def test_a_new_config_dataclass_gets_a_schema_with_all_its_kinds_of_fields():
    @dataclasses.dataclass(frozen=True)
    class Options:
        level: float
        names: tuple[str, ...] = ("a", "b")
        hump: Hump | None = None
        matrix: tuple = ((1.0, 2.0), (3.0, 4.0))
        flag: bool = False

    options = Options(level=2.5, hump=Hump(height=0.02), flag=True)
    text = yaml_dump_typed(to_schema(options, Options))
    assert "level: 2.5" in text and "height: 0.02" in text
    loaded = yaml_load_typed(schema=schema_of(Options), data=text)
    assert from_schema(loaded, Options, "") == options


def test_a_case_rerun_from_its_scenario_yaml_is_bit_identical(tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    assert main(["case2", "--duration", "3", "--alpha", "0.7", "--period", "0.005",
                 "--no-animation", "--out", str(first)]) == 0
    assert main(["run", str(first / SCENARIO_FILE), "--no-animation",
                 "--out", str(second)]) == 0
    assert (first / "timeseries.csv").read_bytes() == (second / "timeseries.csv").read_bytes()
    records = [json.loads((folder / "metrics.json").read_text()) for folder in (first, second)]
    for record in records:
        for timing in ("wall_time", "real_time_factor", "compute_per_step_median",
                       "compute_per_step_p99"):
            del record[timing]
    assert records[0] == records[1] and records[0]["alpha"] == 0.7
    assert (second / SCENARIO_FILE).read_text() == (first / SCENARIO_FILE).read_text()
    # In memory too: every logged array, to the last bit.
    config = load_scenario(first / SCENARIO_FILE)
    assert config == case_config("case2", duration=3.0, alpha=0.7, period=0.005)
    ours, again = simulate(config), simulate(load_scenario(second / SCENARIO_FILE))
    for name in ("t", "eta", "nu", "e", "z2", "tau_bar", "wheel_torque"):
        assert np.array_equal(getattr(ours, name), getattr(again, name)), name


def test_a_waypoint_scenario_reads_its_csv_relative_to_itself_and_dumps_the_waypoints():
    config = load_scenario(ROOT / "examples" / "your_path.yaml")
    expected = WaypointReference.from_csv(ROOT / "examples" / "waypoints.csv",
                                          heading="tangent")
    assert config.trajectory == expected
    text = dump_scenario(config)
    assert "csv" not in text and "times: [0.0, 4.0," in text
    assert parse_scenario(text) == config


@pytest.mark.parametrize("path", EXAMPLES, ids=[path.stem for path in EXAMPLES])
def test_every_example_loads_and_the_paper_cases_are_the_papers(path):
    config = load_scenario(path)
    assert config.case == path.stem
    if config.case in CASES:
        assert config == case_config(config.case)
    assert path.read_text().startswith("#"), f"{path.name} explains itself in comments"


@pytest.mark.parametrize("text, message", [
    ("case: case1\ngains: {alfa: 1.0}\n",
     "gains.alfa: unknown key; ControlGains takes alpha, k_eta, k_z"),
    ("case: case1\nrobots: {}\n", "robots: unknown key; SimulationConfig takes case,"),
    ("case: case1\nduration: soon\n", "duration: expected a number, got 'soon'"),
    ("case: case1\ninitial_error: 1.0\n", "initial_error: expected a list, got 1.0"),
    ("case: case1\nplant: !MultibodyRobotPlant {time_step: [1]}\n",
     "plant.time_step: expected a number, got [1]"),
    ("case: case1\ngains: {alpha: 1.5}\n", "gains.alpha: alpha must lie in (0.5, 1], got 1.5"),
    ("case: case1\nduration: -1\n", "duration: duration must be finite and > 0"),
    ("case: case1\ntrajectory: !CircleReference {radius: 0}\n",
     "trajectory.radius: radius must be finite and > 0"),
    ("case: case1\ninitial_z2: [1, 2]\n", "initial_z2: initial_z2 must be 3 finite numbers"),
    ("case: case1\ntrajectory: !Spiral {}\n", "trajectory: unknown type !Spiral, expected"),
    ("case: case1\ntrajectory: {radius: 2}\n",
     "trajectory: has no type tag, so it reads as !PointReference"),
    ("case: mine\nduration: 3\n", "trajectory: required, since case 'mine' is not one of"),
    ("case: case1\n  duration: 3\n", "YAML syntax error at line 2, column 11"),
    ("case: [case1\n", "YAML syntax error at line 2, column 1"),
    ("- case1\n", "(top level): a scenario is a mapping of keys"),
    ("case: case1\ntrajectory: !WaypointReference {csv: none.csv}\n",
     "trajectory.csv: waypoints: cannot read"),
])
def test_a_bad_file_is_one_line_naming_file_key_and_problem_with_exit_code_2(
        tmp_path, capsys, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as raised:
        load_scenario(path)
    assert str(raised.value).startswith(f"{path}: ") and message in str(raised.value)
    with pytest.raises(SystemExit) as exited:
        main(["run", str(path), "--out", str(tmp_path / "out")])
    assert exited.value.code == 2
    assert capsys.readouterr().err == f"run.py: error: {raised.value}\n"
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_run_py_reports_a_bad_file_in_one_line_without_a_traceback(tmp_path):
    (tmp_path / "bad.yaml").write_text("case: case1\ngains: {alpha: 0.2}\n")
    completed = subprocess.run([sys.executable, str(ROOT / "run.py"), "run", "bad.yaml"],
                               capture_output=True, text=True, cwd=tmp_path)
    assert completed.returncode == 2
    assert completed.stderr == ("run.py: error: bad.yaml: gains.alpha: alpha must lie in "
                                "(0.5, 1], got 0.2\n")


def test_a_missing_file_is_one_line_with_exit_code_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as raised:
        main(["run", str(tmp_path / "none.yaml")])
    assert raised.value.code == 2
    assert capsys.readouterr().err == \
        f"run.py: error: cannot read {tmp_path / 'none.yaml'}: No such file or directory\n"


def test_a_paper_case_file_takes_the_cases_values_for_the_keys_it_leaves_out():
    config = parse_scenario("case: case3\ngains: {alpha: 1.0}\nplant: !MultibodyRobotPlant\n"
                            "  hump: {height: 0.03}\n")
    assert config == case_config("case3", alpha=1.0, plant=MultibodyRobotPlant(
        hump=Hump(height=0.03, length=0.30, x=1.5)))
    assert config.gains.k_eta == ControlGains().k_eta
    assert math.isclose(config.duration, 15.0)


def test_the_readme_scenario_runs(tmp_path):
    text = (ROOT / "README.md").read_text()
    example = text.split("<!-- scenario-example -->\n```yaml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "waypoints.csv").write_text((ROOT / "examples" / "waypoints.csv").read_text())
    path = tmp_path / "readme.yaml"
    path.write_text(example.replace("duration: 30.0", "duration: 1.0"))
    config = load_scenario(path)
    assert config.plant == MultibodyRobotPlant(contact_approximation="sap", time_step=0.002)
    assert main(["run", str(path), "--no-animation", "--out", str(tmp_path / "out")]) == 0
    assert load_scenario(tmp_path / "out" / SCENARIO_FILE) == config


def test_a_case_that_starts_at_rest_does_so_for_the_files_gains():
    config = parse_scenario("case: case1-realisable\ngains: {alpha: 1.0, k_eta: [3, 3, 1]}\n"
                            "initial_error: [0.1, 0.2, 0.0]\n")
    assert config == case_config("case1-realisable", alpha=1.0, initial_error=(0.1, 0.2, 0.0),
                                 gains=ControlGains(1.0, (3, 3, 1)))
    np.testing.assert_allclose(initial_state(config)[1], 0.0, atol=1e-15)
