"""What the figures show: properties of their artists, never their pixels."""

import dataclasses

import numpy as np
import pytest
from matplotlib.collections import LineCollection
from matplotlib.patches import Rectangle

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.metrics import SETTLING_DWELL
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.viz.hump_plots import comparison_figure, run_figures
from fwmr_drake.viz.plots import (ROUNDING_FLOOR, TimeMarks, control_figure, error_figure,
                                  log_floor, path_figure, slip_figure)


def _legend_texts(axes) -> list[str]:
    legend = axes.get_legend()
    return [text.get_text() for text in legend.get_texts()] + [legend.get_title().get_text()]


@pytest.fixture(scope="module")
def case1():
    return simulate(case_config("case1", duration=8.0)), simulate(
        case_config("case1", duration=8.0, alpha=1.0))


def test_coinciding_wheels_are_drawn_apart_and_named(case1):
    t = np.linspace(0.0, 1.0, 50)
    wheel = np.sin(t)[:, None] * np.array([1.0, -1.0, 1.0, -1.0])   # 1 = 3, 2 = 4
    figure = control_figure(t, np.zeros((50, 3)), wheel, "title")
    top, bottom = figure.axes
    assert "[m/s^2; rad/s^2]" in top.get_ylabel()
    note = bottom.get_legend().get_title().get_text()
    assert "wheels 1 and 3 coincide" in note and "wheels 2 and 4 coincide" in note
    styles = {(line.get_linestyle(), line.get_linewidth()) for line in bottom.get_lines()}
    assert len(styles) == 2   # 1 and 3 (and 2 and 4) in different styles
    other = control_figure(t, np.zeros((50, 3)), np.sin(t)[:, None] * np.arange(1, 5), "t")
    assert "coincide" not in other.axes[1].get_legend().get_title().get_text()
    assert "accelerations" in run_figures(case1[0])["control"]._suptitle.get_text()


def test_the_error_plot_marks_the_bound_and_the_settling_and_keeps_its_dips(case1):
    finite = case1[0]
    figure = run_figures(finite)["pose_errors"]
    bottom = figure.axes[1]
    texts = _legend_texts(bottom)
    assert f"bound T = {finite.metrics.bound_T:.2f} s" in texts
    assert f"settled at {finite.metrics.settling_time_eta:.2f} s" in texts
    positive = np.abs(finite.e)[np.abs(finite.e) > 0]
    assert bottom.get_ylim()[0] <= max(positive.min(), ROUNDING_FLOOR)   # no dip clipped
    never = error_figure(finite.t, finite.e, ("x", "y", "theta"), "t",
                         TimeMarks(6.4, None, 1.1e-6))
    legend = " ".join(_legend_texts(never.axes[1]))
    assert f"last {SETTLING_DWELL:g} s" in legend and "final band 1.1e-06" in legend


def test_the_log_floor_follows_the_data_and_stops_at_rounding():
    floor = log_floor([1e-3, 3e-9])   # a decade at or below half the smallest value
    assert 1e-10 <= floor <= 1.5e-9
    assert log_floor([0.0, 5e-324, 1.0]) == ROUNDING_FLOOR
    assert log_floor([0.0]) == ROUNDING_FLOOR


def test_the_path_marks_start_end_and_goal_over_the_error_coloured_robot(case1):
    finite = case1[0]
    figure = path_figure(finite.eta, finite.eta_d, finite.e, "path")
    axes = figure.axes[0]
    labels = _legend_texts(axes)
    assert {"start", "end", "reference"} <= set(labels)
    assert any(label.startswith("goal") for label in labels)
    robot = next(c for c in axes.collections if isinstance(c, LineCollection))
    reference = next(line for line in axes.get_lines() if line.get_label() == "reference")
    assert reference.get_zorder() > robot.get_zorder()   # the reference shows on top
    assert "position error" in figure.axes[1].get_ylabel()   # the colour bar


def test_a_run_without_slip_says_so():
    t = np.linspace(0.0, 1.0, 20)
    figure = slip_figure(t, np.zeros((20, 8)), 0.01, "slip")
    assert any("no wheel slid" in text.get_text() for text in figure.axes[0].texts)
    slipping = slip_figure(t, np.full((20, 8), 0.1), 0.01, "slip")
    assert not any("no wheel slid" in text.get_text() for text in slipping.axes[0].texts)


def test_the_comparison_overlays_both_laws_with_the_bound(case1):
    figure = comparison_figure(*case1)
    assert [axes.get_ylabel() for axes in figure.axes] == ["||e||", "||z2||"]
    labels = _legend_texts(figure.axes[0])
    assert any(label.startswith("finite time") for label in labels)
    assert any(label.startswith("asymptotic") for label in labels)
    assert f"bound T = {case1[0].metrics.bound_T:.2f} s" in labels


def test_the_gain_surface_is_heat_maps_with_never_hatched():
    from fwmr_drake.studies.gains import GainStudy, GainSurface, surface_figure
    study = GainStudy(lambdas_eta=(1.0, 2.0, 3.0), lambdas_z=(1.0, 2.0, 3.0))
    grid = np.arange(9.0).reshape(3, 3) + 1.0
    settling = grid.copy()
    settling[2, 1:] = np.nan   # two runs never settle
    figure = surface_figure(GainSurface(study, grid, settling, grid, grid, grid))
    assert not any(axes.name == "3d" for axes in figure.axes)
    hatched = [patch for patch in figure.axes[1].patches
               if isinstance(patch, Rectangle) and patch.get_hatch()]
    assert len(hatched) == 2
    assert "never" in " ".join(_legend_texts(figure.axes[1]))


def test_real_wheel_bands_are_markers_and_name_the_contact_approximation():
    from test_study_real_wheels import IDEAL, _effects
    effects = _effects([IDEAL, [2e-3, 1e-2, 6e-8]])
    figure = dict(effects.figures())["real_wheels"]
    assert all(not axes.containers for axes in figure.axes)   # no bars on a log axis
    assert effects.study.contact_approximation in figure._suptitle.get_text()
    sap = dataclasses.replace(effects, study=dataclasses.replace(
        effects.study, contact_approximation="sap"))
    assert "sap" in dict(sap.figures())["real_wheels"]._suptitle.get_text()
