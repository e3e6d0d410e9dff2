"""Planar model of the four-wheeled mecanum robot and its DC motors (pure numpy, no Drake).

Conventions (the paper's, with its printed equations corrected where noted):

* ``eta = (x, y, theta)`` is the pose in the inertial frame and ``nu = (u, v, omega)``
  the velocity in the body frame, with ``nu = Q(theta) eta'`` (paper eq.
  ``relation in speeds``).
* Wheels are numbered as in the paper's ``J``: 1 front-left, 2 rear-left, 3 rear-right,
  4 front-right (x forward, y left). The roller axes of diagonal wheels are parallel
  (an "X" configuration); see :func:`roller_axis_directions`.
* The body-frame dynamics follow from Lagrange-d'Alembert with the roller constraint
  ``rho' = J+ nu``::

      M_q nu' = J+^T (tau + tau_d - D rho') + m omega (v, -u, 0)

  where ``M_q = diag(m, m, Iz) + Im J+^T J+ = diag(m_eff, m_eff, Iz_eff)``. The last term
  is the rotating-frame (Coriolis) term of the chassis mass, which the paper's eq.
  ``final dynamics`` leaves out; the wheel spin inertia does not carry it. Solved for
  nu' (:meth:`MecanumDynamics.state_rate`)::

      eta' = Q^T nu
      nu'  = M_q^-1 J+^T (tau + tau_d - D J+ nu) + omega (m / m_eff) (v, -u, 0)

Every function broadcasts over leading batch dimensions: ``theta`` of shape ``(...)``
gives ``Q`` of shape ``(..., 3, 3)``, and ``nu`` of shape ``(..., 3)`` gives the drift of
shape ``(..., 3)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from fwmr_drake.core.components import Vector3, cos, pack, sin, unpack
from fwmr_drake.core.validation import (require_instance, require_non_negative,
                                        require_positive, set_checked)

NUM_WHEELS = 4   # the columns of J: front-left, rear-left, rear-right, front-right


@dataclass(frozen=True)
class RobotParameters:
    """Physical parameters of the robot, defaulting to the Nexus 4WD mecanum robot.

    The values come from the Nexus robot's published description. The centre of mass
    sits 6.8 mm behind the geometric centre on the real robot; the planar model places it
    at the centre, which changes no kinematics and shifts yaw inertia by m d^2 ~ 2e-4.

    Attributes:
        mass: total mass m [kg], wheels included.
        yaw_inertia: Iz about the centre of mass [kg m^2], wheels included.
        wheel_radius: r [m].
        half_wheelbase: l1, longitudinal distance centre to wheel axle [m].
        half_track: l2, lateral distance centre to wheel centre [m].
        wheel_spin_inertia: Im, inertia of one wheel (and its drive train) about its axle
            [kg m^2].
        wheel_viscous_friction: D, viscous friction of each wheel joint [N m s/rad]. The
            Nexus files give none. The default, 1e-3 N m s/rad, is the order of the
            bearing and gearbox drag of a small geared DC motor reflected to the wheel: at
            10 rad/s it costs 0.01 N m, about 1% of the motor's stall torque.
    """

    mass: float = 4.6016
    yaw_inertia: float = 0.1530
    wheel_radius: float = 0.050
    half_wheelbase: float = 0.150
    half_track: float = 0.150
    wheel_spin_inertia: float = 4.80e-4
    wheel_viscous_friction: float = 1.0e-3

    def __post_init__(self) -> None:
        set_checked(self, require_positive, "mass", "yaw_inertia", "wheel_radius",
                    "half_wheelbase", "half_track", "wheel_spin_inertia")
        set_checked(self, require_non_negative, "wheel_viscous_friction")

    @property
    def lever_arm(self) -> float:
        """L = l1 + l2, the yaw lever arm of the wheel speeds [m]."""
        return self.half_wheelbase + self.half_track

    @property
    def effective_mass(self) -> float:
        """m_eff = m + 4 Im / r^2, the translational inertia seen by the wheels [kg]."""
        return self.mass + 4.0 * self.wheel_spin_inertia / self.wheel_radius**2


class YawMatrix(tuple):
    """A 3x3 matrix of the form ``[[a, b, 0], [-b, a, 0], [0, 0, c]]`` as ``(a, b, c)``,
    applied to a :class:`~fwmr_drake.core.components.Vector3` with ``@``.

    The yaw rotation and its relatives have this form: ``Q(theta)`` (:meth:`rotation`)
    is ``(cos theta, sin theta, 1)``, its transpose ``(cos theta, -sin theta, 1)`` and its
    rate ``Q' = omega dQ/dtheta`` (:meth:`rate`) ``(-omega sin theta, omega cos theta,
    0)``. The entries are floats for one angle, arrays of shape ``(...)`` for a batch of
    angles, or Drake's scalars.
    """

    __slots__ = ()

    @classmethod
    def rotation(cls, theta) -> "YawMatrix":
        """Q(theta), the inertial-to-body rotation: nu = Q eta' (eq. ``relation in
        speeds``)."""
        return cls((cos(theta), sin(theta), 1.0))

    @property
    def T(self) -> "YawMatrix":
        """The transpose (for Q, the body-to-inertial rotation Q^T)."""
        a, b, c = self
        return YawMatrix((a, -b, c))

    def rate(self, omega) -> "YawMatrix":
        """Q' = omega dQ/dtheta, for this matrix Q = Q(theta) turning at the yaw rate
        ``omega``."""
        a, b, _ = self
        return YawMatrix((-omega * b, omega * a, 0.0))

    def __matmul__(self, vector: Vector3) -> Vector3:
        a, b, c = self
        x, y, z = vector
        return Vector3((a * x + b * y, a * y - b * x, c * z))

    def matrix(self) -> np.ndarray:
        """The matrix itself, shape ``(..., 3, 3)``."""
        a, b, c = np.broadcast_arrays(*(np.asarray(entry, dtype=float) for entry in self))
        zero = np.zeros_like(a)
        return np.stack([np.stack([a, b, zero], -1), np.stack([-b, a, zero], -1),
                         np.stack([zero, zero, c], -1)], -2)


def rotation(theta):
    """Q(theta) (:meth:`YawMatrix.rotation`) as a matrix, shape ``(..., 3, 3)`` for
    yaw angles of shape ``(...)``."""
    return YawMatrix.rotation(np.asarray(theta, dtype=float)).matrix()


def rotation_rate(theta, omega):
    """Q'(theta, omega) = omega dQ/dtheta as a matrix, shape ``(..., 3, 3)``."""
    return YawMatrix.rotation(np.asarray(theta, dtype=float)).rate(omega).matrix()


