"""The LTV-MPC against its own theory: its model is the robot's linearization along
the reference, with no active constraint its first move is the finite-horizon LQ
solution (a backward Riccati recursion), with active constraints every predicted torque
and wheel speed stays within its bound, a failed solve holds the last command, and the
closed loop converges."""

import numpy as np
import pytest

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.trajectories import SCurveReference
from fwmr_drake.drake.controllers.mpc import (SOLVERS, LtvMpcProblem, Mpc,
                                              NonlinearMpcProblem, body_frame_map,
                                              continuous_jacobians, make, reference_state,
                                              state_error)
from fwmr_drake.drake.diagrams import simulate

DYNAMICS = MecanumDynamics()
REFERENCE = SCurveReference(speed=0.3, amplitude=1.0, period=20.0)
UNBOUNDED = {"max_wheel_torque": 1e6, "max_wheel_speed": 1e6}
AVAILABLE = [name for name, solver in SOLVERS.items() if solver().available()]
AVAILABLE_SOLVERS = [name for name in AVAILABLE if name != "ipopt"]   # the QP's


def test_the_jacobians_are_those_of_the_model():
    rng = np.random.default_rng(0)
    states = rng.normal(size=(4, 6))
    torque = rng.normal(size=4)
    A, B = continuous_jacobians(states, DYNAMICS)
    step = 1e-6
    for state, jacobian in zip(states, A):
        numeric = np.column_stack([
            (DYNAMICS.state_rate(state + step * unit, torque)
             - DYNAMICS.state_rate(state - step * unit, torque)) / (2 * step)
            for unit in np.eye(6)])
        np.testing.assert_allclose(jacobian, numeric, atol=1e-7)
        numeric_b = np.column_stack([
            (DYNAMICS.state_rate(state, torque + step * unit)
             - DYNAMICS.state_rate(state, torque - step * unit)) / (2 * step)
            for unit in np.eye(4)])
        np.testing.assert_allclose(B, numeric_b, atol=1e-7)


def test_the_reference_state_and_torque_satisfy_the_model():
    times = np.linspace(0.0, 20.0, 9)
    step = 1e-5
    state, torque = reference_state(REFERENCE, DYNAMICS, times)
    ahead, _ = reference_state(REFERENCE, DYNAMICS, times + step)
    behind, _ = reference_state(REFERENCE, DYNAMICS, times - step)
    np.testing.assert_allclose(DYNAMICS.state_rate(state, torque),
                               (ahead - behind) / (2 * step), atol=1e-6)


def riccati_first_move(problem: LtvMpcProblem, t, state):
    """The first move of the unconstrained LQ problem of the same horizon, by the
    backward Riccati recursion on the problem's own model and weights."""
    spec = problem.spec
    model = problem.update(t, state)
    S = body_frame_map(model.state[-1, 2])
    cost_to_go = S.T @ problem.rest_weight @ S
    for j in reversed(range(spec.horizon)):
        A, B = model.A[j], model.B[j]
        gain = np.linalg.solve(spec.input_weight + B.T @ cost_to_go @ B,
                               B.T @ cost_to_go @ A)
        cost_to_go = spec.state_weight + A.T @ cost_to_go @ (A - B @ gain)
    return model.torque[0] - gain @ state_error(state, model.state[0])


@pytest.mark.parametrize("solver", AVAILABLE_SOLVERS)
def test_without_active_constraints_the_first_move_is_the_lq_solution(solver):
    problem = LtvMpcProblem(Mpc(solver=solver, **UNBOUNDED), DYNAMICS, REFERENCE)
    rng = np.random.default_rng(1)
    for t in (0.0, 3.7, 11.2):
        reference, _ = reference_state(REFERENCE, DYNAMICS, np.array([t]))
        state = reference[0] + rng.normal(scale=[0.2, 0.2, 0.3, 0.1, 0.1, 0.2])
        expected = riccati_first_move(problem, t, state)
        plan = problem.solve(t, state)
        assert plan.solved
        np.testing.assert_allclose(plan.torque[0], expected,
                                   atol=1e-5 * np.abs(expected).max())
        assert np.abs(plan.speed_excess).max() < 1e-6


