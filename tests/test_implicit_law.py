"""The implicit (resolvent) discretization of the law: s_lambda against its defining
equation and an independent solver, its Jacobian, the implicit law's limits, and the
discrete Lyapunov decrease."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core.bounds import lyapunov
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.components import norm3
from fwmr_drake.core.config import FiniteTimeBackstepping
from fwmr_drake.core.control_law import (ControlGains, Discretization, control, resolvent,
                                         resolvent_rate, sig, tracking_errors)
from fwmr_drake.core.integration import rk3_step
from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.core.trajectories import PointReference, SCurveReference
from reference_resolvent import reference_resolvent, reference_resolvent_jacobian
from strategies import alphas, spd_gains, vector3

PARAMS = RobotParameters(wheel_viscous_friction=0.01)
DYNAMICS = MecanumDynamics(PARAMS)
PAPER_K = ControlGains().k_eta
steps = st.floats(1e-3, 0.2)
log_scales = st.floats(-100.0, 6.0)


def as_rows(matrix):
    return tuple(tuple(float(v) for v in row) for row in np.asarray(matrix))


def k_sig(k, y, alpha):
    """K sig(y) without the underflow of ||y||^2, for the tiny y of tiny x."""
    return np.asarray(k) @ (y * norm3(*y) ** (alpha - 1.0))


@settings(max_examples=300, deadline=None, derandomize=True)
@given(direction=vector3, log_scale=log_scales, alpha=alphas, step=steps, k=spd_gains())
def test_resolvent_satisfies_its_defining_equation(direction, log_scale, alpha, step, k):
    """y + lambda K sig(y) = x to 1e-12 relative, and s = (x - y) / lambda = K sig(y)."""
    if np.linalg.norm(direction) < 1e-3:
        return
    x = direction * 10.0**log_scale
    y, s = resolvent(x, as_rows(k), alpha, step)
    size = norm3(*x)
    assert norm3(*(y + step * k_sig(k, y, alpha) - x)) <= 1e-12 * size
    assert norm3(*(y + step * s - x)) <= 1e-12 * size


@settings(max_examples=300, deadline=None, derandomize=True)
@given(a=vector3, b=vector3, log_scale=st.floats(-8.0, 1.0), alpha=alphas, step=steps,
       k=spd_gains())
def test_resolvent_is_lipschitz_with_constant_one_over_lambda(a, b, log_scale, alpha,
                                                              step, k):
    """||s(a) - s(b)|| <= ||a - b|| / lambda (Euclidean; these K have condition <= 25)."""
    a, b = a * 10.0**log_scale, b * 10.0**log_scale
    s_a, s_b = (resolvent(x, as_rows(k), alpha, step)[1] for x in (a, b))
    assert np.linalg.norm(s_a - s_b) <= np.linalg.norm(a - b) / step * (1 + 1e-9) + 1e-300


@settings(max_examples=200, deadline=None, derandomize=True)
@given(a=vector3, b=vector3, log_scale=st.floats(-8.0, 1.0), alpha=alphas, step=steps,
       k=spd_gains(eigenvalues=st.floats(1e-2, 1e2)))
def test_resolvent_is_lipschitz_in_the_inverse_gain_norm_for_any_k(a, b, log_scale,
                                                                   alpha, step, k):
    """For every SPD K, ||s(a) - s(b)||_M <= ||a - b||_M / lambda with M = K^-1: the
    resolvent of the monotone K grad(||y||^(alpha+1)/(alpha+1)) is firmly
    nonexpansive in that norm."""
    a, b = a * 10.0**log_scale, b * 10.0**log_scale
    s_a, s_b = (resolvent(x, as_rows(k), alpha, step)[1] for x in (a, b))
    k_inv = np.linalg.inv(k)

    def m_norm(v):
        return math.sqrt(max(v @ k_inv @ v, 0.0))

    assert m_norm(s_a - s_b) <= m_norm(a - b) / step * (1 + 1e-8) + 1e-300


def test_an_ill_conditioned_k_can_exceed_one_over_lambda_in_the_euclidean_norm():
    """The Euclidean constant 1/lambda needs a well-conditioned K (condition up to
    (3 + 2 sqrt 2)^2 ~ 34 for any alpha): with condition 1000, a difference quotient
    along the Jacobian's top singular vector exceeds 1/lambda."""
    k, alpha, step = ((1.0, 0.0, 0.0), (0.0, 30.0, 0.0), (0.0, 0.0, 1000.0)), 0.55, 0.02
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4000, 3)) * 10.0 ** rng.uniform(-6, 2, size=(4000, 1))
    jacobian = np.stack([resolvent_rate(x, np.broadcast_to(unit, x.shape), k, alpha, step)
                         for unit in np.eye(3)], axis=-1)
    worst = int(np.argmax(np.linalg.norm(jacobian, 2, axis=(-2, -1))))
    direction = np.linalg.svd(jacobian[worst])[2][0]
    h = 1e-6 * np.linalg.norm(x[worst])
    s_plus, s_minus = (resolvent(x[worst] + sign * h * direction, k, alpha, step)[1]
                       for sign in (1.0, -1.0))
    assert np.linalg.norm(s_plus - s_minus) / (2 * h) > 1.002 / step


