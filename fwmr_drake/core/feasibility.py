"""What a reference asks of the wheel drives, and whether they can give it (pure numpy).

Following eta_d(t) exactly means nu = nu_d = Q(theta_d) eta_d' (eq. ``relation in
speeds``), wheel speeds rho' = J+ nu_d, and the wheel torques the law commands at zero
error, e = z2 = 0: tau = J^T M_q (Psi' - f(nu_d)) with Psi' = Q' eta_d' + Q eta_d''
(eqs. ``tdpsi`` and ``actual controller``; the gains drop out there). A DC drive gives
them only if the voltage they need, V = R tau / (eta_g N k_t) + N k_t rho', stays within
its supply (:meth:`fwmr_drake.core.model.DcMotorParameters.required_voltage`); this is what
a turn tighter than the speed allows, or a path too fast for the motors, violates.

The transient from the initial error adds to this demand and is not counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwmr_drake.core.control_law import ControlGains, control
from fwmr_drake.core.model import (DcMotorParameters, MecanumDynamics, RobotParameters,
                                   to_body)
from fwmr_drake.core.trajectories import Trajectory
from fwmr_drake.core.validation import require_positive

DEMAND_SAMPLE_RATE = 100.0   # [Hz] at which the reference is sampled


@dataclass(frozen=True)
class ReferenceDemand:
    """The wheel speeds, torques and drive voltages of following a reference exactly.

    Attributes:
        times: the sample times [s], shape ``(n,)``.
        wheel_speed: rho' [rad/s], shape ``(n, 4)``.
        wheel_torque: tau [N m], shape ``(n, 4)``.
        voltage: the drive voltage V each wheel needs [V], shape ``(n, 4)``.
        motor: the drives the demand is measured against.
    """

    times: np.ndarray
    wheel_speed: np.ndarray
    wheel_torque: np.ndarray
    voltage: np.ndarray
    motor: DcMotorParameters

    @property
    def peak_wheel_speed(self) -> float:
        """max |rho'| [rad/s]."""
        return float(np.max(np.abs(self.wheel_speed)))

    @property
    def peak_wheel_torque(self) -> float:
        """max |tau| [N m]."""
        return float(np.max(np.abs(self.wheel_torque)))

    @property
    def peak_voltage_ratio(self) -> float:
        """max |V| / V_s: above 1 the drives saturate."""
        return float(np.max(np.abs(self.voltage))) / self.motor.supply_voltage

    @property
    def first_saturation_time(self) -> float | None:
        """The first sample time at which some drive would need more than its supply
        voltage [s], or ``None`` if none does."""
        over = np.any(np.abs(self.voltage) > self.motor.supply_voltage, axis=-1)
        return float(self.times[np.argmax(over)]) if np.any(over) else None

    def warning(self) -> str | None:
        """One line if the drives cannot follow the reference, else ``None``."""
        when = self.first_saturation_time
        if when is None:
            return None
        return (f"the reference asks more than the motors give: from t = {when:.2f} s it "
                f"needs up to {self.peak_voltage_ratio:.2f} x the {self.motor.supply_voltage:g} V "
                f"supply (peak wheel speed {self.peak_wheel_speed:.1f} rad/s against a "
                f"no-load speed of {self.motor.no_load_speed:.1f} rad/s, peak wheel torque "
                f"{self.peak_wheel_torque:.2f} N m against a stall torque of "
                f"{self.motor.stall_torque:.2f} N m); the 'limited' motor stage will saturate "
                "and the robot fall behind")


def reference_demand(trajectory: Trajectory, duration: float,
                     robot: RobotParameters = RobotParameters(),
                     motor: DcMotorParameters = DcMotorParameters(),
                     sample_rate: float = DEMAND_SAMPLE_RATE) -> ReferenceDemand:
    """The demand of following ``trajectory`` over [0, duration] with ``robot``.

    Args:
        trajectory: the reference eta_d(t).
        duration: the span sampled [s], > 0.
        robot: the robot's parameters (its model gives the torques).
        motor: the drives to measure the demand against.
        sample_rate: samples per second [Hz], > 0.
    """
    require_positive("duration", duration)
    require_positive("sample_rate", sample_rate)
    times = np.linspace(0.0, duration, int(np.ceil(duration * sample_rate)) + 1)
    eta_d, eta_d_dot, eta_d_ddot = trajectory.evaluate(times)
    nu_d = to_body(eta_d[..., 2], eta_d_dot)
    dynamics = MecanumDynamics(robot)
    torque = control(eta_d, nu_d, eta_d, eta_d_dot, eta_d_ddot, ControlGains(),
                     dynamics).wheel_torque
    speed = dynamics.wheel_speeds(nu_d)
    return ReferenceDemand(times, speed, torque, motor.required_voltage(torque, speed), motor)
