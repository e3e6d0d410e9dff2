"""The benchmark and tuning studies: their cells, the leaderboard and its computed
winners, the tuning procedure's choice, and bad input."""

import math
import pickle

import numpy as np
import pytest

from fwmr_drake import FunctionController
from fwmr_drake.app.execution import Execution
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.drake.diagrams import SimulationFailed
from fwmr_drake.studies.benchmark import (COLUMNS, CONDITIONS, BenchmarkMetrics,
                                          BenchmarkRun, BenchmarkStudy, seeded_error)
from fwmr_drake.studies.runs import run_study
from fwmr_drake.studies.tuning import TUNING_GRIDS, Tuning, TuningStudy

LOCAL = Execution(workers=1)


@pytest.fixture(scope="module")
def small():
    study = BenchmarkStudy(controllers=("finite-time", "pid", "tvlqr"),
                           references=("point", "circle"),
                           conditions=("nominal", "disturbance"), duration=4.0)
    return run_study(study, LOCAL)


def test_the_leaderboard_s_winner_of_each_column_has_its_lowest_median(small):
    board, winners = small.leaderboard(), small.winners()
    assert set(board) == {"finite-time", "pid", "tvlqr"} and set(winners) == set(COLUMNS)
    for label, winner in winners.items():
        values = [row[label] for row in board.values() if row[label] is not None]
        assert winner is None or board[winner][label] == min(values)
    assert all(board[c]["compute median [s]"] > 0.0 for c in board)
    findings = small.findings()
    by_column = {f.claim: f.holds for f in findings}
    for label, winner in winners.items():
        if winner is not None:
            claim = next(c for c in by_column if label in c)
            assert by_column[claim] == (winner == "finite-time")
    lines = small.section({})
    table = [line for line in lines if line.startswith("| ")]
    assert len(table) == 1 + 3 and all(line.count(" | ") == table[0].count(" | ")
                                       for line in table)


def test_the_cells_apply_their_conditions_and_seeds():
    study = BenchmarkStudy(controllers=("pid",), references=("s-curve",),
                           conditions=tuple(CONDITIONS), seeds=(0, 3), duration=2.0)
    configs = [task.config for task in study.tasks()]
    assert len(configs) == len(CONDITIONS) * 2
    assert {c.controller.name for c in configs} == {"pid"}
    heavy = study.config("pid", "s-curve", "planar", "mass+20%", 0)
    assert heavy.model_robot.mass == pytest.approx(1.2 * heavy.robot.mass)
    assert heavy.model_robot.yaw_inertia == pytest.approx(1.2 * heavy.robot.yaw_inertia)
    assert any(study.config("pid", "s-curve", "planar", "disturbance", 0).disturbance_torque)
    sensed = study.config("pid", "s-curve", "planar", "nexus", 0)
    assert sensed.sensors.encoder_cpr == 768 and sensed.sensors.delay_samples == 1
    rollers = study.config("pid", "s-curve", "multibody-rollers12", "nominal", 0).plant
    assert (rollers.wheels, rollers.rollers) == ("rollers", 12)
    assert study.config("pid", "s-curve", "multibody", "nominal", 0).plant.wheels == "carrier"
    base = case_config("case2").initial_error
    assert study.config("pid", "s-curve", "planar", "nominal", 0).initial_error == base
    seeded = seeded_error(base, 3)
    assert seeded == seeded_error(base, 3) and seeded != base
    assert all(0.5 <= abs(s / b) <= 1.5 for s, b in zip(seeded, base))


def test_a_failed_cell_is_kept_and_counted():
    study = BenchmarkStudy(controllers=("pid",), references=("point",),
                           conditions=("nominal",), duration=2.0)
    benchmark = study.assemble([BenchmarkMetrics(failed_at=1.5)])
    assert benchmark.leaderboard()["pid"]["RMSE ||e||"] is None
    assert benchmark.settled_fraction("pid") == 0.0
    assert not benchmark.findings()[-1].holds