@pytest.mark.parametrize("alpha", [0.55, 0.75, 0.9, 1.0])
def test_resolvent_tends_to_k_sig_as_lambda_tends_to_zero(alpha):
    """||s_lambda(x) - K sig(x)|| shrinks in proportion to lambda."""
    rng = np.random.default_rng(1)
    k = rng.normal(size=(3, 3))
    k = k @ k.T + np.eye(3)
    for x in rng.normal(size=(5, 3)):
        target = k @ sig(x, alpha)
        errors = [np.linalg.norm(resolvent(x, as_rows(k), alpha, step)[1] - target)
                  for step in (1e-3, 1e-5, 1e-7)]
        assert errors[2] <= 1e-5 * np.linalg.norm(target)
        assert errors[1] / errors[0] == pytest.approx(1e-2, rel=0.05)
        assert errors[2] / errors[1] == pytest.approx(1e-2, rel=0.05)


def test_alpha_one_resolvent_is_the_linear_gain_k_over_one_plus_lambda_k():
    k = np.array([[2.0, 0.3, 0.0], [0.3, 1.5, 0.1], [0.0, 0.1, 1.0]])
    x = np.array([0.4, -1.0, 2.0])
    expected = k @ np.linalg.solve(np.eye(3) + 0.05 * k, x)
    np.testing.assert_allclose(resolvent(x, as_rows(k), 1.0, 0.05)[1], expected, rtol=1e-13)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(x=vector3, v=vector3, log_scale=st.floats(-6.0, 1.0), alpha=alphas, step=steps,
       k=spd_gains())
