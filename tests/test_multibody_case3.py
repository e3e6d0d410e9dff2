"""Case 3: the straight line over the hump, its metrics and its disturbance estimate."""

from __future__ import annotations

import numpy as np
import pytest

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import Hump, MultibodyRobotPlant, PlanarPlant
from fwmr_drake.core.hump_metrics import (analyse_hump_run, estimated_disturbance,
                                          hump_window)
from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.drake.diagrams import simulate


@pytest.fixture(scope="module")
def finite_time_run():
    return simulate(case_config("case3"))


def test_disturbance_estimate_vanishes_on_the_nominal_plant():
    """On the planar plant, measured nu' and the model agree: the alignment of the
    held torque with its interval is right."""
    result = simulate(case_config("case2").with_changes(duration=5.0))
    _, disturbance = estimated_disturbance(result.t, result.nu, result.wheel_torque[1:],
                                           MecanumDynamics(result.config.robot))
    assert np.max(np.linalg.norm(disturbance, axis=1)) < 1e-3
    _, misaligned = estimated_disturbance(result.t, result.nu, result.wheel_torque[:-1],
                                          MecanumDynamics(result.config.robot))
    assert np.max(np.linalg.norm(misaligned, axis=1)) > 0.1


def test_the_controller_samples_the_state_the_logs_show(finite_time_run):
    """The held torque logged at t_k is the law at the state logged at t_(k-1): the
    controller and the loggers see the same plant state. (With the MultibodyPlant's
    sampled output ports its update ran before the controller's at each sample, so the
    controller acted on the state one plant step ahead; at 0.3 m/s that left a steady
    0.3 mm error along the path.)"""
    result = finite_time_run
    np.testing.assert_allclose(result.wheel_torque[1:], result.wheel_torque_command[:-1],
                               atol=1e-9)
    assert abs(result.e[-1, 0]) < 1e-5


def test_hump_window_covers_every_wheel_on_the_hump():
    start, end = hump_window(Hump(height=0.025, length=0.3, x=1.5), RobotParameters())
    assert np.isclose(start, 1.5 - 0.15 - 0.05 - 0.15)
    assert np.isclose(end, 1.5 + 0.15 + 0.05 + 0.15)


def test_case3_crosses_the_hump_and_recovers(finite_time_run):
    result = finite_time_run
    chassis = result.extra["chassis_position"]
    case3 = analyse_hump_run(result)
    metrics = case3.metrics
    # One axle on the top lifts the chassis origin by half the hump's height.
    assert metrics.max_chassis_rise == pytest.approx(0.0125, abs=0.001)
    assert chassis[-1, 0] > 4.0                              # it got across, and on
    assert 0.005 < metrics.peak_abs_eta_error_hump[0] < 0.1  # the hump is felt along x
    assert max(metrics.peak_abs_eta_error_hump[1:]) < 1e-4   # and the path stays straight
    assert np.hypot(*result.e[-1, :2]) < 0.01
    # The disturbance exceeds the corollary's bound on the hump, and is small elsewhere.
    start, end = hump_window(result.config.plant.hump, result.config.robot)
    x_mid = 0.5 * (chassis[1:, 0] + chassis[:-1, 0])
    flat = (x_mid > end + 0.1) & (case3.t_mid > 1.0)
    size = np.linalg.norm(case3.disturbance, axis=1)
    assert metrics.estimated_disturbance_peak > result.metrics.upsilon
    assert np.max(size[flat]) < 0.01


@pytest.mark.slow
def test_case3_finite_time_holds_the_path_better_than_asymptotic(finite_time_run):
    asymptotic = simulate(case_config("case3", alpha=1.0))
    finite = analyse_hump_run(finite_time_run).metrics
    slow = analyse_hump_run(asymptotic).metrics
    assert finite.peak_abs_eta_error_hump[0] < slow.peak_abs_eta_error_hump[0]
    assert finite.rms_position_error < slow.rms_position_error


@pytest.mark.parametrize("hump, message", [
    (Hump(height=0.05), r"hump_height must lie in \(0, 0.05\)"),
])
def test_case3_rejects_a_hump_as_high_as_the_wheel_radius(hump, message):
    with pytest.raises(ValueError, match=message):
        case_config("case3", plant=MultibodyRobotPlant(hump=hump))


def test_the_hump_is_an_option_of_the_multibody_plant_alone():
    assert case_config("case3").plant.hump is not None
    with pytest.raises(TypeError, match="hump"):
        PlanarPlant(hump=Hump())
