"""The disturbance observer in the closed loop: it cancels what the model leaves out,
and leaves a matched model alone."""

from dataclasses import replace

import numpy as np
import pytest

from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import FiniteTimeBackstepping, MultibodyRobotPlant
from fwmr_drake.core.metrics import steady_tail
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.drake.diagrams import simulate

# A constant disturbance as a body acceleration d [m/s^2, m/s^2, rad/s^2], entering the
# plant as the wheel torque tau_d = J^T M_q d.
DISTURBANCE = np.array([0.1, -0.05, 0.2])
DISTURBANCE_TORQUE = tuple(MecanumDynamics().wheel_torques(DISTURBANCE))
BAND = 1e-6
# The stated bound of the observer's output on a matched model [m/s^2, rad/s^2], where it
# sees only the trapezoid's error on the drift (largest in the transient, at speed).
MATCHED_ESTIMATE_BOUND = 1e-4


def _tail_max(result, name):
    return float(np.max(np.abs(getattr(result, name)[steady_tail(len(result.t))])))


@pytest.mark.parametrize("period, discretization", [(0.002, "explicit"),
                                                   (0.01, "implicit")])
def test_observer_cancels_a_constant_disturbance_where_the_plain_law_holds_a_neighbourhood(
        period, discretization):
    """Case 1 under a 2 ms hold with the explicit law (fine enough that its own limit
    cycle of z2 stays far below the band) and under the paper's 0.01 s hold with the
    implicit law: with the observer e and z2 reach the 1e-6 band and the estimate
    converges to the disturbance; without it the errors stay in a neighbourhood set by
    the disturbance."""
    base = case_config("case1", period=period, duration=10.0,
                       disturbance_torque=DISTURBANCE_TORQUE,
                       controller=FiniteTimeBackstepping(discretization=discretization))
    plain = simulate(base)
    observed = simulate(base.with_changes(controller=replace(base.controller, observer="dob")))
    assert _tail_max(plain, "e") > 1e-2 and _tail_max(plain, "z2") > 1e-2
    assert _tail_max(observed, "e") < BAND and _tail_max(observed, "z2") < BAND
    assert observed.metrics.settling_time_eta is not None
    assert observed.metrics.settling_time_z2 is not None
    np.testing.assert_allclose(observed.extra["d_hat"][-1], DISTURBANCE, rtol=1e-6)
    assert "d_hat" not in plain.extra


@pytest.mark.parametrize("case, alpha", [("case1", 0.75), ("case1", 1.0),
                                         ("case2", 0.75), ("case2", 1.0)])
def test_on_a_matched_model_the_observer_stays_small_and_keeps_the_settling_times(case,
                                                                                 alpha):
    config = case_config(case, alpha=alpha, duration=16.0)
    plain, observed = simulate_batch([config])[0], simulate_batch(
        [config.with_changes(controller=FiniteTimeBackstepping(observer="dob"))])[0]
    assert np.max(np.abs(observed.extra["d_hat"])) < MATCHED_ESTIMATE_BOUND
    for name in ("settling_time_eta", "settling_time_z2"):
        reference, with_observer = (getattr(r.metrics, name) for r in (plain, observed))
        if reference is None:      # never settles to 1e-6 under the 0.01 s hold
            assert with_observer is None
        else:
            assert with_observer == pytest.approx(reference, rel=0.05)
    # the 1e-3 band, which every run here reaches, within 5% too
    for name in ("e", "z2"):
        times = [_first_time_within(r.t, getattr(r, name), 1e-3) for r in (plain, observed)]
        assert times[1] == pytest.approx(times[0], rel=0.05)


def _first_time_within(t, signal, band):
    outside = np.flatnonzero(np.max(np.abs(signal), axis=1) > band)
    assert outside[-1] < len(t) - 1, "never within the band"
    return t[outside[-1] + 1]


def test_with_velocity_noise_the_estimate_carries_noise_of_about_std_over_t_f():
    """The filter passes the velocity noise differentiated over one step and averaged
    over T_f: at rest its standard deviation is (gamma sigma / h) sqrt(2 / (2 - gamma)),
    gamma = h / T_f, about sigma / T_f."""
    sigma, period = 1e-4, 0.01
    config = case_config("case1", initial_error=(0, 0, 0), initial_z2=(0, 0, 0),
                         duration=30.0, velocity_noise=sigma, noise_seed=3,
                         controller=FiniteTimeBackstepping(observer="dob"))
    (result,) = simulate_batch([config])
    gamma = period / config.controller.observer_options.filter_time(period)
    expected = gamma * sigma / period * np.sqrt(2.0 / (2.0 - gamma))
    measured = np.std(result.extra["d_hat"][100:], axis=0)
    np.testing.assert_allclose(measured, expected, rtol=0.15)


@pytest.mark.slow
def test_on_12_explicit_rollers_the_observer_shrinks_case_1s_band_over_100_times():
    """The roller detent stalls the plain law in a band; the implicit law with the
    observer cancels the detent's force. Case 1, alpha = 0.75, 8 s on the explicit-roller
    wheel with 12 rollers; the band is max |e| over the last 2.5 s."""
    plain = case_config("case1", duration=8.0,
                        plant=MultibodyRobotPlant(wheels="rollers", rollers=12))
    bands = {name: _band(simulate(config), 2.5) for name, config in (
        ("plain", plain),
        ("implicit + observer", plain.with_changes(controller=FiniteTimeBackstepping(
            discretization="implicit", observer="dob"))))}
    assert bands["plain"] > 1e-3
    assert bands["implicit + observer"] < 1e-5
    assert bands["plain"] / bands["implicit + observer"] > 100.0


def _band(result, tail_seconds):
    return float(np.max(np.abs(result.e[result.t >= result.t[-1] - tail_seconds])))
