"""The batch simulator against the Drake diagram, and its own contracts."""

import math

import numpy as np
import pytest

from fwmr_drake.batch.simulator import batch_key, simulate_batch
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import FiniteTimeBackstepping, MultibodyRobotPlant
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.core.integration import rk3_step
from fwmr_drake.core.metrics import settling_time, total_variation
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.studies.runs import simulate_many

E_TOLERANCE = 1e-6

EQUIVALENCE_RUNS = {
    "case1 finite-time": case_config("case1", alpha=0.75),
    "case1 asymptotic": case_config("case1", alpha=1.0),
    "case2 finite-time": case_config("case2", alpha=0.75),
    "case2 asymptotic, disturbed, 0.02 s hold": case_config(
        "case2", alpha=1.0, period=0.02, disturbance_torque=(0.1, -0.05, 0.02, 0.03)),
    # (cut before the 0.05 s hold's chattering amplifies the rounding of the substeps)
    "case2 finite-time, 0.05 s hold (5 plant substeps)": case_config(
        "case2", alpha=0.75, period=0.05).with_changes(duration=8.0),
    "case1 continuous control": case_config("case1", alpha=0.75,
                                            period=0.0).with_changes(duration=3.0),
    "case1 asymptotic, limited motors": case_config("case1", alpha=1.0, motor="limited"),
    "case2 finite-time, limited motors": case_config("case2", alpha=0.75, motor="limited"),
    "case2 finite-time, disturbed, observer": case_config(
        "case2", alpha=0.75, disturbance_torque=(0.1, -0.05, 0.02, 0.03),
        controller=FiniteTimeBackstepping(observer="dob")),
    "case1 finite-time, velocity noise, observer": case_config(
        "case1", alpha=0.75, velocity_noise=1e-4, noise_seed=2,
        controller=FiniteTimeBackstepping(observer="dob")),
    "case1 implicit": case_config(
        "case1", controller=FiniteTimeBackstepping(discretization="implicit")),
    "case2 implicit, half-step prediction": case_config(
        "case2", controller=FiniteTimeBackstepping(discretization="implicit",
                                            prediction="half-step")),
    "case1 explicit, half-step prediction, limited motors, 0.02 s hold": case_config(
        "case1", motor="limited", period=0.02,
        controller=FiniteTimeBackstepping(prediction="half-step")),
    "case1 implicit, disturbed, observer": case_config(
        "case1", disturbance_torque=(0.1, -0.05, 0.02, 0.03),
        controller=FiniteTimeBackstepping(discretization="implicit", observer="dob")),
}


@pytest.mark.parametrize("name", list(EQUIVALENCE_RUNS))
def test_batch_matches_drake_diagram_over_a_whole_run(name):
    config = EQUIVALENCE_RUNS[name]
    drake = simulate(config)
    (batch,) = simulate_batch([config])
    np.testing.assert_array_equal(batch.t, drake.t)
    assert np.max(np.abs(batch.e - drake.e)) < E_TOLERANCE
    np.testing.assert_allclose(batch.wheel_torque, drake.wheel_torque, rtol=0, atol=1e-3)
    # within one logged sample: the drivers round differently
    assert batch.metrics.settling_time_eta == pytest.approx(drake.metrics.settling_time_eta,
                                                            abs=0.015)
    # The TV of the whole run includes the chattering of z2 once e has settled, which
    # only reproduces as a band; before it, the commands agree closely.
    transient = batch.t <= 3.0
    np.testing.assert_allclose(total_variation(batch.tau_bar[transient]),
                               total_variation(drake.tau_bar[transient]), rtol=1e-6)


def test_each_member_of_a_mixed_gain_batch_matches_its_drake_run():
    gains = [ControlGains(0.75, (1, 1, 0.5), (3, 3, 1.5)),
             ControlGains(0.75, (0.5, 0.5, 0.25), (0.5, 0.5, 0.25)),
             ControlGains(0.75)]
    configs = [case_config("case1", gains=g) for g in gains]
    for config, batch in zip(configs, simulate_batch(configs)):
        assert batch.config is config
        assert np.max(np.abs(batch.e - simulate(config).e)) < E_TOLERANCE


def test_where_the_sampled_law_chatters_both_drivers_share_the_band():
    # alpha = 0.6 chatters at ~2.5e-5 in e under the 0.01 s hold, and there the flow is
    # sensitive to 1e-13 perturbations in either driver: only the band is reproducible.
    config = case_config("case1", alpha=0.6)
    drake_run = simulate(config)
    drake = drake_run.metrics
    (batch,) = simulate_batch([config])
    assert 1e-5 < drake.steady_band_eta < 1e-4
    assert batch.metrics.steady_band_eta == pytest.approx(drake.steady_band_eta, rel=1.0)
    assert settling_time(batch.t, batch.e, 1e-4) == pytest.approx(
        settling_time(drake_run.t, drake_run.e, 1e-4), abs=0.015)


def test_rk3_step_is_kuttas_third_order_scheme():
    # On x' = x one step of any 3-stage third-order scheme gives the cubic Taylor
    # polynomial exactly; on x' = t^2 Simpson's weights (1/6, 2/3, 1/6) integrate exactly.
    h = 0.1
    assert rk3_step(lambda t, x: x, 0.0, np.array([1.0]), h)[0] == pytest.approx(
        1 + h + h**2 / 2 + h**3 / 6, abs=1e-15)
    assert rk3_step(lambda t, x: t**2 * np.ones_like(x), 1.0, np.array([0.0]), h)[0] \
        == pytest.approx(((1 + h)**3 - 1) / 3, abs=1e-15)


def test_simulate_many_groups_into_batches_and_keeps_the_order():
    configs = [case_config("case1", alpha=0.75).with_changes(duration=1.0),
               case_config("case1", alpha=1.0).with_changes(duration=1.0),
               case_config("case1", alpha=0.75, initial_error=(1.0, 0.0, 0.0)).with_changes(
                   duration=1.0)]
    assert batch_key(configs[0]) == batch_key(configs[2]) != batch_key(configs[1])
    results = simulate_many(configs + [configs[0].with_changes(plant=MultibodyRobotPlant())],
                            min_batch=2)
    assert [r.config for r in results[:3]] == configs
    np.testing.assert_array_equal(results[1].e, simulate_batch([configs[1]])[0].e)
    np.testing.assert_array_equal(results[2].e, simulate_batch(configs[::2])[1].e)
    # another plant runs in the Drake diagram
    assert results[3].config.plant.name == "multibody" and results[3].t[-1] == 1.0


def test_batch_rejects_what_it_cannot_integrate():
    config = case_config("case1").with_changes(duration=1.0)
    with pytest.raises(ValueError, match="at least one"):
        simulate_batch([])
    with pytest.raises(ValueError, match="share"):
        simulate_batch([config, config.with_changes(period=0.02)])
    with pytest.raises(ValueError, match="planar plant only"):
        simulate_batch([config.with_changes(plant=MultibodyRobotPlant())])


def test_a_period_that_does_not_divide_the_duration_samples_like_drake():
    config = case_config("case1", alpha=0.8, period=0.015).with_changes(duration=3.0)
    drake = simulate(config)
    (batch,) = simulate_batch([config])
    assert len(batch.t) == len(drake.t) == math.floor(3.0 / 0.015 + 1e-9) + 1
    assert np.max(np.abs(batch.e - drake.e)) < E_TOLERANCE
