"""The TVLQR baseline against its own theory: about a reference at rest the linearized
model is time-invariant, so far from the horizon the gains are the algebraic Riccati
equation's; and along a moving reference the nominal trajectory solves the model."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from fwmr_drake import case_config, simulate
from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.core.trajectories import PointReference, SCurveReference
from fwmr_drake.drake.controllers.tvlqr import Tvlqr, nominal_trajectory, solve_tvlqr


def _jacobians(dynamics, x0, u0, step=1e-6):
    """A = df/dx and B = df/du of the model's state rate, by central differences."""
    def column(f, point, i):
        delta = np.zeros_like(point)
        delta[i] = step
        return (f(point + delta) - f(point - delta)) / (2 * step)
    a = np.column_stack([column(lambda x: dynamics.state_rate(x, u0), x0, i)
                         for i in range(6)])
    b = np.column_stack([column(lambda u: dynamics.state_rate(x0, u), u0, i)
                         for i in range(4)])
    return a, b


def test_about_a_pose_at_rest_the_gains_are_the_algebraic_riccati_equation_s():
    params = RobotParameters()
    reference = PointReference(pose=(1.0, -0.5, 0.7))
    spec = Tvlqr(pose_weight=(10.0, 5.0, 2.0), velocity_weight=(1.0, 2.0, 0.5),
                 torque_weight=0.5)
    regulator = solve_tvlqr(spec, params, reference, duration=30.0, knot_period=0.1)
    x0 = np.array([1.0, -0.5, 0.7, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(regulator.x0.value(3.0)[:, 0], x0, atol=1e-12)
    np.testing.assert_allclose(regulator.u0.value(3.0)[:, 0], 0.0, atol=1e-12)
    a, b = _jacobians(MecanumDynamics(params), x0, np.zeros(4))
    s = solve_continuous_are(a, b, spec.state_cost, spec.torque_cost)
    k = np.linalg.solve(spec.torque_cost, b.T @ s)
    # to the accuracy of Drake's integration of the Riccati equation (1e-4 by default)
    np.testing.assert_allclose(regulator.K.value(0.0), k, rtol=1e-3, atol=1e-5)
    np.testing.assert_allclose(regulator.S.value(0.0), s, rtol=1e-3, atol=1e-5)
    assert np.all(np.linalg.eigvals(a - b @ k).real < 0.0)   # the loop it closes


def test_the_nominal_trajectory_solves_the_model_under_its_feed_forward():
    dynamics = MecanumDynamics(RobotParameters())
    times = np.linspace(0.0, 10.0, 1001)
    x0, u0 = nominal_trajectory(SCurveReference(), dynamics, times)
    for t in (1.234, 5.0, 8.765):
        rate = dynamics.state_rate(x0.value(t)[:, 0], u0.value(t)[:, 0])
        np.testing.assert_allclose(x0.EvalDerivative(t, 1)[:, 0], rate, atol=1e-4)


@pytest.mark.parametrize("case", ["case1", "case2"])
def test_tvlqr_tracks_the_paper_s_cases(case):
    result = simulate(case_config(case, duration=12.0, controller=Tvlqr()))
    norm_e = np.linalg.norm(result.e, axis=1)
    assert norm_e[-1] < 1e-3 * norm_e[0]
    assert result.compute.compute_per_step_median > 0.0


def test_bad_tvlqr_options_are_refused_naming_them():
    with pytest.raises(ValueError, match="pose_weight must be 3 weights > 0"):
        Tvlqr(pose_weight=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="torque_weight"):
        Tvlqr(torque_weight=-1.0)
