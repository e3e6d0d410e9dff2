"""The references: derivatives against finite differences, broadcasting, the quintic
spline through its waypoints, heading modes and the CSV reader."""

import math
import tracemalloc

import numpy as np
import pytest

from fwmr_drake.core.trajectories import (CircleReference, FigureEightReference,
                                          LissajousReference, PointReference, QuinticSpline,
                                          SCurveReference, StraightLineReference,
                                          WaypointReference)

WAYPOINTS = dict(times=(0.0, 2.0, 4.5, 7.0, 10.0, 11.0),
                 x=(0.0, 0.8, 2.0, 2.2, 1.0, 0.4),
                 y=(0.0, 0.4, 0.1, -1.0, -1.3, -0.8),
                 theta=(0.0, 0.5, 3.0, -3.0, -2.0, -1.5))   # crosses +-pi between 2 and 3

REFERENCES = {
    "point": PointReference((1.0, -2.0, 0.3)),
    "s_curve": SCurveReference(),
    "line_sideways": StraightLineReference((0.2, 0.1), heading_angle=0.5 * math.pi),
    "circle": CircleReference(radius=1.5, speed=0.4),
    "circle_fixed": CircleReference(radius=0.8, speed=0.3, heading="fixed", heading_angle=1.0),
    "figure8": FigureEightReference(size=3.0, period=30.0),
    "lissajous": LissajousReference(amplitude=(1.2, 0.7), frequencies=(3, 2), period=40.0),
    "lissajous_fixed": LissajousReference(frequencies=(2, 2), phase=0.0, heading="fixed"),
    "waypoints_tangent": WaypointReference(**{**WAYPOINTS, "theta": ()}),
    "waypoints_file": WaypointReference(**WAYPOINTS, heading="file"),
}
# Inside the waypoints, on two knots, and beyond both ends (the linear continuation).
TIMES = np.array([-1.3, 0.37, 2.0, 3.1, 5.55, 7.0, 9.2, 10.9, 12.4, 25.0])


