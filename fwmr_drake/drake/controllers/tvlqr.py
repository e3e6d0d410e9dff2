"""TVLQR along the reference: Drake's ``FiniteHorizonLinearQuadraticRegulator`` on the
plant model linearized about the reference trajectory. The spec :class:`Tvlqr`, its
system :class:`TvlqrController` and its registry entry.

The nominal trajectory is the reference itself: x0(t) = (eta_d, Q(theta_d) eta_d') and
the feed-forward torques u0(t) = J^T M_q tau_bar_0 of the inverse dynamics
tau_bar_0 = Q eta_d'' + Q' Q^T nu_0 - f(nu_0)
(:func:`fwmr_drake.core.model.inverse_dynamics`), so that x0 is a solution of the model
under u0. Drake linearizes the controller's model (its equations in symbols,
:func:`symbolic_model`) about (x0, u0) by automatic differentiation, dx' = A(t) dx + B(t) du, and integrates the differential Riccati
equation backward from S(t_f) = Q_f over the run, for

    min  dx(t_f)' Q_f dx(t_f) + int dx' Q dx + du' R du dt,

which gives du = -K(t) dx - k0(t). The law is u = u0(t) - K(t) (x - x0(t)) - k0(t), with
the yaw of x - x0 wrapped; after the horizon it holds the gains of its end.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pydrake.systems.controllers import (FiniteHorizonLinearQuadraticRegulator,
                                         FiniteHorizonLinearQuadraticRegulatorOptions,
                                         FiniteHorizonLinearQuadraticRegulatorResult)
from pydrake.symbolic import MakeVectorContinuousVariable
from pydrake.systems.primitives import SymbolicVectorSystem
from pydrake.trajectories import PiecewisePolynomial

from fwmr_drake.core.config import DEFAULT_PERIOD, ControllerSpec, SimulationConfig
from fwmr_drake.core.control_law import wrap_angle
from fwmr_drake.core.model import MecanumDynamics, RobotParameters, inverse_dynamics, to_body
from fwmr_drake.core.trajectories import Trajectory
from fwmr_drake.core.validation import require_positive, require_vector
from fwmr_drake.drake.controllers.base import ControllerSystem
from fwmr_drake.drake.controllers.registry import register

#: the pose weight of the defaults [1/m^2]: the grid value of
#: :func:`fwmr_drake.studies.tuning.tune` (the ``tuning`` study) whose Case 1 settling
#: time to 1e-3 is closest to the finite-time law's
TUNED_POSE_WEIGHT = 10.0


@dataclass(frozen=True)
class Tvlqr(ControllerSpec):
    """TVLQR along the reference (module docstring), with Q = diag(pose_weight,
    velocity_weight) (each 3), R = torque_weight I (4) and Q_f = Q.

    The default pose weight, :data:`TUNED_POSE_WEIGHT`, is the value of a one-parameter
    grid whose Case 1 settling time to 1e-3 best matches the finite-time law's
    (``python run.py study tuning`` reruns the procedure, and its finding checks the
    default).

    Attributes:
        pose_weight: the weights of the pose error (x, y, theta), > 0.
        velocity_weight: the weights of the body-velocity error (u, v, omega), > 0.
        torque_weight: the weight of each wheel torque's deviation, > 0 [1/(N m)^2].
        knot_period: the spacing of the nominal trajectory's knots [s], > 0; 0 takes
            the run's period (or the default period for continuous control).
    """

    name: ClassVar[str] = "tvlqr"

    pose_weight: tuple[float, float, float] = (TUNED_POSE_WEIGHT,) * 3
    velocity_weight: tuple[float, float, float] = (1.0, 1.0, 1.0)
    torque_weight: float = 1.0
    knot_period: float = 0.0

    def __post_init__(self) -> None:
        for name in ("pose_weight", "velocity_weight"):
            value = require_vector(name, getattr(self, name), 3)
            if not all(x > 0.0 for x in value):
                raise ValueError(f"{name} must be 3 weights > 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "torque_weight",
                           require_positive("torque_weight", self.torque_weight))
        if not self.knot_period >= 0.0:
            raise ValueError(f"knot_period must be >= 0, got {self.knot_period!r}")

    @property
    def state_cost(self) -> np.ndarray:
        """Q (6 x 6)."""
        return np.diag(self.pose_weight + self.velocity_weight)

    @property
    def torque_cost(self) -> np.ndarray:
        """R (4 x 4)."""
        return self.torque_weight * np.eye(4)


def nominal_trajectory(trajectory: Trajectory, dynamics: MecanumDynamics,
                       times: np.ndarray) -> tuple[PiecewisePolynomial, PiecewisePolynomial]:
    """x0(t) = (eta_d, Q eta_d') and u0(t), the inverse dynamics' wheel torques, as cubic
    (x0, with its derivative) and first-order-hold (u0) trajectories on ``times``."""
    eta_d, eta_d_dot, eta_d_ddot = (np.atleast_2d(v) for v in trajectory.evaluate(times))
    theta = eta_d[:, 2]
    nu = to_body(theta, eta_d_dot)
    tau_bar = np.array([inverse_dynamics(dynamics, th, n, a)
                        for th, n, a in zip(theta, nu, eta_d_ddot)])
    torque = np.array([dynamics.wheel_torques(t) for t in tau_bar])
    state = np.hstack([eta_d, nu])
    # nu' along x0 is the model's under u0: f(nu) + B u0 = tau_bar + f(nu)
    state_rate = np.hstack([eta_d_dot, tau_bar + dynamics.drift(nu)])
    x0 = PiecewisePolynomial.CubicHermite(times, state.T, state_rate.T)
    u0 = PiecewisePolynomial.FirstOrderHold(times, torque.T)
    return x0, u0


def symbolic_model(dynamics: MecanumDynamics) -> SymbolicVectorSystem:
    """The model x' = (Q^T nu, f(nu) + B tau) as a ``SymbolicVectorSystem``: the
    equations of :meth:`MecanumDynamics.state_rate` written once in symbols, which
    Drake differentiates in C++ at every step of the Riccati equation."""
    state = MakeVectorContinuousVariable(6, "x")
    torque = MakeVectorContinuousVariable(4, "tau")
    # numpy's loops over objects report the CPU's floating-point flags afterwards,
    # which symbols never raise: any flag there is stale, left by earlier float code.
    with np.errstate(invalid="ignore"):
        rate = dynamics.state_rate(state, torque)
    return SymbolicVectorSystem(state=state, input=torque, dynamics=rate)


def solve_tvlqr(spec: Tvlqr, params: RobotParameters, trajectory: Trajectory,
                duration: float, knot_period: float
                ) -> FiniteHorizonLinearQuadraticRegulatorResult:
    """Drake's finite-horizon LQR of the model about the reference over [0, duration]."""
    dynamics = MecanumDynamics(params)
    model = symbolic_model(dynamics)
    times = np.linspace(0.0, duration, max(2, int(np.ceil(duration / knot_period)) + 1))
    options = FiniteHorizonLinearQuadraticRegulatorOptions()
    options.x0, options.u0 = nominal_trajectory(trajectory, dynamics, times)
    options.Qf = spec.state_cost
    return FiniteHorizonLinearQuadraticRegulator(model, model.CreateDefaultContext(), 0.0,
                                                 duration, spec.state_cost,
                                                 spec.torque_cost, options)


class TvlqrController(ControllerSystem):
    """The TVLQR law of the module docstring.

    .. pydrake_system::

        name: TvlqrController
        input_ports:
        - state
        - eta_d
        - eta_d_dot
        - eta_d_ddot
        output_ports:
        - wheel_torque_command

    The reference inputs are not read: the nominal trajectory is built in, from the
    same reference.

    Args:
        regulator: Drake's ``FiniteHorizonLinearQuadraticRegulatorResult``.
    """

    def __init__(self, regulator: FiniteHorizonLinearQuadraticRegulatorResult):
        super().__init__()
        self.regulator = regulator
        self.end_time = regulator.K.end_time()

    def wheel_torques(self, context, state, eta_d, eta_d_dot, eta_d_ddot) -> np.ndarray:
        t = min(context.get_time(), self.end_time)
        regulator = self.regulator
        deviation = state - regulator.x0.value(t)[:, 0]
        deviation[2] = wrap_angle(float(deviation[2]))
        return (regulator.u0.value(t)[:, 0] - regulator.K.value(t) @ deviation
                - regulator.k0.value(t)[:, 0])


def make_tvlqr(spec: Tvlqr, config: SimulationConfig) -> TvlqrController:
    knots = spec.knot_period or config.period or DEFAULT_PERIOD
    return TvlqrController(solve_tvlqr(spec, config.model_robot, config.trajectory,
                                       config.duration, knots))


register(Tvlqr, make_tvlqr)
