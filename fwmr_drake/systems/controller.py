"""FiniteTimeController: the backstepping law as a feedthrough LeafSystem."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from fwmr_drake.control_law import ControlGains, control
from fwmr_drake.model import NUM_WHEELS, MecanumDynamics, RobotParameters
from fwmr_drake.observer import compensate


class FiniteTimeController(LeafSystem):
    """The finite-time backstepping law of :func:`fwmr_drake.control_law.control`.

    .. pydrake_system::

        name: FiniteTimeController
        input_ports:
        - state
        - eta_d
        - eta_d_dot
        - eta_d_ddot
        - d_hat (optional)
        output_ports:
        - tau_bar
        - wheel_torque_command

    ``state`` is the plant's ``(x, y, theta, u, v, omega)``; the reference inputs are
    eta_d and its first two derivatives (3 each). ``tau_bar`` is the commanded body
    acceleration (eq. ``actual controller``) and ``wheel_torque_command`` is
    tau = J^T M_q tau_bar [N m] (4). When ``d_hat``, a disturbance estimate of the
    :class:`~fwmr_drake.systems.observer.DisturbanceObserver` [m/s^2, m/s^2, rad/s^2],
    is connected, the law cancels it: tau_bar = tau_bar_nominal - d_hat
    (:func:`fwmr_drake.observer.compensate`); unconnected, the law is the paper's.

    The law is evaluated continuously: both outputs depend on every input and share one
    cache entry. A sampled controller puts Drake's ``ZeroOrderHold`` after
    ``wheel_torque_command``, as :func:`fwmr_drake.diagrams.build_closed_loop` does for a
    period > 0. A non-finite command raises ``RuntimeError``.

    Args:
        gains: alpha, K_eta and K_z (alpha = 1 is the asymptotic controller).
        params: the controller's model of the robot, whose drift it cancels.
    """

    def __init__(self, gains: ControlGains | None = None,
                 params: RobotParameters | None = None):
        super().__init__()
        self.gains = gains or ControlGains()
        self.dynamics = MecanumDynamics(params or RobotParameters())
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self.reference_inputs = [self.DeclareVectorInputPort(name, 3)
                                 for name in ("eta_d", "eta_d_dot", "eta_d_ddot")]
        self.d_hat_input = self.DeclareVectorInputPort("d_hat", 3)
        self._law = self.DeclareCacheEntry(
            "law", ValueProducer(allocate=Value[object]().Clone, calc=self._calc_law),
            {self.all_input_ports_ticket()})
        prerequisites = {self._law.ticket()}
        self.DeclareVectorOutputPort("tau_bar", 3, self._calc_tau_bar,
                                     prerequisites_of_calc=prerequisites)
        self.DeclareVectorOutputPort("wheel_torque_command", NUM_WHEELS,
                                     self._calc_wheel_torque_command,
                                     prerequisites_of_calc=prerequisites)

    def _calc_law(self, context, value):
        """The law at the inputs, as one vector (tau_bar, wheel_torque_command)."""
        state = self.state_input.Eval(context)
        eta_d, eta_d_dot, eta_d_ddot = (port.Eval(context) for port in self.reference_inputs)
        law = control(state[:3], state[3:], eta_d, eta_d_dot, eta_d_ddot,
                      self.gains, self.dynamics)
        tau_bar, wheel_torque = law.tau_bar, law.wheel_torque
        if self.d_hat_input.HasValue(context):
            tau_bar, wheel_torque = compensate(tau_bar, self.d_hat_input.Eval(context),
                                               self.dynamics)
        command = np.concatenate([tau_bar, wheel_torque])
        if not np.all(np.isfinite(command)):
            raise RuntimeError(
                f"FiniteTimeController: non-finite command at t = {context.get_time()} "
                f"from state {state.tolist()}")
        value.set_value(command)

    def _calc_tau_bar(self, context, output: BasicVector):
        output.SetFromVector(self._law.Eval(context)[:3])

    def _calc_wheel_torque_command(self, context, output: BasicVector):
        output.SetFromVector(self._law.Eval(context)[3:])
