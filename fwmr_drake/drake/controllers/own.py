"""A user's own controller in the closed loop: a Python function of the state and the
reference (:class:`FunctionController`), or any LeafSystem with the controller ports
(:class:`SystemController`).

Either goes into a run as its controller spec, ``SimulationConfig(controller=...)`` or
``config.with_changes(controller=...)``; ``simulate``, the metrics, the outputs and
Meshcat then work as for the built-in controllers. Both hold code, so a scenario file
cannot name them, and a run's ``scenario.yaml`` records the controller by name only
(:func:`fwmr_drake.app.scenario.dump_scenario` refuses them), and they pickle only if
their function does (a module-level function does; a lambda does not), which parallel
studies need.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np
from pydrake.systems.framework import LeafSystem

from fwmr_drake.core.config import ControllerSpec, SimulationConfig
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.drake.controllers.base import ControllerSystem
from fwmr_drake.drake.controllers.registry import register

#: law(t, state, eta_d, eta_d_dot, eta_d_ddot) -> tau_bar (3)
Law = Callable[[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def _label(function) -> str:
    return getattr(function, "__qualname__", type(function).__name__)


@dataclass(frozen=True)
class FunctionController(ControllerSpec):
    """A control law as a Python function, the commanded body acceleration
    ``tau_bar = law(t, state, eta_d, eta_d_dot, eta_d_ddot)`` [m/s^2, m/s^2, rad/s^2]
    (3), with ``state`` the measured (x, y, theta, u, v, omega) and the reference and
    its two derivatives (3 each, in the inertial frame). The wheel torques are
    tau = J^T M_q tau_bar with the controller's model of the robot (the config's
    ``model_robot``), the minimum-norm torques that give B tau = tau_bar, as the paper's
    law does. A non-finite tau_bar stops the run as a divergence does.

    Attributes:
        law: the function; it must be deterministic, and it is called once per sample
            (continuously, at every integrator stage, for period 0).
    """

    name: ClassVar[str] = "function"

    law: Law

    def __post_init__(self) -> None:
        if not callable(self.law):
            raise ValueError(f"law must be a function law(t, state, eta_d, eta_d_dot, "
                             f"eta_d_ddot) -> tau_bar, got {self.law!r}")

    def metrics_fields(self, period: float) -> dict:
        return {"law": _label(self.law)}


class FunctionSystem(ControllerSystem):
    """The system of a :class:`FunctionController`: its law, mapped to wheel torques.

    .. pydrake_system::

        name: FunctionSystem
        input_ports:
        - state
        - eta_d
        - eta_d_dot
        - eta_d_ddot
        output_ports:
        - wheel_torque_command
    """

    def __init__(self, law: Law, dynamics: MecanumDynamics):
        super().__init__()
        self.law, self.dynamics = law, dynamics

    def wheel_torques(self, context, state, eta_d, eta_d_dot, eta_d_ddot) -> np.ndarray:
        tau_bar = np.asarray(self.law(context.get_time(), state, eta_d, eta_d_dot,
                                      eta_d_ddot), dtype=float)
        if tau_bar.shape != (3,):
            raise ValueError(f"law {_label(self.law)} must return tau_bar of shape (3,), "
                             f"got shape {tau_bar.shape}")
        return self.dynamics.wheel_torques(tau_bar)


def make_function(spec: FunctionController, config: SimulationConfig) -> FunctionSystem:
    return FunctionSystem(spec.law, MecanumDynamics(config.model_robot))


@dataclass(frozen=True)
class SystemController(ControllerSpec):
    """Any LeafSystem with the controller ports
    (:mod:`fwmr_drake.drake.controllers.base`), built by a factory.

    A system belongs to the one diagram it is added to, and every run builds a diagram,
    so the spec holds a factory ``make(config) -> LeafSystem`` that builds a new system
    for each run, not a system. A system derived from
    :class:`~fwmr_drake.drake.controllers.base.ControllerSystem` has its compute time
    per step measured; any other has none (``null`` in ``metrics.json``).

    Attributes:
        make: the factory, called with the run's :class:`SimulationConfig`.
    """

    name: ClassVar[str] = "system"

    make: Callable[[SimulationConfig], LeafSystem]

    def __post_init__(self) -> None:
        if isinstance(self.make, LeafSystem):
            raise ValueError(
                "make must be a factory make(config) -> LeafSystem, got a system: a "
                "system belongs to one diagram, and every run builds its own; pass "
                f"SystemController(lambda config: {type(self.make).__name__}(...))")
        if not callable(self.make):
            raise ValueError(f"make must be a factory make(config) -> LeafSystem, got "
                             f"{self.make!r}")

    def metrics_fields(self, period: float) -> dict:
        return {"make": _label(self.make)}


def make_system(spec: SystemController, config: SimulationConfig) -> LeafSystem:
    system = spec.make(config)
    if not isinstance(system, LeafSystem):
        raise ValueError(f"make {_label(spec.make)} must return a LeafSystem, got "
                         f"{system!r}")
    return system


register(FunctionController, make_function, named=False)
register(SystemController, make_system, named=False)
