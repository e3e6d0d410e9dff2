"""Kinematics between the multibody robot's state and the planar model (pure numpy).

The multibody robot's chassis is a free body. Its floating joint gives the orientation as
a unit quaternion ``(w, x, y, z)``, the position of the chassis origin (the geometric
centre on the axle line), the angular velocity and the origin's translational velocity,
all in the world frame. The planar model needs the pose ``eta = (x, y, theta)`` and the
body velocity ``nu = (u, v, omega)`` in the chassis *yaw* frame, which on tilted ground
(over the hump) is the heading frame, not the chassis frame.

Each wheel of the roller-carrier model has two joint rates: the spin rate rho'_i about
the axle a_i and the roller rate phi'_i about the contact roller's axis s_i (both fixed
in the chassis when the roller angle is zero). Rolling without slip puts the contact
point at rest, which on flat ground reads, for the hub velocity h_i in the plane,

    h_i = r rho'_i (a_i x z) + r phi'_i (s_i x z).

The component along s_i is the mecanum constraint r rho'_i = sqrt(2) s_i . h_i, row i
of r J+ (paper eq. ``rho dot``, rho' = J+ nu); the component across s_i is taken up by
the free roller.
"""

from __future__ import annotations

import numpy as np

from fwmr_drake.core.components import pack, unpack
from fwmr_drake.core.model import RobotParameters, roller_axis_directions, wheel_positions

#: Sign of each wheel's spin axis along body y (front-left, rear-left, rear-right,
#: front-right). With the roller axes of
#: :func:`fwmr_drake.core.model.roller_axis_directions` these make
#: s_i . (a_i x z) = +1/sqrt(2), so that the spin rates are rho' = J+ nu.
SPIN_AXIS_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0])


def spin_axes() -> np.ndarray:
    """Wheel spin axes a_i (4 x 3) in the chassis frame, along -+y."""
    axes = np.zeros((4, 3))
    axes[:, 1] = SPIN_AXIS_SIGNS
    return axes


def roller_axes(params: RobotParameters) -> np.ndarray:
    """Contact roller axes s_i (4 x 3) in the chassis frame, horizontal unit vectors."""
    axes = np.zeros((4, 3))
    axes[:, :2] = roller_axis_directions(params)
    return axes


def planar_state(quaternion, position, angular_velocity, velocity) -> np.ndarray:
    """The planar state (x, y, theta, u, v, omega) of the chassis, shape (..., 6).

    Args:
        quaternion: chassis orientation (w, x, y, z) in the world, shape (..., 4).
        position: chassis origin in the world, shape (..., 3).
        angular_velocity: chassis angular velocity in the world, shape (..., 3).
        velocity: velocity of the chassis origin in the world, shape (..., 3).

    Returns:
        ``theta`` is the heading, atan2(R_10, R_00), in (-pi, pi]; ``omega`` its exact
        rate; ``(u, v)`` the horizontal velocity of the chassis origin in the heading
        frame. On level ground ``omega`` is the yaw rate and ``(u, v)`` the body
        velocity.

    The heading is that of the first column c = R e_x of the chassis rotation R, which
    is Drake's ``RotationMatrix(Quaternion(q / |q|))`` (pydrake's ``Quaternion`` takes
    only a unit q; here q need not be one). Only c and its rate w x c are needed, so
    they are written out on components (see :mod:`fwmr_drake.core.components`): the
    adapter calls this for one state several times per control period, where building
    Drake's rotation, or stacking small arrays, would cost more than the rest of the
    adapter; and it broadcasts over logged states.
    """
    qw, qx, qy, qz = unpack(quaternion)
    scale = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    # The first column c = R e_x of the rotation matrix, and its rate w x c.
    r00 = 1.0 - scale * (qy * qy + qz * qz)
    r10 = scale * (qx * qy + qw * qz)
    r20 = scale * (qx * qz - qw * qy)
    wx, wy, wz = unpack(angular_velocity)
    dr00 = wy * r20 - wz * r10
    dr10 = wz * r00 - wx * r20
    theta = np.arctan2(r10, r00)
    omega = (r00 * dr10 - r10 * dr00) / (r00 * r00 + r10 * r10)
    c, s = np.cos(theta), np.sin(theta)
    px, py, _ = unpack(position)
    vx, vy, _ = unpack(velocity)
    return pack(px, py, theta, c * vx + s * vy, c * vy - s * vx, omega)


def rolling_joint_rates(params: RobotParameters, nu) -> tuple[np.ndarray, np.ndarray]:
    """Spin and roller rates (rho', phi'), each shape (..., 4), for body velocity ``nu``.

    They solve h_i = r rho'_i (a_i x z) + r phi'_i (s_i x z) on flat ground, with
    h_i = (u - omega y_i, v + omega x_i) the velocity of hub i. ``rho'`` equals J+ nu.
    """
    nu = np.asarray(nu, dtype=float)
    centres = wheel_positions(params)
    hub = np.stack([nu[..., None, 0] - nu[..., None, 2] * centres[:, 1],
                    nu[..., None, 1] + nu[..., None, 2] * centres[:, 0]], -1)
    z = np.array([0.0, 0.0, 1.0])
    rolling = np.cross(spin_axes(), z)[:, :2]        # a_i x z, (4, 2)
    free = np.cross(roller_axes(params), z)[:, :2]   # s_i x z, (4, 2)
    basis = params.wheel_radius * np.stack([rolling, free], -1)   # (4, 2, 2)
    rates = np.linalg.solve(basis, hub[..., None])[..., 0]        # (..., 4, 2)
    return rates[..., 0], rates[..., 1]