@pytest.mark.parametrize("name", REFERENCES)
def test_derivatives_match_finite_differences(name):
    reference, h = REFERENCES[name], 1e-5
    eta, eta_dot, eta_ddot = reference.evaluate(TIMES)
    before, after = reference.evaluate(TIMES - h), reference.evaluate(TIMES + h)
    pose_step = after[0] - before[0]
    pose_step[:, 2] = (pose_step[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
    np.testing.assert_allclose(pose_step / (2 * h), eta_dot, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose((after[1] - before[1]) / (2 * h), eta_ddot,
                               rtol=1e-5, atol=1e-6)
    assert np.all(np.isfinite(eta)) and np.all(np.isfinite(eta_ddot))


@pytest.mark.parametrize("name", [name for name in REFERENCES if name != "point"])
def test_third_derivative_of_the_path_matches_finite_differences(name):
    reference, h = REFERENCES[name], 1e-5
    third = np.array(reference.path(TIMES)[6:])
    second = np.array(reference.path(TIMES + h)[4:6]) - np.array(reference.path(TIMES - h)[4:6])
    np.testing.assert_allclose(second / (2 * h), third, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("name", REFERENCES)
def test_evaluate_broadcasts_like_one_time_at_a_time(name):
    reference = REFERENCES[name]
    grid = TIMES[:8].reshape(2, 4)
    batch = reference.evaluate(grid)
    for index in np.ndindex(grid.shape):
        for whole, single in zip(batch, reference.evaluate(float(grid[index]))):
            assert whole.shape == grid.shape + (3,)
            np.testing.assert_allclose(whole[index], single, rtol=0.0, atol=1e-14)


def test_circle_has_its_radius_speed_and_tangent_heading():
    circle = CircleReference(radius=1.5, speed=0.4)
    t = np.linspace(0.0, 30.0, 301)
    eta, eta_dot, eta_ddot = circle.evaluate(t)
    np.testing.assert_allclose(np.hypot(eta[:, 0], eta[:, 1] - 1.5), 1.5, atol=1e-12)
    np.testing.assert_allclose(np.hypot(eta_dot[:, 0], eta_dot[:, 1]), 0.4, atol=1e-12)
    np.testing.assert_allclose(eta_dot[:, 2], 0.4 / 1.5, atol=1e-12)   # v / R
    np.testing.assert_allclose(eta[:, 2], np.arctan2(eta_dot[:, 1], eta_dot[:, 0]), atol=1e-12)


def test_figure_eight_closes_after_one_period_and_spans_its_size():
    eight = FigureEightReference(size=3.0, period=30.0)
    t = np.linspace(0.0, 30.0, 3001)
    eta = eight.evaluate(t)[0]
    np.testing.assert_allclose(eta[-1, :2], eta[0, :2], atol=1e-12)
    assert np.ptp(eta[:, 0]) == pytest.approx(3.0, rel=1e-6)
    assert np.ptp(eta[:, 1]) == pytest.approx(1.5, rel=1e-5)


def test_fixed_heading_is_constant_and_the_offset_shifts_the_tangent():
    fixed = REFERENCES["circle_fixed"].evaluate(TIMES)
    np.testing.assert_array_equal(fixed[0][:, 2], 1.0)
    assert not np.any(fixed[1][:, 2]) and not np.any(fixed[2][:, 2])
    sideways = StraightLineReference((0.2, 0.1), heading_angle=0.5 * math.pi).evaluate(1.0)[0]
    assert sideways[2] == pytest.approx(math.atan2(0.1, 0.2) + 0.5 * math.pi)


def test_tangent_heading_refuses_a_path_that_stops():
    with pytest.raises(ValueError, match="heading 'tangent'.*use heading 'fixed'"):
        LissajousReference(frequencies=(2, 2), phase=0.0)   # a segment, back and forth
    with pytest.raises(ValueError, match="heading 'tangent'"):
        LissajousReference(amplitude=(1.0, 0.0))
    with pytest.raises(ValueError, match="heading 'tangent'"):   # overshoots and reverses
        WaypointReference(times=(0.0, 1.0, 2.0), x=(0.0, 1.0, 1.0), y=(0.0, 0.0, 0.0))
    WaypointReference(times=(0.0, 1.0, 2.0), x=(0.0, 1.0, 1.0), y=(0.0, 0.0, 0.0),
                      heading="fixed")


@pytest.mark.parametrize("bad, message", [
    (dict(radius=0.0), "radius must be finite and > 0"),
    (dict(speed=-0.1), "speed must be finite and > 0"),
    (dict(heading="sideways"), "heading must be one of tangent, fixed for CircleReference"),
    (dict(heading="file"), "heading must be one of tangent, fixed for"),
    (dict(heading_angle=math.nan), "heading_angle must be a finite number"),
])
def test_bad_parameters_name_themselves(bad, message):
    with pytest.raises(ValueError, match=message):
        CircleReference(**bad)


@pytest.mark.parametrize("bad, message", [
    (dict(times=(0.0,), x=(0.0,), y=(0.0,)), "at least 2 waypoints"),
    (dict(times=(0.0, 1.0, 1.0), x=(0, 1, 2), y=(0, 0, 1)), "strictly increasing"),
    (dict(times=(0.0, 1.0, 2.0), x=(0, 1), y=(0, 0, 1)), "x must be 3 finite numbers"),
    (dict(times=(0.0, 1.0), x=(0, 1), y=(0, 0), heading="file"), "needs the waypoints' theta"),
    (dict(frequencies=(1.5, 2)), "frequencies must be 2 whole numbers"),
])
def test_bad_waypoints_and_lissajous_name_the_parameter(bad, message):
    cls = LissajousReference if "frequencies" in bad else WaypointReference
    with pytest.raises(ValueError, match=message):
        cls(**bad)


def test_spline_passes_through_its_waypoints_with_a_continuous_fourth_derivative():
    knots = np.array(WAYPOINTS["times"])
    values = np.column_stack([WAYPOINTS["x"], WAYPOINTS["y"]])
    spline = QuinticSpline(knots, values)
    np.testing.assert_allclose(spline(knots)[0], values, atol=1e-12)
    # Every derivative up to the fourth agrees from both sides of each interior knot:
    # the left piece's polynomial at its right end against the right piece's at s = 0.
    steps = np.diff(knots)
    for order in range(5):
        coefficients = spline.pieces.derivative(order).c    # highest power first
        powers = np.arange(len(coefficients))[::-1]
        for k in range(1, len(knots) - 1):
            left = np.einsum("r...,r->...", coefficients[:, k - 1], steps[k - 1] ** powers)
            np.testing.assert_allclose(left, coefficients[-1, k], rtol=1e-9, atol=1e-9)
    # p'' = p''' = 0 at both ends, and straight lines beyond them.
    _, slope, second, third = spline(knots[[0, -1]])
    np.testing.assert_allclose(second, 0.0, atol=1e-10)
    np.testing.assert_allclose(third, 0.0, atol=1e-10)
    beyond = spline(knots[-1] + 3.0)
    np.testing.assert_allclose(beyond[0], values[-1] + 3.0 * slope[1], atol=1e-12)
    np.testing.assert_allclose(beyond[1], slope[1], atol=1e-12)
    np.testing.assert_allclose(beyond[2:], 0.0, atol=0.0)


def test_a_spline_through_ten_thousand_waypoints_takes_little_memory():
    """The banded solve's memory grows linearly with N (a dense solve of the 2N x 3N
    system would take about 5 GB here), and one time evaluates like many."""
    count = 10_000
    knots = np.arange(count, dtype=float)
    values = np.column_stack([np.cos(knots / 50.0), np.sin(knots / 70.0)])
    tracemalloc.start()
    try:
        spline = QuinticSpline(knots, values)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 100e6
    times = np.array([-1.0, 0.0, 1234.5, 9998.25, 9999.0, 10_002.0])
    for t, *row in zip(times, *spline(times)):
        for one, many in zip(spline(float(t)), row):
            np.testing.assert_allclose(one, many, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(spline(knots)[0], values, atol=1e-10)


def test_spline_through_points_on_a_line_at_constant_speed_is_that_line():
    knots = np.array([0.0, 0.5, 2.0, 2.2, 6.0])
    spline = QuinticSpline(knots, np.column_stack([1.0 + 0.3 * knots, -0.2 * knots]))
    t = np.linspace(-1.0, 7.0, 81)
    value, slope, second, _ = spline(t)
    np.testing.assert_allclose(value, np.column_stack([1.0 + 0.3 * t, -0.2 * t]), atol=1e-12)
    np.testing.assert_allclose(slope, np.broadcast_to([0.3, -0.2], slope.shape), atol=1e-12)
    np.testing.assert_allclose(second, 0.0, atol=1e-12)


def test_file_heading_passes_through_the_unwrapped_headings():
    reference = REFERENCES["waypoints_file"]
    eta = reference.evaluate(np.array(WAYPOINTS["times"]))[0]
    np.testing.assert_allclose(eta[:, :2], np.column_stack([WAYPOINTS["x"], WAYPOINTS["y"]]),
                               atol=1e-12)
    np.testing.assert_allclose(eta[:, 2], np.unwrap(WAYPOINTS["theta"]), atol=1e-12)
    # The heading turns the short way from 3.0 to -3.0 (through pi), not back through 0.
    between = reference.evaluate(np.linspace(4.5, 7.0, 50))[0][:, 2]
    assert np.all(between > 2.9)


def test_csv_reader_takes_a_header_comments_and_an_optional_theta(tmp_path):
    path = tmp_path / "path.csv"
    path.write_text("# my path\nt, x, y, theta\n0, 0, 0, 0\n\n2, 1, 0.5, 0.5\n5, 2, 0, 0\n")
    reference = WaypointReference.from_csv(path)
    assert reference.heading == "file"
    assert reference.times == (0.0, 2.0, 5.0) and reference.theta == (0.0, 0.5, 0.0)
    path.write_text("0,0,0\n2,1,0.5\n5,2,0\n")
    plain = WaypointReference.from_csv(path, heading="fixed", heading_angle=0.2)
    assert plain.heading == "fixed" and plain.theta == () and plain.y == (0.0, 0.5, 0.0)


@pytest.mark.parametrize("text, message", [
    ("t,x,y\n0,0,0\n1,abc,0\n", r"path.csv line 3: expected 3 or 4 numbers"),
    ("t,x,z\n0,0,0\n1,1,0\n", r"path.csv line 1: the header must be"),
    ("0,0,0\n1,1,0,0.2\n", r"path.csv: every row needs the same columns"),
    ("0,0,0\n0,1,0\n", r"path.csv: times must be strictly increasing"),
    ("# nothing\n", r"path.csv: times must hold at least 2 waypoints, got 0"),
])
def test_csv_reader_names_the_file_and_line_of_a_bad_row(tmp_path, text, message):
    path = tmp_path / "path.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        WaypointReference.from_csv(path)


def test_csv_reader_names_a_missing_file(tmp_path):
    with pytest.raises(ValueError, match="cannot read .*missing.csv"):
        WaypointReference.from_csv(tmp_path / "missing.csv")
