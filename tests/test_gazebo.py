"""The Gazebo-equivalent pipeline: plugin body, torque-to-velocity converter, closed loop."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import PLANTS, GazeboPlant
from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.drake.systems.gazebo import (GazeboParameters, VelocityCommandConverter,
                                             force_based_move_step)

ROBOT = RobotParameters()


def _drive(command, steps, plugin=GazeboParameters(), theta=0.0):
    pose, velocity = np.array([0.0, 0.0, theta]), np.zeros(3)
    for _ in range(steps):
        pose, velocity = force_based_move_step(pose, velocity, command, ROBOT, plugin)
    return pose, velocity


def test_body_follows_a_velocity_command_as_a_first_order_lag_of_m_over_k():
    # Along body x from rest: u_n = u_cmd (1 - (1 - h k / m)^n), semi-implicit Euler.
    plugin = GazeboParameters()
    steps = 300
    _, velocity = _drive((0.2, 0.0, 0.0), steps, plugin)
    decay = (1 - plugin.physics_step * plugin.velocity_gain_xy / ROBOT.mass) ** steps
    assert velocity[0] == pytest.approx(0.2 * (1 - decay), rel=1e-12)
    # ... and the yaw rate with the time constant Iz / k_yaw.
    _, velocity = _drive((0.0, 0.0, 0.3), steps, plugin)
    decay = (1 - plugin.physics_step * plugin.velocity_gain_yaw / ROBOT.yaw_inertia) ** steps
    assert velocity[2] == pytest.approx(0.3 * (1 - decay), rel=1e-12)


def test_force_acts_along_the_body_axes():
    # Heading 90 degrees: a body-x command moves the robot along inertial y.
    pose, velocity = _drive((0.2, 0.0, 0.0), 100, theta=np.pi / 2)
    assert abs(velocity[0]) < 1e-15 and velocity[1] > 0.05
    assert pose[1] > 0.0 and abs(pose[0]) < 1e-15


def test_clipping_limits_commands_from_above_only():
    clipped = GazeboParameters(clip_commands=True)
    _, fast = _drive((2.0, 2.0, 0.0), 20000, clipped)
    np.testing.assert_allclose(fast, (0.6, 0.6, 0.0), rtol=1e-9)
    _, spin = _drive((0.0, 0.0, 2.0), 20000, clipped)
    assert spin[2] == pytest.approx(0.5, rel=1e-9)
    _, backwards = _drive((-2.0, -2.0, 0.0), 20000, clipped)
    np.testing.assert_allclose(backwards, (-2.0, -2.0, 0.0), rtol=1e-9)
    _, spin_back = _drive((0.0, 0.0, -2.0), 20000, clipped)
    assert spin_back[2] == pytest.approx(-2.0, rel=1e-9)


def _converter_run(integrate, torque, nu0, periods):
    builder = DiagramBuilder()
    converter = builder.AddSystem(VelocityCommandConverter(ROBOT, 0.01, integrate))
    torque_source = builder.AddSystem(ConstantVectorSource(np.array(torque)))
    state_source = builder.AddSystem(ConstantVectorSource(np.concatenate([np.zeros(3), nu0])))
    builder.Connect(torque_source.get_output_port(), converter.GetInputPort("wheel_torque"))
    builder.Connect(state_source.get_output_port(), converter.GetInputPort("state"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    simulator.AdvanceTo(0.01 * periods)
    context = converter.GetMyContextFromRoot(simulator.get_context())
    return converter.GetOutputPort("velocity_command").Eval(context)


def test_integrating_converter_is_the_euler_integration_of_the_nominal_model():
    dynamics = MecanumDynamics(ROBOT)
    torque, nu = np.array([0.3, -0.1, 0.2, 0.05]), np.array([0.1, -0.2, 0.3])
    command = _converter_run(True, torque, nu, periods=7)
    expected = nu.copy()
    for _ in range(8):   # the command over [7h, 8h) is the 8th Euler step
        expected = expected + 0.01 * dynamics.acceleration(expected, torque)
    np.testing.assert_allclose(command, expected, rtol=1e-12)


def test_rebased_converter_steps_from_the_measured_velocity():
    dynamics = MecanumDynamics(ROBOT)
    torque, nu = np.array([0.3, -0.1, 0.2, 0.05]), np.array([0.1, -0.2, 0.3])
    command = _converter_run(False, torque, nu, periods=7)
    np.testing.assert_allclose(command, nu + 0.01 * dynamics.acceleration(nu, torque),
                               rtol=1e-12)


def test_controller_sees_odometry_at_25_hz():
    result = simulate(case_config("case1", plant=GazeboPlant()).with_changes(duration=0.2))
    # Logged at t = 0 ... 0.04 (a log precedes the update at its instant), then refreshed.
    assert np.all(result.eta[:5] == result.eta[0])
    assert np.any(result.eta[5] != result.eta[0])
    assert np.all(result.eta[5:9] == result.eta[5])
    assert set(PLANTS) >= {"gazebo", "gazebo-clipped", "gazebo-rebased"}


@pytest.mark.slow
def test_gazebo_pipeline_tracks_but_the_lag_stops_finite_time_settling():
    asymptotic = simulate(case_config("case1", alpha=1.0, plant=GazeboPlant()))
    assert asymptotic.metrics.settling_time_eta is not None
    assert asymptotic.metrics.settling_time_eta < 25.0
    finite = simulate(case_config("case1", alpha=0.75, plant=GazeboPlant()))
    assert finite.metrics.settling_time_eta is None          # never within 1e-6
    assert np.linalg.norm(finite.e[-1]) < 0.05               # but within 5 cm
    assert finite.metrics.steady_band_eta > 1e-4


def test_rebasing_on_the_measured_velocity_realises_too_little_acceleration():
    result = simulate(case_config("case1", alpha=1.0, plant=GazeboPlant(rebased=True))
                      .with_changes(duration=5.0))
    assert np.linalg.norm(result.e[-1]) > 1.0


def test_gazebo_plant_rejects_what_it_cannot_model():
    with pytest.raises(ValueError, match="disturbance"):
        simulate(case_config("case1", plant=GazeboPlant(),
                             disturbance_torque=(0.1, 0.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="period > 0"):
        simulate(case_config("case1", plant=GazeboPlant(), period=0.0))
    with pytest.raises(ValueError, match="odometry_period"):
        GazeboParameters(odometry_period=-1.0)
