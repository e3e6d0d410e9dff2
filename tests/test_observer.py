"""The disturbance observer's math (fwmr_drake.core.observer) and its LeafSystem."""

import math

import numpy as np
import pytest

from fwmr_drake.core.model import (MecanumDynamics, RobotParameters, body_inertia,
                                   wheel_jacobian_pinv)
from fwmr_drake.core.observer import DEFAULT_LIMIT, DisturbanceFilter, ObserverOptions

PERIOD = 0.01
MODEL = MecanumDynamics(RobotParameters())


def drift_reference(params: RobotParameters, nu: np.ndarray) -> np.ndarray:
    """f(nu) in plain matrix form, the oracle: -M_q^-1 J+^T D J+ nu + w (m/m_eff)(v, -u, 0)."""
    pinv, inertia = wheel_jacobian_pinv(params), body_inertia(params)
    damping = -np.linalg.solve(inertia, pinv.T @ (params.wheel_viscous_friction * pinv))
    u, v, omega = nu
    gain = params.mass / np.diag(inertia)
    return damping @ nu + omega * np.array([gain[0] * v, -gain[1] * u, 0.0])


def gain_reference(params, options, nu, h):
    """gamma in its defining form, with the rim speed s = r max|J+ nu|."""
    rim_speed = params.wheel_radius * np.max(np.abs(wheel_jacobian_pinv(params) @ nu))
    return (h / options.filter_time(h)) / (1.0 + (rim_speed / options.gate_speed) ** 2)


def held_step(params, nu0, tau_bar, d, h, substeps=400):
    """nu after h seconds of nu' = f(nu) + tau_bar + d (tau_bar and d constant), by RK4."""
    def rate(nu):
        return drift_reference(params, nu) + tau_bar + d
    nu, dt = np.array(nu0, dtype=float), h / substeps
    for _ in range(substeps):
        k1 = rate(nu)
        k2 = rate(nu + dt / 2 * k1)
        k3 = rate(nu + dt / 2 * k2)
        k4 = rate(nu + dt * k3)
        nu = nu + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return nu


def test_raw_estimate_is_exact_for_a_constant_disturbance_without_drift():
    params = RobotParameters(wheel_viscous_friction=0.0)   # f = 0 while omega stays 0
    observer = DisturbanceFilter(MecanumDynamics(params), PERIOD)
    d, tau_bar = np.array([0.3, -0.2, 0.0]), np.array([1.0, 0.5, 0.0])
    nu0 = np.array([0.4, -0.7, 0.0])
    nu1 = held_step(params, nu0, tau_bar, d, PERIOD)
    # exact up to the rounding of 400 substeps, divided by h
    np.testing.assert_allclose(observer.raw(nu0, nu1, tau_bar), d, rtol=0, atol=1e-10)


def test_raw_estimate_error_on_the_drift_is_second_order_in_the_step():
    """With drift (wheel friction and the rotating-frame term), the trapezoid leaves an
    error that falls 4 times when the step halves, and is small at the paper's 0.01 s."""
    d, tau_bar = np.array([0.3, -0.2, 0.4]), np.array([1.0, 0.5, -2.0])
    nu0 = np.array([0.8, -0.5, 1.5])
    errors = []
    for h in (0.02, 0.01, 0.005):
        observer = DisturbanceFilter(MODEL, h)
        nu1 = held_step(MODEL.params, nu0, tau_bar, d, h)
        errors.append(np.linalg.norm(observer.raw(nu0, nu1, tau_bar) - d))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.6) & (ratios < 4.4)), ratios
    assert errors[1] < 1e-3 * np.linalg.norm(d)


def test_raw_estimate_matches_its_matrix_form():
    rng = np.random.default_rng(1)
    observer = DisturbanceFilter(MODEL, PERIOD)
    for _ in range(20):
        nu0, nu1, tau_bar = rng.normal(size=(3, 3))
        expected = ((nu1 - nu0) / PERIOD
                    - 0.5 * (drift_reference(MODEL.params, nu0)
                             + drift_reference(MODEL.params, nu1)) - tau_bar)
        np.testing.assert_allclose(observer.raw(nu0, nu1, tau_bar), expected,
                                   rtol=1e-12, atol=1e-12)


def test_filter_converges_geometrically_to_a_constant_disturbance_at_rest():
    """At rest the gate is open (gamma = h / T_f) and the error falls by (1 - gamma) a
    step; the default T_f = 5 h gives 0.8 a step."""
    observer = DisturbanceFilter(MODEL, PERIOD)
    d = np.array([0.2, -0.1, 0.7])
    rest = np.zeros(3)
    d_hat = np.zeros(3)
    for k in range(1, 101):
        d_hat = observer.update(d_hat, rest, rest, -d)   # the plant stays at rest
        np.testing.assert_allclose(d - d_hat, 0.8**k * d, rtol=1e-9, atol=1e-15)
    assert np.max(np.abs(d - d_hat)) < 1e-9


