"""The control law: Psi', the Lyapunov identity, the alpha = 1 limit, singular points."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwmr_drake.core.bounds import (disturbance_bound, lyapunov, lyapunov_rate_bound,
                                    settling_time_bound)
from fwmr_drake.core.control_law import (EXPLICIT, ControlGains, Discretization, control,
                                         sig, sig_rate, tracking_errors, wrap_angle)
from fwmr_drake.core.model import MecanumDynamics, RobotParameters, rotation, rotation_rate
from fwmr_drake.core.trajectories import SCurveReference
from strategies import alphas, spd_gains, vector3

DYNAMICS = MecanumDynamics(RobotParameters(wheel_viscous_friction=0.01))

def closed_loop_rate(state, t, trajectory, gains, dynamics):
    """The matched closed loop's vector field at (state, t)."""
    law = control(state[:3], state[3:], *trajectory.evaluate(t), gains, dynamics)
    return dynamics.state_rate(state, law.wheel_torque)


def lyapunov_along(state, t, trajectory, gains):
    e, z2, _ = tracking_errors(state[:3], state[3:], *trajectory.evaluate(t)[:2], gains)
    return lyapunov(e, z2)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(eta=vector3, nu=vector3, alpha=alphas, k_eta=spd_gains(), k_z=spd_gains(),
       t=st.floats(0.0, 20.0))
def test_lyapunov_identity_holds_along_the_closed_loop(eta, nu, alpha, k_eta, k_z, t):
    """V' = -e^T K_eta sig(e) - z2^T K_z sig(z2), with V' measured by a central
    difference of V along the closed-loop flow: nothing of the law's own Psi' is used."""
    trajectory = SCurveReference()
    gains = ControlGains(alpha=alpha, k_eta=k_eta, k_z=k_z)
    eta_d = trajectory.evaluate(t)[0]
    eta = eta.copy()
    eta[2] = eta_d[2] + wrap_angle(eta[2] - eta_d[2]) * 0.9  # keep off the wrap at +-pi
    state = np.concatenate([eta, nu])
    e, z2, _ = tracking_errors(eta, nu, *trajectory.evaluate(t)[:2], gains)
    if min(np.linalg.norm(e), np.linalg.norm(z2)) < 1e-2:
        return  # sig is not differentiable at 0; its derivative is checked elsewhere
    rate = closed_loop_rate(state, t, trajectory, gains, DYNAMICS)
    h = 1e-5
    measured = (lyapunov_along(state + h * rate, t + h, trajectory, gains)
                - lyapunov_along(state - h * rate, t - h, trajectory, gains)) / (2 * h)
    expected = lyapunov_rate_bound(e, z2, gains)
    assert measured == pytest.approx(expected, rel=1e-5, abs=1e-5 * (1 + np.abs(rate).max()))
    assert expected < 0.0


@pytest.mark.parametrize("discretization", [EXPLICIT, Discretization("implicit", 0.02)],
                         ids=["explicit", "implicit"])
def test_psi_dot_matches_a_finite_difference_along_a_trajectory(discretization):
    """Psi' from eq. tdpsi against d/dt Psi(eta(t), t) along a smooth eta(t); for the
    implicit law this holds its Ds_lambda(e) e' to the chain rule of s_lambda(e)."""
    trajectory = SCurveReference()
    for alpha in (0.6, 0.75, 1.0):
        gains = ControlGains(alpha=alpha, k_eta=[[2.0, 0.3, 0.0], [0.3, 1.5, 0.1],
                                                 [0.0, 0.1, 1.0]])

        def pose(t):
            return np.array([1.0 + np.sin(t), -0.5 + np.cos(2 * t), 0.3 * t + 0.2])

        def psi(t, h=1e-6):
            eta_dot = (pose(t + h) - pose(t - h)) / (2 * h)
            nu = rotation(pose(t)[2]) @ eta_dot
            return nu, tracking_errors(pose(t), nu, *trajectory.evaluate(t)[:2], gains,
                                       discretization)[2]

        for t in np.linspace(0.5, 8.0, 7):
            nu, _ = psi(t)
            law = control(pose(t), nu, *trajectory.evaluate(t), gains, DYNAMICS,
                          discretization)
            h = 1e-4
            numeric = (psi(t + h)[1] - psi(t - h)[1]) / (2 * h)
            np.testing.assert_allclose(law.psi_dot, numeric, rtol=1e-5, atol=1e-6)


