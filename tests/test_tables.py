"""The one Markdown table renderer and the comparison rows it draws."""

import math
import re

import pytest

from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.metrics import TrackingMetrics
from fwmr_drake.core.metrics import SETTLING_DWELL
from fwmr_drake.core.results import RunRecord
from fwmr_drake.viz.tables import (PAPER_COMPARISON_HEADER, format_band, format_seconds,
                                   late_settling_text, markdown_table, never_rule,
                                   paper_comparison_rows)


def _cells(line: str) -> list[str]:
    """The cells of a Markdown table line, split at the pipes that are not escaped."""
    return [cell.strip() for cell in re.split(r"(?<!\\)\|", line)[1:-1]]


def test_pipes_inside_cells_are_escaped_so_every_row_keeps_its_cells():
    lines = markdown_table(["metric", "value"], [("final band max|e|", "1e-5"),
                                                 ("||z2||", 3)])
    assert lines[1] == "|---|---|"
    assert [_cells(line) for line in lines[2:]] == [["final band max\\|e\\|", "1e-5"],
                                                    ["\\|\\|z2\\|\\|", "3"]]


def test_a_row_of_the_wrong_width_is_refused():
    with pytest.raises(ValueError, match="the header's 2 cells, got 3"):
        markdown_table(["a", "b"], [(1, 2, 3)])


def _metrics(**changes) -> TrackingMetrics:
    fields = dict(bound_T=6.4031, settling_time_eta=4.04, settling_time_z2=None,
                  settling_time_eta_components=[4.0, 4.0, 4.0],
                  settling_time_z2_components=[None] * 3, tv_tau_bar=[15.1, 12.9, 2.1],
                  max_abs_tau_bar=[1.0] * 3, max_abs_wheel_torque=1.0,
                  settled_within_bound=False, final_abs_eta_error=[0.0] * 3,
                  steady_band_eta=1e-9, steady_band_z2=2e-5, upsilon=0.36,
                  upsilon_neighbourhood=[0.1, 0.1])
    return TrackingMetrics(**{**fields, **changes})


def test_the_paper_comparison_sets_ours_beside_the_paper_s_numbers():
    paper = CASES["case1"].paper
    rows = paper_comparison_rows(_metrics(), _metrics(bound_T=math.inf, tv_tau_bar=[116.0,
                                                       115.0, 113.0]), paper)
    assert all(len(row) == len(PAPER_COMPARISON_HEADER) for row in rows)
    by_label = {row[0]: row[1:] for row in rows}
    assert by_label["guaranteed bound T"][:2] == ("6.40 s", "6.4031 s")
    # a "never" cell carries the band the signal ends in
    assert by_label["settling z2 (1e-6)"][0] == "never (band 2.0e-05)"
    assert by_label["TV tau_bar(1)"] == ("15.10", "56.11", "116.00", "116.76")
    # Without the asymptotic run or the paper's figures the cells stay empty.
    alone = {row[0]: row[1:] for row in paper_comparison_rows(_metrics(), None, None)}
    assert alone["settling e (1e-6)"] == ("4.04 s", "", "", "")


def test_seconds_read_never_for_a_settling_that_did_not_happen():
    assert [format_seconds(v) for v in (4.236, None, math.nan, math.inf)] == [
        "4.24 s", "never", "never", "inf"]


def test_a_band_of_rounding_reads_zero_underflow_and_the_never_rule_names_the_dwell():
    assert format_band(3.2e-298) == "0, underflow"
    assert format_band(0.0) == "0, underflow"
    assert format_band(1.1e-6) == "1.1e-06"
    rows = {row[0]: row[1:] for row in paper_comparison_rows(
        _metrics(steady_band_eta=3.2e-298), None, None)}
    assert rows["final band max|e|"][0] == "0, underflow"
    assert f"last {SETTLING_DWELL:g} s" in never_rule()


def test_a_run_that_settles_after_its_bound_says_why_and_one_within_it_says_nothing():
    late = RunRecord(case_config("case1"), _metrics(settling_time_eta=12.7), None, None, 1.0,
                     late_reasons=("saturation: the limited motors delivered less",))
    text = late_settling_text(late, "finite-time")
    assert "settles e at 12.70 s, after its bound T = 6.40 s" in text
    assert "saturation" in text
    assert late_settling_text(RunRecord(case_config("case1"), _metrics(), None, None, 1.0),
                              "finite-time") is None
