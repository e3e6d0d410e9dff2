"""The studies on explicit-roller wheels: their tasks, the typed run and detent
summaries, and the roller study's findings."""

import dataclasses
import json

import numpy as np
import pytest

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import FiniteTimeBackstepping, MultibodyRobotPlant
from fwmr_drake.studies.real_wheels import RealWheelStudy
from fwmr_drake.studies.roller_runs import (Detent, DetentTask, RollerRun, RollerRunSummary,
                                            grid, spread_tasks, wheel_results)
from fwmr_drake.studies.rollers import RollerEffects, RollerStudy, detent_keeps_e_out
from fwmr_drake.studies.runs import simulate_many

DETENT = Detent(ripple=8e-5, sideways_deficit=0.01, breakaway_predicted=(0.2, 0.2, 1.4),
                breakaway_measured=(0.2, 1.4))


def test_the_roller_study_lists_carrier_and_roller_runs_and_checks_its_options():
    study = RollerStudy(cases=("case1-realisable",), alphas=(0.75,), roller_counts=(12, 24))
    plants = [config.plant.name for config in study.configs()]
    assert plants == ["multibody", "multibody-rollers12", "multibody-rollers24"]
    assert all(config.motor == "limited" for config in study.configs())
    tasks = study.tasks()
    assert [type(task).__name__ for task in tasks] == (
        ["RollerRun"] * 3 + ["DetentTask"] * 2 + ["RollerRun"] * 2 * study.spread_runs)
    perturbed = [task.config for task in tasks[5:]]
    assert {config.plant.name for config in perturbed} == {"multibody-rollers12",
                                                           "multibody-rollers24"}
    ratio = np.array(perturbed[0].initial_error) / np.array(tasks[1].config.initial_error)
    np.testing.assert_allclose(ratio, 1.0 + 1e-12, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="case must be one of"):
        RollerStudy(cases=("case9",))
    with pytest.raises(ValueError, match=r"rollers must be an integer in \[3, 30\]"):
        RollerStudy(roller_counts=(2,))
    with pytest.raises(ValueError, match=r"spread_runs must be a whole number"):
        RollerStudy(spread_runs=-1)


def test_a_roller_run_that_failed_keeps_only_its_failure_time():
    task = RollerRun(case_config("case2"))
    failed = task.decode_result({"failed_at": 1.98})
    assert failed == RollerRunSummary(failed_at=1.98) and failed.failed
    assert np.isnan(failed.band) and failed.settling(1e-6, (1e-6,)) is None
    assert task.encode_result(failed) == {"failed_at": 1.98}
    with pytest.raises(ValueError, match="wrong keys"):
        task.decode_result({"failed_at": None})


def test_a_detent_keeps_its_fields_through_the_cache_format():
    task = DetentTask(12)
    data = json.loads(json.dumps(task.encode_result(DETENT)))
    assert task.decode_result(data) == DETENT
    assert DETENT.breakaway_limit() == (0.2, 0.2, 1.4)
    with pytest.raises(ValueError, match="wrong keys"):
        task.decode_result({**data, "rollers": 12})


def test_the_roller_studies_run_on_the_multibody_plant_s_default_contact():
    """TAMSI left Drake in 1.57: the roller studies, their runs and their detent
    measurement take the multibody spec's default approximation (SAP's lagged)."""
    default = MultibodyRobotPlant().contact_approximation
    for study in (RollerStudy(cases=("case2",), alphas=(0.75,)), RealWheelStudy()):
        assert study.contact_approximation == default
        assert {config.plant.contact_approximation for config in study.configs()} == {default}
        detents = [task for task in study.tasks() if isinstance(task, DetentTask)]
        assert [task.rollers for task in detents] == [12, 24]
        assert {task.contact_approximation for task in detents} == {default}


