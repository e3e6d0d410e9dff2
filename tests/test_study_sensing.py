"""The sensing study: its runs, its table and its findings, which follow their data."""

from dataclasses import replace

import numpy as np
import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.studies.runs import run_study
from fwmr_drake.studies.sensing import (LAYERS, MULTIBODY_ROWS, PLANAR, PLANAR_ROWS,
                                        ROLLER_OBSERVER_BAND, SensingRun, SensingStudy,
                                        SensingSummary, SensingTable)

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


@pytest.fixture(scope="module")
def table():
    return run_study(SensingStudy(laws=("implicit",), seeds=2, duration=5.0,
                                  multibody_seeds=0), LOCAL)


def test_the_study_runs_every_layer_and_seeds_only_the_noisy_ones(table):
    study = table.study
    assert set(table.runs) == {(PLANAR, "implicit", row) for row in PLANAR_ROWS}
    for row in PLANAR_ROWS:
        assert len(table.runs[PLANAR, "implicit", row]) == (
            2 if LAYERS[row].sensors.gyro_noise else 1)
    seeded = table.values("implicit", "nexus", "tv")
    assert seeded[0] != seeded[1]   # the seeds draw different gyro noise
    assert [task.config.sensors for task in study.tasks()][:1] == [
        LAYERS["exact state"].sensors]
    # Quantised velocities raise the TV; the filter gives the exact state's back.
    tv = {row: table.values("implicit", row, "tv")[0] for row in PLANAR_ROWS}
    assert tv["768 counts, 1x"] > 2 * tv["exact state"]
    assert tv["768 counts, 1x, kalman"] < 1.5 * tv["exact state"]
    assert np.isnan(table.values("implicit", "nexus", "drift")).all()
    assert (table.values("implicit", "nexus, odometry", "drift") > 0).all()
    changes = {row: table.values("implicit", row, "count_changes") for row in PLANAR_ROWS}
    assert np.isnan(changes["exact state"]).all() and np.isnan(
        changes["gyro 0.05 deg/s rms + 0.2 deg/s bias"]).all()
    # Count differences keep the wheels toggling between counts; the filter holds them.
    assert 0 < changes["768 counts, 4x"][0] <= 1
    assert changes["768 counts, 4x, kalman"][0] < changes["768 counts, 4x"][0]


def test_the_section_tabulates_every_row_and_its_findings(table):
    text = "\n".join(table.section({}))
    for row in PLANAR_ROWS:
        assert f"| planar | implicit | {row} |" in text
    assert text.count("**holds**") + text.count("**does not hold**") == len(
        table.findings())
    assert "python run.py study sensing" in text


def test_the_kalman_finding_flips_when_its_data_do(table):
    assert table.findings()[1].holds
    worse = dict(table.runs)
    row = (PLANAR, "implicit", "768 counts, 1x, kalman")
    worse[row] = [replace(summary, tv=10 * summary.tv) for summary in worse[row]]
    assert not SensingTable(table.study, worse).findings()[1].holds


@pytest.fixture(scope="module")
def multibody_table():
    """Short runs on both multibody wheels: the rows' wiring, not their tails."""
    return run_study(SensingStudy(laws=("implicit",), seeds=1, duration=1.0,
                                  multibody_seeds=1, multibody_duration=3.0), LOCAL)


@pytest.mark.slow
def test_the_multibody_rows_run_on_the_carrier_and_the_rollers(multibody_table):
    study = multibody_table.study
    assert list(study.plants) == [PLANAR, "ideal wheel", "12 rollers"]
    for wheel in ("ideal wheel", "12 rollers"):
        assert {row for plant, _, row in multibody_table.runs if plant == wheel} == set(
            MULTIBODY_ROWS)
    tasks = {(task.config.plant.wheels, task.config.sensors, task.config.controller.observer)
             for task in study.tasks() if task.config.plant.name.startswith("multibody")}
    assert ("rollers", LAYERS["nexus, observer"].sensors, "dob") in tasks
    assert ("carrier", LAYERS["nexus, kalman-disturbance"].sensors, "none") in tasks
    assert {task.config.duration for task in study.tasks()
            if task.config.plant.name.startswith("multibody")} == {3.0}
    # The observer differences the counts: their quantisation reaches its estimate and
    # the command, on either wheel.
    for wheel in ("ideal wheel", "12 rollers"):
        tv = {row: multibody_table.values("implicit", row, "tv", wheel)[0]
              for row in MULTIBODY_ROWS}
        assert tv["768 counts, 1x, delay, observer"] > 2 * tv["one-sample delay, observer"]
    text = "\n".join(multibody_table.section({}))
    assert "| 12 rollers | implicit | nexus, observer |" in text


@pytest.mark.slow
def test_the_roller_finding_follows_the_band_and_names_the_layers_beyond_it(
        multibody_table):
    finding = multibody_table.findings()[-1]
    assert finding.claim.startswith("On 12 rollers") and f"{ROLLER_OBSERVER_BAND:g}" in (
        finding.claim)
    runs = dict(multibody_table.runs)
    for row in ("nexus, observer", "768 counts, 1x, delay, observer"):
        key = ("12 rollers", "implicit", row)
        runs[key] = [replace(summary, band=ROLLER_OBSERVER_BAND / 10) for summary in runs[key]]
    good = SensingTable(multibody_table.study, runs).findings()[-1]
    assert good.holds and "768 counts, 1x, delay, observer 1.0e-06" in good.evidence
    key = ("12 rollers", "implicit", "nexus, observer")
    runs[key] = [replace(summary, band=ROLLER_OBSERVER_BAND * 10) for summary in runs[key]]
    assert not SensingTable(multibody_table.study, runs).findings()[-1].holds


def test_a_summary_survives_the_cache_codec():
    summary = SensingSummary(1e-7, (1.0, None, 3.0), 20.0, 0.5, None, None, 0.25, 0.1)
    task = SensingRun(SensingStudy(seeds=1).tasks()[0].config)
    assert task.decode_result(task.encode_result(summary)) == summary
    with pytest.raises(ValueError, match="wrong keys"):
        task.decode_result({"band": 1.0})


@pytest.mark.parametrize("make, message", [
    (lambda: SensingStudy(seeds=0), "seeds must be a whole number in [1, 100]"),
    (lambda: SensingStudy(laws=()), "laws must not be empty"),
    (lambda: SensingStudy(laws=("fancy",)), "laws must be one of"),
    (lambda: SensingStudy(duration=-1.0), "duration must be finite and > 0"),
    (lambda: SensingStudy(multibody_seeds=-1), "multibody_seeds must be a whole number in [0"),
    (lambda: SensingStudy(multibody_duration=0.0), "multibody_duration must be finite and > 0"),
    (lambda: SensingStudy(roller_counts=(1,)), "rollers must be an integer in"),
])
def test_bad_sensing_study_input_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[")):
        make()