def test_speed_gate_is_the_rim_speed_law():
    options = ObserverOptions(gate_speed=0.5)
    observer = DisturbanceFilter(MODEL, PERIOD, options)
    assert observer.gain(np.zeros(3)) == pytest.approx(0.2)
    # pure sideways motion at the gate speed: every rim moves at s_c, so the gain halves
    assert observer.gain(np.array([0.0, 0.5, 0.0])) == pytest.approx(0.1)
    rng = np.random.default_rng(2)
    for nu in rng.normal(size=(50, 3)):
        assert observer.gain(nu) == pytest.approx(
            gain_reference(MODEL.params, options, nu, PERIOD), rel=1e-12)
    # at 6 times the gate speed the filter moves 37 times slower than at rest
    fast, tau_bar = np.array([3.0, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0])
    d_hat = observer.update(np.zeros(3), fast, fast, tau_bar)
    np.testing.assert_allclose(d_hat, 0.2 / 37 * observer.raw(fast, fast, tau_bar),
                               rtol=1e-12)


def test_estimate_is_clipped_componentwise():
    limit = (0.1, 0.2, 0.3)
    observer = DisturbanceFilter(MODEL, PERIOD, ObserverOptions(time_constant=PERIOD,
                                                                limit=limit))
    rest = np.zeros(3)
    huge = np.array([-1e3, 1e3, -5.0])
    d_hat = observer.update(rest, rest, rest, huge)     # d_raw = -tau_bar
    np.testing.assert_array_equal(d_hat, [0.1, -0.2, 0.3])
    small = np.array([-0.05, 0.0, 0.01])
    np.testing.assert_allclose(observer.update(rest, rest, rest, small), -small)


@pytest.mark.parametrize("scale", [0.0, 1e-300, 1e-8, 1.0, 1e6, 1e100])
@pytest.mark.parametrize("h", [1e-9, PERIOD, 1.0])
def test_no_nan_or_inf_at_any_scale(scale, h):
    observer = DisturbanceFilter(MODEL, min(h, 1.0))
    nu0, nu1 = np.array([1.0, -2.0, 0.5]) * scale, np.array([-1.0, 1.0, 3.0]) * scale
    d_hat = observer.update(np.array(DEFAULT_LIMIT), nu0, nu1, np.full(3, scale), h)
    assert np.all(np.isfinite(d_hat))
    assert np.all(np.abs(d_hat) <= np.array(DEFAULT_LIMIT))


def test_a_step_of_zero_length_keeps_the_estimate():
    observer = DisturbanceFilter(MODEL, PERIOD)
    d_hat = np.array([0.1, -0.2, 0.3])
    np.testing.assert_array_equal(
        observer.update(d_hat, np.ones(3), 2 * np.ones(3), np.ones(3), 0.0), d_hat)


def test_batches_like_single_states():
    rng = np.random.default_rng(3)
    observer = DisturbanceFilter(MODEL, PERIOD)
    d_hat, nu0, nu1, tau_bar = rng.normal(size=(4, 7, 3)) * 0.3
    batch = observer.update(d_hat, nu0, nu1, tau_bar)
    single = np.array([observer.update(*args) for args in zip(d_hat, nu0, nu1, tau_bar)])
    np.testing.assert_allclose(batch, single, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(observer.gain(nu1),
                               [observer.gain(nu) for nu in nu1], rtol=1e-14)


def test_defaults_are_the_designs():
    options = ObserverOptions()
    assert options.filter_time(PERIOD) == pytest.approx(5 * PERIOD)
    assert options.gate_speed == 1.0
    assert options.limit == (0.5, 0.5, 2.0)


@pytest.mark.parametrize("kwargs, period, match", [
    ({"time_constant": 0.0}, PERIOD, "observer_time must be finite and > 0"),
    ({"time_constant": math.nan}, PERIOD, "observer_time must be a finite number"),
    ({"time_constant": 0.005}, PERIOD, r"observer_time must be >= the sampling period"),
    ({"gate_speed": -1.0}, PERIOD, "observer_gate must be finite and > 0"),
    ({"gate_speed": math.inf}, PERIOD, "observer_gate must be a finite number"),
    ({"limit": (1.0, 1.0)}, PERIOD, "observer_limit must be 3 finite numbers"),
    ({"limit": (1.0, 0.0, 1.0)}, PERIOD, r"observer_limit must be 3 numbers > 0"),
    ({}, 0.0, "period"),
])
def test_invalid_options_name_the_parameter_and_range(kwargs, period, match):
    with pytest.raises(ValueError, match=match):
        DisturbanceFilter(MODEL, period, ObserverOptions(**kwargs))
