"""MecanumPlant: the planar rigid-body model of the robot as a continuous LeafSystem; the
state every plant outputs (:class:`PlanarState`) and the ports every plant offers the
closed loop (:class:`PlantPorts`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector_, DiagramBuilder, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.model import NUM_WHEELS, MecanumDynamics, RobotParameters
from fwmr_drake.core.validation import require_finite_signal, require_vector


class PlanarState(namedview("PlanarState", ("x", "y", "theta", "u", "v", "omega"))):
    """A named view of the planar state ``(x, y, theta, u, v, omega)``, which every plant
    outputs on its ``state`` port: the pose eta = (x, y, theta) in the inertial frame
    [m, m, rad] and the velocity nu = (u, v, omega) in the body frame [m/s, m/s, rad/s].

    ``PlanarState(vector)`` aliases ``vector``; ``eta`` and ``nu`` are views of its two
    halves.
    """

    # Straight from the viewed vector: the controller and the observer read these at
    # every sample.
    eta = property(lambda self: self._value[:3], doc="The pose (x, y, theta).")
    nu = property(lambda self: self._value[3:], doc="The body velocity (u, v, omega).")


@TemplateSystem.define("MecanumPlant_")
def MecanumPlant_(T):
    """The plant templated on Drake's scalar types (float, AutoDiffXd, Expression), so
    that it can be linearized (``Linearize``) or written out symbolically
    (``ToSymbolic``); ``MecanumPlant`` is the float instantiation."""

    class Impl(LeafSystem_[T]):
        """Planar mecanum robot: eta' = Q^T nu, nu' = f(nu) + M_q^-1 J+^T (tau + tau_d).

        The continuous state is the :class:`PlanarState` ``(x, y, theta, u, v, omega)``:
        the pose in the inertial frame and the velocity in the body frame. The dynamics
        are those of :class:`fwmr_drake.core.model.MecanumDynamics`, the complete
        Lagrange-d'Alembert model (paper eq. ``final dynamics`` with the rotating-frame
        term restored):

            M_q nu' = J+^T (tau + tau_d - D rho') + m omega (v, -u, 0),   rho' = J+ nu,

        M_q = diag(m, m, Iz) + Im J+^T J+, which is nu' = f(nu) + B (tau + tau_d) with
        B = M_q^-1 J+^T.

        .. pydrake_system::

            name: MecanumPlant
            input_ports:
            - wheel_torque
            - disturbance_torque
            output_ports:
            - state
            - wheel_speed

        ``wheel_torque`` and ``disturbance_torque`` (tau_d, optional: zero when
        unconnected) are the four wheel torques [N m] in the order front-left,
        rear-left, rear-right, front-right. ``state`` is the 6-vector above and
        ``wheel_speed`` is rho' = J+ nu [rad/s]. Neither output depends on an input, so
        the plant closes loops freely. A non-finite input torque raises
        :class:`~fwmr_drake.core.validation.NonFiniteSignal` rather than entering the state.

        Args:
            params: the robot's parameters; the Nexus defaults by default.
        """

        def _construct(self, params: RobotParameters | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.dynamics = MecanumDynamics(params or RobotParameters())
            state_index = self.DeclareContinuousState(3, 3, 0)   # q = eta, v = nu
            self.wheel_torque_input = self.DeclareVectorInputPort("wheel_torque",
                                                                  NUM_WHEELS)
            self.disturbance_input = self.DeclareVectorInputPort(
                "disturbance_torque", NUM_WHEELS)
            self.DeclareStateOutputPort("state", state_index)
            self.DeclareVectorOutputPort(
                "wheel_speed", NUM_WHEELS, self._calc_wheel_speed,
                prerequisites_of_calc={self.xc_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.dynamics.params, converter=converter)

        def set_state(self, context, eta, nu) -> None:
            """Set the pose ``eta`` and the body velocity ``nu`` in this plant's context
            (ValueError unless each is 3 finite numbers)."""
            context.SetContinuousState(np.concatenate([require_vector("eta", eta, 3),
                                                       require_vector("nu", nu, 3)]))

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            torque = self.wheel_torque_input.Eval(context)
            if self.disturbance_input.HasValue(context):
                torque = torque + self.disturbance_input.Eval(context)
            if T == float:
                require_finite_signal("MecanumPlant", "wheel torque", torque,
                                      context.get_time())
            derivatives.SetFromVector(self.dynamics.state_rate(x, torque))

        def _calc_wheel_speed(self, context, output: BasicVector_[T]):
            state = PlanarState(context.get_continuous_state_vector().CopyToVector())
            output.SetFromVector(self.dynamics.wheel_speeds(state.nu))

    return Impl


MecanumPlant = MecanumPlant_[None]


@dataclass
class PlantPorts:
    """What the closed loop needs of a plant, whatever its spec.

    Attributes:
        state: output port of the :class:`PlanarState` ``(x, y, theta, u, v, omega)``.
        wheel_speed: output port of the four wheel speeds.
        wheel_torque: input port of the four applied wheel torques.
        disturbance_torque: input port of a wheel-torque disturbance, or ``None``.
        set_initial_state: ``f(root_context, eta, nu)`` that sets the plant's state.
        roller_reset: for a plant whose state must be changed between simulator steps
            (the roller-carrier robot's roller angles), ``f(start_time)`` that makes the
            :class:`~fwmr_drake.drake.multibody.roller_reset.RollerReset` of a run
            starting then; the run's monitor asks it when to stop for a reset. ``None``
            for a plant that needs none.
        scene_graph: the SceneGraph that holds the plant's own geometry (to draw it),
            or ``None`` for a plant without geometry.
        extra_outputs: further output ports of the plant to log, by name; they appear
            in :attr:`Result.extra` (the multibody robot's ``chassis_position``).
        check: ``f(root_context)``, called with the state checks of
            :func:`fwmr_drake.drake.diagrams.run_closed_loop`, that raises
            ``DivergenceError`` when the plant has left its valid range (the multibody
            robot off its ground); ``None`` for none.
    """

    state: object
    wheel_speed: object
    wheel_torque: object
    disturbance_torque: object | None
    set_initial_state: Callable
    roller_reset: Callable | None = None
    scene_graph: object | None = None
    extra_outputs: dict = field(default_factory=dict)
    check: Callable | None = None


def add_planar_plant(builder: DiagramBuilder, config: SimulationConfig) -> PlantPorts:
    """Add a :class:`MecanumPlant` with the config's robot parameters (spec
    :class:`fwmr_drake.core.config.PlanarPlant`)."""
    plant = builder.AddNamedSystem("plant", MecanumPlant(config.robot))

    def set_initial_state(root_context, eta, nu):
        plant.set_state(plant.GetMyMutableContextFromRoot(root_context), eta, nu)

    return PlantPorts(plant.GetOutputPort("state"), plant.GetOutputPort("wheel_speed"),
                      plant.GetInputPort("wheel_torque"),
                      plant.GetInputPort("disturbance_torque"), set_initial_state)
