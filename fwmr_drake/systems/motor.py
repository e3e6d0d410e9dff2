"""DcMotorStage: the wheel drives between the torque command and the wheels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from fwmr_drake.model import NUM_WHEELS
from fwmr_drake.validation import require_finite_signal, require_positive, set_checked

MOTOR_MODES = ("ideal", "limited")


@dataclass(frozen=True)
class DcMotorParameters:
    """A 12 V permanent-magnet DC motor with a 64:1 gearbox, one per wheel.

    The numbers are those of a small coreless 12 V motor of the kind the Nexus 4WD kit
    uses (Faulhaber 2342-012CR class: 7.1 ohm, 13.4 mN m/A) behind a 64:1 gearhead of
    70% efficiency. At the wheel this gives a stall torque of 1.01 N m and a no-load
    speed of 14.0 rad/s (0.70 m/s at r = 0.05 m). The armature inductance (~0.27 mH,
    L/R ~ 0.04 ms) is treated as quasi-static, which keeps the stage non-stiff.

    Attributes:
        supply_voltage: V_s [V], the saturation of the drive voltage.
        armature_resistance: R [ohm].
        torque_constant: k_t [N m/A] at the motor shaft (= back-EMF constant [V s/rad]).
        gear_ratio: N, motor speed over wheel speed.
        gearbox_efficiency: eta_g in (0, 1], applied to the delivered torque.
    """

    supply_voltage: float = 12.0
    armature_resistance: float = 7.1
    torque_constant: float = 0.0134
    gear_ratio: float = 64.0
    gearbox_efficiency: float = 0.7

    def __post_init__(self) -> None:
        set_checked(self, require_positive, "supply_voltage", "armature_resistance",
                    "torque_constant", "gear_ratio", "gearbox_efficiency")
        if self.gearbox_efficiency > 1.0:
            raise ValueError("gearbox_efficiency must lie in (0, 1], "
                             f"got {self.gearbox_efficiency!r}")

    @property
    def wheel_torque_per_amp(self) -> float:
        """eta_g N k_t [N m/A] at the wheel."""
        return self.gearbox_efficiency * self.gear_ratio * self.torque_constant

    @property
    def back_emf_per_wheel_speed(self) -> float:
        """N k_t [V s/rad]: back-EMF per unit wheel speed."""
        return self.gear_ratio * self.torque_constant

    @property
    def stall_torque(self) -> float:
        """Wheel torque at zero speed and full voltage [N m]."""
        return self.wheel_torque_per_amp * self.supply_voltage / self.armature_resistance

    @property
    def no_load_speed(self) -> float:
        """Wheel speed at full voltage and zero torque [rad/s]."""
        return self.supply_voltage / self.back_emf_per_wheel_speed

    def delivered_torque(self, torque_command, wheel_speed):
        """Wheel torque under supply-voltage saturation and back-EMF.

        The drive asks for the voltage that produces the commanded torque at the present
        speed, V = R tau_cmd / (eta_g N k_t) + N k_t rho', clips it to +-V_s, and the
        motor delivers tau = eta_g N k_t (V - N k_t rho') / R. Below saturation the
        command passes unchanged.
        """
        back_emf = self.back_emf_per_wheel_speed * np.asarray(wheel_speed, dtype=float)
        resistance = self.armature_resistance
        voltage = resistance * np.asarray(torque_command) / self.wheel_torque_per_amp + back_emf
        voltage = np.clip(voltage, -self.supply_voltage, self.supply_voltage)
        return self.wheel_torque_per_amp * (voltage - back_emf) / resistance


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
    :meth:`DcMotorParameters.delivered_torque`: supply-voltage saturation and back-EMF.
    All ports are 4-vectors in the wheel order front-left, rear-left, rear-right,
    front-right; torques in N m, speeds in rad/s. A non-finite input raises
    ``RuntimeError``.
    """

    def __init__(self, mode: str = "ideal", parameters: DcMotorParameters | None = None):
        super().__init__()
        if mode not in MOTOR_MODES:
            raise ValueError(f"motor mode must be one of {', '.join(MOTOR_MODES)}, "
                             f"got {mode!r}")
        self.mode = mode
        self.parameters = parameters or DcMotorParameters()
        self.torque_command_input = self.DeclareVectorInputPort("torque_command", NUM_WHEELS)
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

    def _calc_ideal(self, context, output: BasicVector):
        output.SetFromVector(self._finite(context, "torque_command",
                                          self.torque_command_input))

    def _calc_limited(self, context, output: BasicVector):
        output.SetFromVector(self.parameters.delivered_torque(
            self._finite(context, "torque_command", self.torque_command_input),
            self._finite(context, "wheel_speed", self.wheel_speed_input)))

    @staticmethod
    def _finite(context, name, port):
        value = port.Eval(context)
        require_finite_signal("DcMotorStage", name, value, context.get_time())
        return value
