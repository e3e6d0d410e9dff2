"""The robot as a MultibodyPlant with contact: terrain, roller-carrier or explicit-roller
wheels, the adapter to the planar state, the wheels' slip."""

from fwmr_drake.drake.multibody.contact import available_contact_approximations
from fwmr_drake.drake.multibody.plant import add_multibody_plant
from fwmr_drake.drake.multibody.robot import (MultibodyRobot, MultibodyToPlanarAdapter,
                                              RollerResetGuard, add_multibody_robot,
                                              add_wheel_speed_servo,
                                              advance_with_roller_reset)

__all__ = ["MultibodyRobot", "MultibodyToPlanarAdapter", "RollerResetGuard",
           "add_multibody_plant", "add_multibody_robot", "add_wheel_speed_servo",
           "advance_with_roller_reset", "available_contact_approximations"]
