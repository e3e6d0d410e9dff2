"""The planar model: kinematics, inertia, the printed-M permutation, energy balance."""

import numpy as np
import pytest

from fwmr_drake.core.model import (MecanumDynamics, RobotParameters, body_inertia,
                                   paper_printed_wheel_space_inertia,
                                   roller_axis_directions, rotation, rotation_rate,
                                   rotation_rate_times, to_body, to_inertial,
                                   wheel_jacobian, wheel_jacobian_pinv, wheel_space_inertia)

PARAMS = RobotParameters()
RNG = np.random.default_rng(0)


def test_pseudo_inverse_is_a_right_inverse_and_moore_penrose():
    jac, pinv = wheel_jacobian(PARAMS), wheel_jacobian_pinv(PARAMS)
    np.testing.assert_allclose(jac @ pinv, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(pinv, np.linalg.pinv(jac), atol=1e-12)


def test_wheel_space_inertia_is_symmetric_positive_definite():
    inertia = wheel_space_inertia(PARAMS)
    np.testing.assert_allclose(inertia, inertia.T)
    assert np.linalg.eigvalsh(inertia).min() > 0.0


def test_printed_inertia_is_ours_with_wheels_3_and_4_swapped():
    swap = np.eye(4)[[0, 1, 3, 2]]
    printed = paper_printed_wheel_space_inertia(PARAMS)
    ours = wheel_space_inertia(PARAMS)
    assert not np.allclose(printed, ours)
    np.testing.assert_allclose(swap @ ours @ swap.T, printed, rtol=1e-12)


def test_printed_inertia_with_printed_jacobian_is_not_isotropic():
    """Used with J, the printed M (wheels 3 and 4 swapped) gives different masses along x
    and y, where the M of the kinetic energy gives one mass."""
    jac = wheel_jacobian(PARAMS)
    effective = np.linalg.inv(jac @ np.linalg.inv(paper_printed_wheel_space_inertia(PARAMS))
                              @ jac.T)
    ours = np.linalg.inv(jac @ np.linalg.inv(wheel_space_inertia(PARAMS)) @ jac.T)
    assert effective[1, 1] / effective[0, 0] == pytest.approx(2.2, rel=0.05)
    assert ours[0, 0] == pytest.approx(ours[1, 1], rel=1e-12)


@pytest.mark.parametrize("nu, pattern", [
    ((1.0, 0.0, 0.0), (-1, 1, -1, 1)),   # forward: FL and RR spin backwards
    ((0.0, 1.0, 0.0), (1, 1, 1, 1)),     # sideways: all wheels alike
    ((0.0, 0.0, 1.0), (1, -1, -1, 1)),   # rotation: left pair against right pair
])
def test_pure_motions_map_to_the_expected_wheel_patterns(nu, pattern):
    speeds = MecanumDynamics(PARAMS).wheel_speeds(nu)
    scale = PARAMS.lever_arm if nu[2] else 1.0
    np.testing.assert_allclose(speeds, np.array(pattern) * scale / PARAMS.wheel_radius)


def test_kinetic_energy_in_wheel_coordinates_equals_body_coordinates():
    dynamics = MecanumDynamics(PARAMS)
    for nu in RNG.normal(size=(20, 3)):
        rho_dot = dynamics.wheel_speeds(nu)
        wheel_energy = 0.5 * rho_dot @ wheel_space_inertia(PARAMS) @ rho_dot
        chassis = 0.5 * nu @ np.diag([PARAMS.mass, PARAMS.mass, PARAMS.yaw_inertia]) @ nu
        spin = 0.5 * PARAMS.wheel_spin_inertia * rho_dot @ rho_dot
        assert wheel_energy == pytest.approx(chassis + spin, rel=1e-12)
        assert dynamics.kinetic_energy(nu) == pytest.approx(wheel_energy, rel=1e-12)


def test_paper_tau_bar_map_equals_body_inertia_form():
    """J M^-1 = M_q^-1 J+^T, so the paper's tau_bar = J M^-1 tau is B tau."""
    jac = wheel_jacobian(PARAMS)
    np.testing.assert_allclose(jac @ np.linalg.inv(wheel_space_inertia(PARAMS)),
                               MecanumDynamics(PARAMS).torque_map, atol=1e-12)
    pinv = wheel_jacobian_pinv(PARAMS)
    r, lever = PARAMS.wheel_radius, PARAMS.lever_arm
    np.testing.assert_allclose(pinv.T @ pinv, np.diag([4, 4, 4 * lever**2]) / r**2,
                               atol=1e-9)
    np.testing.assert_allclose(np.diag(body_inertia(PARAMS))[:2], PARAMS.effective_mass)


def test_power_balance_holds_and_the_rotating_frame_term_does_no_work():
    """d/dt (nu^T M_q nu / 2) = rho'.tau - D |rho'|^2 at every state."""
    params = RobotParameters(wheel_viscous_friction=0.02)
    dynamics = MecanumDynamics(params)
    for nu, tau in zip(RNG.normal(size=(20, 3)), RNG.normal(size=(20, 4))):
        power = nu @ dynamics.inertia @ dynamics.acceleration(nu, tau)
        rho_dot = dynamics.wheel_speeds(nu)
        expected = rho_dot @ tau - params.wheel_viscous_friction * rho_dot @ rho_dot
        assert power == pytest.approx(expected, rel=1e-10, abs=1e-12)


def test_free_rolling_turn_rotates_the_velocity_at_the_reduced_rate():
    """With no torque and no friction, nu' = omega (m/m_eff) (v, -u, 0): the chassis
    mass keeps its inertial velocity, the wheels' spin inertia does not carry it."""
    dynamics = MecanumDynamics(RobotParameters(wheel_viscous_friction=0.0))
    ratio = PARAMS.mass / PARAMS.effective_mass
    np.testing.assert_allclose(dynamics.acceleration([0.5, -0.2, 2.0], np.zeros(4)),
                               [2.0 * ratio * -0.2, -2.0 * ratio * 0.5, 0.0])


def test_rotation_helpers_match_the_matrices_and_broadcast():
    theta, omega = RNG.normal(size=5), RNG.normal(size=5)
    vectors = RNG.normal(size=(5, 3))
    q, q_dot = rotation(theta), rotation_rate(theta, omega)
    np.testing.assert_allclose(to_body(theta, vectors), np.einsum("kij,kj->ki", q, vectors))
    np.testing.assert_allclose(to_inertial(theta, vectors),
                               np.einsum("kji,kj->ki", q, vectors))
    np.testing.assert_allclose(rotation_rate_times(theta, omega, vectors),
                               np.einsum("kij,kj->ki", q_dot, vectors))
    step = 1e-6
    np.testing.assert_allclose(q_dot, (rotation(theta + step * omega)
                                       - rotation(theta - step * omega)) / (2 * step),
                               atol=1e-8)


def test_roller_axes_are_diagonal_and_parallel_on_diagonals():
    axes = roller_axis_directions(PARAMS)
    np.testing.assert_allclose(np.abs(axes), np.sqrt(0.5))
    np.testing.assert_allclose(axes[0], axes[2])
    np.testing.assert_allclose(axes[1], axes[3])


def test_state_rate_batches_like_single_states():
    dynamics = MecanumDynamics(PARAMS)
    states, torques = RNG.normal(size=(4, 6)), RNG.normal(size=(4, 4))
    batch = dynamics.state_rate(states, torques)
    for state, torque, row in zip(states, torques, batch):
        np.testing.assert_allclose(dynamics.state_rate(state, torque), row)
        np.testing.assert_allclose(row[:3], dynamics.pose_rate(state[:3], state[3:]))
        np.testing.assert_allclose(row[3:], dynamics.acceleration(state[3:], torque))


@pytest.mark.parametrize("field, value", [("mass", 0.0), ("wheel_radius", -0.05),
                                          ("yaw_inertia", float("nan")),
                                          ("wheel_viscous_friction", -1.0)])
def test_invalid_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        RobotParameters(**{field: value})
