"""PID with feed-forward through the inverse dynamics (computed torque), with a clamping
anti-windup: the spec :class:`Pid`, its system :class:`PidController` and its registry
entry.

The law, in the pose error e = eta - eta_d (yaw wrapped) and e' = Q^T nu - eta_d', with
the integral xi of e kept as discrete state updated every period h:

    a = eta_d'' - K_D e' - K_P e - K_I xi                (the pose acceleration wanted)
    tau_bar = Q a + Q' Q^T nu - f(nu)                  (inverse dynamics of the model)
    tau = J^T M_q tau_bar, scaled by min(1, tau_max / max |tau_i|)

so that on a matched model without saturation each axis obeys
e''' + K_D e'' + K_P e' + K_I e = 0 (from e'' = a - eta_d''). Anti-windup by clamping
(conditional integration): xi <- xi + h e only while the unscaled command is within the
torque limit, so at saturation the integrator stops growing, and it resumes once the
command is back inside the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from fwmr_drake.core.config import DEFAULT_PERIOD, ControllerSpec, SimulationConfig
from fwmr_drake.core.control_law import wrap_angle
from fwmr_drake.core.model import (DcMotorParameters, MecanumDynamics, inverse_dynamics,
                                   to_inertial)
from fwmr_drake.core.validation import require_positive, require_vector
from fwmr_drake.drake.controllers.base import ControllerSystem
from fwmr_drake.drake.controllers.registry import register

_MOTOR = DcMotorParameters()
#: [N m] the wheel torque of the limited motor stage at stall (V / R times its torque
#: per amp, the most the drives give), rounded down to 0.01 N m
STALL_TORQUE = math.floor(100.0 * _MOTOR.supply_voltage / _MOTOR.armature_resistance
                          * _MOTOR.wheel_torque_per_amp) / 100.0
#: [rad/s] each axis' triple closed-loop pole -omega of the defaults: the grid value of
#: :func:`fwmr_drake.studies.tuning.tune` (the ``tuning`` study) whose Case 1 settling
#: time to 1e-3 is closest to the finite-time law's
TUNED_POLE = 4.0


def pole_gains(omega: float) -> tuple[tuple, tuple, tuple]:
    """K_P, K_I, K_D (diagonals) placing each axis' three poles at -omega:
    s^3 + K_D s^2 + K_P s + K_I = (s + omega)^3."""
    return ((3 * omega**2,) * 3, (omega**3,) * 3, (3 * omega,) * 3)


_KP, _KI, _KD = pole_gains(TUNED_POLE)


@dataclass(frozen=True)
class Pid(ControllerSpec):
    """PID with computed-torque feed-forward and clamping anti-windup (module docstring).

    The defaults place every axis' three poles at -:data:`TUNED_POLE`
    (:func:`pole_gains`), the pole of a one-parameter grid whose Case 1 settling time to
    1e-3 best matches the finite-time law's (``python run.py study tuning`` reruns the
    procedure, and its finding checks the default).

    Attributes:
        kp: diagonal of K_P [1/s^2], > 0.
        ki: diagonal of K_I [1/s^3], >= 0.
        kd: diagonal of K_D [1/s], > 0.
        saturation_torque: the largest wheel torque the controller commands [N m], > 0; by
            default the limited motors' stall torque (:data:`STALL_TORQUE`).
    """

    name: ClassVar[str] = "pid"

    kp: tuple[float, float, float] = _KP
    ki: tuple[float, float, float] = _KI
    kd: tuple[float, float, float] = _KD
    saturation_torque: float = STALL_TORQUE

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            value = require_vector(name, getattr(self, name), 3)
            if not all(x >= 0.0 for x in value) or (name != "ki" and not all(value)):
                raise ValueError(f"{name} must be 3 gains {'>= 0' if name == 'ki' else '> 0'}"
                                 f", got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "saturation_torque",
                           require_positive("saturation_torque", self.saturation_torque))


class PidController(ControllerSystem):
    """The PID law of the module docstring.

    .. pydrake_system::

        name: PidController
        input_ports:
        - state
        - eta_d
        - eta_d_dot
        - eta_d_ddot
        output_ports:
        - wheel_torque_command

    Its discrete state is the integral xi of e (3), updated every ``period`` by the
    clamped rule of the module docstring.

    Args:
        spec: the gains and the torque limit.
        dynamics: the controller's model of the robot.
        period: the integrator's update period [s], > 0.
    """

    def __init__(self, spec: Pid, dynamics: MecanumDynamics, period: float):
        super().__init__()
        self.spec, self.dynamics = spec, dynamics
        self.period = require_positive("period", period)
        self.gains = tuple(np.array(g) for g in (spec.kp, spec.ki, spec.kd))
        self.integral = self.DeclareDiscreteState(3)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._integrate)

    def errors(self, state, eta_d, eta_d_dot) -> tuple[np.ndarray, np.ndarray]:
        """e = eta - eta_d (yaw wrapped) and e' = Q^T nu - eta_d'."""
        e = np.asarray(state[:3], dtype=float) - eta_d
        e[2] = wrap_angle(float(e[2]))
        return e, to_inertial(state[2], state[3:]) - eta_d_dot

    def command(self, context, state, eta_d, eta_d_dot, eta_d_ddot):
        """The unscaled wheel torques and their scale factor min(1, limit / max |tau|)."""
        kp, ki, kd = self.gains
        e, e_dot = self.errors(state, eta_d, eta_d_dot)
        xi = context.get_discrete_state(self.integral).get_value()
        acceleration = eta_d_ddot - kd * e_dot - kp * e - ki * xi
        torque = self.dynamics.wheel_torques(
            inverse_dynamics(self.dynamics, state[2], state[3:], acceleration))
        peak = float(np.max(np.abs(torque)))
        return torque, min(1.0, self.spec.saturation_torque / peak) if peak > 0.0 else 1.0

    def wheel_torques(self, context, state, eta_d, eta_d_dot, eta_d_ddot) -> np.ndarray:
        torque, scale = self.command(context, state, eta_d, eta_d_dot, eta_d_ddot)
        return scale * torque

    def _integrate(self, context, discrete_state) -> None:
        state = self.state_input.Eval(context)
        reference = [port.Eval(context) for port in self.reference_inputs]
        xi = context.get_discrete_state(self.integral).get_value()
        _, scale = self.command(context, state, *reference)
        if scale == 1.0:   # clamping: no integration while the command saturates
            e, _ = self.errors(state, *reference[:2])
            xi = xi + self.period * e
        discrete_state.get_mutable_vector(self.integral).SetFromVector(xi)


def make_pid(spec: Pid, config: SimulationConfig) -> PidController:
    return PidController(spec, MecanumDynamics(config.model_robot),
                         config.period or DEFAULT_PERIOD)


register(Pid, make_pid)
