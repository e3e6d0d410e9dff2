"""The spread of a figure that moves with the rounding."""

import math

import pytest

from fwmr_drake.core.cases import case_config
from fwmr_drake.studies.spread import paired, perturbed, spread_text
from fwmr_drake.viz.tables import format_seconds


def test_a_cell_shows_its_spread_only_where_it_prints_otherwise():
    assert spread_text([30.21, 30.24, 30.19], "{:.1f}".format) == "30.2"
    assert spread_text([30.2, 28.6, 31.0], "{:.1f}".format) == "30.2 [28.6, 31.0]"
    assert spread_text([1.9e-5], "{:.1e}".format) == "1.9e-05"


def test_a_never_and_a_failure_sort_after_every_number():
    assert spread_text([4.0, None, 3.5], format_seconds) == "4.00 s [3.50 s, never]"
    assert spread_text([None, 3.5], format_seconds) == "never [3.50 s, never]"
    assert spread_text([math.nan, 1.0], "{:.1f}".format) == "nan [1.0, nan]"


def test_perturbed_runs_scale_e0_by_one_plus_k_1e_12():
    config = case_config("case1")
    runs = perturbed(config, 3)
    assert len(runs) == 3
    for k, run in enumerate(runs, start=1):
        assert run.initial_error == tuple(e * (1 + k * 1e-12) for e in config.initial_error)
        assert run.initial_z2 == config.initial_z2 and run.duration == config.duration
    assert perturbed(config, 0) == []


def test_paired_values_broadcast_a_run_without_perturbed_runs():
    assert paired(lambda a, b: a / b, [4.0, 6.0], [2.0]) == [2.0, 3.0]
    assert paired(lambda a, b: a - b, [1.0], [1.0]) == [0.0]
    with pytest.raises(ValueError, match="one value or as many as the others"):
        paired(lambda a, b: a, [1.0, 2.0, 3.0], [1.0, 2.0])
