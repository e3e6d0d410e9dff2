"""FiniteTimeController: the backstepping law as a feedthrough LeafSystem."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from fwmr_drake.core.control_law import (EXPLICIT, PREDICTIONS, ControlGains,
                                         Discretization, control, predicted_control)
from fwmr_drake.core.model import NUM_WHEELS, MecanumDynamics, RobotParameters
from fwmr_drake.core.validation import (NonFiniteSignal, require_choice, require_instance,
                                        require_non_negative)
from fwmr_drake.drake.systems.plant import PlanarState


class FiniteTimeController(LeafSystem):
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
        - tau_bar
        - wheel_torque_command
        - command

    ``state`` is the plant's :class:`~fwmr_drake.drake.systems.plant.PlanarState`
    ``(x, y, theta, u, v, omega)`` (as measured); the reference inputs are eta_d and its
    first two derivatives (3 each). ``tau_bar`` is the commanded body acceleration, the
    paper's law (eqs. ``virtualc``, ``tdpsi``, ``actual controller``)

        e = eta - eta_d,   Psi = Q (eta_d' - K_eta sig(e)),   z2 = nu - Psi,
        tau_bar = -Q e - f(nu) + Psi' - K_z sig(z2),

    with sig(x) = x ||x||^(alpha - 1) and f the model's drift, and
    ``wheel_torque_command`` is tau = J^T M_q tau_bar [N m] (4 wheels), the
    minimum-norm wheel torques with B tau = tau_bar (the paper's tau_bar = J M^-1 tau, B
    the model's torque map). ``command`` is the two together, tau_bar then the wheel
    torques (7): what the closed loop takes and logs, both in one Python call a sample.
    When ``d_hat``, a disturbance estimate of the
    :class:`~fwmr_drake.drake.systems.observer.DisturbanceObserver`
    [m/s^2, m/s^2, rad/s^2], is connected, the law cancels it too:
    tau_bar = tau_bar_nominal - d_hat (the ``d_hat`` argument of
    :func:`~fwmr_drake.core.control_law.control`); unconnected, the law is the paper's.

    The law is evaluated continuously: the outputs depend on every input and share one
    cache entry. A sampled controller puts Drake's ``ZeroOrderHold`` after the wheel
    torques, as :func:`fwmr_drake.drake.diagrams.build_closed_loop` does for a
    period > 0. A non-finite command raises
    :class:`~fwmr_drake.core.validation.NonFiniteSignal`.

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
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self.reference_inputs = [self.DeclareVectorInputPort(name, 3)
                                 for name in ("eta_d", "eta_d_dot", "eta_d_ddot")]
        self.d_hat_input = self.DeclareVectorInputPort("d_hat", 3)
        self.held_command_input = (
            self.DeclareVectorInputPort("held_command", NUM_WHEELS)
            if self.prediction == "half-step" else None)
        self._command = self.DeclareCacheEntry(
            "command", ValueProducer(allocate=Value[object]().Clone,
                                     calc=self._calc_command),
            {self.all_input_ports_ticket()})
        prerequisites = {self._command.ticket()}
        self.DeclareVectorOutputPort("tau_bar", 3, self._calc_tau_bar,
                                     prerequisites_of_calc=prerequisites)
        self.DeclareVectorOutputPort("wheel_torque_command", NUM_WHEELS,
                                     self._calc_wheel_torque_command,
                                     prerequisites_of_calc=prerequisites)
        self.DeclareVectorOutputPort("command", 3 + NUM_WHEELS, self._calc_both,
                                     prerequisites_of_calc=prerequisites)

    def _calc_command(self, context, value):
        """The law at the inputs, as one vector (tau_bar, wheel torques)."""
        state = self.state_input.Eval(context)
        reference = [port.Eval(context) for port in self.reference_inputs]
        d_hat = (self.d_hat_input.Eval(context) if self.d_hat_input.HasValue(context)
                 else None)
        if self.held_command_input is None:
            measured = PlanarState(state)
            law = control(measured.eta, measured.nu, *reference, self.gains, self.dynamics,
                          self.discretization, d_hat)
        elif d_hat is not None:
            raise ValueError("FiniteTimeController: a connected d_hat does not combine "
                             "with prediction 'half-step' (the prediction integrates the "
                             "model, which does not hold the estimate)")
        else:
            law = predicted_control(state, self.held_command_input.Eval(context), reference,
                                    self.gains, self.dynamics, self.discretization,
                                    self.period / 2)
        command = np.concatenate((law.tau_bar, law.wheel_torque))
        # A sum of the values is finite exactly when they all are (barring overflow),
        # and is much cheaper than numpy's test on so few.
        if not math.isfinite(sum(command.tolist())):
            raise NonFiniteSignal(
                f"FiniteTimeController: non-finite command at t = {context.get_time()} "
                f"from state {state.tolist()}")
        value.set_value(command)

    def _calc_tau_bar(self, context, output: BasicVector):
        output.SetFromVector(self._command.Eval(context)[:3])

    def _calc_wheel_torque_command(self, context, output: BasicVector):
        output.SetFromVector(self._command.Eval(context)[3:])

    def _calc_both(self, context, output: BasicVector):
        output.SetFromVector(self._command.Eval(context))
