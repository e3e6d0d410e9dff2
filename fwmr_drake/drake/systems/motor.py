"""DcMotorStage: the wheel drives between the torque command and the wheels."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from fwmr_drake.core.config import MOTOR_MODES
from fwmr_drake.core.model import NUM_WHEELS, DcMotorParameters, limit_wheel_torques
from fwmr_drake.core.validation import require_finite_signal, require_positive


class DcMotorStage(LeafSystem):
    """The four wheel drives, from torque command to delivered wheel torque.

    .. pydrake_system::

        name: DcMotorStage
        input_ports:
        - torque_command
        - wheel_speed
        output_ports:
        - wheel_torque

    In ``ideal`` mode the output equals ``torque_command`` and does not depend on
    ``wheel_speed`` (which may stay unconnected). In ``limited`` mode the output is
    :meth:`DcMotorParameters.delivered_torque`, supply-voltage saturation and back-EMF:
    the drive applies the voltage of the commanded torque clipped to the supply,

        V = clip(R tau_cmd / (eta_g N k_t) + N k_t rho', -V_s, V_s),
        tau = eta_g N k_t (V - N k_t rho') / R,

    so below saturation the command passes unchanged. With a ``torque_limit``, the
    command is first scaled, all four wheels together, so that none exceeds it
    (:func:`~fwmr_drake.core.model.limit_wheel_torques`: the drive's current limit, which
    keeps the direction of motion). All ports are 4-vectors in the
    wheel order front-left, rear-left, rear-right, front-right; torques in N m, speeds
    in rad/s. A non-finite input raises
    :class:`~fwmr_drake.core.validation.NonFiniteSignal`.
    """

    def __init__(self, mode: str = "ideal", parameters: DcMotorParameters | None = None,
                 torque_limit: float | None = None):
        super().__init__()
        self.torque_limit = (None if torque_limit is None
                             else require_positive("torque_limit", torque_limit))
        if mode not in MOTOR_MODES:
            raise ValueError(f"motor mode must be one of {', '.join(MOTOR_MODES)}, "
                             f"got {mode!r}")
        self.mode = mode
        self.parameters = parameters or DcMotorParameters()
        self.torque_command_input = self.DeclareVectorInputPort("torque_command",
                                                                NUM_WHEELS)
        self.wheel_speed_input = self.DeclareVectorInputPort("wheel_speed", NUM_WHEELS)
        if mode == "ideal":
            self.DeclareVectorOutputPort(
                "wheel_torque", NUM_WHEELS, self._calc_ideal,
                prerequisites_of_calc={self.torque_command_input.ticket()})
        else:
            self.DeclareVectorOutputPort(
                "wheel_torque", NUM_WHEELS, self._calc_limited,
                prerequisites_of_calc={self.torque_command_input.ticket(),
                                       self.wheel_speed_input.ticket()})

    def _command(self, context):
        command = self._finite(context, "torque_command", self.torque_command_input)
        return command if self.torque_limit is None else limit_wheel_torques(
            command, self.torque_limit)

    def _calc_ideal(self, context, output: BasicVector):
        output.SetFromVector(self._command(context))

    def _calc_limited(self, context, output: BasicVector):
        output.SetFromVector(self.parameters.delivered_torque(
            self._command(context),
            self._finite(context, "wheel_speed", self.wheel_speed_input)))

    @staticmethod
    def _finite(context, name, port):
        value = port.Eval(context)
        require_finite_signal("DcMotorStage", name, value, context.get_time())
        return value
