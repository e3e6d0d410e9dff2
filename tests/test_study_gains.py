"""The gain surface (the paper's Figs. 13 and 14) on small grids, and its findings."""

import dataclasses

import numpy as np
import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.studies.gains import (GainStudy, bound_falls_with_gains, every_gain_settles,
                                      effort_rises_with_gains)
from fwmr_drake.studies.runs import run_study

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


@pytest.fixture(scope="module")
def surface():
    return run_study(GainStudy(lambdas_eta=(1.0, 2.0), lambdas_z=(1.0, 2.0)), LOCAL)


def test_gain_surface_reproduces_the_paper_tuning_and_its_trade_off(surface):
    assert surface.bound_T.shape == (2, 2)
    # lambda_1 = lambda_2 = 2 is the paper's tuning: T = 6.4031 s, e settles at 4.04 s.
    assert surface.bound_T[1, 1] == pytest.approx(6.4031, abs=5e-5)
    assert surface.settling_eta[1, 1] == pytest.approx(4.04, abs=0.02)
    # T only depends on the smaller gain; a larger one shortens T and costs TV.
    assert surface.bound_T[0, 1] == surface.bound_T[1, 0] == surface.bound_T[0, 0]
    assert surface.bound_T[1, 1] < surface.bound_T[0, 0]
    assert surface.tv_total[1, 1] > surface.tv_total[0, 0]


def test_the_gain_findings_flip_when_their_data_do(surface):
    assert bound_falls_with_gains(surface).holds
    rising = dataclasses.replace(surface, bound_T=surface.bound_T[::-1, ::-1].copy())
    assert not bound_falls_with_gains(rising).holds
    assert effort_rises_with_gains(surface).holds
    cheaper = dataclasses.replace(surface, tv_total=surface.tv_total[::-1, ::-1].copy())
    assert not effort_rises_with_gains(cheaper).holds
    assert every_gain_settles(surface).holds
    never = surface.settling_eta.copy()
    never[0, 1] = np.nan
    finding = every_gain_settles(dataclasses.replace(surface, settling_eta=never))
    assert not finding.holds and "1 of 4 runs never settle" in finding.evidence
    assert "min(lambda_1, lambda_2) among them is 1" in finding.evidence
    assert effort_rises_with_gains(dataclasses.replace(
        surface, tv_total=surface.tv_total[:, :1])) is None   # no diagonal


def test_the_gain_section_and_figures_come_from_the_surface(surface):
    figures = dict(surface.figures())
    assert set(figures) == {"gain_surface", "gain_tradeoff"}
    text = "\n".join(surface.section({stem: f"{stem}.png" for stem in figures}))
    assert text.startswith("## Gain surface (the paper's Figs. 13 and 14)")
    assert "The bound T falls as either gain rises (Fig. 13): **holds**" in text
    assert "| 2 | 6.40 s | 4.04 s |" in text and "![trade-off](gain_tradeoff.png)" in text


@pytest.mark.parametrize("make, message", [
    (lambda: GainStudy(lambdas_eta=()), "must not be empty"),
    (lambda: GainStudy(lambdas_z=(1.0, -1.0)), "> 0"),
    (lambda: GainStudy(alpha=0.5), "alpha"),
    (lambda: GainStudy(discretization="euler"), "discretization"),
])
def test_bad_gain_study_input_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()
