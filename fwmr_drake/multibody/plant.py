"""The Drake half of :class:`fwmr_drake.config.MultibodyRobotPlant`: the robot on its
wheels (roller-carrier or explicit rollers) and terrain, with its wheels' slip logged."""

from __future__ import annotations

from fwmr_drake.config import SimulationConfig
from fwmr_drake.multibody.explicit_rollers import add_explicit_roller_robot
from fwmr_drake.multibody.robot import add_multibody_robot
from fwmr_drake.multibody.slip import add_wheel_slip
from fwmr_drake.systems.plant import PlantPorts


def add_multibody_plant(builder, config: SimulationConfig) -> PlantPorts:
    """Add the MultibodyPlant robot of the config's spec, on its terrain; it has no
    disturbance input.

    ``spec.wheels`` picks the wheel model: ``carrier``
    (:func:`fwmr_drake.multibody.robot.add_multibody_robot`, advanced with its roller
    reset) or ``rollers`` (:func:`fwmr_drake.multibody.explicit_rollers.add_explicit_roller_robot`
    with ``spec.rollers`` rollers per wheel, advanced plainly). Besides
    ``chassis_position``, the plant logs ``slip_velocity``
    (:class:`fwmr_drake.multibody.slip.WheelSlip`), which ``Result.slip`` summarizes.
    """
    spec = config.plant
    options = {"hump": spec.hump, "time_step": spec.time_step,
               "contact_approximation": spec.contact_approximation}
    if spec.wheels == "rollers":
        robot = add_explicit_roller_robot(builder, config.robot,
                                          rollers_per_wheel=spec.rollers, **options)
    else:
        robot = add_multibody_robot(builder, config.robot, **options)

    def set_initial_state(root_context, eta, nu):
        robot.set_state(robot.plant.GetMyMutableContextFromRoot(root_context), eta, nu)

    return PlantPorts(robot.state_output_port(), robot.wheel_speed_output_port(),
                      robot.wheel_torque_input_port(), None, set_initial_state,
                      robot.advance,
                      robot.scene_graph,
                      {"chassis_position": robot.chassis_position_output_port(),
                       "slip_velocity": add_wheel_slip(builder, robot)})
