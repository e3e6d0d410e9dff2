"""The paper's cases on every plant: their runs, the spread of the figures that move with
the rounding, the Tables 1 and 2, and the findings."""

import dataclasses

import numpy as np
import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.core.cases import CASES
from fwmr_drake.studies.cases import (SPREAD_RUNS, CaseRun, CasesStudy,
                                      asymptotic_case1_is_not_realisable, bound_of_case1,
                                      bound_of_case2, finite_time_is_faster,
                                      finite_time_needs_less_effort, gazebo_pipeline_settles,
                                      only_case1_slips, paper_settling_time,
                                      realisable_case1_grips_and_settles,
                                      settles_within_bound, z2_settles_under_sampling)
from fwmr_drake.studies.runs import SimulationChunk, run_study
from fwmr_drake.studies.sampling import SamplingStudy

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


def test_the_cases_cover_every_case_controller_and_plant():
    configs = CasesStudy().configs()
    keys = {(c.case, c.plant.name, c.gains.alpha) for c in configs}
    assert ("case1", "planar", 0.75) in keys and ("case2", "gazebo", 1.0) in keys
    assert ("case1", "multibody", 1.0) in keys
    assert {c.plant.name for c in configs if c.case == "case3"} == {"multibody"}
    assert len(keys) == len(configs) == 2 * (2 * 5 + 2)
    assert {c.duration for c in configs} == {definition.duration
                                             for definition in CASES.values()}


def test_only_the_runs_of_spread_run_again_with_e0_perturbed():
    study = CasesStudy(spread_runs=3)
    spread = study.spread_configs()
    assert len(spread) == 3 * len(SPREAD_RUNS)
    assert {(c.case, c.plant.name, c.gains.alpha) for c in spread} == set(SPREAD_RUNS)
    nominal = {(c.case, c.plant.name, c.gains.alpha): c for c in study.configs()}
    first = spread[0]
    ratio = (np.array(first.initial_error)
             / np.array(nominal[(first.case, first.plant.name, first.gains.alpha)]
                        .initial_error))
    np.testing.assert_allclose(ratio, 1.0 + 1e-12, rtol=0, atol=1e-15)
    tasks = study.tasks()
    assert all(isinstance(task, CaseRun) for task in tasks[:len(study.configs())])
    chunks = tasks[len(study.configs()):]
    assert all(isinstance(task, SimulationChunk) for task in chunks)
    assert sum(len(chunk.configs) for chunk in chunks) == len(spread)
    assert CasesStudy(spread_runs=0).spread_configs() == []
    with pytest.raises(ValueError, match="spread_runs"):
        CasesStudy(spread_runs=21)


@pytest.fixture(scope="module")
def planar():
    """Cases 1 and 2 for 6 s on the planar plant, two perturbed runs each."""
    return run_study(CasesStudy(cases=("case1", "case2"), plants=("planar",), duration=6.0,
                                spread_runs=2), LOCAL)


@pytest.fixture(scope="module")
def sampling():
    return run_study(SamplingStudy(periods=(0.0, 0.01), alphas=(0.75,), duration=6.0), LOCAL)


def test_the_case_findings_are_the_data_s_verdicts(planar, sampling):
    c1 = planar.run("case1", "planar", 0.75).metrics
    c1_as = planar.run("case1", "planar", 1.0).metrics
    assert bound_of_case1(planar).holds == (abs(c1.bound_T - 6.4031) < 5e-5) is True
    assert not bound_of_case2(planar).holds   # the printed e(0) give 5.4350 s
    assert settles_within_bound(planar).holds == (c1.settling_time_eta <= c1.bound_T)
    assert paper_settling_time(planar).holds
    assert finite_time_is_faster(planar).holds == (c1_as.settling_time_eta is None
                                                   or c1.settling_time_eta
                                                   < c1_as.settling_time_eta)
    z2 = z2_settles_under_sampling(planar, sampling)
    assert not z2.holds and "only with: continuous (sampling study)" in z2.evidence
    assert "sampling study" not in z2_settles_under_sampling(planar).evidence
    effort = finite_time_needs_less_effort(planar)
    sums = [sum(planar.run(case, "planar", a).metrics.tv_tau_bar)
            for case in ("case1", "case2") for a in (0.75, 1.0)]
    assert effort.holds == (sums[0] < sums[1] and sums[2] < sums[3])
    # the plants and runs this study did not make
    assert gazebo_pipeline_settles(planar) is None and only_case1_slips(planar) is None
    assert asymptotic_case1_is_not_realisable(planar) is None
    assert realisable_case1_grips_and_settles(planar) is None
    assert all(finding.headline for finding in planar.findings(sampling=sampling))


