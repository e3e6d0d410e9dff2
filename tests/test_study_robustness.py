"""Robustness: disturbances against the corollary (eq. (29)) and a mismatched model,
and their findings."""

import dataclasses

import numpy as np
import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.studies.robustness import (DisturbanceStudy, MismatchStudy, RobustnessStudy,
                                           corollary_holds, finite_time_is_more_robust,
                                           inertia_matters_more)
from fwmr_drake.studies.runs import RunSummary, run_study, simulate_many

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


def test_disturbances_are_seeded_and_inside_the_bound():
    study = DisturbanceStudy(samples=6, seed=3)
    tau_bar_d = study.disturbances()
    np.testing.assert_array_equal(tau_bar_d, DisturbanceStudy(samples=6, seed=3).disturbances())
    assert not np.array_equal(tau_bar_d, DisturbanceStudy(samples=6, seed=4).disturbances())
    norms = np.linalg.norm(tau_bar_d, axis=-1)
    assert np.all(norms <= np.array([study.upsilon(a) for a in study.alphas])[:, None])
    # The wheel torque of each run maps back to its tau_bar_d through B.
    torque_map = MecanumDynamics().torque_map
    configs = study.configs()
    np.testing.assert_allclose(torque_map @ np.array(configs[7].disturbance_torque),
                               tau_bar_d[1, 1], atol=1e-12)


def test_corollary_fails_for_finite_time_along_the_weakest_axis():
    # A yaw disturbance at the bound: at alpha = 1 the equilibrium sits on the boundary
    # of N (e = z2 = 0.1); at alpha = 0.75 the larger Upsilon pushes z2 out to ~0.168.
    study = DisturbanceStudy(samples=1)
    result = run_study(study, LOCAL)
    assert result.inside.shape == (2, 1)
    yaw = [case_config("case1", alpha=a, disturbance_torque=tuple(
        MecanumDynamics().wheel_torques((0.0, 0.0, study.upsilon(a))))) for a in study.alphas]
    finite, asymptotic = (RunSummary.of(r) for r in simulate_many(yaw))
    assert finite.final_norm_z2 == pytest.approx(0.1683, abs=1e-3)
    assert asymptotic.final_norm_z2 == pytest.approx(0.1, abs=1e-4)


@pytest.mark.slow
def test_the_observer_brings_the_disturbances_of_the_corollary_inside_n():
    plain, observed = (run_study(DisturbanceStudy(samples=6, observer=observer), LOCAL)
                       for observer in ("none", "dob"))
    assert plain.fraction_inside[0] < 1.0       # some yaw-heavy disturbances leave N
    assert np.all(observed.inside)
    assert np.max(observed.final_norm_e) < 1e-5


def test_mismatch_degrades_tracking():
    mismatch = run_study(MismatchStudy(mass_factors=(1.0, 1.2), inertia_factors=(1.0, 0.8),
                                       alphas=(0.75,)), LOCAL)
    error = mismatch.tail_max_norm_e[0]
    assert mismatch.matched() == (0, 0)
    assert error[0, 0] < 1e-5
    assert error[1, 0] > 3 * error[0, 0] and error[0, 1] > 3 * error[0, 0]


@pytest.fixture(scope="module")
def robustness():
    return run_study(RobustnessStudy(samples=1, mass_factors=(1.0, 1.2),
                                     inertia_factors=(1.0, 1.2)), LOCAL)


def test_the_robustness_study_is_its_parts_run_as_studies(robustness):
    study = robustness.study
    parts = study.parts()
    assert list(parts) == ["disturbance", "disturbance_common", "disturbance_observer",
                           "mismatch"]
    alone = run_study(parts["disturbance_common"], LOCAL)
    np.testing.assert_array_equal(alone.final_norm_e, robustness.common.final_norm_e)
    assert robustness.common.study.bound_alpha == 1.0
    assert robustness.observed.study.observer == "dob"
    assert set(robustness.record()) == set(parts)
    assert set(dict(robustness.figures())) == set(parts)
    text = "\n".join(robustness.section({"mismatch": "m.png"}))
    assert "end inside N with the observer" in text and "![mismatch](m.png)" in text


def test_the_robustness_findings_flip_when_their_data_do(robustness):
    rob = robustness.disturbance
    for inside in (np.ones_like(rob.inside), np.zeros_like(rob.inside)):
        finding = corollary_holds(dataclasses.replace(rob, inside=inside))
        assert finding.holds == bool(inside.all()) and finding.headline
    common = robustness.common
    assert finite_time_is_more_robust(common).holds == bool(
        common.fraction_inside[0] >= common.fraction_inside[1]
        and common.final_norm_e[0].max() < common.final_norm_e[1].max())
    worse = dataclasses.replace(common, final_norm_e=common.final_norm_e[::-1].copy())
    assert not finite_time_is_more_robust(worse).holds
    mismatch = robustness.mismatch
    assert inertia_matters_more(mismatch).holds
    swapped = dataclasses.replace(mismatch, tail_max_norm_e=np.swapaxes(
        mismatch.tail_max_norm_e, 1, 2).copy())
    assert not inertia_matters_more(swapped).holds
    unmatched = run_study(MismatchStudy(mass_factors=(1.2,), inertia_factors=(1.2,),
                                        alphas=(0.75,)), LOCAL)
    assert inertia_matters_more(unmatched) is None
    only_finite = run_study(DisturbanceStudy(alphas=(0.75,), samples=1, bound_alpha=1.0),
                            LOCAL)
    assert finite_time_is_more_robust(only_finite) is None


@pytest.mark.parametrize("make, message", [
    (lambda: DisturbanceStudy(samples=0), "samples"),
    (lambda: DisturbanceStudy(seed=-1), "seed"),
    (lambda: RobustnessStudy(samples=0), "samples"),
    (lambda: RobustnessStudy(alphas=(0.4,)), "alphas"),
    (lambda: MismatchStudy(mass_factors=()), "mass_factors must not be empty"),
])
def test_bad_robustness_input_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()
