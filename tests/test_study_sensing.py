"""The sensing study: its runs, its table and its findings, which follow their data."""

from dataclasses import replace

import numpy as np
import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.studies.runs import run_study
from fwmr_drake.studies.sensing import (LAYERS, SensingRun, SensingStudy, SensingSummary,
                                        SensingTable)

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


@pytest.fixture(scope="module")
def table():
    return run_study(SensingStudy(laws=("implicit",), seeds=2, duration=5.0), LOCAL)


def test_the_study_runs_every_layer_and_seeds_only_the_noisy_ones(table):
    study = table.study
    assert set(table.runs) == {("implicit", row) for row in LAYERS}
    for row, (spec, _) in LAYERS.items():
        assert len(table.runs["implicit", row]) == (2 if spec.gyro_noise else 1)
    seeded = table.values("implicit", "nexus", "tv")
    assert seeded[0] != seeded[1]   # the seeds draw different gyro noise
    assert [task.config.sensors for task in study.tasks()][:1] == [LAYERS["exact state"][0]]
    # Quantised velocities raise the TV; the filter gives the exact state's back.
    tv = {row: table.values("implicit", row, "tv")[0] for row in LAYERS}
    assert tv["768 counts, 1x"] > 2 * tv["exact state"]
    assert tv["768 counts, 1x, kalman"] < 1.5 * tv["exact state"]
    assert np.isnan(table.values("implicit", "nexus", "drift")).all()
    assert (table.values("implicit", "nexus, odometry", "drift") > 0).all()


def test_the_section_tabulates_every_row_and_its_findings(table):
    text = "\n".join(table.section({}))
    for row in LAYERS:
        assert f"| implicit | {row} |" in text
    assert text.count("**holds**") + text.count("**does not hold**") == len(
        table.findings())
    assert "python run.py study sensing" in text


def test_the_kalman_finding_flips_when_its_data_do(table):
    assert table.findings()[1].holds
    worse = dict(table.runs)
    row = ("implicit", "768 counts, 1x, kalman")
    worse[row] = [replace(summary, tv=10 * summary.tv) for summary in worse[row]]
    assert not SensingTable(table.study, worse).findings()[1].holds


def test_a_summary_survives_the_cache_codec():
    summary = SensingSummary(1e-7, (1.0, None, 3.0), 20.0, 0.5, None, None, 0.1)
    task = SensingRun(SensingStudy(seeds=1).tasks()[0].config)
    assert task.decode_result(task.encode_result(summary)) == summary
    with pytest.raises(ValueError, match="wrong keys"):
        task.decode_result({"band": 1.0})


@pytest.mark.parametrize("make, message", [
    (lambda: SensingStudy(seeds=0), "seeds must be a whole number in [1, 100]"),
    (lambda: SensingStudy(laws=()), "laws must not be empty"),
    (lambda: SensingStudy(laws=("fancy",)), "laws must be one of"),
    (lambda: SensingStudy(duration=-1.0), "duration must be finite and > 0"),
])
def test_bad_sensing_study_input_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[")):
        make()
