"""The base of the controller systems: the documented ports, and the timing of the law.

Every controller of the closed loop (:func:`fwmr_drake.drake.diagrams.build_closed_loop`)
is a LeafSystem with these ports:

.. pydrake_system::

    name: ControllerSystem
    input_ports:
    - state
    - eta_d
    - eta_d_dot
    - eta_d_ddot
    output_ports:
    - wheel_torque_command

``state`` is the plant's :class:`~fwmr_drake.drake.systems.plant.PlanarState`
``(x, y, theta, u, v, omega)`` as measured, the reference inputs are eta_d and its first
two derivatives (3 each), and ``wheel_torque_command`` is the four wheel torques [N m].
A controller may declare more inputs (the finite-time law's ``d_hat``) and state of its
own (an integrator, a warm start). :class:`ControllerSystem` declares these ports and
times each evaluation of the law, so that a controller only writes its law
(:meth:`ControllerSystem.wheel_torques`).
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from fwmr_drake.core.model import NUM_WHEELS
from fwmr_drake.core.validation import NonFiniteSignal

STATE_SIZE = 6
REFERENCE_PORTS = ("eta_d", "eta_d_dot", "eta_d_ddot")
COMMAND_PORT = "wheel_torque_command"


class ControllerSystem(LeafSystem):
    """A controller with the ports of the module docstring, whose
    ``wheel_torque_command`` is :meth:`wheel_torques` of the inputs.

    The command is a feedthrough of the inputs (it depends on every input, the system's
    own state and its parameters, as Drake assumes by default). Each evaluation of
    :meth:`wheel_torques` is timed (``time.perf_counter``) into :attr:`compute_times`,
    which the closed loop clears at the start of each run; a non-finite command raises
    :class:`~fwmr_drake.core.validation.NonFiniteSignal`.

    Attributes:
        compute_times: the wall time [s] of each evaluation of the law so far.
    """

    def __init__(self):
        super().__init__()
        self.state_input = self.DeclareVectorInputPort("state", STATE_SIZE)
        self.reference_inputs = [self.DeclareVectorInputPort(name, 3)
                                 for name in REFERENCE_PORTS]
        self.DeclareVectorOutputPort(COMMAND_PORT, NUM_WHEELS, self._calc_command)
        self.compute_times: list[float] = []

    def wheel_torques(self, context, state: np.ndarray, eta_d: np.ndarray,
                      eta_d_dot: np.ndarray, eta_d_ddot: np.ndarray) -> np.ndarray:
        """The law: the wheel torques [N m] (4) at the inputs; ``context`` gives the time
        and any further input or state of the controller."""
        raise NotImplementedError

    def _calc_command(self, context, output: BasicVector) -> None:
        state = self.state_input.Eval(context)
        reference = [port.Eval(context) for port in self.reference_inputs]
        start = time.perf_counter()
        torque = self.wheel_torques(context, state, *reference)
        self.compute_times.append(time.perf_counter() - start)
        # A sum of the values is finite exactly when they all are (barring overflow),
        # and is much cheaper than numpy's test on so few.
        if not math.isfinite(sum(np.asarray(torque, dtype=float).tolist())):
            raise NonFiniteSignal(
                f"{self.get_name() or type(self).__name__}: non-finite command at "
                f"t = {context.get_time()} from state {state.tolist()}")
        output.SetFromVector(torque)