def test_alpha_one_is_linear_backstepping():
    """alpha = 1 gives Psi = Q (eta_d' - K e) and tau_bar = -Q e - f + Psi' - K_z z2."""
    rng = np.random.default_rng(1)
    gains = ControlGains(alpha=1.0, k_eta=(2.0, 3.0, 1.0), k_z=(1.0, 2.0, 0.5))
    k_eta, k_z = np.diag([2.0, 3.0, 1.0]), np.diag([1.0, 2.0, 0.5])
    for _ in range(10):
        eta, nu, eta_d, eta_d_dot, eta_d_ddot = rng.normal(size=(5, 3))
        law = control(eta, nu, eta_d, eta_d_dot, eta_d_ddot, gains, DYNAMICS)
        q, q_dot = rotation(eta[2]), rotation_rate(eta[2], nu[2])
        e = eta - eta_d
        e[2] = wrap_angle(e[2])
        psi = q @ (eta_d_dot - k_eta @ e)
        e_dot = q.T @ nu - eta_d_dot
        psi_dot = q_dot @ (eta_d_dot - k_eta @ e) + q @ (eta_d_ddot - k_eta @ e_dot)
        tau_bar = -q @ e - DYNAMICS.drift(nu) + psi_dot - k_z @ (nu - psi)
        np.testing.assert_allclose(law.psi, psi, atol=1e-12)
        np.testing.assert_allclose(law.tau_bar, tau_bar, atol=1e-12)


@pytest.mark.parametrize("alpha", [0.51, 0.75, 1.0])
@pytest.mark.parametrize("where", ["e", "z2", "both"])
def test_no_nan_or_inf_at_zero_errors(alpha, where):
    gains = ControlGains(alpha=alpha)
    trajectory = SCurveReference()
    reference = trajectory.evaluate(3.0)
    eta = reference[0] + (0.0 if where in ("e", "both") else 0.4)
    psi = tracking_errors(eta, np.zeros(3), *reference[:2], gains)[2]
    nu = psi + (0.0 if where in ("z2", "both") else 0.3)
    law = control(eta, nu, *reference, gains, DYNAMICS)
    for value in law:
        assert np.all(np.isfinite(value))
    if where == "both":
        # at the equilibrium only the feed-forward of the reference remains
        assert np.linalg.norm(law.z2) == 0.0 and np.linalg.norm(law.e) == 0.0


def test_sig_is_exactly_zero_at_zero_and_continuous_near_it():
    for alpha in (0.55, 0.75, 1.0):
        assert np.array_equal(sig(np.zeros(3), alpha), np.zeros(3))
        assert np.array_equal(sig_rate(np.zeros(3), np.ones(3), alpha),
                              np.zeros(3) if alpha < 1 else np.ones(3))
        tiny = np.array([1e-12, -2e-12, 0.0])
        assert np.linalg.norm(sig(tiny, alpha)) < 1e-6
    np.testing.assert_allclose(np.linalg.norm(sig([3.0, 4.0, 0.0], 0.5)), 5.0**0.5)


def test_sig_rate_matches_a_finite_difference():
    rng = np.random.default_rng(2)
    for alpha in (0.6, 0.9):
        for _ in range(10):
            x, x_dot = rng.normal(size=(2, 3))
            h = 1e-6
            numeric = (sig(x + h * x_dot, alpha) - sig(x - h * x_dot, alpha)) / (2 * h)
            np.testing.assert_allclose(sig_rate(x, x_dot, alpha), numeric, rtol=1e-6)


@pytest.mark.parametrize("alpha", [0.51, 0.75, 0.9])
def test_sig_rate_is_homogeneous_down_to_1e_300(alpha):
    """d/dt sig(c x) = c^(alpha-1) d/dt sig(x) along the same x': the unit-vector form
    keeps this where ||x||^(alpha-3) overflows (below about 1e-137), in single states
    and in batches alike."""
    rng = np.random.default_rng(5)
    x, x_dot = rng.normal(size=(2, 3))
    unit = sig_rate(x, x_dot, alpha)
    scales = 10.0 ** np.arange(-300.0, 7.0, 20.0)
    batch = sig_rate(x * scales[:, None], np.broadcast_to(x_dot, (len(scales), 3)), alpha)
    for scale, batched in zip(scales, batch):
        expected = unit * scale ** (alpha - 1.0)
        np.testing.assert_allclose(sig_rate(x * scale, x_dot, alpha), expected, rtol=1e-12)
        np.testing.assert_allclose(batched, expected, rtol=1e-12)


@pytest.mark.parametrize("scale", [1e-310, 5e-324])
def test_sig_rate_is_finite_at_subnormal_errors(scale):
    """Below about 1e-308, 1 / ||x|| overflows; the unit vector is a quotient, so
    d/dt sig(x) = ||x||^(alpha-1) (x' + (alpha-1) (xhat.x') xhat) stays finite and exact,
    in single states and in batches (hypothesis drew such an e(0) in the closed-loop
    property tests, and the scalar path raised OverflowError)."""
    alpha, x, x_dot = 0.55, np.array([scale, 0.0, 0.0]), np.array([0.0, 4.0, 0.0])
    expected = x_dot * scale ** (alpha - 1.0)
    np.testing.assert_allclose(sig_rate(x, x_dot, alpha), expected, rtol=1e-12)
    batch = sig_rate(np.array([x, np.zeros(3)]), np.array([x_dot, x_dot]), alpha)
    np.testing.assert_allclose(batch, [expected, np.zeros(3)], rtol=1e-12)


