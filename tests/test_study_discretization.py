"""The explicit law against its implicit discretization, and the section's findings."""

import dataclasses

import numpy as np
import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.studies.discretization import (DiscretizationStudy, implicit_findings,
                                               same_neighbourhood)
from fwmr_drake.studies.runs import run_study

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


@pytest.fixture(scope="module")
def comparison():
    study = DiscretizationStudy(alphas=(0.75, 1.0), periods=(0.01, 0.02), cases=("case1",),
                                period_duration=6.0, disturbance_samples=1,
                                mass_factors=(1.2,), inertia_factors=(1.0,))
    return run_study(study, LOCAL)


@pytest.mark.slow
def test_discretization_study_compares_the_laws_and_renders_its_findings(comparison):
    """On a small grid: implicit settles Case 1 within T where explicit cycles, the
    period sweep's explicit band grows with h, and the report section's findings and
    figures come from the result."""
    implicit = comparison.at("alpha", "case1", "implicit", "none", 0.75)
    explicit = comparison.at("alpha", "case1", "explicit", "none", 0.75)
    assert max(implicit.settling_eta, implicit.settling_z2) <= implicit.bound_T
    assert implicit.band_z2 < 1e-14 < 1e-6 < explicit.band_z2
    bands = comparison.over_period.band_z2[0, comparison.variant("explicit")]
    assert bands[1] > 4.0 * bands[0]     # ~ h^3
    assert comparison.mismatch_case1["implicit"].metrics.steady_band_z2 < 1e-14
    record = comparison.record()
    assert set(record) >= {"over_alpha", "over_period", "disturbance"}
    assert record["over_alpha"].band_z2.shape == (1, 4, 2)
    figures = dict(comparison.figures())
    assert set(figures) == {"discretization_bands", "discretization_tv"}
    lines = "\n".join(comparison.section({k: k for k in figures}))
    assert "case1: e and z2 to 1e-6 within T" in lines
    assert "is reachable: **holds**" in lines
    assert f"{implicit.settling_z2:.2f} s" in lines
    assert "| case1, alpha 0.75, h = 10 ms, implicit |" in lines   # the reference table
    with pytest.raises(ValueError, match="not on the study's alpha grid"):
        comparison.at("alpha", "case1", "implicit", "none", 0.6)


def test_the_discretization_findings_flip_when_their_data_do(comparison):
    reachable = implicit_findings(comparison)[0]
    assert reachable.holds
    never = comparison.over_alpha.settling_z2.copy()
    never[:, 1:] = np.nan   # no implicit variant settles z2
    slow = dataclasses.replace(comparison, over_alpha=dataclasses.replace(
        comparison.over_alpha, settling_z2=never))
    assert not implicit_findings(slow)[0].holds
    near = same_neighbourhood(comparison)
    far = dataclasses.replace(comparison, disturbance={
        **comparison.disturbance, "implicit": dataclasses.replace(
            comparison.disturbance["implicit"],
            tail_max_norm_e=10 * comparison.disturbance["implicit"].tail_max_norm_e)})
    assert not same_neighbourhood(far).holds
    assert near.holds == bool(float(near.evidence.split(" to ")[1].split(",")[0]) <= 1.25
                              and "by up to 0.0%" in near.evidence)


@pytest.mark.parametrize("make, message", [
    (lambda: DiscretizationStudy(disturbance_samples=0), "samples"),
    (lambda: DiscretizationStudy(periods=(0.0,)), "periods"),
    (lambda: DiscretizationStudy(cases=("case9",)), "case"),
    (lambda: DiscretizationStudy(mismatch_case1=0.0), "mismatch_case1"),
])
def test_bad_discretization_input_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()
