"""The PID baseline: computed-torque feed-forward (exact on a matched model), clamping
anti-windup, and its options."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from fwmr_drake import case_config, simulate
from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.drake.controllers.pid import Pid, PidController, pole_gains

PERIOD = 0.01


def _held_inputs(controller, error):
    """The controller's context with the robot at rest at ``error`` from a fixed
    reference at the origin."""
    context = controller.CreateDefaultContext()
    controller.GetInputPort("state").FixValue(context, np.concatenate([error, np.zeros(3)]))
    for name in ("eta_d", "eta_d_dot", "eta_d_ddot"):
        controller.GetInputPort(name).FixValue(context, np.zeros(3))
    return context


def _integral_after(spec, error, periods):
    controller = PidController(spec, MecanumDynamics(RobotParameters()), PERIOD)
    simulator = Simulator(controller, _held_inputs(controller, error))
    simulator.AdvanceTo(periods * PERIOD - 1e-9)
    context = simulator.get_context()
    return (context.get_discrete_state(0).get_value().copy(),
            controller.GetOutputPort("wheel_torque_command").Eval(context))


def test_the_integrator_stops_growing_while_the_command_saturates():
    spec = Pid(saturation_torque=0.2)
    far = np.array([2.0, -1.0, 0.5])            # K_P e asks far more than 0.2 N m
    xi, torque = _integral_after(spec, far, 20)
    np.testing.assert_array_equal(xi, np.zeros(3))
    assert np.max(np.abs(torque)) == pytest.approx(spec.saturation_torque, rel=1e-12)
    near = np.array([1e-3, -2e-3, 1e-3])        # inside the limit: xi = k h e
    xi, torque = _integral_after(spec, near, 20)
    np.testing.assert_allclose(xi, 20 * PERIOD * near, rtol=1e-12)
    assert np.max(np.abs(torque)) < spec.saturation_torque


def test_on_a_matched_model_each_axis_follows_its_placed_poles():
    """K_I = 0, K_P = 4, K_D = 4, continuous control: e'' + 4 e' + 4 e = 0, so
    e(t) = (e0 + (e0' + 2 e0) t) exp(-2 t) along every axis."""
    spec = Pid(kp=(4.0,) * 3, ki=(0.0,) * 3, kd=(4.0,) * 3, saturation_torque=1e3)
    config = case_config("case1", period=0.0, duration=4.0, initial_error=(0.3, -0.2, 0.4),
                         initial_z2=(0.0, 0.0, 0.0), controller=spec)
    result = simulate(config)
    e0, e0_dot = result.e[0], _pose_rate(result)[0]
    t = result.t[:, None]
    expected = (e0 + (e0_dot + 2 * e0) * t) * np.exp(-2 * t)
    np.testing.assert_allclose(result.e, expected, atol=2e-6)


def _pose_rate(result):
    """e' = Q^T nu - eta_d' at the samples (the reference of Case 1 is fixed)."""
    theta, nu = result.eta[:, 2], result.nu
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c * nu[:, 0] - s * nu[:, 1], s * nu[:, 0] + c * nu[:, 1], nu[:, 2]], 1)


def test_the_pole_gains_place_a_triple_pole():
    kp, ki, kd = pole_gains(1.5)
    roots = np.roots([1.0, kd[0], kp[0], ki[0]])
    np.testing.assert_allclose(roots, -1.5, atol=1e-4)


@pytest.mark.parametrize("options, message", [
    ({"kp": (1.0, 0.0, 1.0)}, "kp must be 3 gains > 0"),
    ({"ki": (-1.0, 0.0, 0.0)}, "ki must be 3 gains >= 0"),
    ({"saturation_torque": 0.0}, "saturation_torque must be finite and > 0"),
])
def test_bad_pid_options_are_refused_naming_them(options, message):
    with pytest.raises(ValueError, match=message):
        Pid(**options)
