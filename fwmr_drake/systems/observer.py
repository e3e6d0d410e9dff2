"""DisturbanceObserver: the speed-gated disturbance observer of :mod:`fwmr_drake.observer`
as a sampled LeafSystem."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from fwmr_drake.model import MecanumDynamics, RobotParameters
from fwmr_drake.observer import DisturbanceFilter, ObserverOptions
from fwmr_drake.validation import NonFiniteSignal


class DisturbanceObserver(LeafSystem):
    """Estimates the lumped disturbance d of nu' = f(nu) + tau_bar + d once per sample.

    .. pydrake_system::

        name: DisturbanceObserver
        input_ports:
        - state
        - tau_bar
        output_ports:
        - d_hat

    ``state`` is the plant's ``(x, y, theta, u, v, omega)``, of which the observer reads
    nu; ``tau_bar`` is the controller's command held over the last sample. In the closed
    loop of :func:`fwmr_drake.diagrams.build_closed_loop` it is B times the output of the
    zero-order hold before the motors (a ``MatrixGain``), B the model's torque map: the
    wheel torques tau = J^T M_q tau_bar are the minimum-norm solution of B tau = tau_bar,
    so the one hold holds both. ``d_hat`` is the estimate [m/s^2, m/s^2, rad/s^2] that the
    controller subtracts from its nominal tau_bar (eq. ``actual controller``).

    The discrete state holds the last sample: ``(nu_{k-1}, d_hat_{k-1}, t_{k-1})``,
    updated every ``period`` seconds from t = 0, as the controller is sampled. The
    output is the update of :meth:`DisturbanceFilter.update` over the time since the
    last sample, with the inputs' current values. At a sample instant t_k it is d_hat_k
    (the controller samples its law at the same instant, so the estimate enters the
    command without a sample's delay), and at t_{k-1} itself it is d_hat_{k-1}. Neither
    input reaches ``d_hat`` through an algebraic loop: the plant's state and the
    hold's output do not depend on their inputs.

    Args:
        params: the controller's model of the robot, whose drift the estimate removes.
        period: the controller's sampling period h [s], > 0.
        options: T_f, s_c and d_max (:class:`fwmr_drake.observer.ObserverOptions`).
    """

    def __init__(self, params: RobotParameters | None = None, period: float = 0.01,
                 options: ObserverOptions | None = None):
        super().__init__()
        self.filter = DisturbanceFilter(MecanumDynamics(params or RobotParameters()),
                                        period, options or ObserverOptions())
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self.tau_bar_input = self.DeclareVectorInputPort("tau_bar", 3)
        self._memory = self.DeclareDiscreteState(7)   # nu_{k-1}, d_hat_{k-1}, t_{k-1}
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(self.filter.period, 0.0, self._sample)
        self.d_hat_output = self.DeclareVectorOutputPort(
            "d_hat", 3, self._calc_d_hat,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket(),
                                   self.state_input.ticket(), self.tau_bar_input.ticket()})

    def _calc_d_hat(self, context, output: BasicVector) -> None:
        memory = context.get_discrete_state(self._memory).get_value().tolist()
        nu = self.state_input.Eval(context)[3:].tolist()
        time = context.get_time()
        tau_bar = self.tau_bar_input.Eval(context).tolist()
        d_hat = self.filter.update_components(memory[3:6], memory[:3], nu, tau_bar,
                                              time - memory[6])
        # A non-finite nu shows in d_hat; tau_bar is checked too, as the clip of d_hat
        # would hide an infinite one.
        if not math.isfinite(sum(d_hat) + sum(tau_bar)):
            raise NonFiniteSignal(f"DisturbanceObserver: non-finite estimate or tau_bar at "
                                  f"t = {time}: nu {nu}, tau_bar {tau_bar}")
        output.SetFromVector(d_hat)

    def _initialize(self, context, discrete_state) -> None:
        nu = self.state_input.Eval(context)[3:]
        discrete_state.get_mutable_vector().SetFromVector(
            np.concatenate([nu, np.zeros(3), [context.get_time()]]))

    def _sample(self, context, discrete_state) -> None:
        memory = discrete_state.get_mutable_value()
        memory[:3] = self.state_input.Eval(context)[3:]
        memory[3:6] = self.d_hat_output.Eval(context)
        memory[6] = context.get_time()
