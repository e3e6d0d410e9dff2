"""FiniteTimeController: the backstepping law as a sampled or continuous LeafSystem."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import LeafSystem, ValueProducer

from fwmr_drake.control_law import ControlGains, control
from fwmr_drake.model import MecanumDynamics, RobotParameters
from fwmr_drake.validation import require_non_negative

DEFAULT_PERIOD = 0.01


class FiniteTimeController(LeafSystem):
    """The finite-time backstepping law of :func:`fwmr_drake.control_law.control`.

    .. pydrake_system::

        name: FiniteTimeController
        input_ports:
        - state
        - eta_d
        - eta_d_dot
        - eta_d_ddot
        output_ports:
        - tau_bar
        - wheel_torque_command

    ``state`` is the plant's ``(x, y, theta, u, v, omega)``; the reference inputs are
    eta_d and its first two derivatives (3 each). ``tau_bar`` is the commanded body
    acceleration (eq. ``actual controller``) and ``wheel_torque_command`` is
    tau = J^T M_q tau_bar [N m] (4).

    With ``period > 0`` (default 0.01 s, the paper's sampling time) the law is sampled
    at t = 0, period, 2 period, ... and held (zero-order hold): the outputs read the
    discrete state and do not depend on the inputs. With ``period = 0`` the law is
    evaluated continuously, and both outputs share one cache entry.

    Args:
        gains: alpha, K_eta and K_z (alpha = 1 is the asymptotic controller).
        params: the controller's model of the robot, whose drift it cancels.
        period: the sampling period [s], >= 0.
    """

    def __init__(self, gains: ControlGains | None = None,
                 params: RobotParameters | None = None, period: float = DEFAULT_PERIOD):
        super().__init__()
        self.gains = gains or ControlGains()
        self.dynamics = MecanumDynamics(params or RobotParameters())
        self.period = require_non_negative("period", period)
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self.reference_inputs = [self.DeclareVectorInputPort(name, 3)
                                 for name in ("eta_d", "eta_d_dot", "eta_d_ddot")]
        if self.period > 0.0:
            held = self.DeclareDiscreteState(7)
            self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._sample)
            self.DeclareInitializationDiscreteUpdateEvent(self._sample)
            self._command = lambda context: context.get_discrete_state(held).value()
            prerequisites = {self.xd_ticket()}
        else:
            cache = self.DeclareCacheEntry(
                "law", ValueProducer(allocate=Value[object]().Clone,
                                     calc=self._calc_cached_law),
                {self.all_input_ports_ticket()})
            self._command = lambda context: cache.Eval(context)
            prerequisites = {self.all_input_ports_ticket()}
        self.DeclareVectorOutputPort(
            "tau_bar", 3, lambda context, out: out.SetFromVector(self._command(context)[:3]),
            prerequisites_of_calc=prerequisites)
        self.DeclareVectorOutputPort(
            "wheel_torque_command", 4,
            lambda context, out: out.SetFromVector(self._command(context)[3:]),
            prerequisites_of_calc=prerequisites)

    def _evaluate_law(self, context) -> np.ndarray:
        state = self.state_input.Eval(context)
        eta_d, eta_d_dot, eta_d_ddot = (port.Eval(context) for port in self.reference_inputs)
        law = control(state[:3], state[3:], eta_d, eta_d_dot, eta_d_ddot,
                      self.gains, self.dynamics)
        command = np.concatenate([law.tau_bar, law.wheel_torque])
        if not np.all(np.isfinite(command)):
            raise RuntimeError(
                f"FiniteTimeController: non-finite command at t = {context.get_time()} "
                f"from state {state.tolist()}")
        return command

    def _sample(self, context, discrete_state):
        discrete_state.get_mutable_vector().SetFromVector(self._evaluate_law(context))

    def _calc_cached_law(self, context, value):
        value.set_value(self._evaluate_law(context))