@pytest.mark.slow
def test_a_cell_that_diverges_is_kept_as_failed_at_its_time():
    config = case_config("case1", duration=2.0).with_changes(controller=FunctionController(
        lambda t, *inputs: np.full(3, np.nan) if t > 1.0 else np.zeros(3)))
    metrics = BenchmarkRun(config).run()
    assert 1.0 <= metrics.failed_at <= 1.0 + 0.1   # within a check interval of the NaN


@pytest.mark.parametrize("error", [DivergenceError("the run diverged at t = 1.5 s", 1.5),
                                   SimulationFailed(1.5, "a contact solver gave up")])
def test_a_failed_run_s_error_reaches_the_parent_process_whole(error):
    copy = pickle.loads(pickle.dumps(error))   # how a worker sends it
    assert type(copy) is type(error) and str(copy) == str(error) and copy.time == 1.5


@pytest.mark.parametrize("options, message", [
    ({"controllers": ("lqg",)}, "controller must be one of"),
    ({"conditions": ("windy",)}, "condition must be one of"),
    ({"plants": ("moon",)}, "plant must be one of"),
    ({"seeds": (-1,)}, "seeds must be integers >= 0"),
    ({"duration": 0.0}, "duration must be finite and > 0"),
])
def test_bad_benchmark_input_is_refused_naming_it(options, message):
    with pytest.raises(ValueError, match=message):
        BenchmarkStudy(**options)


def test_the_tuning_chooses_the_grid_value_closest_to_the_finite_time_law():
    grids = {name: grid.values for name, grid in TUNING_GRIDS.items()}
    settling = {name: [math.inf] * len(values) for name, values in grids.items()}
    settling["pid"][2], settling["pid"][4] = 3.2, 2.5     # 3.2 is the closest to 3.0
    settling["tvlqr"][0] = 9.0
    settling["mpc"] = [8.0 + k for k in range(len(grids["mpc"]))]   # all settle
    tuning = Tuning(study=TuningStudy(), target=3.0, settling=settling)
    assert tuning.chosen("pid") == grids["pid"][2]
    assert tuning.chosen("tvlqr") == grids["tvlqr"][0]
    holds = {f.claim.split()[1]: f.holds for f in tuning.findings()}
    assert holds == {name: tuning.chosen(name) == grid.default
                     for name, grid in TUNING_GRIDS.items()}
    figure = dict(tuning.figures())["tuning"]
    for axes, (name, grid) in zip(figure.axes, TUNING_GRIDS.items()):
        assert [label.get_text() for label in axes.get_xticklabels()] == [
            f"{value:g}" for value in grid.values]   # every grid value, named
        legend = [text.get_text() for text in axes.get_legend().get_texts()]
        assert f"chosen: {tuning.chosen(name):g}" in legend
        assert ("never settled" in legend) == (name != "mpc")


@pytest.mark.slow
def test_the_shipped_defaults_are_the_tuning_s_choice():
    tuning = run_study(TuningStudy(), LOCAL)
    assert np.isfinite(tuning.target)
    assert all(finding.holds for finding in tuning.findings()), tuning.findings()


def test_the_leaderboard_figure_marks_each_median_and_stars_each_column_s_best(small):
    from fwmr_drake.studies.benchmark import leaderboard_figure
    figure = leaderboard_figure(small)
    board, winners = small.leaderboard(), small.winners()
    controllers = list(board)
    assert len(figure.axes) == len(COLUMNS)
    for axes, label in zip(figure.axes, COLUMNS):
        assert not axes.containers   # markers, not bars: no length set by the axis floor
        assert axes.get_title() == label
        stars = [line for line in axes.get_lines() if line.get_marker() == "*"]
        if winners[label] is None:
            assert not stars
            continue
        (star,) = stars
        assert star.get_xdata()[0] == controllers.index(winners[label])
        assert star.get_ydata()[0] == board[winners[label]][label]
    assert "(e_x [m], e_y [m], e_theta [rad])" in figure._suptitle.get_text()
