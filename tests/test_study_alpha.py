"""The alpha sweep (the paper's Figs. 15, 16 and 17), and its findings."""

import dataclasses
import math

import numpy as np
import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.app.outputs import json_ready
from fwmr_drake.core.bounds import settling_time_bound
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.studies.alpha import (AlphaStudy, bound_grows_with_alpha,
                                      effort_rises_with_alpha, recommended_alphas_settle,
                                      upsilon_falls_with_alpha)
from fwmr_drake.studies.runs import run_study

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


@pytest.fixture(scope="module")
def sweep():
    return run_study(AlphaStudy(alphas=(0.75, 1.0)), LOCAL)


def test_alpha_sweep_bounds_and_normalised_upsilon(sweep):
    case = case_config("case1")
    v0 = 0.5 * (np.dot(case.initial_error, case.initial_error)
                + np.dot(case.initial_z2, case.initial_z2))
    assert sweep.bound_T[0] == pytest.approx(settling_time_bound(v0, ControlGains(0.75)))
    assert math.isinf(sweep.bound_T[1])
    assert sweep.settling_eta.tolist() == pytest.approx([4.04, 13.0], abs=0.02)
    # Upsilon(D, D) = (1 + 1) D^alpha with lambda_min = 1, so the ratio is D^(alpha - 1).
    assert sweep.upsilon_normalised.tolist() == pytest.approx([0.1 ** -0.25, 1.0])
    assert sweep.tv.shape == (2, 3)
    assert json_ready(sweep.record())["bound_T"][1] is None


def test_the_alpha_findings_flip_when_their_data_do(sweep):
    three = run_study(AlphaStudy(alphas=(0.6, 0.75, 0.8)), LOCAL)
    assert bound_grows_with_alpha(three).holds
    reversed_bound = dataclasses.replace(three, bound_T=three.bound_T[::-1].copy())
    assert not bound_grows_with_alpha(reversed_bound).holds
    assert upsilon_falls_with_alpha(three).holds
    assert not upsilon_falls_with_alpha(dataclasses.replace(
        three, upsilon=three.upsilon[::-1].copy())).holds
    rising = dataclasses.replace(three, tv=np.sort(three.tv, axis=0))
    assert effort_rises_with_alpha(rising).holds
    assert not effort_rises_with_alpha(dataclasses.replace(
        three, tv=np.sort(three.tv, axis=0)[::-1].copy())).holds
    settled = recommended_alphas_settle(dataclasses.replace(
        three, settling_eta=np.array([3.0, 4.0, 4.6])))
    assert settled.holds and settled.headline
    no_settling = recommended_alphas_settle(dataclasses.replace(
        three, settling_eta=np.full(3, np.nan)))
    assert not no_settling.holds and "none settle" in no_settling.evidence


def test_a_finding_without_its_data_is_left_out(sweep):
    outside = run_study(AlphaStudy(alphas=(0.9,)), LOCAL)
    assert recommended_alphas_settle(outside) is None   # no alpha in [0.6, 0.8]
    assert effort_rises_with_alpha(outside) is None and upsilon_falls_with_alpha(outside) is None
    assert [f.claim for f in outside.findings()] == [bound_grows_with_alpha(outside).claim]


def test_the_alpha_section_keeps_its_headline_finding_out(sweep):
    text = "\n".join(sweep.section({"alpha_tv": "a.png"}))
    assert text.startswith("## alpha (the paper's Figs. 15, 16 and 17)")
    assert "The bound T grows with alpha (Fig. 16)" in text
    assert "recommended" not in text and "![TV against alpha](a.png)" in text
    assert "| 1 | inf | 13.00 s |" in text


@pytest.mark.parametrize("alphas", [(0.5,), (1.01,), ()])
def test_bad_alphas_are_a_value_error(alphas):
    with pytest.raises(ValueError, match="alpha"):
        AlphaStudy(alphas=alphas)
