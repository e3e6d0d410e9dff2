"""MecanumPlant: the planar rigid-body model of the robot as a continuous LeafSystem."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from fwmr_drake.model import NUM_WHEELS, MecanumDynamics, RobotParameters
from fwmr_drake.validation import require_finite_signal


@TemplateSystem.define("MecanumPlant_")
def MecanumPlant_(T):
    """The plant templated on Drake's scalar types (float, AutoDiffXd, Expression), so
    that it can be linearized (``Linearize``) or written out symbolically
    (``ToSymbolic``); ``MecanumPlant`` is the float instantiation."""

    class Impl(LeafSystem_[T]):
        """Planar mecanum robot: eta' = Q^T nu, nu' = f(nu) + M_q^-1 J+^T (tau + tau_d).

        The continuous state is ``(x, y, theta, u, v, omega)``: the pose in the inertial
        frame and the velocity in the body frame. The dynamics are those of
        :class:`fwmr_drake.model.MecanumDynamics`, the complete Lagrange-d'Alembert model
        (paper eq. ``final dynamics`` with the rotating-frame term restored).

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
        ``RuntimeError`` rather than entering the state.

        Args:
            params: the robot's parameters; the Nexus defaults by default.
        """

        def _construct(self, params: RobotParameters | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.dynamics = MecanumDynamics(params or RobotParameters())
            state_index = self.DeclareContinuousState(3, 3, 0)
            self.wheel_torque_input = self.DeclareVectorInputPort("wheel_torque", NUM_WHEELS)
            self.disturbance_input = self.DeclareVectorInputPort(
                "disturbance_torque", NUM_WHEELS)
            self.DeclareStateOutputPort("state", state_index)
            self.DeclareVectorOutputPort(
                "wheel_speed", NUM_WHEELS, self._calc_wheel_speed,
                prerequisites_of_calc={self.xc_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.dynamics.params, converter=converter)

        def set_state(self, context, eta, nu) -> None:
            """Set the pose ``eta`` and the body velocity ``nu`` in this plant's context."""
            context.SetContinuousState(np.concatenate([eta, nu]))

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
            nu = context.get_continuous_state_vector().CopyToVector()[3:]
            output.SetFromVector(self.dynamics.wheel_speeds(nu))

    return Impl


MecanumPlant = MecanumPlant_[None]
