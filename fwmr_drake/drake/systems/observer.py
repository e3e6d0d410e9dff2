"""DisturbanceObserver: the speed-gated disturbance observer of
:mod:`fwmr_drake.core.observer` as a LeafSystem with its own sampled memory."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector, LeafSystem

from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.core.observer import DisturbanceFilter, ObserverOptions
from fwmr_drake.core.validation import NonFiniteSignal
from fwmr_drake.drake.systems.plant import PlanarState


class ObserverMemory(namedview("ObserverMemory", (
        "u", "v", "omega", "d_hat_u", "d_hat_v", "d_hat_omega", "sampled"))):
    """A named view of the observer's discrete state, what it keeps of the last sample
    t_(k-1): the velocity nu_(k-1) = (u, v, omega), the estimate d_hat_(k-1) and
    ``sampled``, 1 once a sample has been taken (0 before the first)."""

    nu = property(lambda self: self._value[:3], doc="nu_(k-1).")
    d_hat = property(lambda self: self._value[3:6], doc="d_hat_(k-1).")

    @staticmethod
    def of_sample(nu, d_hat) -> np.ndarray:
        """The memory of a sample with velocity ``nu`` and estimate ``d_hat``."""
        return np.concatenate((nu, d_hat, (1.0,)))


class DisturbanceObserver(LeafSystem):
    """Estimates the lumped disturbance d of nu' = f(nu) + tau_bar + d once per sample.

    .. pydrake_system::

        name: DisturbanceObserver
        input_ports:
        - state
        - tau_bar
        output_ports:
        - d_hat

    ``state`` is the plant's :class:`~fwmr_drake.drake.systems.plant.PlanarState`, of
    which the observer reads nu; ``tau_bar`` is the controller's command held over the
    last sample. In the closed loop of :func:`fwmr_drake.drake.diagrams.build_closed_loop`
    it is B times the output of the zero-order hold before the motors (a
    ``MatrixGain``), B the model's torque map: the wheel torques tau = J^T M_q tau_bar
    are the minimum-norm solution of B tau = tau_bar, so the one hold holds both.
    ``d_hat`` is the estimate [m/s^2, m/s^2, rad/s^2] that the controller subtracts from
    its nominal tau_bar.

    The discrete state is the :class:`ObserverMemory` of the last sample, zero at
    first. ``d_hat`` is the filter's step (:meth:`DisturbanceFilter.update`) from the
    memory to the present inputs,

        d_hat = clip(d_hat_(k-1) + gamma (d_raw - d_hat_(k-1)), -d_max, d_max),
        d_raw = (nu - nu_(k-1)) / h - (f(nu) + f(nu_(k-1))) / 2 - tau_bar,
        gamma = (h / T_f) / (1 + (s / s_c)^2),   s = r max_i |(J+ nu)_i|,

    and 0 before the first sample. A periodic update at t_k = k h, the controller's
    sampling instants, stores nu_k and d_hat_k, the output at t_k. At t_k the hold
    before the motors samples the law with that same output (the updates at one instant
    all read the state before any of them), so d_hat_k enters the command u_k without a
    sample's delay. ``d_hat`` depends on both inputs (direct feedthrough), but no loop
    closes through them: the plant's state and the motors' hold do not depend on their
    inputs. A non-finite input raises :class:`~fwmr_drake.core.validation.NonFiniteSignal`.

    Args:
        params: the controller's model of the robot, whose drift the estimate removes.
        period: the controller's sampling period h [s], > 0.
        options: T_f, s_c and d_max (:class:`fwmr_drake.core.observer.ObserverOptions`).
    """

    def __init__(self, params: RobotParameters | None = None, period: float = 0.01,
                 options: ObserverOptions | None = None):
        super().__init__()
        self.filter = DisturbanceFilter(MecanumDynamics(params or RobotParameters()),
                                        period, options or ObserverOptions())
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self.tau_bar_input = self.DeclareVectorInputPort("tau_bar", 3)
        self.DeclareDiscreteState(len(ObserverMemory.get_fields()))
        self.DeclarePeriodicDiscreteUpdateEvent(self.filter.period, 0.0, self._sample)
        self.d_hat_output = self.DeclareVectorOutputPort(
            "d_hat", 3, self._calc_d_hat,
            prerequisites_of_calc={self.xd_ticket(), self.state_input.ticket(),
                                   self.tau_bar_input.ticket()})

    def _calc_d_hat(self, context, output: BasicVector) -> None:
        memory = ObserverMemory(context.get_discrete_state_vector().value().tolist())
        nu = PlanarState(self.state_input.Eval(context).tolist()).nu
        tau_bar = self.tau_bar_input.Eval(context).tolist()
        # The clip of d_hat would hide an infinite input, so the inputs are checked.
        if not math.isfinite(sum(nu) + sum(tau_bar)):
            raise NonFiniteSignal(f"DisturbanceObserver: non-finite input at "
                                  f"t = {context.get_time()}: nu {nu}, tau_bar {tau_bar}")
        if memory.sampled == 0.0:   # no sample yet
            output.SetZero()
            return
        output.SetFromVector(self.filter.update_components(
            memory.d_hat, memory.nu, nu, tau_bar, self.filter.period))

    def _sample(self, context, discrete_state) -> None:
        """The periodic update at t_k: the memory becomes (nu_k, d_hat_k, 1)."""
        nu = PlanarState(self.state_input.Eval(context)).nu
        d_hat = self.d_hat_output.Eval(context)
        discrete_state.set_value(ObserverMemory.of_sample(nu, d_hat))
