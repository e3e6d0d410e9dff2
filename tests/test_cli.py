"""The command line: outputs of a run, and one-line errors with exit code 2."""

import json
import re
import subprocess
import sys
from functools import partial
from pathlib import Path

import pytest

from fwmr_drake.app.cli import build_parser, main
from fwmr_drake.app.run_options import (HUMP_OPTIONS, PATH_OPTIONS, PLANT_OPTIONS,
                                        command_options, option_names, run_config, shown)
from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import (CONTACT_APPROXIMATIONS, DEFAULT_CONTACT_APPROXIMATION,
                                    DEFAULT_PLANT_STEP, PlanarPlant)
from fwmr_drake.drake.multibody import available_contact_approximations

ROOT = Path(__file__).resolve().parents[1]
METRIC_KEYS = {"case", "alpha", "k_eta", "k_z", "bound_T", "settling_time_eta",
               "settling_time_z2", "settling_time_eta_components",
               "settling_time_z2_components", "tv_tau_bar", "max_abs_tau_bar",
               "max_abs_wheel_torque", "settled_within_bound", "final_abs_eta_error"}


def test_a_case_run_writes_metrics_timeseries_and_plots(tmp_path):
    out, extra = tmp_path / "run", tmp_path / "copy" / "m.json"
    assert main(["case1", "--duration", "5", "--alpha", "0.8", "--k-eta", "2", "2", "1",
                 "--k-z", "3", "3", "1.5", "--out", str(out), "--json", str(extra)]) == 0
    record = json.loads((out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(record)
    assert record["alpha"] == 0.8 and record["k_z"][0][0] == 3.0
    assert json.loads(extra.read_text()) == record
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "eta_1", "eta_2", "eta_3"] and "z2_3" in header
    for stem in ("pose_errors", "velocity_errors", "control", "xy_path"):
        assert (out / f"{stem}.png").stat().st_size > 10_000


def test_observer_options_reach_the_run_its_metrics_and_a_plot(tmp_path):
    out = tmp_path / "run"
    assert main(["case1", "--duration", "2", "--no-animation", "--observer", "dob",
                 "--observer-time", "0.08", "--observer-gate", "0.5", "--observer-limit",
                 "0.4", "0.3", "1.5", "--velocity-noise", "1e-4", "--out", str(out)]) == 0
    record = json.loads((out / "metrics.json").read_text())
    assert record["observer"] == "dob" and record["observer_time"] == 0.08
    assert record["observer_gate"] == 0.5 and record["observer_limit"] == [0.4, 0.3, 1.5]
    assert record["velocity_noise"] == 1e-4
    assert all(0 < peak <= bound for peak, bound in zip(record["peak_abs_d_hat"],
                                                        record["observer_limit"]))
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert {"d_hat_1", "d_hat_2", "d_hat_3"} <= set(header)
    assert (out / "disturbance_estimate.png").stat().st_size > 10_000


def test_initial_errors_and_period_reach_the_run(tmp_path):
    out = tmp_path / "run"
    main(["case2", "--duration", "1", "--period", "0.02", "--initial-error", "0.1", "0.2",
          "0.3", "--initial-z2", "0", "0", "0", "--out", str(out)])
    record = json.loads((out / "metrics.json").read_text())
    assert record["period"] == 0.02
    assert record["initial_error"] == [0.1, 0.2, 0.3]


def test_a_run_that_never_settles_says_the_band_it_ends_in(tmp_path, capsys):
    main(["case2", "--duration", "1", "--no-animation", "--out", str(tmp_path)])
    record = json.loads((tmp_path / "metrics.json").read_text())
    assert record["settling_time_eta"] is None   # 1 s is too short to settle
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert f"settling e never (band {record['steady_band_eta']:.1e})" in line


@pytest.mark.slow
@pytest.mark.parametrize("case, plant", [("case1", "planar"), ("case2", "gazebo"),
                                         ("case3", "multibody")])
def test_the_law_options_reach_the_run_and_metrics_json(case, plant, tmp_path):
    """--discretization, --implicit-step and --prediction on each case command and
    plant; metrics.json records all three (lambda null for the explicit law)."""
    out = tmp_path / "run"
    assert main([case, "--plant", plant, "--duration", "0.3", "--discretization",
                 "implicit", "--implicit-step", "0.03", "--prediction", "half-step",
                 "--no-animation", "--out", str(out)]) == 0
    record = json.loads((out / "metrics.json").read_text())
    assert (record["discretization"], record["implicit_step"], record["prediction"]) \
        == ("implicit", 0.03, "half-step")
    assert main([case, "--plant", plant, "--duration", "0.3", "--no-animation",
                 "--period", "0.02", "--discretization", "implicit", "--out", str(out)]) == 0
    record = json.loads((out / "metrics.json").read_text())
    assert (record["implicit_step"], record["prediction"]) == (0.04, "none")
    assert main([case, "--plant", plant, "--duration", "0.3", "--no-animation",
                 "--out", str(out)]) == 0
    record = json.loads((out / "metrics.json").read_text())
    assert (record["discretization"], record["implicit_step"], record["prediction"]) \
        == ("explicit", None, "none")


@pytest.mark.parametrize("args, fragment", [
    (["case1", "--discretization", "implicit", "--implicit-step", "0"],
     "--implicit-step must be finite and > 0"),
    (["case1", "--discretization", "implicit", "--implicit-step", "-0.01"],
     "--implicit-step must be finite and > 0"),
    (["case1", "--discretization", "implicit", "--implicit-step", "nan"],
     "--implicit-step must be a finite number"),
    (["case1", "--discretization", "implicit", "--implicit-step", "inf"],
     "--implicit-step must be a finite number"),
    (["case1", "--discretization", "implicit", "--period", "0"],
     "--discretization 'implicit' needs a sampled controller (period > 0)"),
    (["case1", "--prediction", "half-step", "--period", "0"],
     "--prediction 'half-step' needs a sampled controller (period > 0)"),
    (["case1", "--implicit-step", "0.02"], "--implicit-step applies to the implicit"),
    (["case1", "--discretization", "trapezoid"], "invalid choice: 'trapezoid'"),
    (["case1", "--prediction", "full"], "invalid choice: 'full'"),
    (["case1", "--alpha", "0.3"], "--alpha must lie in (0.5, 1]"),
    (["case1", "--alpha", "1.5"], "--alpha must lie in (0.5, 1]"),
    (["case1", "--k-eta", "1", "-1", "1"], "--k-eta must be positive definite"),
    (["case1", "--period", "-0.1"], "--period must be finite and >= 0"),
    (["case1", "--duration", "0"], "--duration must be finite and > 0"),
    (["case1", "--initial-error", "nan", "0", "0"], "--initial-error must be 3 finite"),
    (["case1", "--motor", "turbo"], "invalid choice: 'turbo'"),
    (["case1", "--plant", "lego"], "--plant must be one of"),
    (["case1", "--wheels", "rollers"], "--wheels applies to --plant multibody, not planar"),
    (["case1", "--plant", "gazebo", "--rollers", "12", "--wheels", "rollers"],
     "--wheels applies to --plant multibody, not gazebo"),
    (["case1", "--rollers", "12"], "--rollers needs --wheels rollers"),
    (["case1", "--plant", "multibody", "--rollers", "12"], "--rollers needs --wheels rollers"),
    (["case1", "--plant", "multibody", "--wheels", "rollers", "--rollers", "2"],
     "rollers must be an integer in [3, 30]"),
    (["case7"], "invalid choice: 'case7'"),
    (["case1", "--alpha", "abc"], "invalid float value: 'abc'"),
    (["case1", "--initial-error", "-inf", "0", "0"], "--initial-error must be 3 finite"),
    (["case1", "--k-z", "-1e6", "1", "1"], "--k-z must be positive definite"),
    (["case1", "--dur", "3"], "unrecognized arguments: --dur"),
    (["case1", "--observer", "kalman"], "invalid choice: 'kalman'"),
    (["case1", "--observer", "dob", "--observer-time", "0.001"],
     "--observer-time must be >= the sampling period 0.01 s"),
    (["case1", "--observer", "dob", "--observer-gate", "0"], "--observer-gate must be"),
    (["case1", "--observer", "dob", "--observer-limit", "1", "-1", "1"],
     "--observer-limit must be 3 numbers > 0"),
    (["case1", "--observer", "dob", "--period", "0"], "needs a sampled controller"),
    (["case1", "--observer-time", "0.05"], "--observer-time needs --observer dob"),
    (["case1", "--velocity-noise", "inf"], "--velocity-noise must be a finite number"),
    (["case1", "--contact", "pgs"], "invalid choice: 'pgs'"),
    (["case1", "--contact", "lagged"], "--contact applies to --plant multibody, not planar"),
    (["case1", "--plant-step", "0.002"],
     "--plant-step applies to --plant multibody, not planar"),
    (["case1", "--plant", "multibody", "--plant-step", "-1e-3"],
     "--plant-step must be finite and > 0"),
    (["case1", "--plant", "multibody", "--plant-step", "0.003"],
     "--plant-step must divide the controller period 0.01 s"),
    (["case3", "--plant", "planar"],
     "case3 crosses a hump, which needs plant 'multibody', got plant 'planar'"),
    (["case3", "--hump-height", "0.06"], "--hump-height must lie in (0, 0.05) m"),
    (["case3", "--hump-x", "nan"], "--hump-x must be a finite number"),
    (["case1", "--observer", "dob", "--observer-time", "-1"],
     "--observer-time must be finite and > 0"),
    *[(["case1", "--plant", "multibody", "--contact", name],
       f"--contact must be one of {', '.join(available_contact_approximations())}; "
       f"'{name}' is not available in Drake")
      for name in CONTACT_APPROXIMATIONS if name not in available_contact_approximations()],
])
def test_bad_input_is_one_line_and_exit_code_2(args, fragment, tmp_path, capsys):
    """In process (a traceback would fail the test); ``run.py`` as a process prints the
    same line (tests/test_scenario.py runs one)."""
    with pytest.raises(SystemExit) as exit_:
        main([*args, "--out", str(tmp_path)] if args[0].startswith("case1") else args)
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], lines


