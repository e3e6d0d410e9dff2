"""DisturbanceObserver: the speed-gated disturbance observer of :mod:`fwmr_drake.core.observer`
as a feedthrough LeafSystem, sampled by Drake's ``ZeroOrderHold`` as the controller is."""

from __future__ import annotations

import math

from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer, ZeroOrderHold

from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.core.observer import DisturbanceFilter, ObserverOptions
from fwmr_drake.core.validation import NonFiniteSignal

# The sample the observer's memory holds: the state (6), d_hat (3) and a 1 (0 before the
# first sample, the hold's initial value).
_SAMPLE_SIZES = (6, 3, 1)


class DisturbanceObserver(LeafSystem):
    """Estimates the lumped disturbance d of nu' = f(nu) + tau_bar + d once per sample.

    .. pydrake_system::

        name: DisturbanceObserver
        input_ports:
        - state
        - tau_bar
        - previous_sample
        output_ports:
        - d_hat

    ``state`` is the plant's ``(x, y, theta, u, v, omega)``, of which the observer reads
    nu; ``tau_bar`` is the controller's command held over the last sample. In the closed
    loop of :func:`fwmr_drake.drake.diagrams.build_closed_loop` it is B times the output of the
    zero-order hold before the motors (a ``MatrixGain``), B the model's torque map: the
    wheel torques tau = J^T M_q tau_bar are the minimum-norm solution of B tau = tau_bar,
    so the one hold holds both. ``previous_sample`` is the observer's memory, the
    ``(state, d_hat, 1)`` of the last sample, held by a ``ZeroOrderHold`` that
    :func:`add_disturbance_observer` wires around the observer; before the first sample
    it holds zeros. ``d_hat`` is the estimate [m/s^2, m/s^2, rad/s^2] that the
    controller subtracts from its nominal tau_bar.

    The observer is a feedthrough system, like the controller: ``d_hat`` is
    :meth:`DisturbanceFilter.update` over one period from the held sample to the current
    inputs. Sampled by the hold at t_k, with the controller's period, it is d_hat_k: the
    controller samples its law at the same instant, so the estimate enters the command
    without a sample's delay. Before the first sample (a memory whose last entry is 0)
    it is 0. The hold breaks the loop d_hat -> memory -> d_hat, and the plant's state and
    the motors' hold do not depend on their inputs, so no input reaches ``d_hat``
    through an algebraic loop. A non-finite input raises
    :class:`~fwmr_drake.core.validation.NonFiniteSignal`.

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
        self.previous_input = self.DeclareVectorInputPort("previous_sample",
                                                          sum(_SAMPLE_SIZES))
        self.d_hat_output = self.DeclareVectorOutputPort(
            "d_hat", 3, self._calc_d_hat,
            prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc_d_hat(self, context, output: BasicVector) -> None:
        previous = self.previous_input.Eval(context).tolist()
        nu = self.state_input.Eval(context)[3:].tolist()
        tau_bar = self.tau_bar_input.Eval(context).tolist()
        # The clip of d_hat would hide an infinite input, so the inputs are checked.
        if not math.isfinite(sum(previous) + sum(nu) + sum(tau_bar)):
            raise NonFiniteSignal(f"DisturbanceObserver: non-finite input at "
                                  f"t = {context.get_time()}: nu {nu}, tau_bar {tau_bar}, "
                                  f"previous sample {previous}")
        if previous[-1] == 0.0:   # no sample yet
            output.SetZero()
            return
        output.SetFromVector(self.filter.update_components(
            previous[6:9], previous[3:6], nu, tau_bar, self.filter.period))


def add_disturbance_observer(builder: DiagramBuilder, observer: DisturbanceObserver,
                             state: OutputPort, tau_bar: OutputPort,
                             name: str = "observer") -> DisturbanceObserver:
    """Add ``observer`` to ``builder`` with its memory, and connect its inputs.

    The memory is a ``ZeroOrderHold`` with the observer's period, fed by a
    ``Multiplexer`` of ``state``, the observer's own ``d_hat`` and a constant 1; its
    systems are named ``<name>_sample`` and ``<name>_memory``. The caller connects
    ``d_hat`` onwards.

    Args:
        builder: the diagram builder.
        observer: the observer, not yet in a builder.
        state: the (measured) state the observer reads.
        tau_bar: the held tau_bar.
        name: the observer's name in the diagram.
    """
    builder.AddNamedSystem(name, observer)
    started = builder.AddNamedSystem(f"{name}_started", ConstantVectorSource([1.0]))
    sample = builder.AddNamedSystem(f"{name}_sample", Multiplexer(list(_SAMPLE_SIZES)))
    memory = builder.AddNamedSystem(f"{name}_memory", ZeroOrderHold(
        observer.filter.period, sum(_SAMPLE_SIZES)))
    builder.Connect(state, sample.get_input_port(0))
    builder.Connect(observer.d_hat_output, sample.get_input_port(1))
    builder.Connect(started.get_output_port(), sample.get_input_port(2))
    builder.Connect(sample.get_output_port(), memory.get_input_port())
    builder.Connect(memory.get_output_port(), observer.previous_input)
    builder.Connect(state, observer.state_input)
    builder.Connect(tau_bar, observer.tau_bar_input)
    return observer