def test_resolvent_jacobian_matches_finite_differences(x, v, log_scale, alpha, step, k):
    """Ds_lambda(x) v against a central difference of s_lambda along v, and against
    the vector form (I - (I + lambda K Dsig(y))^-1) / lambda."""
    x = x * 10.0**log_scale
    size = np.linalg.norm(x)
    if size == 0.0 or np.linalg.norm(v) < 1e-3:
        return
    rows = as_rows(k)
    rate = resolvent_rate(x, v, rows, alpha, step)
    h = 1e-6 * size / np.linalg.norm(v)
    numeric = (resolvent(x + h * v, rows, alpha, step)[1]
               - resolvent(x - h * v, rows, alpha, step)[1]) / (2 * h)
    scale = np.linalg.norm(v) / step
    np.testing.assert_allclose(rate, numeric, rtol=0, atol=1e-6 * scale)
    if alpha < 1.0:
        np.testing.assert_allclose(rate, reference_resolvent_jacobian(x, k, alpha, step) @ v,
                                   rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("alpha", [0.51, 0.55, 0.75, 0.9, 1.0])
def test_resolvent_is_finite_from_1e_300_to_1e6_and_linear_near_zero(alpha):
    """Nothing is NaN or inf for ||x|| from 1e-300 to 1e6, singly or in a batch; near
    0, s_lambda(x) -> x / lambda (alpha < 1), the bound ||s|| <= ||x|| / lambda holds,
    and s_lambda(0) = 0 with Jacobian I / lambda."""
    rng = np.random.default_rng(2)
    step = 0.02
    scales = 10.0 ** np.linspace(-300.0, 6.0, 154)
    x = rng.normal(size=(len(scales), 3)) * scales[:, None]
    v = rng.normal(size=x.shape)
    for k in (PAPER_K, as_rows(np.diag([0.3, 4.0, 1.0]) + 0.2)):
        y, s = resolvent(x, k, alpha, step)
        rate = resolvent_rate(x, v, k, alpha, step)
        for batch_value in (y, s, rate):
            assert np.all(np.isfinite(batch_value))
        for i in range(len(scales)):
            y_i, s_i = resolvent(x[i], k, alpha, step)
            rate_i = resolvent_rate(x[i], v[i], k, alpha, step)
            assert np.all(np.isfinite(y_i)) and np.all(np.isfinite(s_i))
            assert np.all(np.isfinite(rate_i))
            np.testing.assert_allclose(s_i, s[i], rtol=1e-12, atol=0)
            assert norm3(*s_i) <= norm3(*x[i]) / step * (1 + 1e-12)
        if alpha < 1.0:
            tiny = scales < 1e-200
            np.testing.assert_allclose(s[tiny], x[tiny] / step, rtol=1e-12, atol=0)
            np.testing.assert_allclose(rate[tiny], v[tiny] / step, rtol=1e-9, atol=0)
        y0, s0 = resolvent(np.zeros(3), k, alpha, step)
        assert np.array_equal(s0, np.zeros(3)) and np.array_equal(y0, np.zeros(3))
        zero_rate = resolvent_rate(np.zeros(3), v[0], k, alpha, step)
        if alpha < 1.0:
            np.testing.assert_allclose(zero_rate, v[0] / step, rtol=1e-14)


def test_resolvent_agrees_with_the_convex_minimiser_of_the_vector_form():
    rng = np.random.default_rng(3)
    for alpha in (0.55, 0.75, 0.95):
        k = rng.normal(size=(3, 3))
        k = k @ k.T + 0.5 * np.eye(3)
        for x in rng.normal(size=(5, 3)) * 0.1:
            y, s = resolvent(x, as_rows(k), alpha, 0.03)
            y_ref, s_ref = reference_resolvent(x, k, alpha, 0.03)
            np.testing.assert_allclose(y, y_ref, rtol=1e-10, atol=1e-15)
            np.testing.assert_allclose(s, s_ref, rtol=1e-10, atol=1e-13)


def test_implicit_alpha_one_is_the_linear_law_with_gains_k_over_one_plus_lambda_k():
    rng = np.random.default_rng(4)
    k_eta = np.array([[2.0, 0.3, 0.0], [0.3, 1.5, 0.1], [0.0, 0.1, 1.0]])
    k_z = np.diag([3.0, 1.0, 0.5])
    step = 0.02

    def effective(k):
        return k @ np.linalg.inv(np.eye(3) + step * k)

    implicit = ControlGains(alpha=1.0, k_eta=k_eta, k_z=k_z)
    linear = ControlGains(alpha=1.0, k_eta=(effective(k_eta) + effective(k_eta).T) / 2,
                          k_z=effective(k_z))
    for _ in range(10):
        inputs = rng.normal(size=(5, 3))
        a = control(*inputs, implicit, DYNAMICS, Discretization("implicit", step))
        b = control(*inputs, linear, DYNAMICS)
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("alpha", [0.6, 0.85])
def test_the_implicit_law_tends_to_the_explicit_law_as_lambda_tends_to_zero(alpha):
    """Every output of the implicit law differs from the explicit law's in proportion to
    lambda: s_lambda = K sig + O(lambda) and Ds_lambda = K Dsig + O(lambda) away from 0."""
    rng = np.random.default_rng(6)
    gains = ControlGains(alpha=alpha, k_eta=[[2.0, 0.3, 0.0], [0.3, 1.5, 0.1],
                                             [0.0, 0.1, 1.0]], k_z=(1.0, 2.0, 3.0))
    inputs = rng.normal(size=(5, 20, 3))
    explicit = control(*inputs, gains, DYNAMICS)
    differences = [max(float(np.max(np.abs(a - b))) for a, b in zip(
        control(*inputs, gains, DYNAMICS, Discretization("implicit", step)), explicit))
        for step in (1e-4, 1e-6)]
    assert differences[1] < 1e-4
    assert differences[1] / differences[0] == pytest.approx(1e-2, rel=0.05)


def test_implicit_law_batches_like_single_states():
    rng = np.random.default_rng(5)
    gains = ControlGains(alpha=0.7, k_eta=[[2.0, 0.3, 0.0], [0.3, 1.5, 0.1], [0.0, 0.1, 1.0]])
    discretization = Discretization("implicit", 0.02)
    inputs = rng.normal(size=(5, 6, 3)) * 10.0 ** rng.uniform(-8, 0, size=(1, 6, 1))
    batch = control(*inputs, gains, DYNAMICS, discretization)
    for k in range(6):
        single = control(*(inputs[i, k] for i in range(5)), gains, DYNAMICS, discretization)
        for a, b in zip(single, batch):
            np.testing.assert_allclose(a, b[k], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("kwargs, match", [
    ({"method": "trapezoidal"}, "discretization must be one of explicit, implicit"),
    ({"method": "implicit", "step": 0.0}, "implicit_step must be finite and > 0"),
    ({"method": "implicit", "step": -0.01}, "implicit_step must be finite and > 0"),
    ({"method": "implicit", "step": math.nan}, "implicit_step must be a finite number"),
    ({"method": "implicit", "step": math.inf}, "implicit_step must be a finite number"),
    ({"method": "implicit"}, "implicit_step must be a finite number"),
    ({"method": "explicit", "step": 0.02}, "implicit_step applies to the implicit"),
])
def test_invalid_discretizations_name_the_parameter_and_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Discretization(**kwargs)


def test_the_implicit_step_defaults_to_two_periods():
    assert Discretization.for_period("implicit", 0.01).step == pytest.approx(0.02)
    assert Discretization.for_period("implicit", 0.01, 0.05).step == 0.05
    assert Discretization.for_period("explicit", 0.01).step is None


# --- The discrete Lyapunov decrease -------------------------------------------------

PERIOD = 0.01
POINT = PointReference((0.0, 0.0, 0.7))
MATCHED = MecanumDynamics(RobotParameters())
LYAPUNOV_SCALES = (1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-9)


def random_states(count, scale, gains, discretization, rng):
    """States with (e, z2) uniform in direction and ||(e, z2)|| in [0.01, 1] * scale."""
    direction = rng.normal(size=(count, 6))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    errors = direction * scale * rng.uniform(0.01, 1.0, size=(count, 1))
    reference = POINT.evaluate(0.0)
    eta = reference[0] + errors[:, :3]
    psi = tracking_errors(eta, np.zeros_like(eta), *reference[:2], gains, discretization)[2]
    return np.concatenate([eta, errors[:, 3:] + psi], axis=1)


def lyapunov_of(state, gains, discretization):
    """V = (e.e + z2.z2) / 2 with the law's own z2 = nu - Psi."""
    e, z2, _ = tracking_errors(state[:, :3], state[:, 3:], *POINT.evaluate(0.0)[:2], gains,
                               discretization)
    return lyapunov(e, z2)


def sampled_steps(state, gains, discretization, samples):
    """``samples`` periods of the matched planar loop under the zero-order hold, the
    plant integrated by 10 RK3 substeps a period."""
    reference = POINT.evaluate(0.0)
    for _ in range(samples):
        torque = control(state[:, :3], state[:, 3:], *reference, gains, MATCHED,
                         discretization).wheel_torque
        for _ in range(10):
            state = rk3_step(lambda t, s: MATCHED.state_rate(s, torque), 0.0, state,
                             PERIOD / 10)
    return state


def worst_ratio(alpha, discretization, scale, samples, count=400):
    """max V(after ``samples`` periods) / V(before) over random states near 0."""
    gains = ControlGains(alpha=alpha)
    rng = np.random.default_rng(6)
    state = random_states(count, scale, gains, discretization, rng)
    after = sampled_steps(state, gains, discretization, samples)
    return float(np.max(lyapunov_of(after, gains, discretization)
                        / lyapunov_of(state, gains, discretization)))


def hold_map_growth(step_periods: float) -> float:
    """max V_(k+1) / V_k of the implicit law in its linear regime near 0, where
    s_lambda(x) = x / lambda: per axis a double integrator e'' = u under the held
    u = -(1 + 1/lambda^2) e - (2/lambda) e', with V = (e^2 + (e' + e/lambda)^2) / 2.
    The squared V-norm of the one-period map."""
    h, lam = PERIOD, step_periods * PERIOD
    gain = np.array([[-(1.0 + 1.0 / lam**2), -2.0 / lam]])
    hold = np.array([[1.0, h], [0.0, 1.0]]) + np.array([[h * h / 2], [h]]) @ gain
    to_v = np.array([[1.0, 0.0], [1.0 / lam, 1.0]])
    return float(np.linalg.norm(to_v @ hold @ np.linalg.inv(to_v), 2) ** 2)


@pytest.mark.parametrize("alpha", [0.55, 0.75, 0.9])
def test_one_sampled_step_never_increases_v_with_lambda_six_periods(alpha):
    """With lambda = 6 h, V is a discrete Lyapunov function at every scale from 0.1 down
    to 1e-9: one sample multiplies it by less than 1 everywhere. The explicit law at
    the same states lets it grow, without bound as the states shrink (alpha < 0.9)."""
    implicit = Discretization("implicit", 6 * PERIOD)
    assert hold_map_growth(6.0) < 1.0
    for scale in LYAPUNOV_SCALES:
        assert worst_ratio(alpha, implicit, scale, 1) < 1.0
    if alpha < 0.9:
        explicit = [worst_ratio(alpha, Discretization(), scale, 1) for scale in (1e-3, 1e-6)]
        assert explicit[1] > 1.0 and explicit[1] > 1e3 * explicit[0]


@pytest.mark.parametrize("alpha", [0.55, 0.75])
def test_at_the_default_lambda_v_grows_by_at_most_the_hold_map_norm_then_decays(alpha):
    """At lambda = 2 h (faster, eigenvalues 0.70 and 0.18 near 0) V is not monotone.
    One sample multiplies it by at most the squared V-norm of the linear hold map, which
    it approaches where s_lambda is linear (||x|| << (lambda k)^(1/(1-alpha)), reached
    at 1e-9 for alpha = 0.55), and ten samples contract it at every scale. The explicit
    law's ten-sample growth instead increases without bound as the states shrink."""
    implicit = Discretization("implicit", 2 * PERIOD)
    growth = hold_map_growth(2.0)
    one_step = [worst_ratio(alpha, implicit, scale, 1) for scale in LYAPUNOV_SCALES]
    assert max(one_step) < 1.01 * growth
    assert one_step[-1] > (0.9 * growth if alpha == 0.55 else 1.0)
    for scale in LYAPUNOV_SCALES:
        assert worst_ratio(alpha, implicit, scale, 10, count=200) < 0.75
    explicit = [worst_ratio(alpha, Discretization(), scale, 10, count=200)
                for scale in (1e-5, 1e-7, 1e-9)]
    assert 1.0 < explicit[0] < explicit[1] < explicit[2]


# --- Closed-loop runs -----------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.6, 0.75, 0.9])
def test_case1_implicit_settles_e_and_z2_to_1e_6_inside_the_bound(alpha):
    """At the paper's 0.01 s hold the implicit law brings e and z2 to 1e-6 within T and
    on to rounding level, where the explicit law leaves z2 in a limit cycle (alpha
    < 0.9)."""
    config = case_config("case1", alpha=alpha, duration=14.0,
                         controller=FiniteTimeBackstepping(discretization="implicit"))
    metrics = simulate_batch([config])[0].metrics
    assert metrics.settled_within_bound
    assert max(metrics.settling_time_eta, metrics.settling_time_z2) <= metrics.bound_T
    assert metrics.steady_band_eta < 1e-14 and metrics.steady_band_z2 < 1e-14
    explicit = simulate_batch([config.with_changes(
        controller=FiniteTimeBackstepping(discretization="explicit"))])[0].metrics
    assert explicit.bound_T == metrics.bound_T   # T is the paper's, from the same V0
    if alpha < 0.9:
        assert explicit.settling_time_z2 is None and explicit.steady_band_z2 > 1e-6


def test_the_explicit_limit_cycle_scales_with_the_laws_homogeneity():
    """Under a hold of period h the explicit law's tail bands grow like
    h^(alpha / (1 - alpha)) for z2 and h^(1 / (1 - alpha)) for e: slopes 3 and 4 on
    log-log axes at alpha = 0.75, fitted over h from 1 to 20 ms."""
    periods = np.array([0.001, 0.002, 0.005, 0.01, 0.02])
    runs = [simulate_batch([case_config("case1", period=h, duration=8.0)])[0].metrics
            for h in periods]
    slope_e = np.polyfit(np.log(periods), np.log([m.steady_band_eta for m in runs]), 1)[0]
    slope_z2 = np.polyfit(np.log(periods), np.log([m.steady_band_z2 for m in runs]), 1)[0]
    assert slope_e == pytest.approx(4.0, abs=0.5)
    assert slope_z2 == pytest.approx(3.0, abs=0.4)