@pytest.mark.slow
def test_help_documents_every_option():
    completed = subprocess.run([sys.executable, str(ROOT / "run.py"), "case1", "--help"],
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0
    for option in ("--alpha", "--k-eta", "--k-z", "--initial-error", "--initial-z2",
                   "--duration", "--period", "--motor", "--json", "--out", "--plant",
                   "--wheels", "--rollers", "--contact", "--plant-step",
                   "--observer", "--observer-time", "--observer-gate", "--observer-limit",
                   "--velocity-noise", "--noise-seed", "--discretization", "--implicit-step",
                   "--prediction"):
        assert option in completed.stdout


def _case_run(*arguments):
    """The run that ``run.py CASE arguments`` makes, without running it."""
    args = build_parser().parse_args(list(arguments))
    definition = CASES[args.command]
    return run_config(args, partial(case_config, args.command), definition.plant,
                      args.command)


def _documented_defaults(case):
    """Each run option of ``case`` with the default its help gives as a value, and the
    options it needs to mean something."""
    definition = CASES[case]
    plant = definition.plant
    hump = getattr(plant, "hump", None)
    defaults = {}
    for option in command_options(plant):
        if option.flag in ("--motor", "--plant"):
            value = definition.motor if option.flag == "--motor" else plant.name
        elif option in PLANT_OPTIONS.get(type(plant), ()):
            value = getattr(plant, option.field)
        elif option in HUMP_OPTIONS:
            value = getattr(hump, option.field)
        else:
            value = option.default
        if value is not None:
            defaults[option.flag] = (shown(value).split(), list(option.needs or ()))
    return defaults


@pytest.mark.parametrize("case", list(CASES))
def test_giving_an_option_its_documented_default_changes_nothing(case):
    """The help's default of each option is the run's value without the option: the
    run with ``--option DEFAULT`` is the run without it."""
    defaults = _documented_defaults(case)
    assert {"--alpha", "--k-eta", "--period", "--motor", "--plant"} <= set(defaults)
    if case == "case3":
        assert {"--hump-height", "--hump-x", "--plant-step", "--contact"} <= set(defaults)
    for flag, (words, needed) in defaults.items():
        assert _case_run(case, *needed, flag, *words) == _case_run(case, *needed), flag


def test_only_a_case_over_a_hump_offers_the_hump_options(capsys):
    helps = {}
    for case in ("case1", "case3"):
        with pytest.raises(SystemExit):
            main([case, "--help"])
        helps[case] = capsys.readouterr().out
    assert "--hump-height" in helps["case3"] and "--hump-height" not in helps["case1"]
    assert "(default: limited)" not in helps["case1"]
    with pytest.raises(SystemExit):
        main(["case1-realisable", "--help"])
    assert "(default: limited)" in capsys.readouterr().out


@pytest.mark.parametrize("plant", [PlanarPlant(), CASES["case3"].plant],
                         ids=["planar", "over a hump"])
def test_an_error_names_one_option_for_each_parameter(plant):
    """No two run options of a command claim a name an error may give (the option's
    own or its field's), so the renamed error names the right one."""
    claims = {}
    for option in command_options(plant):
        for name in option.names:
            claims.setdefault(name, set()).add(option.flag)
    assert all(len(flags) == 1 for flags in claims.values()), claims
    path_options = {option for options in PATH_OPTIONS.values() for option in options}
    path_claims = {}
    for option in path_options:
        for name in option.names:
            path_claims.setdefault(name, set()).add(option.flag)
    assert all(len(flags) == 1 for flags in path_claims.values()), path_claims
    assert option_names(command_options(plant))["time_step"] == "--plant-step"


def test_negative_numbers_are_values(tmp_path):
    """-1e6 and -.5 as values of a 3-value option ("expected 3 arguments" before)."""
    assert main(["case1", "--initial-error", "-1e-1", "-.5", "-0", "--duration", "0.1",
                 "--no-animation", "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "metrics.json").read_text())
    assert record["initial_error"] == [-0.1, -0.5, 0.0]


def test_summary_adds_the_implicit_column_for_cases_1_and_2(tmp_path):
    """The main job's summary.md: finite time, asymptotic and the implicit law side by
    side, each row with a cell for each, and why ours differs from the paper."""
    from fwmr_drake.app.outputs import write_summary
    from fwmr_drake.batch.simulator import simulate_batch
    from fwmr_drake.core.cases import case_config
    from fwmr_drake.core.config import FiniteTimeBackstepping
    from fwmr_drake.core.results import RunRecord
    implicit = {"controller": FiniteTimeBackstepping(discretization="implicit")}
    records = [RunRecord.of(simulate_batch([case_config(case, duration=6.0, **options)])[0])
               for case in ("case1", "case2") for options in ({}, {"alpha": 1.0}, implicit)]
    write_summary(records, tmp_path / "summary.md")
    text = (tmp_path / "summary.md").read_text()
    assert text.count("| ours, finite time, implicit |") == 2
    implicit_z2 = records[2].metrics.settling_time_z2
    rows = [line for line in text.splitlines() if line.startswith("| settling z2 (1e-6)")]
    cells = [[cell.strip() for cell in row.split("|")[1:-1]] for row in rows]
    assert cells and all(len(row) == 7 for row in cells)
    assert cells[0][5] == f"{implicit_z2:.2f} s"
    # the reasons report.md gives, and each case's comparison of the two laws
    assert text.count("| why ours differs |") == 2
    assert "limit cycle" in cells[0][6]
    assert "![case1: finite time against asymptotic](case1_ft_vs_asymptotic.png)" in text


def _tables(markdown: str) -> list[list[list[str]]]:
    """The Markdown tables of ``markdown``: each a list of rows of cells, split at the
    pipes that are not escaped."""
    tables, current = [], None
    for line in markdown.splitlines():
        if line.startswith("|"):
            if current is None:
                current = []
                tables.append(current)
            current.append([cell.strip() for cell in re.split(r"(?<!\\)\|", line)[1:-1]])
        else:
            current = None
    return tables


@pytest.mark.slow
def test_the_main_job_writes_every_run_and_a_summary_whose_tables_parse(tmp_path):
    """``python run.py`` itself, shortened to 2 s runs."""
    completed = subprocess.run([sys.executable, str(ROOT / "run.py"), "--no-animation",
                                "--duration", "2"], cwd=tmp_path, capture_output=True,
                               text=True, timeout=600)
    assert completed.returncode == 0, completed.stderr
    results = tmp_path / "results"
    for case in CASES:
        for folder in (case, f"{case}_asymptotic"):
            record = json.loads((results / folder / "metrics.json").read_text())
            assert record["duration"] == 2.0 and record["case"] == case
    summary = (results / "summary.md").read_text()
    for case in CASES:   # the paper's central figure, in the outputs and in the summary
        assert (results / f"{case}_ft_vs_asymptotic.png").stat().st_size > 10_000
        assert f"]({case}_ft_vs_asymptotic.png)" in summary
    assert ".staging-" not in completed.stdout   # every path printed is where it stays
    tables = _tables(summary)
    assert len(tables) == len(CASES) and "## Case 3" in summary
    for table in tables:
        header, separator, *rows = table
        assert set(separator) == {"---"} and len(separator) == len(header)
        assert rows and all(len(row) == len(header) for row in rows), table
    labels = [row[0] for row in tables[0][2:]]
    assert "final band max\\|e\\|" in labels and "guaranteed bound T" in labels
    assert tables[0][2][1:3] == ["6.40 s", "6.4031 s"]


@pytest.mark.slow
def test_the_main_job_refuses_a_bad_duration_in_one_line():
    completed = subprocess.run([sys.executable, "run.py", "--duration", "-1"], cwd=ROOT,
                               capture_output=True, text=True, timeout=60)
    assert completed.returncode == 2
    assert completed.stderr.strip().splitlines() == [
        "run.py: error: --duration must be finite and > 0, got -1.0"]


@pytest.mark.slow
def test_contact_and_plant_step_reach_the_multibody_run_and_a_default_run_warns_of_nothing(
        tmp_path):
    """No deprecation warning, nor any other, on stderr of a default Case 3 run (TAMSI's
    printed one on every multibody run of Drake 1.51)."""
    default = subprocess.run([sys.executable, str(ROOT / "run.py"), "case3", "--duration",
                              "0.5", "--no-animation", "--out", str(tmp_path / "default")],
                             capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert default.returncode == 0, default.stderr
    assert default.stderr == ""
    record = json.loads((tmp_path / "default" / "metrics.json").read_text())
    assert record["contact_approximation"] == DEFAULT_CONTACT_APPROXIMATION
    assert record["plant_step"] == DEFAULT_PLANT_STEP
    assert main(["case3", "--duration", "0.5", "--contact", "sap", "--plant-step", "0.002",
                 "--no-animation", "--out", str(tmp_path / "sap")]) == 0
    record = json.loads((tmp_path / "sap" / "metrics.json").read_text())
    assert (record["contact_approximation"], record["plant_step"]) == ("sap", 0.002)