def to_body(theta, vector):
    """Q(theta) vector; shapes ``(...)`` and ``(..., 3)``."""
    return (YawMatrix.rotation(theta) @ Vector3.of(vector)).array()


def to_inertial(theta, vector):
    """Q(theta)^T vector; shapes ``(...)`` and ``(..., 3)``."""
    return (YawMatrix.rotation(theta).T @ Vector3.of(vector)).array()


def rotation_rate_times(theta, omega, vector):
    """Q'(theta, omega) vector = omega dQ/dtheta vector."""
    return (YawMatrix.rotation(theta).rate(omega) @ Vector3.of(vector)).array()


def inverse_dynamics(dynamics: "MecanumDynamics", theta: float, nu, eta_ddot) -> np.ndarray:
    """The commanded body acceleration tau_bar that gives the pose the acceleration
    ``eta_ddot`` on the model (computed torque): from nu = Q eta',
    nu' = Q' eta' + Q eta'' = f(nu) + tau_bar, so

        tau_bar = Q eta'' + Q' Q^T nu - f(nu)."""
    nu = np.asarray(nu, dtype=float)
    return (to_body(theta, eta_ddot) + rotation_rate_times(theta, nu[2], to_inertial(theta, nu))
            - dynamics.drift(nu))


def wheel_jacobian(params: RobotParameters) -> np.ndarray:
    """J (3 x 4), body velocity from wheel speeds: nu = J rho' (paper, as printed)."""
    k = 1.0 / params.lever_arm
    return params.wheel_radius / 4.0 * np.array([[-1.0, 1.0, -1.0, 1.0],
                                                 [1.0, 1.0, 1.0, 1.0],
                                                 [k, -k, -k, k]])


def wheel_jacobian_pinv(params: RobotParameters) -> np.ndarray:
    """J+ = J^T (J J^T)^-1 (4 x 3), wheel speeds from body velocity: rho' = J+ nu.

    This is the paper's ``J-dagger`` (eq. ``rho dot``) with the factor 1/r that the
    printed matrix lacks.
    """
    lever = params.lever_arm
    return np.array([[-1.0, 1.0, lever],
                     [1.0, 1.0, -lever],
                     [-1.0, 1.0, -lever],
                     [1.0, 1.0, lever]]) / params.wheel_radius


