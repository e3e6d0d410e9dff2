"""The robot as a MultibodyPlant with contact: terrain, roller-carrier wheels, adapter."""

from fwmr_drake.multibody.robot import (
    CONTACT_APPROXIMATIONS, MultibodyRobot, MultibodyToPlanarAdapter,
    add_multibody_robot, add_wheel_speed_servo, advance_with_roller_reset)
from fwmr_drake.multibody.terrain import Hump

__all__ = ["CONTACT_APPROXIMATIONS", "Hump", "MultibodyRobot", "MultibodyToPlanarAdapter",
           "add_multibody_robot", "add_wheel_speed_servo", "advance_with_roller_reset"]
