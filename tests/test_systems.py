"""The Drake LeafSystems against the numpy math they wrap."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from fwmr_drake import DcMotorStage, FiniteTimeController, MecanumPlant, ReferenceSource
from fwmr_drake.core.control_law import (ControlGains, Discretization, control,
                                         predicted_control)
from fwmr_drake.core.model import DcMotorParameters, MecanumDynamics, RobotParameters
from fwmr_drake.core.trajectories import SCurveReference

STATE = np.array([0.3, -0.2, 0.5, 0.4, -0.1, 0.2])


def test_plant_derivatives_and_outputs_match_the_model():
    plant = MecanumPlant()
    context = plant.CreateDefaultContext()
    plant.set_state(context, STATE[:3], STATE[3:])
    torque, disturbance = np.array([0.1, -0.2, 0.3, 0.05]), np.array([0.0, 0.1, 0.0, -0.1])
    plant.GetInputPort("wheel_torque").FixValue(context, torque)
    derivatives = plant.AllocateTimeDerivatives()
    plant.CalcTimeDerivatives(context, derivatives)
    dynamics = MecanumDynamics(RobotParameters())
    np.testing.assert_allclose(derivatives.CopyToVector(), dynamics.state_rate(STATE, torque))
    plant.GetInputPort("disturbance_torque").FixValue(context, disturbance)
    plant.CalcTimeDerivatives(context, derivatives)
    np.testing.assert_allclose(derivatives.CopyToVector(),
                               dynamics.state_rate(STATE, torque + disturbance))
    np.testing.assert_allclose(plant.GetOutputPort("state").Eval(context), STATE)
    np.testing.assert_allclose(plant.GetOutputPort("wheel_speed").Eval(context),
                               dynamics.wheel_speeds(STATE[3:]))
    for output in range(plant.num_output_ports()):
        for port in range(plant.num_input_ports()):
            assert not plant.HasDirectFeedthrough(port, output)


def test_ideal_motor_passes_the_command_without_feedthrough_from_speed():
    motors = DcMotorStage("ideal")
    context = motors.CreateDefaultContext()
    command = np.array([2.0, -3.0, 0.1, 0.0])
    motors.GetInputPort("torque_command").FixValue(context, command)
    np.testing.assert_array_equal(motors.GetOutputPort("wheel_torque").Eval(context), command)
    assert not motors.HasDirectFeedthrough(1, 0)


def test_limited_motor_saturates_with_back_emf():
    parameters = DcMotorParameters()
    motors = DcMotorStage("limited", parameters)
    context = motors.CreateDefaultContext()
    small, huge = 0.3, 50.0
    motors.GetInputPort("torque_command").FixValue(context, [small, huge, -huge, huge])
    no_load = parameters.no_load_speed
    motors.GetInputPort("wheel_speed").FixValue(context, [5.0, 0.0, 0.0, no_load])
    torque = motors.GetOutputPort("wheel_torque").Eval(context)
    assert torque[0] == pytest.approx(small)              # below saturation: unchanged
    assert torque[1] == pytest.approx(parameters.stall_torque)
    assert torque[2] == pytest.approx(-parameters.stall_torque)
    assert torque[3] == pytest.approx(0.0, abs=1e-12)     # no torque left at no-load speed
    assert parameters.stall_torque == pytest.approx(1.0146, rel=1e-3)
    assert motors.HasDirectFeedthrough(1, 0)


def test_motor_mode_is_validated():
    with pytest.raises(ValueError, match="motor mode must be one of ideal, limited"):
        DcMotorStage("magic")
    with pytest.raises(ValueError, match="gearbox_efficiency"):
        DcMotorParameters(gearbox_efficiency=1.5)


def test_trajectory_source_outputs_the_reference_and_its_derivatives():
    trajectory = SCurveReference()
    source = ReferenceSource(trajectory)
    context = source.CreateDefaultContext()
    context.SetTime(3.7)
    for port, expected in zip(("eta_d", "eta_d_dot", "eta_d_ddot"),
                              trajectory.evaluate(3.7)):
        np.testing.assert_allclose(source.GetOutputPort(port).Eval(context), expected)


def _controller_loop():
    """Controller fed by a constant state and the S-curve."""
    builder = DiagramBuilder()
    controller = builder.AddSystem(FiniteTimeController(ControlGains()))
    source = builder.AddSystem(ReferenceSource(SCurveReference()))
    state = builder.AddSystem(ConstantVectorSource(STATE))
    builder.Connect(state.get_output_port(), controller.GetInputPort("state"))
    for name in ("eta_d", "eta_d_dot", "eta_d_ddot"):
        builder.Connect(source.GetOutputPort(name), controller.GetInputPort(name))
    return builder.Build(), controller


def _law_at(t):
    return control(STATE[:3], STATE[3:], *SCurveReference().evaluate(t), ControlGains(),
                   MecanumDynamics(RobotParameters()))


def test_controller_evaluates_the_law_at_the_current_time():
    diagram, controller = _controller_loop()
    context = diagram.CreateDefaultContext()
    context.SetTime(1.234)
    sub = controller.GetMyContextFromRoot(context)
    np.testing.assert_allclose(controller.GetOutputPort("wheel_torque_command").Eval(sub),
                               _law_at(1.234).wheel_torque)
    assert all(controller.HasDirectFeedthrough(port, 0) for port in range(4))
    assert len(controller.compute_times) == 1 and controller.compute_times[0] > 0.0


def test_controller_refuses_to_output_non_finite_commands():
    controller = FiniteTimeController()
    context = controller.CreateDefaultContext()
    controller.GetInputPort("state").FixValue(context, [np.nan, 0, 0, 0, 0, 0])
    for name in ("eta_d", "eta_d_dot", "eta_d_ddot"):
        controller.GetInputPort(name).FixValue(context, np.zeros(3))
    with pytest.raises(RuntimeError, match="non-finite command"):
        controller.GetOutputPort("wheel_torque_command").Eval(context)


def _controller_output(controller, held=None, d_hat=None):
    context = controller.CreateDefaultContext()
    controller.GetInputPort("state").FixValue(context, STATE)
    reference = SCurveReference().evaluate(2.0)
    for name, value in zip(("eta_d", "eta_d_dot", "eta_d_ddot"), reference):
        controller.GetInputPort(name).FixValue(context, value)
    if held is not None:
        controller.GetInputPort("held_command").FixValue(context, held)
    if d_hat is not None:
        controller.GetInputPort("d_hat").FixValue(context, d_hat)
    return controller.GetOutputPort("wheel_torque_command").Eval(context)


def test_controller_cancels_a_connected_estimate_and_refuses_it_with_a_prediction():
    d_hat = np.array([0.03, -0.02, 0.1])
    torque_map = MecanumDynamics(RobotParameters()).torque_map
    nominal = torque_map @ _controller_output(FiniteTimeController())
    torque = _controller_output(FiniteTimeController(), d_hat=d_hat)
    np.testing.assert_allclose(torque_map @ torque, nominal - d_hat, rtol=0, atol=1e-14)
    np.testing.assert_allclose(torque, MecanumDynamics(RobotParameters()).wheel_torques(
        nominal - d_hat), rtol=1e-14)
    predicting = FiniteTimeController(prediction="half-step", period=0.01)
    with pytest.raises(ValueError, match="d_hat does not combine with prediction"):
        _controller_output(predicting, held=np.zeros(4), d_hat=d_hat)


def test_controller_discretization_and_prediction_apply_to_sampled_control_only():
    """With period 0 the controller ignores both options (the paper's explicit law, no
    held_command port); with a period it evaluates the implicit law, and with the
    half-step prediction reads the held command."""
    implicit = Discretization("implicit", 0.02)
    explicit = _controller_output(FiniteTimeController())
    continuous = FiniteTimeController(discretization=implicit, prediction="half-step")
    assert not continuous.HasInputPort("held_command")
    np.testing.assert_array_equal(_controller_output(continuous), explicit)
    sampled = _controller_output(FiniteTimeController(discretization=implicit, period=0.01))
    reference, dynamics = SCurveReference().evaluate(2.0), MecanumDynamics(RobotParameters())
    expected = control(STATE[:3], STATE[3:], *reference, ControlGains(), dynamics,
                       implicit).wheel_torque
    np.testing.assert_allclose(sampled, expected, rtol=1e-14)
    assert np.abs(sampled - explicit).max() > 1e-3
    held = np.array([0.1, -0.2, 0.05, 0.0])
    predicting = FiniteTimeController(discretization=implicit, prediction="half-step",
                                      period=0.01)
    expected = predicted_control(STATE, held, reference, ControlGains(), dynamics, implicit,
                                 0.005)
    np.testing.assert_allclose(_controller_output(predicting, held), expected.wheel_torque,
                               rtol=1e-14)


def test_plant_and_motors_refuse_non_finite_inputs():
    plant = MecanumPlant()
    context = plant.CreateDefaultContext()
    plant.GetInputPort("wheel_torque").FixValue(context, [0.0, np.inf, 0.0, 0.0])
    with pytest.raises(RuntimeError, match="MecanumPlant: non-finite wheel torque"):
        plant.CalcTimeDerivatives(context, plant.AllocateTimeDerivatives())
    for mode in ("ideal", "limited"):
        motors = DcMotorStage(mode)
        context = motors.CreateDefaultContext()
        motors.GetInputPort("torque_command").FixValue(context, [np.nan, 0, 0, 0])
        motors.GetInputPort("wheel_speed").FixValue(context, np.zeros(4))
        with pytest.raises(RuntimeError, match="DcMotorStage: non-finite torque_command"):
            motors.GetOutputPort("wheel_torque").Eval(context)


def test_plant_converts_to_autodiff_and_linearizes_to_the_model_jacobians():
    """The scalar-templated plant linearizes through Drake's AutoDiffXd; its A and B
    match central differences of the numpy model, and its symbolic form is the model."""
    from pydrake.symbolic import MakeVectorVariable
    from pydrake.systems.framework import InputPortIndex, OutputPortIndex
    from pydrake.systems.primitives import FirstOrderTaylorApproximation

    plant = MecanumPlant()
    context = plant.CreateDefaultContext()
    torque = np.array([0.1, 0.2, -0.1, 0.05])
    context.SetContinuousState(STATE)
    plant.GetInputPort("wheel_torque").FixValue(context, torque)
    linear = FirstOrderTaylorApproximation(plant, context, input_port_index=InputPortIndex(0),
                                           output_port_index=OutputPortIndex(0))
    dynamics = MecanumDynamics(RobotParameters())
    h = 1e-6
    jacobian = np.column_stack([
        (dynamics.state_rate(STATE + h * d, torque) - dynamics.state_rate(STATE - h * d, torque))
        / (2 * h) for d in np.eye(6)])
    np.testing.assert_allclose(linear.A(), jacobian, atol=1e-8)
    np.testing.assert_allclose(linear.B()[3:], dynamics.torque_map, atol=1e-12)
    np.testing.assert_allclose(linear.B()[:3], 0.0)

    symbolic = plant.ToSymbolic()
    symbolic_context = symbolic.CreateDefaultContext()
    x, tau = MakeVectorVariable(6, "x"), MakeVectorVariable(4, "tau")
    symbolic_context.SetContinuousState(x)
    symbolic.GetInputPort("wheel_torque").FixValue(symbolic_context, tau)
    # numpy's object loop over Drake Expressions can report a stale floating-point
    # "invalid" flag; the arguments are symbols, not NaN, and the result is checked below.
    with np.errstate(invalid="ignore"):
        rate = symbolic.EvalTimeDerivatives(symbolic_context).CopyToVector()
    values = dict(zip(list(x) + list(tau), list(STATE) + list(torque)))
    np.testing.assert_allclose([r.Evaluate(values) for r in rate],
                               dynamics.state_rate(STATE, torque), atol=1e-12)


def test_observer_samples_the_filter_without_delay_and_finds_a_torque_disturbance():
    """Plant under a held constant command and a wheel-torque disturbance: the logged
    d_hat is the filter's recursion over the logged velocities, sample by sample, and
    it converges to the disturbance as a body acceleration, B tau_d."""
    from pydrake.systems.primitives import LogVectorOutput, MatrixGain, ZeroOrderHold

    from fwmr_drake.core.observer import DisturbanceFilter
    from fwmr_drake.drake.systems.observer import DisturbanceObserver

    period, dynamics = 0.01, MecanumDynamics(RobotParameters())
    tau_bar, tau_d = np.array([0.2, -0.1, 0.3]), np.array([0.05, -0.02, 0.03, 0.01])
    builder = DiagramBuilder()
    plant = builder.AddSystem(MecanumPlant())
    hold = builder.AddSystem(ZeroOrderHold(period, 3))
    allocation = builder.AddSystem(MatrixGain(dynamics.torque_allocation))
    builder.Connect(builder.AddSystem(ConstantVectorSource(tau_bar)).get_output_port(),
                    hold.get_input_port())
    builder.Connect(hold.get_output_port(), allocation.get_input_port())
    builder.Connect(allocation.get_output_port(), plant.GetInputPort("wheel_torque"))
    builder.Connect(builder.AddSystem(ConstantVectorSource(tau_d)).get_output_port(),
                    plant.GetInputPort("disturbance_torque"))
    observer = builder.AddSystem(DisturbanceObserver(period=period))
    builder.Connect(plant.GetOutputPort("state"), observer.GetInputPort("state"))
    builder.Connect(hold.get_output_port(), observer.GetInputPort("tau_bar"))
    state_log = LogVectorOutput(plant.GetOutputPort("state"), builder, period)
    d_hat_log = LogVectorOutput(observer.GetOutputPort("d_hat"), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    simulator.AdvanceTo(1.0)
    context = simulator.get_context()
    nu = state_log.FindLog(context).data().T[:, 3:]
    logged = d_hat_log.FindLog(context).data().T
    assert len(logged) == 101

    core = DisturbanceFilter(dynamics, period)
    expected = [np.zeros(3)]
    for k in range(1, len(nu)):
        expected.append(core.update(expected[-1], nu[k - 1], nu[k], tau_bar))
    np.testing.assert_allclose(logged, expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(logged[-1], dynamics.torque_map @ tau_d, rtol=1e-4)
    assert all(observer.HasDirectFeedthrough(i, 0) for i in range(2))
    # Its memory is its own discrete state: nu and d_hat of the last sample taken (the
    # update at t = 1 s comes at the start of the next step), and the flag that one was.
    memory = observer.GetMyContextFromRoot(context).get_discrete_state_vector().value()
    np.testing.assert_array_equal(memory, np.concatenate([nu[-2], logged[-2], [1.0]]))