def test_a_roller_run_summarises_the_tail_it_is_given():
    """A 2 s run on 12 rollers: the band over the last 0.5 s, the thresholds asked for,
    the effort and the observer's estimate; the summary passes its own schema check."""
    config = case_config("case1", duration=2.0,
                         plant=MultibodyRobotPlant(wheels="rollers", rollers=12),
                         controller=FiniteTimeBackstepping(
                             discretization="implicit", observer="dob"))
    task = RollerRun(config, thresholds=(1e-1, 1e-3), tail_seconds=0.5)
    summary = task.run()
    assert task.decode_result(json.loads(json.dumps(task.encode_result(summary)))) == summary
    assert len(summary.settling_eta_bands) == 2 and len(summary.tail_mean_d_hat) == 3
    (result,) = simulate_many([config])
    tail = result.t >= result.t[-1] - 0.5
    np.testing.assert_allclose(summary.band_e, np.max(np.abs(result.e[tail]), axis=0))
    assert summary.tv_tau_bar == pytest.approx(result.metrics.tv_tau_bar)
    np.testing.assert_allclose(summary.tail_mean_d_hat,
                               np.mean(result.extra["d_hat"][tail], axis=0))
    with pytest.raises(ValueError, match="wrong keys"):
        task.decode_result({k: v for k, v in summary.to_data().items()
                            if k != "tail_mean_d_hat"})


def test_only_the_runs_on_explicit_rollers_run_again_perturbed():
    study = RollerStudy(cases=("case1",), alphas=(0.75,), roller_counts=(12,), spread_runs=2)
    runs = study.runs()
    extra = spread_tasks(runs, 2)
    assert [task.config.plant.name for task in extra] == ["multibody-rollers12"] * 2
    summaries, detents, spread = wheel_results(runs, ["s0", "s1", "d", "a", "b"], (12,), 2)
    assert (summaries, detents, spread) == (["s0", "s1"], ["d"], [(), ("a", "b")])


def summary(band, settled=True, tail=0.01):
    """A made-up run summary whose band max |e_i| is ``band``."""
    return RollerRunSummary(band_e=(band / 10, band / 10, band), band_z2=(band,) * 3,
                            tail_max_abs_tau_bar=(tail,) * 3,
                            settling_eta_bands=(3.8 if settled else None, 3.5, 3.0),
                            tv_tau_bar=(10.0,) * 3, max_abs_wheel_torque=0.5,
                            max_slip_speed=0.0, max_slip_speed_across=0.0, slip_fraction=0.0,
                            tail_mean_slip_speed=0.0, wall_time=1.0)


def effects(carrier, rollers, spread=()):
    """Roller effects of Case 1 at alpha 0.75: the carrier wheel's and 12 rollers'."""
    study = RollerStudy(cases=("case1",), alphas=(0.75,), roller_counts=(12,))
    return RollerEffects(study, grid([carrier, rollers], (1, 1, 2)), [DETENT],
                         grid([(), tuple(spread)], (1, 1, 2)))


def test_the_detent_finding_flips_when_its_data_do():
    stalls = detent_keeps_e_out(effects(summary(1e-8), summary(1e-3, settled=False)),
                                "case1", 0.75)
    assert stalls.holds and stalls.headline
    assert "the law's tail commands lie below the measured breakaway" in stalls.evidence
    settles = detent_keeps_e_out(effects(summary(1e-8), summary(1e-7)), "case1", 0.75)
    assert not settles.holds and "(reaches 1e-6" in settles.evidence
    carrier_fails = detent_keeps_e_out(effects(RollerRunSummary(failed_at=1.0),
                                               summary(1e-3, settled=False)), "case1", 0.75)
    assert not carrier_fails.holds and "Roller-carrier wheel: fails" in carrier_fails.evidence
    pushing = detent_keeps_e_out(effects(summary(1e-8), summary(1e-3, False, tail=5.0)),
                                 "case1", 0.75)
    assert pushing.holds and "below the measured breakaway" not in pushing.evidence


def test_the_roller_table_gives_a_moving_figure_s_spread():
    spread = [summary(3e-3, settled=False), summary(5e-4, settled=False)]
    text = "\n".join(effects(summary(1e-8), summary(1e-3, settled=False), spread).section({}))
    assert "1.0e-03 [5.0e-04, 3.0e-03]" in text       # the yaw band moves
    assert "| case1 | 0.75 | multibody | 1.0e-09, 1.0e-09, 1.0e-08 |" in text   # no spread
    assert "e(0) scaled by 1 + k 1e-12 (k = 1 .. 3)" in text
    assert [f.holds for f in effects(summary(1e-8), summary(1e-3, False)).findings()] == [True]
    assert dataclasses.replace(summary(1.0), failed_at=None).band == 1.0