def wheel_positions(params: RobotParameters) -> np.ndarray:
    """Wheel centres in the body frame (4 x 2): FL, RL, RR, FR."""
    a, b = params.half_wheelbase, params.half_track
    return np.array([[a, b], [-a, b], [-a, -b], [a, -b]])


def roller_axis_directions(params: RobotParameters) -> np.ndarray:
    """Unit axes (4 x 2) of the roller touching the ground, in the body frame.

    Row i of ``r J+`` is ``(s_x, s_y, p_i x s)`` with ``s`` the roller axis scaled to
    (+-1, +-1) and ``p_i`` the wheel centre: the constraint is that the hub velocity
    along the roller axis equals the rim speed's projection on it.
    """
    scaled = params.wheel_radius * wheel_jacobian_pinv(params)[:, :2]
    return scaled / np.linalg.norm(scaled, axis=1, keepdims=True)


def body_inertia(params: RobotParameters) -> np.ndarray:
    """M_q = diag(m, m, Iz) + Im J+^T J+ (3 x 3), the inertia in body coordinates."""
    pinv = wheel_jacobian_pinv(params)
    return (np.diag([params.mass, params.mass, params.yaw_inertia])
            + params.wheel_spin_inertia * pinv.T @ pinv)


def wheel_space_inertia(params: RobotParameters) -> np.ndarray:
    """M = J^T diag(m, m, Iz) J + Im I4 (4 x 4), from the kinetic energy.

    The kinetic energy is 0.5 nu^T diag(m, m, Iz) nu + 0.5 Im |rho'|^2 with nu = J rho'.
    """
    jac = wheel_jacobian(params)
    return (jac.T @ np.diag([params.mass, params.mass, params.yaw_inertia]) @ jac
            + params.wheel_spin_inertia * np.eye(4))


def paper_printed_wheel_space_inertia(params: RobotParameters) -> np.ndarray:
    """The paper's printed M (eq. ``equ of motion in rho``), kept for comparison.

    It equals :func:`wheel_space_inertia` with wheels 3 and 4 swapped.
    """
    m1 = params.yaw_inertia * params.wheel_radius**2 / (16.0 * params.lever_arm**2)
    m2 = params.mass * params.wheel_radius**2 / 8.0
    gamma = m1 + m2 + params.wheel_spin_inertia
    return np.array([[gamma, -m1, m1, m2 - m1],
                     [-m1, gamma, m2 - m1, m1],
                     [m1, m2 - m1, gamma, -m1],
                     [m2 - m1, m1, -m1, gamma]])


