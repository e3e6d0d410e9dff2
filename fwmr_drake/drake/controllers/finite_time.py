"""The paper's finite-time backstepping law as a controller: its system,
:class:`FiniteTimeController`, and its registry entry. Its spec,
:class:`~fwmr_drake.core.config.FiniteTimeBackstepping`, lives in the core, since it is
every run's default."""

from __future__ import annotations

import numpy as np

from fwmr_drake.core.config import FiniteTimeBackstepping, SimulationConfig
from fwmr_drake.core.control_law import (EXPLICIT, PREDICTIONS, ControlGains,
                                         Discretization, control, predicted_control)
from fwmr_drake.core.model import NUM_WHEELS, MecanumDynamics, RobotParameters
from fwmr_drake.core.validation import (require_choice, require_instance,
                                        require_non_negative)
from fwmr_drake.drake.controllers.base import ControllerSystem
from fwmr_drake.drake.controllers.registry import register
from fwmr_drake.drake.systems.plant import PlanarState


class FiniteTimeController(ControllerSystem):
    """The finite-time backstepping law of :func:`fwmr_drake.core.control_law.control`.

    .. pydrake_system::

        name: FiniteTimeController
        input_ports:
        - state
        - eta_d
        - eta_d_dot
        - eta_d_ddot
        - d_hat (optional)
        - held_command (half-step prediction only)
        output_ports:
        - wheel_torque_command

    ``state`` is the plant's :class:`~fwmr_drake.drake.systems.plant.PlanarState`
    ``(x, y, theta, u, v, omega)`` (as measured); the reference inputs are eta_d and its
    first two derivatives (3 each). The commanded body acceleration tau_bar is the
    paper's law (eqs. ``virtualc``, ``tdpsi``, ``actual controller``)

        e = eta - eta_d,   Psi = Q (eta_d' - K_eta sig(e)),   z2 = nu - Psi,
        tau_bar = -Q e - f(nu) + Psi' - K_z sig(z2),

    with sig(x) = x ||x||^(alpha - 1) and f the model's drift, and
    ``wheel_torque_command`` is tau = J^T M_q tau_bar [N m] (4 wheels), the
    minimum-norm wheel torques with B tau = tau_bar (the paper's tau_bar = J M^-1 tau, B
    the model's torque map, which gives the closed loop's logged tau_bar back). When
    ``d_hat``, a disturbance estimate of the
    :class:`~fwmr_drake.drake.systems.observer.DisturbanceObserver`
    [m/s^2, m/s^2, rad/s^2], is connected, the law cancels it too:
    tau_bar = tau_bar_nominal - d_hat (the ``d_hat`` argument of
    :func:`~fwmr_drake.core.control_law.control`); unconnected, the law is the paper's.

    The law is evaluated continuously, a feedthrough of every input
    (:class:`~fwmr_drake.drake.controllers.base.ControllerSystem`, which times it). A
    sampled controller puts Drake's ``ZeroOrderHold`` after the wheel torques, as
    :func:`fwmr_drake.drake.diagrams.build_closed_loop` does for a period > 0. A
    non-finite command raises :class:`~fwmr_drake.core.validation.NonFiniteSignal`.

    For a sampled controller (``period > 0``) the law can be discretized implicitly
    (``discretization``: the resolvent s_lambda replaces K sig in both layers) and
    evaluated half a period ahead (``prediction="half-step"``,
    :func:`fwmr_drake.core.control_law.predicted_control`): then the reference inputs
    must carry eta_d(t + period/2) and its derivatives, and ``held_command`` the hold's
    output, the wheel torques held over the last period. Continuous control
    (``period = 0``) ignores both options and evaluates the paper's explicit law: the
    implicit form is a discretization for a hold, and with no hold there is nothing to
    predict.

    Args:
        gains: alpha, K_eta and K_z (alpha = 1 is the asymptotic controller).
        params: the controller's model of the robot, whose drift it cancels.
        discretization: explicit (the paper's law, default) or implicit.
        prediction: ``none`` or ``half-step``.
        period: the sampling period of the hold that follows [s], >= 0.
    """

    def __init__(self, gains: ControlGains | None = None,
                 params: RobotParameters | None = None,
                 discretization: Discretization = EXPLICIT, prediction: str = "none",
                 period: float = 0.0):
        super().__init__()
        self.gains = require_instance("gains", gains, ControlGains, allow_none=True) \
            or ControlGains()
        self.dynamics = MecanumDynamics(params or RobotParameters())
        require_instance("discretization", discretization, Discretization)
        require_choice("prediction", prediction, PREDICTIONS)
        self.period = require_non_negative("period", period)
        sampled = self.period > 0.0
        self.discretization = discretization if sampled else EXPLICIT
        self.prediction = prediction if sampled else "none"
        self.d_hat_input = self.DeclareVectorInputPort("d_hat", 3)
        self.held_command_input = (
            self.DeclareVectorInputPort("held_command", NUM_WHEELS)
            if self.prediction == "half-step" else None)

    def wheel_torques(self, context, state, *reference) -> np.ndarray:
        """The law at the inputs: tau = J^T M_q tau_bar."""
        d_hat = (self.d_hat_input.Eval(context) if self.d_hat_input.HasValue(context)
                 else None)
        if self.held_command_input is None:
            measured = PlanarState(state)
            return control(measured.eta, measured.nu, *reference, self.gains,
                           self.dynamics, self.discretization, d_hat).wheel_torque
        if d_hat is not None:
            raise ValueError("FiniteTimeController: a connected d_hat does not combine "
                             "with prediction 'half-step' (the prediction integrates the "
                             "model, which does not hold the estimate)")
        return predicted_control(state, self.held_command_input.Eval(context), reference,
                                 self.gains, self.dynamics, self.discretization,
                                 self.period / 2).wheel_torque


def make_finite_time(spec: FiniteTimeBackstepping,
                     config: SimulationConfig) -> FiniteTimeController:
    """The law with the run's gains and controller model, and the spec's options."""
    return FiniteTimeController(config.gains, config.model_robot,
                                config.error_discretization, spec.prediction, config.period)


register(FiniteTimeBackstepping, make_finite_time)