def test_law_batches_like_single_states():
    rng = np.random.default_rng(3)
    gains = ControlGains(alpha=0.7)
    inputs = rng.normal(size=(5, 6, 3))
    batch = control(*inputs, gains, DYNAMICS)
    for k in range(6):
        single = control(*(inputs[i, k] for i in range(5)), gains, DYNAMICS)
        for a, b in zip(single, batch):
            np.testing.assert_allclose(a, b[k], atol=1e-14)


def test_wheel_torques_are_the_minimum_norm_realisation_of_tau_bar():
    tau_bar = np.array([0.4, -1.2, 0.7])
    tau = DYNAMICS.wheel_torques(tau_bar)
    np.testing.assert_allclose(DYNAMICS.torque_map @ tau, tau_bar, atol=1e-12)
    null = np.linalg.svd(DYNAMICS.torque_map)[2][-1]  # the torque that moves nothing
    assert abs(null @ tau) < 1e-12


def test_yaw_error_is_wrapped():
    gains = ControlGains()
    e, _, _ = tracking_errors([0, 0, 3.1], np.zeros(3), [0, 0, -3.1], np.zeros(3), gains)
    assert e[2] == pytest.approx(6.2 - 2 * math.pi)
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


def test_time_bound_reproduces_the_papers_case_1_and_explains_case_2():
    gains = ControlGains(alpha=0.75, k_eta=(2, 2, 1), k_z=(2, 2, 1))
    v_case1 = lyapunov(np.array([5, -4, math.pi / 4]), np.array([1, 0.5, -0.5]))
    assert settling_time_bound(v_case1, gains) == pytest.approx(6.4031, abs=5e-5)
    v_case2 = lyapunov(np.array([-1, -2, math.pi / 4]), np.array([-1, 2, 1]))
    assert settling_time_bound(v_case2, gains) == pytest.approx(5.4350, abs=5e-5)
    # the printed 5.2357 s is the bound for a squared norm smaller by exactly 3
    assert settling_time_bound(v_case2 - 1.5, gains) == pytest.approx(5.2357, abs=5e-5)
    assert settling_time_bound(v_case1, ControlGains(alpha=1.0)) == math.inf


def test_disturbance_bound_formula_and_its_growth_as_alpha_falls():
    gains = ControlGains(alpha=0.75, k_eta=(2, 2, 1), k_z=(3, 3, 1.5))
    expected = (1.0 * 0.1**1.75 + 1.5 * 0.2**1.75) / 0.2
    assert disturbance_bound(0.1, 0.2, gains) == pytest.approx(expected)
    assert (disturbance_bound(0.1, 0.1, ControlGains(alpha=0.6))
            > disturbance_bound(0.1, 0.1, ControlGains(alpha=1.0)))
    with pytest.raises(ValueError, match="delta_eta"):
        disturbance_bound(0.0, 0.1, gains)


@pytest.mark.parametrize("kwargs, match", [
    ({"alpha": 0.5}, r"alpha must lie in \(0.5, 1\]"),
    ({"alpha": 1.2}, r"alpha must lie in \(0.5, 1\]"),
    ({"k_eta": (1.0, -1.0, 1.0)}, "k_eta must be positive definite"),
    ({"k_z": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}, "k_z must be symmetric"),
    ({"k_z": (1.0, 2.0)}, "k_z must be a symmetric positive definite 3x3"),
])
def test_invalid_gains_name_the_parameter_and_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ControlGains(**kwargs)


def test_the_printed_cross_term_breaks_the_identity_and_can_raise_v():
    """With the paper's printed -Q^T e instead of -Q e, V' gains z2.(Q e - Q^T e): the
    closed loop then lets V grow at some states, where the corrected law never does."""
    trajectory = SCurveReference()
    gains = ControlGains(alpha=0.75, k_eta=(0.3, 0.3, 0.3), k_z=(0.3, 0.3, 0.3))
    rng = np.random.default_rng(4)
    rises = 0
    for _ in range(200):
        t = rng.uniform(0.0, 20.0)
        state = np.concatenate([trajectory.evaluate(t)[0] + rng.normal(size=3) * 0.5,
                                rng.normal(size=3)])
        reference = trajectory.evaluate(t)
        law = control(state[:3], state[3:], *reference, gains, DYNAMICS)
        q = rotation(state[2])
        printed_tau_bar = law.tau_bar + q @ law.e - q.T @ law.e
        printed_rate = DYNAMICS.state_rate(state, DYNAMICS.wheel_torques(printed_tau_bar))
        correct_rate = closed_loop_rate(state, t, trajectory, gains, DYNAMICS)
        h = 1e-6

        def v_rate(rate):
            return (lyapunov_along(state + h * rate, t + h, trajectory, gains)
                    - lyapunov_along(state - h * rate, t - h, trajectory, gains)) / (2 * h)

        expected = lyapunov_rate_bound(law.e, law.z2, gains)
        assert v_rate(correct_rate) == pytest.approx(expected, rel=1e-4, abs=1e-6)
        assert v_rate(printed_rate) == pytest.approx(
            expected + law.z2 @ (q @ law.e - q.T @ law.e), rel=1e-4, abs=1e-6)
        rises += v_rate(printed_rate) > 0.0
    assert rises > 0
