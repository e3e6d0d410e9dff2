"""An open-loop test drive of the multibody robot: its wheels servoed to constant speeds."""

from __future__ import annotations

import numpy as np
from pydrake.systems.primitives import Adder, ConstantVectorSource, Gain

from fwmr_drake.core.model import NUM_WHEELS
from fwmr_drake.core.validation import require_positive


def add_wheel_speed_servo(builder, robot, wheel_speeds, gain: float) -> None:
    """Drive ``robot``'s wheels toward constant ``wheel_speeds`` [rad/s] with the torque
    tau = gain (rho'_target - rho') [N m], from stock systems: a constant
    gain rho'_target, a ``Gain`` of -gain on the measured rho' and their ``Adder``.

    Args:
        builder: the builder that holds ``robot``.
        robot: the :class:`~fwmr_drake.drake.multibody.robot.MultibodyRobot` whose
            wheel-torque input to drive.
        wheel_speeds: the four target wheel speeds.
        gain: the servo gain [N m s/rad], > 0.
    """
    require_positive("gain", gain)
    target = builder.AddSystem(ConstantVectorSource(gain * np.asarray(wheel_speeds)))
    feedback = builder.AddSystem(Gain(-gain, NUM_WHEELS))
    adder = builder.AddSystem(Adder(2, NUM_WHEELS))
    builder.Connect(robot.wheel_speed_output_port(), feedback.get_input_port())
    builder.Connect(target.get_output_port(), adder.get_input_port(0))
    builder.Connect(feedback.get_output_port(), adder.get_input_port(1))
    builder.Connect(adder.get_output_port(), robot.wheel_torque_input_port())