@dataclass(frozen=True)
class MecanumDynamics:
    """The body-frame dynamics nu' = f(nu) + B (tau + tau_d), with constant matrices.

    ``f`` is the drift, the paper's ``F nu`` with the rotating-frame term added, and
    ``B = M_q^-1 J+^T`` maps wheel torques to body accelerations, so that the paper's
    ``tau_bar = J M^-1 tau`` equals ``B tau`` (with M the wheel-space inertia of
    :func:`wheel_space_inertia`).

    The controller and the plant both use this class, so the model cancellation in the
    control law is exact when the parameters match.
    """

    params: RobotParameters = field(default_factory=RobotParameters)

    def __post_init__(self) -> None:
        require_instance("params", self.params, RobotParameters)

    @cached_property
    def wheel_speed_map(self) -> np.ndarray:
        """J+ (4 x 3)."""
        return wheel_jacobian_pinv(self.params)

    @cached_property
    def inertia(self) -> np.ndarray:
        """M_q (3 x 3)."""
        return body_inertia(self.params)

    @cached_property
    def torque_map(self) -> np.ndarray:
        """B = M_q^-1 J+^T (3 x 4)."""
        return np.linalg.solve(self.inertia, self.wheel_speed_map.T)

    @cached_property
    def damping_map(self) -> tuple:
        """-M_q^-1 J+^T D J+ (3 x 3, as nested rows), the viscous part of the drift."""
        matrix = -self.params.wheel_viscous_friction * self.torque_map @ self.wheel_speed_map
        return tuple(map(tuple, matrix.tolist()))

    @cached_property
    def coriolis_gain(self) -> tuple:
        """m / m_eff along body x and y (M_q's first two entries are m_eff): the
        rotating-frame term's weights."""
        return tuple(float(x) for x in self.params.mass / np.diag(self.inertia)[:2])

    @cached_property
    def torque_allocation(self) -> np.ndarray:
        """J^T M_q (4 x 3), body acceleration to minimum-norm wheel torques."""
        return wheel_jacobian(self.params).T @ self.inertia

    def drift(self, nu):
        """f(nu), the body acceleration with zero wheel torque (:meth:`drift_components`),
        for ``nu`` a :class:`~fwmr_drake.core.components.Vector3` or an array of shape
        ``(..., 3)`` (then so is f)."""
        if not isinstance(nu, Vector3):
            return self.drift(Vector3.of(nu)).array()
        return Vector3(self.drift_components(*nu))

    def drift_components(self, u, v, omega) -> tuple:
        """The components of the drift at nu = (u, v, omega)::

            f(nu) = -M_q^-1 J+^T D J+ nu + omega (m / m_eff) (v, -u, 0)
        """
        (a, b, c), (d, e, f), (g, h, i) = self.damping_map
        gain_u, gain_v = self.coriolis_gain
        return (a * u + b * v + c * omega + gain_u * omega * v,
                d * u + e * v + f * omega - gain_v * omega * u,
                g * u + h * v + i * omega)

    def acceleration(self, nu, wheel_torque) -> np.ndarray:
        """nu' = M_q^-1 J+^T tau + f(nu) for wheel torques ``tau`` of shape ``(..., 4)``,
        shape ``(..., 3)``."""
        return (self._actuation(wheel_torque) + self.drift(Vector3.of(nu))).array()

    def state_rate(self, state, wheel_torque) -> np.ndarray:
        """The derivative of the state ``(eta, nu)`` (shape ``(..., 6)``) under the wheel
        torques ``tau`` (shape ``(..., 4)``), on its components::

            eta' = Q^T nu
            nu'  = M_q^-1 J+^T (tau - D J+ nu) + omega (m / m_eff) (v, -u, 0)
                 = M_q^-1 J+^T tau + f(nu)

        (Drake's plant evaluates it at every stage of every step: written on the
        components, it builds no vector between its input and its output.)
        """
        _, _, theta, u, v, omega = unpack(state)
        cos_theta, sin_theta = cos(theta), sin(theta)
        actuation_u, actuation_v, actuation_omega = self._actuation(wheel_torque)
        drift_u, drift_v, drift_omega = self.drift_components(u, v, omega)
        return pack(cos_theta * u - sin_theta * v, sin_theta * u + cos_theta * v, omega,
                    actuation_u + drift_u, actuation_v + drift_v,
                    actuation_omega + drift_omega)

    def _actuation(self, wheel_torque) -> Vector3:
        """M_q^-1 J+^T tau."""
        return Vector3.of(np.asarray(wheel_torque) @ self.torque_map.T)

    def wheel_torques(self, tau_bar):
        """tau = J^T M_q tau_bar, the minimum-norm solution of B tau = tau_bar, shape
        ``(..., 4)``."""
        return np.asarray(tau_bar, dtype=float) @ self.torque_allocation.T

    def wheel_speeds(self, nu):
        """rho' = J+ nu, shape ``(..., 4)``."""
        return np.asarray(nu) @ self.wheel_speed_map.T

    def pose_rate(self, eta, nu):
        """eta' = Q(theta)^T nu, shape ``(..., 3)``."""
        return to_inertial(np.asarray(eta)[..., 2], nu)

    def kinetic_energy(self, nu):
        """0.5 nu^T M_q nu, shape ``(...)``."""
        nu = np.asarray(nu, dtype=float)
        return 0.5 * np.einsum("...i,ij,...j->...", nu, self.inertia, nu)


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

    def required_voltage(self, torque, wheel_speed):
        """The drive voltage that produces ``torque`` at ``wheel_speed``:
        V = R tau / (eta_g N k_t) + N k_t rho' [V] (unclipped)."""
        back_emf = self.back_emf_per_wheel_speed * np.asarray(wheel_speed, dtype=float)
        return self.armature_resistance * np.asarray(torque) / self.wheel_torque_per_amp \
            + back_emf

    def delivered_torque(self, torque_command, wheel_speed):
        """Wheel torque under supply-voltage saturation and back-EMF.

        The drive asks for the voltage that produces the commanded torque at the present
        speed (:meth:`required_voltage`), clips it to +-V_s, and the motor delivers
        tau = eta_g N k_t (V - N k_t rho') / R. Below saturation the command passes
        unchanged.
        """
        back_emf = self.back_emf_per_wheel_speed * np.asarray(wheel_speed, dtype=float)
        voltage = np.clip(self.required_voltage(torque_command, wheel_speed),
                          -self.supply_voltage, self.supply_voltage)
        return self.wheel_torque_per_amp * (voltage - back_emf) / self.armature_resistance
