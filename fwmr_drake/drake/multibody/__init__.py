"""The robot as a MultibodyPlant with contact: terrain, roller-carrier or explicit-roller
wheels, the adapter to the planar state, the roller reset, the wheels' slip."""

from fwmr_drake.drake.multibody.adapter import MultibodyToPlanarAdapter
from fwmr_drake.drake.multibody.contact import available_contact_approximations
from fwmr_drake.drake.multibody.plant import add_multibody_plant
from fwmr_drake.drake.multibody.robot import MultibodyRobot, add_multibody_robot
from fwmr_drake.drake.multibody.roller_reset import RollerReset, advance_with_roller_reset
from fwmr_drake.drake.multibody.servo import add_wheel_speed_servo

__all__ = ["MultibodyRobot", "MultibodyToPlanarAdapter", "RollerReset",
           "add_multibody_plant", "add_multibody_robot", "add_wheel_speed_servo",
           "advance_with_roller_reset", "available_contact_approximations"]
