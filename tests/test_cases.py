"""The cases as data: the realisable variant of Case 1 fits the robot's motors and grip."""

import numpy as np
import pytest

from fwmr_drake.core.cases import (ASYMPTOTIC_ALPHA, CASE1_ERROR, CASES, FINITE_TIME_ALPHA,
                                   REALISABLE_SCALE, case_config)
from fwmr_drake.core.config import PlanarPlant
from fwmr_drake.core.model import DcMotorParameters, wheel_jacobian_pinv
from fwmr_drake.core.results import initial_state
from fwmr_drake.drake.diagrams import simulate

MU = 1.5   # the wheels' friction with the ground (models/mecanum_robot.sdf)


def _demand(config):
    """The run's largest wheel-torque command over what the wheel can take at that
    instant (the limited stage's saturation torque at its speed, and the grip torque
    mu m g r / (4 sqrt(2)) at static load), and its largest wheel speed [rad/s]."""
    result = simulate(config.with_changes(plant=PlanarPlant(), motor="ideal"))
    robot, motor = config.robot, DcMotorParameters()
    speed = result.nu @ wheel_jacobian_pinv(robot).T
    torque = result.wheel_torque_command
    available = np.abs(motor.delivered_torque(np.sign(torque) * 1e3, speed))
    grip = MU * robot.mass * 9.81 * robot.wheel_radius / (4.0 * np.sqrt(2.0))
    return np.max(np.abs(torque) / np.minimum(available, grip)), np.max(np.abs(speed))


@pytest.mark.parametrize("alpha", [FINITE_TIME_ALPHA, ASYMPTOTIC_ALPHA])
def test_the_realisable_case1_asks_for_at_most_half_of_what_motors_and_grip_give(alpha):
    config = case_config("case1-realisable", alpha=alpha)
    _, nu0 = initial_state(config)
    np.testing.assert_allclose(nu0, 0.0, atol=1e-12)              # it starts at rest
    np.testing.assert_allclose(config.initial_error,
                               REALISABLE_SCALE * np.array(CASE1_ERROR))
    assert (config.plant.name, config.motor) == ("multibody", "limited")
    demand, speed = _demand(config)
    assert demand <= 0.5
    assert speed < DcMotorParameters().no_load_speed


def test_the_realisable_scale_is_the_largest_of_its_grid_that_fits():
    larger = tuple(0.08 * e for e in CASE1_ERROR)   # the grid's next value above 0.06
    assert REALISABLE_SCALE == 0.06
    demand, _ = _demand(case_config("case1-realisable", alpha=FINITE_TIME_ALPHA,
                                    initial_error=larger))
    assert demand > 0.5


def test_starting_case1_at_rest_is_not_enough():
    """Case 1's own pose error from rest: the law's cross term -Q e accelerates the robot
    to metres per second whatever the gains, far beyond the motors' no-load speed."""
    config = case_config("case1", initial_z2=None)
    np.testing.assert_allclose(initial_state(config)[1], 0.0, atol=1e-12)
    demand, speed = _demand(config)
    assert speed > 5.0 * DcMotorParameters().no_load_speed
    assert demand > 1.0


def test_the_default_cases_keep_their_printed_initial_errors():
    assert CASES["case1"].initial_z2 == (1.0, 0.5, -0.5)
    assert case_config("case1").initial_z2 == (1.0, 0.5, -0.5)
