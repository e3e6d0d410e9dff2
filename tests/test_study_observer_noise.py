"""The observer's filter time T_f [s] against velocity-measurement noise, and its
findings."""

import dataclasses
import re

import numpy as np
import pytest

from fwmr_drake.app.execution import Execution
from fwmr_drake.app.outputs import json_ready
from fwmr_drake.studies.observer_noise import (ObserverNoiseStudy, added_tv, estimate_noise,
                                               estimate_noise_follows_the_filter,
                                               observer_recovers_the_noise_floor,
                                               observer_tv_follows_the_rule)
from fwmr_drake.studies.runs import run_study

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


@pytest.fixture(scope="module")
def trade():
    study = ObserverNoiseStudy(noise_levels=(1e-3,), time_constants=(0.02, 0.2),
                               discretizations=("explicit",))
    return run_study(study, LOCAL)


def test_the_observer_noise_study_trades_effort_against_t_f(trade):
    """Case 1 under a constant disturbance and 1e-3 m/s of velocity noise: the observer
    brings e back near the noise floor at every T_f, and a longer T_f costs less TV, as
    the estimate's noise predicts."""
    assert trade.band_e.shape == (1, 1, 4) and trade.estimate_noise.shape == (1, 1, 2, 3)
    assert np.all(trade.band_ratio[0, 0, 2:] < 1.5) and trade.band_ratio[0, 0, 1] > 100.0
    tv = trade.tv_total[0, 0]
    assert tv[2] > tv[3] > tv[0]             # T_f = 0.02 s costs more than 0.2 s
    predicted = estimate_noise(np.array([[0.5], [0.05]]), 1e-3, 0.01)   # gamma = h / T_f
    np.testing.assert_allclose(trade.estimate_noise[0, 0], np.broadcast_to(predicted, (2, 3)),
                               rtol=0.15)
    assert tv[3] - tv[0] == pytest.approx(added_tv(2500, 1e-3, 0.2), rel=0.2)
    assert trade.recommended_time_constant(allowance=0.25) == [[0.2]]
    assert trade.recommended_time_constant(allowance=0.01) == [[None]]
    record = json_ready(trade.record())
    assert record["recommended_time_constant"] == [[0.2]]
    assert record["time_constants"] == [0.02, 0.2]


def test_t_f_is_in_seconds_and_at_least_the_period(trade):
    assert trade.study.columns[2:] == ["T_f = 0.02 s", "T_f = 0.2 s"]
    assert ObserverNoiseStudy().time_constants[2] == 0.05   # the observer's default, 5 h
    with pytest.raises(ValueError,
                       match="time_constants must be >= the sampling period 0.01 s"):
        ObserverNoiseStudy(time_constants=(0.005,))
    text = "\n".join(trade.section({}))
    assert "T_f = 0.2 s" in text and "Recommended T_f" in text
    assert re.search(r"\d h\b", text) is None   # no T_f counted in sampling periods h
    assert "for T_f >= 0.05 s (5 sampling periods)" in text


def test_the_observer_noise_findings_flip_when_their_data_do(trade):
    found = trade.findings()
    assert len(found) == 3
    assert found[0].holds == bool(np.all(trade.band_ratio[..., 2:] <= 1.5))
    wide = dataclasses.replace(trade, band_e=trade.band_e * np.array([1.0, 1.0, 3.0, 3.0]))
    assert not observer_recovers_the_noise_floor(wide).holds
    assert estimate_noise_follows_the_filter(trade).holds
    noisy = dataclasses.replace(trade, estimate_noise=2.0 * trade.estimate_noise)
    assert not estimate_noise_follows_the_filter(noisy).holds
    assert observer_tv_follows_the_rule(trade).holds
    costly = dataclasses.replace(trade, tv_total=trade.tv_total * np.array([1, 1, 1, 2.0]))
    assert not observer_tv_follows_the_rule(costly).holds
    short = dataclasses.replace(trade, study=dataclasses.replace(
        trade.study, time_constants=(0.02, 0.03)))
    assert observer_tv_follows_the_rule(short) is None   # no T_f of 5 periods or more


@pytest.mark.parametrize("make, message", [
    (lambda: ObserverNoiseStudy(noise_levels=(-1.0,)), "noise_levels must be finite and > 0"),
    (lambda: ObserverNoiseStudy(seed=-1), "seed"),
    (lambda: ObserverNoiseStudy(discretizations=()), "discretizations must not be empty"),
])
def test_bad_observer_noise_input_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()
