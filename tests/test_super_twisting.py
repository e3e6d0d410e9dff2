"""The super-twisting controller against its own theory: the implicit step slides
exactly, the explicit one chatters at O(h^2) in s and O(h) in s', the equivalent
control reduces the sliding dynamics to s' = v, and the closed loop tracks."""

import math

import numpy as np
import pytest

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.metrics import total_variation
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.trajectories import SCurveReference
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.drake.controllers.super_twisting import (
    SuperTwisting, equivalent_acceleration, explicit_step, implicit_step, levant_gains,
    sliding_variable)

BOUND = 2.0   # L, the bound on |Delta'| of the scalar tests
K1, K2 = levant_gains(BOUND)


def worst_case_rate(t):
    """A disturbance rate at the bound L that switches sign: |Delta'| = L."""
    return BOUND * np.sign(np.sin(3.0 * t) + 0.1)


def sliding_dynamics(method, h, duration=6.0, s=0.5, x2=-1.0, rate=worst_case_rate):
    """The discrete STA on s' = x2, x2' = -k2 sgn(s) + Delta' (x2 = w + Delta): rows
    (t, s, x2) after each step."""
    rows = []
    for k in range(int(round(duration / h))):
        t = k * h
        if method == "explicit":
            v, w = explicit_step(s, x2, K1, K2, h)
            s, x2 = s + h * v, w + h * rate(t)
        else:   # the implicit Euler step of the whole inclusion, Delta' entering x2
            _, x2, s = implicit_step(s, x2 + h * rate(t), K1, K2, h)
        rows.append((t + h, float(s), float(x2)))
    return np.array(rows)


def test_levant_gains_meet_the_sufficient_condition():
    assert K2 > BOUND and K1 == pytest.approx(1.5 * math.sqrt(BOUND))


@pytest.mark.parametrize("h", [0.01, 0.004])
def test_the_implicit_step_reaches_exact_sliding_and_stays(h):
    rows = sliding_dynamics("implicit", h)
    moving = np.flatnonzero((rows[:, 1] != 0.0) | (np.abs(rows[:, 2]) > 1e-12))
    reached = rows[moving[-1] + 1, 0]
    assert reached < 3.0                     # within finitely many steps ...
    assert np.all(rows[moving[-1] + 1:, 1] == 0.0)   # ... then s is exactly 0
    assert moving[-1] + 1 < len(rows) - 100


def test_exact_sliding_needs_the_disturbance_within_the_gain():
    rows = sliding_dynamics("implicit", 0.01, rate=lambda t: 1.5 * K2)
    assert np.all(rows[-100:, 1] != 0.0)


def test_the_explicit_step_chatters_at_second_order_in_s_and_first_in_its_rate():
    steps = np.array([0.01, 0.005, 0.0025])
    amplitudes = []
    for h in steps:
        rows = sliding_dynamics("explicit", h)
        tail = rows[rows[:, 0] > 4.0]
        amplitudes.append((np.abs(tail[:, 1]).max(), np.abs(tail[:, 2]).max()))
    amplitudes = np.array(amplitudes)
    assert np.all(amplitudes > 0.0)
    order_s, order_rate = np.polyfit(np.log(steps), np.log(amplitudes), 1)[0]
    assert 1.6 < order_s < 2.4
    assert 0.8 < order_rate < 1.25


def test_the_equivalent_control_makes_the_sliding_variable_rate_v():
    """s(t, x) = e' + Lambda e along the flow nu' = f(nu) + tau_bar: ds/dt = v."""
    dynamics = MecanumDynamics()
    reference = SCurveReference(speed=0.3, amplitude=1.0, period=20.0)
    gain = np.array([1.5, 2.0, 0.7])
    rng = np.random.default_rng(3)
    for _ in range(5):
        t = rng.uniform(0.0, 10.0)
        state = rng.normal(size=6)
        v = rng.normal(size=3)
        eta_d, eta_d_dot, eta_d_ddot = reference.evaluate(t)
        _, e_dot, _ = sliding_variable(state[:3], state[3:], eta_d, eta_d_dot, gain)
        tau_bar = equivalent_acceleration(state[:3], state[3:], eta_d_ddot, e_dot, v, gain,
                                          dynamics)
        torque = dynamics.wheel_torques(tau_bar)
        rate = dynamics.state_rate(state, torque)
        delta = 1e-6

        def s_at(step):
            x = state + step * rate
            reference_now = reference.evaluate(t + step)
            return sliding_variable(x[:3], x[3:], *reference_now[:2], gain)[2]

        numeric = (s_at(delta) - s_at(-delta)) / (2 * delta)
        np.testing.assert_allclose(numeric, v, atol=1e-6)


def test_the_spec_rejects_bad_options():
    with pytest.raises(ValueError, match="sliding_gain"):
        SuperTwisting(sliding_gain=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="lipschitz_bound"):
        SuperTwisting(lipschitz_bound=(1.0, 1.0))
    with pytest.raises(ValueError, match="discretization_scheme"):
        SuperTwisting(discretization_scheme="midpoint")
    with pytest.raises(ValueError, match="period"):
        case_config("case2", period=0.0, controller=SuperTwisting())


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_both_discretizations_track_and_the_implicit_one_does_not_chatter(case):
    runs = {method: simulate(case_config(case, duration=12.0, controller=SuperTwisting(
        (2.0, 2.0, 2.0), (4.0, 4.0, 4.0), method))) for method in ("explicit", "implicit")}
    tail = slice(-200, None)
    for run in runs.values():
        assert np.abs(run.e[tail]).max() < 1e-4
    tv = {method: total_variation(run.wheel_torque_command[tail]).sum()
          for method, run in runs.items()}
    assert tv["implicit"] < 0.2 * tv["explicit"]
