"""Pure kinematics of the multibody robot and the hump profile."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix

from fwmr_drake.core.config import Hump
from fwmr_drake.core.model import RobotParameters, wheel_jacobian_pinv, wheel_positions
from fwmr_drake.drake.multibody.kinematics import (planar_state, roller_axes,
                                                   rolling_joint_rates, spin_axes)

PARAMS = RobotParameters()
finite = st.floats(-2.0, 2.0)


def test_spin_axes_make_the_no_slip_condition_row_of_r_jplus():
    """s_i . (a_i x z) = 1/sqrt(2) for every wheel: spin axes -y, +y, -y, +y."""
    rolling = np.cross(spin_axes(), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(np.sum(roller_axes(PARAMS) * rolling, axis=1),
                               np.full(4, 1.0 / np.sqrt(2.0)))
    np.testing.assert_array_equal(spin_axes()[:, 1], [-1, 1, -1, 1])


@settings(max_examples=50, deadline=None, derandomize=True)
@given(finite, finite, finite)
def test_rolling_rates_are_jplus_nu_and_leave_the_contact_at_rest(u, v, omega):
    nu = np.array([u, v, omega])
    spin, roller = rolling_joint_rates(PARAMS, nu)
    np.testing.assert_allclose(spin, wheel_jacobian_pinv(PARAMS) @ nu, atol=1e-9)
    z = np.array([0.0, 0.0, 1.0])
    centres = np.column_stack([wheel_positions(PARAMS), np.zeros(4)])
    hub = np.array([u, v, 0.0]) + np.cross([0.0, 0.0, omega], centres)
    contact = (hub - PARAMS.wheel_radius * (spin[:, None] * np.cross(spin_axes(), z)
                                           + roller[:, None] * np.cross(roller_axes(PARAMS), z)))
    np.testing.assert_allclose(contact, 0.0, atol=1e-9)


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.floats(-3.1, 3.1), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),
       st.floats(0.5, 2.0))
def test_planar_state_heading_is_that_of_drakes_rotation_of_the_normalized_quaternion(
        yaw, pitch, roll, scale):
    """theta = atan2(R_10, R_00) with R = RotationMatrix(Quaternion(q / |q|)): planar_state
    normalizes a quaternion that is not of unit length, as Drake's rotation needs."""
    attitude = RotationMatrix(RollPitchYaw(roll, pitch, yaw))
    quaternion = scale * attitude.ToQuaternion().wxyz()
    rotation = RotationMatrix(Quaternion(quaternion / np.linalg.norm(quaternion))).matrix()
    theta = planar_state(quaternion, np.zeros(3), np.zeros(3), np.zeros(3))[2]
    assert theta == pytest.approx(np.arctan2(rotation[1, 0], rotation[0, 0]), abs=1e-12)
    if abs(scale - 1.0) > 1e-3:
        with pytest.raises((RuntimeError, ValueError), match="not normalized"):
            Quaternion(quaternion)


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.floats(-3.1, 3.1), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),
       finite, finite, finite)
def test_planar_state_heading_rate_is_the_derivative_of_the_heading(yaw, pitch, roll,
                                                                    wx, wy, wz):
    """omega is d(theta)/dt also when the chassis is tilted (over the hump)."""
    omega_world = np.array([wx, wy, wz])
    rotation = RotationMatrix(RollPitchYaw(roll, pitch, yaw)).matrix()

    def heading(matrix):
        quaternion = RotationMatrix(matrix).ToQuaternion().wxyz()
        return planar_state(quaternion, np.zeros(3), np.zeros(3), np.zeros(3))[2]

    h = 1e-6
    skew = np.array([[0, -wz, wy], [wz, 0, -wx], [-wy, wx, 0]])
    ahead = RotationMatrix.ProjectToRotationMatrix(rotation + h * skew @ rotation).matrix()
    behind = RotationMatrix.ProjectToRotationMatrix(rotation - h * skew @ rotation).matrix()
    expected = np.angle(np.exp(1j * (heading(ahead) - heading(behind)))) / (2 * h)
    quaternion = RotationMatrix(rotation).ToQuaternion().wxyz()
    state = planar_state(quaternion, np.zeros(3), omega_world, np.zeros(3))
    np.testing.assert_allclose(state[5], expected, atol=1e-5)


def test_planar_state_expresses_velocity_in_the_heading_frame():
    yaw = 0.7
    quaternion = RotationMatrix(RollPitchYaw(0.0, 0.0, yaw)).ToQuaternion().wxyz()
    velocity = np.array([np.cos(yaw), np.sin(yaw), 0.0]) * 0.4
    state = planar_state(quaternion, [1.0, 2.0, 0.05], [0.0, 0.0, 0.3], velocity)
    np.testing.assert_allclose(state, [1.0, 2.0, yaw, 0.4, 0.0, 0.3], atol=1e-12)


def test_hump_profile_has_the_requested_height_and_length():
    hump = Hump(height=0.025, length=0.30, x=1.5)
    assert np.isclose(hump.radius, 0.4625)
    np.testing.assert_allclose(hump.profile([1.5, 1.35, 1.65, 0.0, 3.0]),
                               [0.025, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert 0.0 < hump.profile(1.4) < 0.025
