"""Linear time-varying model-predictive control (LTV-MPC) with wheel-torque and
wheel-speed constraints, as a quadratic program solved by OSQP or Clarabel.

The model is the planar robot x = (eta, nu), x' = F(x, tau) with eta' = Q^T nu and
nu' = f(nu) + B tau (:class:`~fwmr_drake.core.model.MecanumDynamics`). The reference
trajectory gives a reference state and input at every time::

    x_r = (eta_d, Q(theta_d) eta_d'),   nu_r' = Q'(theta_d, theta_d') eta_d' + Q eta_d'',
    u_r = J^T M_q (nu_r' - f(nu_r))     (the minimum-norm torques with B u_r = nu_r' - f)

and the error dx = x - x_r (yaw wrapped), du = tau - u_r obeys, to first order,
dx' = A_c(t) dx + B_c du with A_c = dF/dx and B_c = dF/dtau at the reference
(:func:`linearize`). Over a horizon of N steps of dt (the prediction step, not the
controller's period), the discrete model is its second-order Taylor step
A_j = I + dt A_c + dt^2 A_c^2 / 2, B_j = (dt I + dt^2 A_c / 2) B_c at t_j = t + j dt.
The QP::

    min   sum_(j=1..N-1) dx_j^T W dx_j + dx_N^T P_N dx_N + sum_(j=0..N-1) du_j^T R du_j
          + rho sum_(j=1..N) sigma_j
    s.t.  dx_(j+1) = A_j dx_j + B_j du_j,   dx_0 measured,
          |u_r,j + du_j| <= tau_max                      (each wheel, hard)
          |J+ (nu_r,j + dnu_j)| <= rho_max + sigma_j,  sigma_j >= 0   (each wheel, soft)

W = diag(q_p, q_p, q_theta, q_v, q_v, q_omega) and R = r I. The wheel-speed bound is
soft with an exact (L1) penalty rho: when the hard-constrained problem is feasible and rho
exceeds its multipliers the slack is zero and the solution is the hard one; a robot that
starts faster than rho_max (the paper's cases do) still gets a plan that brakes within
the torque bound. The terminal weight P_N is the infinite-horizon cost of the robot at
rest (the discrete algebraic Riccati equation of the model linearized at nu = 0), turned
to the reference's heading at the horizon's end: the position error enters it in the
body frame, where the rest model does not depend on theta.

The program is built once; each step updates the dynamics' coefficients, the bounds and
the terminal cost, and warm-starts the solver from the previous solution. With the
solver ``ipopt`` the controller is the nonlinear MPC instead: the same costs and bounds
on the robot's own model (:class:`NonlinearMpcProblem`). The first
move u_r,0 + du_0 is the command. A step whose solve fails (no solution within the
solver's limits) is recorded with its time and the solver's result in
:attr:`MpcController.failed_steps`, and the controller goes on with the last command that
was solved (zero torque before the first): the run continues.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np
import scipy.linalg
import scipy.sparse
from pydrake.solvers import (ClarabelSolver, IpoptSolver, MathematicalProgram, OsqpSolver,
                             SolverOptions)

from fwmr_drake.core.config import ControllerSpec, SimulationConfig
from fwmr_drake.core.control_law import wrap_angle
from fwmr_drake.core.model import (NUM_WHEELS, DcMotorParameters, MecanumDynamics,
                                   RobotParameters, rotation)
from fwmr_drake.core.trajectories import PointReference, Trajectory
from fwmr_drake.core.validation import require_choice, require_positive, require_whole
from fwmr_drake.drake.controllers.base import ControllerSystem
from fwmr_drake.drake.controllers.registry import register

#: The QP's solvers, and IPOPT for the NMPC (:class:`NonlinearMpcProblem`).
SOLVERS = {"osqp": OsqpSolver, "clarabel": ClarabelSolver, "ipopt": IpoptSolver}
STATE_SIZE = 6
MAX_HORIZON = 200
#: The solvers' options: OSQP's absolute and relative residuals (with solution
#: polishing) and its iteration cap; IPOPT's tolerance, iteration cap and silence.
SOLVER_OPTIONS = {
    "osqp": {"eps_abs": 1e-4, "eps_rel": 1e-4, "polishing": 1, "max_iter": 4000,
             "verbose": 0},
    "ipopt": {"tol": 1e-6, "max_iter": 200, "print_level": 0},
}


_MOTOR = DcMotorParameters()
#: [N m] and [rad/s]: the motors' stall torque and no-load speed at the wheel, rounded
#: down to 0.01 (so that the help shows the defaults exactly)
STALL_TORQUE = math.floor(100.0 * _MOTOR.stall_torque) / 100.0
NO_LOAD_SPEED = math.floor(100.0 * _MOTOR.no_load_speed) / 100.0
#: the pose weight of the defaults [1/m^2, 1/rad^2]: the grid value of the ``tuning``
#: study (:mod:`fwmr_drake.studies.tuning`) whose Case 1 settling time to 1e-3 is closest
#: to the finite-time law's
TUNED_POSE_WEIGHT = 10000.0


@dataclass(frozen=True)
class Mpc(ControllerSpec):
    """The LTV-MPC's options (module docstring for the problem they define).

    The default pose weight (q_p = q_theta), :data:`TUNED_POSE_WEIGHT`, is the value of a
    one-parameter grid whose Case 1 settling time to 1e-3 best matches the finite-time
    law's (``python run.py study tuning`` reruns the procedure, and its finding checks
    the default); the velocity and torque weights are 1, so the pose weight sets the
    ratios that matter. The bounds default to the motors' limits
    (:class:`~fwmr_drake.core.model.DcMotorParameters`): the stall torque and the
    no-load speed at the wheel. The speed penalty is large enough that the plans keep
    the speed bound whenever they can (the tests check it with active bounds).

    Attributes:
        horizon: N, the number of prediction steps, an integer in [1, 200].
        prediction_step: dt [s], > 0.
        position_weight: q_p, the weight of the position errors [1/m^2], > 0.
        heading_weight: q_theta, the weight of the heading error [1/rad^2], > 0.
        body_velocity_weight: q_v, the weight of the body velocity errors [s^2/m^2], > 0.
        yaw_rate_weight: q_omega, the weight of the yaw-rate error [s^2/rad^2], > 0.
        move_weight: r, the weight of the torque moves du [1/(N m)^2], > 0.
        max_wheel_torque: tau_max [N m], > 0.
        max_wheel_speed: rho_max [rad/s], > 0.
        speed_penalty: rho, the exact penalty on the wheel-speed bound's violation
            [1/(rad/s)], > 0.
        solver: ``osqp`` (the QP by warm-started ADMM), ``clarabel`` (the QP by an
            interior-point method) or ``ipopt`` (the NMPC, :class:`NonlinearMpcProblem`).
    """

    name: ClassVar[str] = "mpc"

    horizon: int = 20
    prediction_step: float = 0.02
    position_weight: float = TUNED_POSE_WEIGHT
    heading_weight: float = TUNED_POSE_WEIGHT
    body_velocity_weight: float = 1.0
    yaw_rate_weight: float = 1.0
    move_weight: float = 1.0
    max_wheel_torque: float = STALL_TORQUE
    max_wheel_speed: float = NO_LOAD_SPEED
    speed_penalty: float = 1000.0
    solver: str = "osqp"

    field_choices: ClassVar[dict[str, tuple[str, ...]]] = {"solver": tuple(SOLVERS)}

    def __post_init__(self) -> None:
        object.__setattr__(self, "horizon",
                           require_whole("horizon", self.horizon, 1, MAX_HORIZON))
        for name in ("prediction_step", "position_weight", "heading_weight",
                     "body_velocity_weight", "yaw_rate_weight", "move_weight",
                     "max_wheel_torque", "max_wheel_speed", "speed_penalty"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        require_choice("solver", self.solver, tuple(SOLVERS))

    def check(self, config: SimulationConfig) -> None:
        if not config.period > 0.0:
            raise ValueError(f"controller {self.name!r} needs a sampled controller "
                             "(period > 0), got period 0")

    @property
    def state_weight(self) -> np.ndarray:
        """W (6 x 6)."""
        return np.diag([self.position_weight] * 2 + [self.heading_weight]
                       + [self.body_velocity_weight] * 2 + [self.yaw_rate_weight])

    @property
    def input_weight(self) -> np.ndarray:
        """R (4 x 4)."""
        return self.move_weight * np.eye(NUM_WHEELS)


class Linearization(NamedTuple):
    """The reference and the discrete error model along the horizon.

    Attributes:
        state: x_r at t_0 .. t_N, shape (N + 1, 6).
        torque: u_r at t_0 .. t_(N-1), shape (N, 4).
        A: A_j, shape (N, 6, 6).
        B: B_j, shape (N, 6, 4).
    """

    state: np.ndarray
    torque: np.ndarray
    A: np.ndarray
    B: np.ndarray


def reference_state(trajectory: Trajectory, dynamics: MecanumDynamics, times):
    """``(x_r, u_r)`` at ``times`` (shape (n,)): shapes (n, 6) and (n, 4) (module
    docstring), with Q' = theta_d' dQ/dtheta written out::

        nu_r  = Q eta_d',   nu_r' = Q' eta_d' + Q eta_d''
    """
    eta_d, eta_d_dot, eta_d_ddot = trajectory.evaluate(np.asarray(times, dtype=float))
    c, s = np.cos(eta_d[:, 2]), np.sin(eta_d[:, 2])
    (x_dot, y_dot, omega), (x_ddot, y_ddot, omega_dot) = eta_d_dot.T, eta_d_ddot.T
    nu = np.column_stack([c * x_dot + s * y_dot, c * y_dot - s * x_dot, omega])
    nu_dot = np.column_stack([omega * nu[:, 1] + c * x_ddot + s * y_ddot,
                              -omega * nu[:, 0] + c * y_ddot - s * x_ddot, omega_dot])
    return (np.hstack([eta_d, nu]),
            dynamics.wheel_torques(nu_dot - dynamics.drift(nu)))


def continuous_jacobians(state, dynamics: MecanumDynamics):
    """``(A_c, B_c)``: dF/dx at the states ``state`` (shape (n, 6)), shape (n, 6, 6),
    and dF/dtau (6 x 4)::

        d(Q^T nu)/dtheta = (-sin u - cos v, cos u - sin v, 0),   d(Q^T nu)/dnu = Q^T,
        df/dnu = -M_q^-1 J+^T D J+ + (m/m_eff) [[0, w, v], [-w, 0, -u], [0, 0, 0]]
    """
    theta, u, v, omega = state[:, 2], state[:, 3], state[:, 4], state[:, 5]
    c, s = np.cos(theta), np.sin(theta)
    gain_u, gain_v = dynamics.coriolis_gain
    A = np.zeros((len(state), STATE_SIZE, STATE_SIZE))
    A[:, 0, 2] = -s * u - c * v
    A[:, 1, 2] = c * u - s * v
    A[:, 0, 3], A[:, 0, 4], A[:, 1, 3], A[:, 1, 4], A[:, 2, 5] = c, -s, s, c, 1.0   # Q^T
    A[:, 3:, 3:] = np.array(dynamics.damping_map)
    A[:, 3, 4] += gain_u * omega
    A[:, 3, 5] += gain_u * v
    A[:, 4, 3] -= gain_v * omega
    A[:, 4, 5] -= gain_v * u
    B = np.vstack([np.zeros((3, NUM_WHEELS)), dynamics.torque_map])
    return A, B


def linearize(trajectory: Trajectory, dynamics: MecanumDynamics, t: float,
              horizon: int, step: float) -> Linearization:
    """The reference x_r, u_r and the discrete error model A_j, B_j at t_j = t + j dt
    (module docstring)."""
    times = t + step * np.arange(horizon + 1)
    state, torque = reference_state(trajectory, dynamics, times)
    A_c, B_c = continuous_jacobians(state[:-1], dynamics)
    identity = np.eye(STATE_SIZE)
    half_step = identity + 0.5 * step * A_c
    A = identity + step * A_c @ half_step
    B = step * half_step @ B_c
    return Linearization(state, torque[:-1], A, B)


def body_frame_map(theta: float) -> np.ndarray:
    """S(theta) = blockdiag(Q(theta), I3): the state error with its position in the body
    frame (6 x 6)."""
    S = np.eye(STATE_SIZE)
    S[:3, :3] = rotation(theta)
    return S


def rest_terminal_weight(spec: Mpc, dynamics: MecanumDynamics) -> np.ndarray:
    """P0, the infinite-horizon cost-to-go of the discrete error model at rest at
    theta = 0 (the discrete algebraic Riccati equation); at heading theta it is
    S(theta)^T P0 S(theta)."""
    rest = linearize(PointReference(), dynamics, 0.0, 1, spec.prediction_step)
    return scipy.linalg.solve_discrete_are(rest.A[0], rest.B[0], spec.state_weight,
                                           spec.input_weight)


def state_error(state, reference_state) -> np.ndarray:
    """dx = x - x_r with the yaw error wrapped to (-pi, pi]."""
    error = np.asarray(state, dtype=float) - reference_state
    error[2] = wrap_angle(float(error[2]))
    return error


class MpcPlan(NamedTuple):
    """One step's solution.

    Attributes:
        torque: the predicted wheel torques u_r,j + du_j, shape (N, 4).
        state: the predicted states x_r,j + dx_j for j = 1..N, shape (N, 6).
        speed_excess: sigma_j, the slack of the wheel-speed bound, shape (N,).
        solved: whether the solver reported a solution.
        result: the solver's result code, by name.
    """

    torque: np.ndarray
    state: np.ndarray
    speed_excess: np.ndarray
    solved: bool
    result: str


class _MpcProgram:
    """What the QP and the NMPC share, built once as a Drake ``MathematicalProgram``: the
    moves (N x 4), the predicted states of steps 1..N (N x 6, errors or absolute states
    as the formulation has them) and the speed slacks sigma (N) as variables, the
    penalty rho sum sigma, sigma >= 0, a box on the moves, the wheel-speed rows
    (J+ nu_j - sigma_j, J+ nu_j + sigma_j) of each predicted state, and the solver.
    :meth:`solve` sets the program for one step (:meth:`update`, the formulation's) and
    solves it, warm-started from the last solution.

    Args:
        spec: the MPC's options.
        dynamics: the controller's model of the robot.
        trajectory: the reference it previews.
    """

    def __init__(self, spec: Mpc, dynamics: MecanumDynamics, trajectory: Trajectory):
        self.spec, self.dynamics, self.trajectory = spec, dynamics, trajectory
        n = spec.horizon
        prog = self.prog = MathematicalProgram()
        self.moves = prog.NewContinuousVariables(n, NUM_WHEELS, "u")
        self.states = prog.NewContinuousVariables(n, STATE_SIZE, "x")
        self.sigma = prog.NewContinuousVariables(n, "sigma")
        prog.AddLinearCost(spec.speed_penalty * np.ones(n), 0.0, self.sigma)
        prog.AddBoundingBoxConstraint(0.0, np.inf, self.sigma)
        self.torque_bounds = prog.AddBoundingBoxConstraint(
            -np.inf, np.inf, self.moves.ravel()).evaluator()
        pinv = dynamics.wheel_speed_map
        speed_rows = np.zeros((2 * NUM_WHEELS * n, STATE_SIZE * n + n))
        for j in range(n):
            for sign, block in ((-1.0, 0), (1.0, 1)):
                rows = slice((2 * j + block) * NUM_WHEELS, (2 * j + block + 1) * NUM_WHEELS)
                speed_rows[rows, STATE_SIZE * j + 3:STATE_SIZE * (j + 1)] = pinv
                speed_rows[rows, STATE_SIZE * n + j] = sign
        infinite = np.full(len(speed_rows), np.inf)
        self.speed_constraint = prog.AddLinearConstraint(
            scipy.sparse.csc_matrix(speed_rows), -infinite, infinite,
            np.concatenate([self.states.ravel(), self.sigma])).evaluator()
        self.rest_weight = rest_terminal_weight(spec, dynamics)
        self.solver = SOLVERS[spec.solver]()
        if not self.solver.available():
            raise ValueError(f"solver {spec.solver!r} is not available in this Drake build")
        self.options = SolverOptions()
        for name, value in SOLVER_OPTIONS.get(spec.solver, {}).items():
            self.options.SetOption(self.solver.id(), name, value)
        self.guess = None

    def variable_indices(self, variables) -> np.ndarray:
        """The positions of ``variables`` in the solution vector, in their shape."""
        return np.array(self.prog.FindDecisionVariableIndices(
            variables.ravel())).reshape(variables.shape)

    def set_speed_bounds(self, reference_speed) -> None:
        """The wheel-speed rows' bounds for predicted speeds J+ nu_j that add
        ``reference_speed`` (N x 4) to the rows' own."""
        rho_max = self.spec.max_wheel_speed
        infinite = np.full_like(reference_speed, np.inf)
        self.speed_constraint.set_bounds(
            np.stack([-infinite, -rho_max - reference_speed], axis=1).ravel(),
            np.stack([rho_max - reference_speed, infinite], axis=1).ravel())

    def terminal_weight(self, theta: float) -> np.ndarray:
        """P_N = S(theta)^T P0 S(theta) at the reference's heading at the horizon's end."""
        S = body_frame_map(theta)
        return S.T @ self.rest_weight @ S

    def update(self, t: float, state) -> Linearization:
        """Set the program for the measured ``state`` at time ``t``; return the reference
        and model along the horizon."""
        raise NotImplementedError

    def plan(self, solution, model: Linearization) -> tuple[np.ndarray, np.ndarray]:
        """``(torques, states)`` of the plan in ``solution``, absolute."""
        raise NotImplementedError

    def solve(self, t: float, state) -> MpcPlan:
        """Update the program for ``state`` at ``t`` and solve it."""
        model = self.update(t, state)
        result = self.solver.Solve(self.prog, self.guess, self.options)
        solved = result.is_success()
        solution = result.get_x_val()
        if solved:
            self.guess = solution
        torque, states = self.plan(solution, model)
        return MpcPlan(torque, states, solution[self._sigma_index], solved,
                       result.get_solution_result().name)


class LtvMpcProblem(_MpcProgram):
    """The QP of the module docstring over the moves du_j, the predicted errors dx_j and
    the slacks; :meth:`update` sets the dynamics' coefficients, the bounds and the
    terminal cost for one step."""

    def __init__(self, spec: Mpc, dynamics: MecanumDynamics, trajectory: Trajectory):
        super().__init__(spec, dynamics, trajectory)
        prog, n = self.prog, spec.horizon
        self.du, self.dx = self.moves, self.states
        W, R = spec.state_weight, spec.input_weight
        for j in range(n):
            prog.AddQuadraticCost(2.0 * R, np.zeros(NUM_WHEELS), self.du[j], is_convex=True)
        for j in range(n - 1):
            prog.AddQuadraticCost(2.0 * W, np.zeros(STATE_SIZE), self.dx[j], is_convex=True)
        self.terminal_cost = prog.AddQuadraticCost(
            2.0 * W, np.zeros(STATE_SIZE), self.dx[n - 1], is_convex=True).evaluator()
        # dx_(j+1) - A_j dx_j - B_j du_j = 0, one sparse block of rows over (du, dx) whose
        # pattern is fixed: I, then each -B_j, then each -A_j (j >= 1).
        self.dynamics_matrix, self._dynamics_order = _dynamics_pattern(n)
        self.dynamics_constraint = prog.AddLinearEqualityConstraint(
            self.dynamics_matrix, np.zeros(STATE_SIZE * n),
            np.concatenate([self.du.ravel(), self.dx.ravel()])).evaluator()
        self._identity_entries = np.ones(STATE_SIZE * n)
        self._du_index, self._dx_index = map(self.variable_indices, (self.du, self.dx))
        self._sigma_index = self.variable_indices(self.sigma)

    def update(self, t: float, state) -> Linearization:
        spec, n = self.spec, self.spec.horizon
        model = linearize(self.trajectory, self.dynamics, t, n, spec.prediction_step)
        entries = np.concatenate([self._identity_entries, -model.B.ravel(),
                                  -model.A[1:].ravel()])
        self.dynamics_matrix.data = entries[self._dynamics_order]
        rhs = np.zeros(STATE_SIZE * n)
        rhs[:STATE_SIZE] = model.A[0] @ state_error(state, model.state[0])
        self.dynamics_constraint.UpdateCoefficients(self.dynamics_matrix, rhs)
        tau_max = spec.max_wheel_torque
        reference_torque = model.torque.ravel()
        self.torque_bounds.set_bounds(-tau_max - reference_torque, tau_max - reference_torque)
        self.set_speed_bounds(model.state[1:, 3:] @ self.dynamics.wheel_speed_map.T)
        self.terminal_cost.UpdateCoefficients(2.0 * self.terminal_weight(model.state[-1, 2]),
                                              np.zeros(STATE_SIZE), is_convex=True)
        return model

    def plan(self, solution, model: Linearization):
        return (model.torque + solution[self._du_index],
                model.state[1:] + solution[self._dx_index])


class NonlinearMpcProblem(_MpcProgram):
    """The NMPC: the same costs and bounds on the robot's own model, a nonlinear program
    for IPOPT over the absolute states x_j and torques u_j.

    The dynamics are the explicit midpoint step of x' = F(x, u) (second order, as the
    QP's Taylor step), x_(j+1) = x_j + dt F(x_j + (dt/2) F(x_j, u_j), u_j), written as
    symbolic constraints once; x_0 is a variable that a box fixes at the measured state.
    The costs (x_j - x_r,j)^T W (x_j - x_r,j) and (u_j - u_r,j)^T R (u_j - u_r,j) are
    updated each step, with the reference's yaw unwound to lie within pi of the
    measured one; the torque and speed bounds are constant.
    """

    def __init__(self, spec: Mpc, dynamics: MecanumDynamics, trajectory: Trajectory):
        super().__init__(spec, dynamics, trajectory)
        prog, n, dt = self.prog, spec.horizon, spec.prediction_step
        self.initial = prog.NewContinuousVariables(STATE_SIZE, "x0")
        self.initial_bounds = prog.AddBoundingBoxConstraint(
            np.zeros(STATE_SIZE), np.zeros(STATE_SIZE), self.initial).evaluator()
        previous = self.initial
        # numpy's loops over symbolic (object) arrays leave stale floating-point flags
        with np.errstate(invalid="ignore"):
            for j in range(n):
                move = self.moves[j]
                midpoint = previous + 0.5 * dt * dynamics.state_rate(previous, move)
                residual = self.states[j] - previous - dt * dynamics.state_rate(midpoint, move)
                for component in residual:
                    prog.AddConstraint(component, 0.0, 0.0)
                previous = self.states[j]
        self.move_costs = [prog.AddQuadraticCost(
            2.0 * spec.input_weight, np.zeros(NUM_WHEELS), self.moves[j],
            is_convex=True).evaluator() for j in range(n)]
        self.state_costs = [prog.AddQuadraticCost(
            2.0 * spec.state_weight, np.zeros(STATE_SIZE), self.states[j],
            is_convex=True).evaluator() for j in range(n)]
        tau_max = spec.max_wheel_torque
        self.torque_bounds.set_bounds(np.full(NUM_WHEELS * n, -tau_max),
                                      np.full(NUM_WHEELS * n, tau_max))
        self.set_speed_bounds(np.zeros((n, NUM_WHEELS)))
        self._move_index, self._state_index = map(self.variable_indices,
                                                   (self.moves, self.states))
        self._initial_index = self.variable_indices(self.initial)
        self._sigma_index = self.variable_indices(self.sigma)

    def update(self, t: float, state) -> Linearization:
        spec, n = self.spec, self.spec.horizon
        model = linearize(self.trajectory, self.dynamics, t, n, spec.prediction_step)
        state = np.asarray(state, dtype=float)
        reference = model.state.copy()
        reference[:, 2] = state[2] - wrap_angle(state[2] - reference[:, 2])
        self.initial_bounds.set_bounds(state, state)
        for j in range(n):
            weight = (spec.state_weight if j < n - 1
                      else self.terminal_weight(reference[-1, 2]))
            self.state_costs[j].UpdateCoefficients(2.0 * weight, -2.0 * weight @ reference[j + 1],
                                                   is_convex=True)
            self.move_costs[j].UpdateCoefficients(
                2.0 * spec.input_weight, -2.0 * spec.input_weight @ model.torque[j],
                is_convex=True)
        if self.guess is None:   # start from the reference
            self.guess = np.zeros(self.prog.num_vars())
            self.guess[self._move_index] = model.torque
            self.guess[self._state_index] = reference[1:]
        self.guess[self._initial_index] = state
        return model

    def plan(self, solution, model: Linearization):
        return solution[self._move_index], solution[self._state_index]


def _dynamics_pattern(horizon: int):
    """The sparse matrix of the dynamics' rows (entries to be set) and the order that
    takes the entries of I, the -B_j and the -A_j (j >= 1), concatenated, to its data."""
    n, nu, nx = horizon, NUM_WHEELS, STATE_SIZE
    rows, cols = [np.arange(nx * n)], [nu * n + np.arange(nx * n)]
    block_rows, input_cols = np.meshgrid(np.arange(nx), np.arange(nu), indexing="ij")
    for j in range(n):
        rows.append((nx * j + block_rows).ravel())
        cols.append((nu * j + input_cols).ravel())
    block_rows, state_cols = np.meshgrid(np.arange(nx), np.arange(nx), indexing="ij")
    for j in range(1, n):
        rows.append((nx * j + block_rows).ravel())
        cols.append((nu * n + nx * (j - 1) + state_cols).ravel())
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    labels = np.arange(1.0, len(rows) + 1.0)
    matrix = scipy.sparse.csc_matrix((labels, (rows, cols)), shape=(nx * n, (nu + nx) * n))
    order = matrix.data.astype(int) - 1
    matrix.data = np.zeros(len(order))
    return matrix, order


class FailedStep(NamedTuple):
    """A step whose QP the solver did not solve: its time [s] and the solver's result."""

    time: float
    result: str


class MpcController(ControllerSystem):
    """The LTV-MPC of the module docstring, evaluated at each sample of the loop's hold.

    .. pydrake_system::

        name: MpcController
        input_ports:
        - state
        - eta_d
        - eta_d_dot
        - eta_d_ddot
        output_ports:
        - wheel_torque_command

    ``state`` is the plant's :class:`~fwmr_drake.drake.systems.plant.PlanarState`;
    ``wheel_torque_command`` is the first move of the plan [N m]. The reference over the
    horizon is the run's trajectory, previewed from the context time; the reference
    inputs (eta_d and its derivatives at t) are those of the controller interface, and
    the closed loop feeds them from the same trajectory.

    The command is a feedthrough of the state and the time, which the loop's hold
    samples once a period (:class:`~fwmr_drake.drake.controllers.base.ControllerSystem`
    times each evaluation: the update and the solve). The solver's warm start (the last
    solution), the last solved command and the records below live on the system, not
    in the context: they carry over from one sample to the next of a single run.

    Attributes:
        failed_steps: the :class:`FailedStep` of each step the solver did not solve; the
            controller held the last solved command through it (zero before the first).
        last_plan: the :class:`MpcPlan` of the last step.

    Args:
        spec: the MPC's options.
        params: the controller's model of the robot.
        trajectory: the reference the MPC previews.
    """

    def __init__(self, spec: Mpc, params: RobotParameters, trajectory: Trajectory):
        super().__init__()
        self.spec = spec
        problem = NonlinearMpcProblem if spec.solver == "ipopt" else LtvMpcProblem
        self.problem = problem(spec, MecanumDynamics(params), trajectory)
        self.failed_steps: list[FailedStep] = []
        self.last_plan: MpcPlan | None = None
        self._last_command = np.zeros(NUM_WHEELS)

    def wheel_torques(self, context, state, *reference) -> np.ndarray:
        """The first move of the plan solved at the state and the context time, clipped
        to the torque bound (which an ADMM solution meets to its tolerance only)."""
        plan = self.last_plan = self.problem.solve(context.get_time(), state)
        if plan.solved and np.all(np.isfinite(plan.torque[0])):
            bound = self.spec.max_wheel_torque
            self._last_command = np.clip(plan.torque[0], -bound, bound)
        else:
            self.failed_steps.append(FailedStep(context.get_time(), plan.result))
        return self._last_command.copy()


def make(spec: Mpc, config: SimulationConfig) -> MpcController:
    """The controller of ``spec`` for the run ``config``: its model robot and its
    reference."""
    return MpcController(spec, config.model_robot, config.trajectory)


register(Mpc, make)
