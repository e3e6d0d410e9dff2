"""The Drake half of :class:`fwmr_drake.core.config.MultibodyRobotPlant`: the robot on its
wheels (roller-carrier or explicit rollers) and terrain, with its wheels' slip logged."""

from __future__ import annotations

from functools import partial

from pydrake.systems.primitives import Adder

from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.core.model import NUM_WHEELS
from fwmr_drake.drake.multibody.explicit_rollers import add_explicit_roller_robot
from fwmr_drake.drake.multibody.robot import add_multibody_robot
from fwmr_drake.drake.multibody.roller_reset import RollerReset
from fwmr_drake.drake.multibody.slip import add_wheel_slip
from fwmr_drake.drake.multibody.terrain import ground_extent, require_path_on_ground
from fwmr_drake.drake.systems.plant import PlantPorts


FALL_DEPTH = 0.5   # [m] below the ground's top face: the chassis has fallen off it


def add_multibody_plant(builder, config: SimulationConfig) -> PlantPorts:
    """Add the MultibodyPlant robot of the config's spec, on its terrain.

    ``spec.wheels`` picks the wheel model: ``carrier``
    (:func:`fwmr_drake.drake.multibody.robot.add_multibody_robot`, whose rollers the run
    resets, :class:`~fwmr_drake.drake.multibody.roller_reset.RollerReset`) or ``rollers``
    (:func:`fwmr_drake.drake.multibody.explicit_rollers.add_explicit_roller_robot` with
    ``spec.rollers`` rollers per wheel, which need no reset). Besides
    ``chassis_position``, the plant logs ``slip_velocity``
    (:class:`fwmr_drake.drake.multibody.slip.WheelSlip`), which ``Result.slip`` summarizes.

    The run's reference must stay on the ground (:func:`require_path_on_ground`, a
    ValueError before the run), and a chassis that falls :data:`FALL_DEPTH` below it
    stops the run with a :class:`~fwmr_drake.core.divergence.DivergenceError`. A nonzero
    ``config.disturbance_torque`` is added to the motors' torque at the wheel spin
    actuators, as the planar plant adds it.
    """
    spec = config.plant
    options = {"hump": spec.hump, "time_step": spec.time_step,
               "contact_approximation": spec.contact_approximation}
    if spec.wheels == "rollers":
        robot = add_explicit_roller_robot(builder, config.robot,
                                          rollers_per_wheel=spec.rollers, **options)
    else:
        robot = add_multibody_robot(builder, config.robot, **options)
    ground_geometry = robot.plant.GetCollisionGeometriesForBody(
        robot.plant.GetBodyByName("ground"))[0]
    require_path_on_ground(robot.scene_graph, ground_geometry, config)
    wheel_torque, disturbance = robot.wheel_torque_input_port(), None
    if any(config.disturbance_torque):
        adder = builder.AddNamedSystem("wheel_torque_and_disturbance",
                                       Adder(2, NUM_WHEELS))
        builder.Connect(adder.get_output_port(), wheel_torque)
        wheel_torque, disturbance = adder.get_input_port(0), adder.get_input_port(1)

    def set_initial_state(root_context, eta, nu):
        robot.set_state(robot.plant.GetMyMutableContextFromRoot(root_context), eta, nu)

    def check(root_context):
        position = robot.chassis_position_output_port().Eval(
            robot.adapter.GetMyContextFromRoot(root_context))
        if position[2] < -FALL_DEPTH:
            centre, half = ground_extent(robot.scene_graph, ground_geometry)
            now = root_context.get_time()
            raise DivergenceError(
                f"the robot fell off the multibody ground at t = {now:.4g} s: chassis at "
                f"({position[0]:.1f}, {position[1]:.1f}, {position[2]:.2f}) m, the ground "
                f"covers |x - {centre[0]:g}| <= {half[0]:g} m, |y - {centre[1]:g}| <= "
                f"{half[1]:g} m; likely cause: the robot left its reference path", now)

    return PlantPorts(robot.state_output_port(), robot.wheel_speed_output_port(),
                      wheel_torque, disturbance, set_initial_state,
                      partial(RollerReset, robot) if robot.roller_carrier else None,
                      robot.scene_graph,
                      {"chassis_position": robot.chassis_position_output_port(),
                       "slip_velocity": add_wheel_slip(builder, robot)}, check)