def test_a_case_finding_flips_when_its_data_do(planar):
    c1 = planar.run("case1", "planar", 0.75)
    never = dataclasses.replace(c1, e=np.ones_like(c1.e))   # e never settles
    altered = dataclasses.replace(planar, runs={**planar.runs, ("case1", "planar", 0.75): never})
    assert settles_within_bound(planar).holds
    assert not settles_within_bound(altered).holds
    assert "never" in settles_within_bound(altered).evidence
    assert not paper_settling_time(altered).holds and not finite_time_is_faster(altered).holds


def test_the_tables_give_the_spread_of_a_figure_the_rounding_moves(planar, sampling):
    values = planar.values(("case1", "planar", 0.75), lambda m: m.steady_band_z2)
    assert len(values) == 3 and len(set(values)) > 1   # the limit cycle moves its band
    text = "\n".join(planar.section({}, sampling=sampling))
    assert "## Case 1: point stabilization: the paper's Table 1" in text
    assert "the paper's figure captions (its Figs. 6 to 11)" in text
    assert "| e(1) x | 4.35 s |" in text and "| z2(3) omega | 4.15 s |" in text
    key = ("case1", "planar", 0.75)
    fine = planar.cell(key, lambda m: m.steady_band_z2, "{:.6e}".format)
    assert fine == (f"{values[0]:.6e} [{min(values):.6e}, {max(values):.6e}]")
    assert planar.cell(key, lambda m: m.steady_band_z2, lambda v: "small") == "small"
    shown = planar.cell(key, lambda m: m.steady_band_z2, "{:.1e}".format)
    assert f"leaves z2 in a {shown} limit cycle" in text
    assert planar.cell(("case1", "gazebo", 0.75), lambda m: m.bound_T) == "-"
    assert "z2 reaches 1e-6 only with: continuous" in text
    assert "## Case 3" in text and "ran no case over a hump" in text


@pytest.mark.slow
def test_the_slip_findings_are_the_data_s_verdicts():
    runs = run_study(CasesStudy(cases=("case1", "case2", "case1-realisable"),
                                plants=("planar", "multibody"), duration=4.0,
                                spread_runs=0), LOCAL)
    slips = only_case1_slips(runs)
    assert slips.holds and "Without slip: case2 alpha = 0.75" in slips.evidence
    assert asymptotic_case1_is_not_realisable(runs).holds
    realisable = realisable_case1_grips_and_settles(runs)
    assert realisable.holds and "Max slip 0.0e+00 m/s" in realisable.evidence
    text = "\n".join(runs.section({}))
    assert "## Wheel slip on the MultibodyPlant" in text
    # a run of Case 2 that slips, and a run of Case 1 that follows the planar path
    key = ("case2", "multibody", 0.75)
    case2 = runs.runs[key]
    slipping = dataclasses.replace(case2, extra={
        **case2.extra, "slip_velocity": np.ones_like(case2.extra["slip_velocity"])})
    assert not only_case1_slips(dataclasses.replace(runs, runs={**runs.runs,
                                                                key: slipping})).holds
    planar = runs.runs[("case1", "planar", 1.0)]
    on_path = dataclasses.replace(runs.runs[("case1", "multibody", 1.0)], e=planar.e.copy())
    assert not asymptotic_case1_is_not_realisable(dataclasses.replace(runs, runs={
        **runs.runs, ("case1", "multibody", 1.0): on_path})).holds