@pytest.mark.parametrize("solver", AVAILABLE_SOLVERS)
def test_with_active_constraints_the_plan_keeps_every_bound(solver):
    spec = Mpc(solver=solver, max_wheel_torque=0.1, max_wheel_speed=9.0)
    problem = LtvMpcProblem(spec, DYNAMICS, REFERENCE)
    reference, _ = reference_state(REFERENCE, DYNAMICS, np.array([2.0]))
    state = reference[0] + np.array([-0.3, 0.2, 0.2, 0.0, 0.0, 0.0])
    plan = problem.solve(2.0, state)
    assert plan.solved
    speeds = DYNAMICS.wheel_speeds(plan.state[:, 3:])
    tolerance = 1e-3
    assert np.abs(plan.torque).max() <= spec.max_wheel_torque * (1 + tolerance)
    assert np.abs(speeds).max() <= spec.max_wheel_speed * (1 + tolerance)
    assert np.abs(plan.speed_excess).max() < tolerance
    # both bounds bind somewhere along the plan
    assert np.abs(plan.torque).max() > spec.max_wheel_torque * (1 - tolerance)
    assert np.abs(speeds).max() > spec.max_wheel_speed * (1 - 10 * tolerance)


@pytest.mark.skipif("ipopt" not in AVAILABLE or not AVAILABLE_SOLVERS,
                    reason="IPOPT or a QP solver is not available")
def test_near_the_reference_the_nmpc_moves_as_the_ltv_mpc():
    """The NMPC and the QP are the same problem to first order in the error: their first
    moves differ by the second-order discretizations' difference only."""
    t = 3.7
    reference, reference_torque = reference_state(REFERENCE, DYNAMICS, np.array([t]))
    state = reference[0] + 1e-2 * np.array([1.0, -0.5, 0.7, 0.3, 0.2, -0.4])
    ltv = LtvMpcProblem(Mpc(solver=AVAILABLE_SOLVERS[0], **UNBOUNDED), DYNAMICS, REFERENCE)
    nonlinear = NonlinearMpcProblem(Mpc(solver="ipopt", **UNBOUNDED), DYNAMICS, REFERENCE)
    expected, plan = ltv.solve(t, state), nonlinear.solve(t, state)
    assert plan.solved
    move = expected.torque[0] - reference_torque[0]
    assert np.linalg.norm(plan.torque[0] - expected.torque[0]) < 0.02 * np.linalg.norm(move)


@pytest.mark.skipif("osqp" not in AVAILABLE_SOLVERS, reason="OSQP is not available")
def test_a_failed_solve_holds_the_last_solved_command():
    config = case_config("case2", controller=Mpc(solver="osqp"))
    controller = make(config.controller, config)
    context = controller.CreateDefaultContext()
    reference = REFERENCE.evaluate(0.0)
    state = np.concatenate([reference[0] + 0.1, [0.3, 0.0, 0.0]])
    for port, value in zip([controller.state_input, *controller.reference_inputs],
                           [state, *reference]):
        port.FixValue(context, value)
    solved = controller.wheel_torques(context, state, *reference)
    problem = controller.problem
    problem.options.SetOption(problem.solver.id(), "max_iter", 1)
    problem.options.SetOption(problem.solver.id(), "polishing", 0)
    context.SetTime(0.01)
    held = controller.wheel_torques(context, state + 0.05, *reference)
    np.testing.assert_array_equal(held, solved)
    assert [step.time for step in controller.failed_steps] == [0.01]
    assert not controller.last_plan.solved


def test_the_spec_rejects_bad_options():
    with pytest.raises(ValueError, match="horizon"):
        Mpc(horizon=0)
    with pytest.raises(ValueError, match="max_wheel_speed"):
        Mpc(max_wheel_speed=-1.0)
    with pytest.raises(ValueError, match="solver"):
        Mpc(solver="gurobi")
    with pytest.raises(ValueError, match="period"):
        case_config("case2", period=0.0, controller=Mpc())


def test_the_closed_loop_stabilizes_a_small_pose_error():
    result = simulate(case_config("case1", initial_error=(0.2, -0.1, 0.1),
                                  initial_z2=(0.0, 0.0, 0.0), duration=4.0,
                                  controller=Mpc()))
    assert np.abs(result.e[-50:]).max() < 1e-3
    assert np.abs(result.wheel_torque_command).max() <= Mpc().max_wheel_torque * 1.001


@pytest.mark.slow
def test_the_closed_loop_converges_on_case2():
    result = simulate(case_config("case2", controller=Mpc()))
    assert np.abs(result.e[-100:]).max() < 1e-3
    assert np.abs(result.wheel_torque_command).max() <= Mpc().max_wheel_torque * 1.001
