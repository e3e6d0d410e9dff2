"""The paper's Gazebo pipeline as Drake systems: how the paper's own simulation moved the
robot, for comparison with the plants that move it through its wheels.

In the paper's Gazebo-ROS set-up the robot is not driven through its wheels: the wheels
are frictionless and the ``nexus_ros_force_based_move`` plugin pushes the base link
towards a commanded body velocity. The paper's controller turns its wheel torques into
that command with an Euler step of its own model at the 0.01 s control period ("these
torques are then incorporated to update the position and velocity states in discrete
setting"). Two systems reproduce the pipeline:

* :class:`VelocityCommandConverter`: nu_cmd = s_k + h (f(s_k) + B tau), where the base
  s_k is either the controller's own Euler-integrated velocity (s_(k+1) = nu_cmd, the
  default) or the velocity measured at t_k (the Euler step re-based on odometry);
* :class:`ForceBasedMoveBody`: a planar rigid body with the robot's mass and yaw
  inertia, pushed by F = k_xy (u_cmd - u, v_cmd - v) along body x and y and
  tau_z = k_yaw (w_cmd - w), stepped at 1 ms with semi-implicit Euler as Gazebo's ODE
  world does. The plugin optionally clips the command from above (0.6 m/s, 0.5 rad/s).

Re-basing on the measured velocity makes the P loop push with 15 h a ~ 0.15 a N where
the model needs m a ~ 4.6 a N, so only ~3% of the commanded acceleration is realised;
the loop then drifts by metres. The integrating converter is the working reading.

The plugin publishes odometry at 25 Hz; :func:`add_gazebo_plant`
holds the body's state at that rate to form what the controller measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import ZeroOrderHold

from fwmr_drake.core.config import GazeboPlant, SimulationConfig
from fwmr_drake.core.model import (NUM_WHEELS, MecanumDynamics, RobotParameters, to_body,
                                   to_inertial)
from fwmr_drake.core.validation import (require_finite_signal, require_flag,
                                        require_non_negative, require_positive,
                                        require_vector, set_checked)
from fwmr_drake.drake.systems.plant import PlanarState, PlantPorts


@dataclass(frozen=True)
class GazeboParameters:
    """The Gazebo pipeline: the force-based-move plugin of the Nexus description
    (``nexus_4wd_mecanum.gazebo``) and how the controller feeds it.

    Attributes:
        integrate_command: base the Euler step on the controller's own integrated
            velocity (True) or on the velocity measured at each control instant.
        velocity_gain_xy: x and y velocity P gains [N/(m/s)].
        velocity_gain_yaw: yaw-rate P gain [N m/(rad/s)].
        physics_step: Gazebo's world step [s].
        odometry_period: the period of the ``odom`` topic [s]; 0 measures the body's
            state continuously.
        clip_commands: clip the command from above, as the plugin does.
        max_velocity_xy: the plugin's ``max_x_velocity`` and ``max_y_velocity`` [m/s].
        max_yaw_rate: the plugin's ``max_yaw_velocity`` [rad/s].
    """

    integrate_command: bool = True
    velocity_gain_xy: float = 15.0
    velocity_gain_yaw: float = 1.0
    physics_step: float = 1e-3
    odometry_period: float = 0.04
    clip_commands: bool = False
    max_velocity_xy: float = 0.6
    max_yaw_rate: float = 0.5

    def __post_init__(self) -> None:
        set_checked(self, require_positive, "velocity_gain_xy", "velocity_gain_yaw",
                    "physics_step", "max_velocity_xy", "max_yaw_rate")
        set_checked(self, require_non_negative, "odometry_period")
        set_checked(self, require_flag, "integrate_command", "clip_commands")

    @classmethod
    def of(cls, spec: GazeboPlant) -> "GazeboParameters":
        """The pipeline of a :class:`fwmr_drake.core.config.GazeboPlant` spec."""
        return cls(integrate_command=not spec.rebased, clip_commands=spec.clipped)


def euler_velocity_command(nu, wheel_torque, dynamics: MecanumDynamics, period: float):
    """nu + period (f(nu) + B tau): one Euler step of the nominal model."""
    return np.asarray(nu, dtype=float) + period * dynamics.acceleration(nu, wheel_torque)


def force_based_move_step(pose, world_velocity, command, params: RobotParameters,
                          plugin: GazeboParameters):
    """One physics step of the plugin-driven body; returns the new pose and velocity.

    Args:
        pose: (x, y, theta).
        world_velocity: (x', y', theta') in the inertial frame, the body's state.
        command: the body velocity command (u, v, omega).

    The force acts along the body axes; the velocity is updated first and the pose with
    the new velocity (semi-implicit Euler).
    """
    command = np.asarray(command, dtype=float)
    if plugin.clip_commands:
        limit = (plugin.max_velocity_xy, plugin.max_velocity_xy, plugin.max_yaw_rate)
        command = np.minimum(command, limit)
    theta = pose[2]
    nu = to_body(theta, world_velocity)
    gains = (plugin.velocity_gain_xy, plugin.velocity_gain_xy, plugin.velocity_gain_yaw)
    inertia = (params.mass, params.mass, params.yaw_inertia)
    body_acceleration = np.multiply(gains, command - nu) / inertia
    velocity = world_velocity + plugin.physics_step * to_inertial(theta, body_acceleration)
    return pose + plugin.physics_step * velocity, velocity


class VelocityCommandConverter(LeafSystem):
    """Wheel torques to a body velocity command, by an Euler step of the nominal model.

    .. pydrake_system::

        name: VelocityCommandConverter
        input_ports:
        - wheel_torque
        - state
        output_ports:
        - velocity_command

    The discrete state is the base velocity s_k, initialised to the measured velocity
    nu of ``state`` (a :class:`~fwmr_drake.drake.systems.plant.PlanarState`).
    ``velocity_command`` =
    s_k + h (f(s_k) + B tau) with tau the present ``wheel_torque`` [N m] (4), which the
    controller holds over the period; it depends on ``wheel_torque`` and the discrete
    state only. At t = h, 2h, ... the base becomes the command (``integrate``) or, at
    t = 0, h, 2h, ..., the measured velocity.

    Args:
        params: the controller's model of the robot.
        period: the control period h [s], > 0.
        integrate: integrate the command (True) or re-base it on the measurement.
    """

    def __init__(self, params: RobotParameters, period: float, integrate: bool = True):
        super().__init__()
        self.dynamics = MecanumDynamics(params)
        self.period = require_positive("period", period)
        self.torque_input = self.DeclareVectorInputPort("wheel_torque", NUM_WHEELS)
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self._base_index = self.DeclareDiscreteState(3)
        self.DeclareInitializationDiscreteUpdateEvent(self._sample)
        self.DeclarePeriodicDiscreteUpdateEvent(
            self.period, self.period if integrate else 0.0,
            self._integrate if integrate else self._sample)
        self.DeclareVectorOutputPort(
            "velocity_command", 3, self._calc_command,
            prerequisites_of_calc={self.xd_ticket(), self.torque_input.ticket()})

    def _sample(self, context, discrete_state):
        state = self.state_input.Eval(context)
        require_finite_signal("VelocityCommandConverter", "state", state,
                              context.get_time())
        discrete_state.get_mutable_vector().SetFromVector(PlanarState(state).nu)

    def _integrate(self, context, discrete_state):
        discrete_state.get_mutable_vector().SetFromVector(
            self.get_output_port().Eval(context))

    def _calc_command(self, context, output: BasicVector):
        torque = self.torque_input.Eval(context)
        require_finite_signal("VelocityCommandConverter", "wheel_torque", torque,
                              context.get_time())
        output.SetFromVector(euler_velocity_command(
            context.get_discrete_state(self._base_index).value(), torque, self.dynamics,
            self.period))


class BodyState(namedview("BodyState", ("x", "y", "theta", "x_dot", "y_dot", "theta_dot"))):
    """A named view of :class:`ForceBasedMoveBody`'s discrete state: the pose (x, y, theta)
    and its rate (x', y', theta') in the inertial frame, as Gazebo's world holds a body."""

    pose = property(lambda self: self._value[:3], doc="(x, y, theta).")
    velocity = property(lambda self: self._value[3:], doc="(x', y', theta').")


class ForceBasedMoveBody(LeafSystem):
    """A planar rigid body under the force-based-move velocity P loop, stepped at 1 ms.

    .. pydrake_system::

        name: ForceBasedMoveBody
        input_ports:
        - velocity_command
        output_ports:
        - state
        - wheel_speed

    ``velocity_command`` is the body velocity (u, v, omega) the plugin tracks. ``state``
    is the :class:`~fwmr_drake.drake.systems.plant.PlanarState` like the planar
    plant's, and ``wheel_speed`` is the kinematic rho' = J+ nu [rad/s] (the wheels are
    frictionless in Gazebo, so they carry no load). The discrete state is the
    :class:`BodyState`, stepped every ``plugin.physics_step`` by
    :func:`force_based_move_step`: the body acceleration
    (k_xy (u_cmd - u) / m, k_xy (v_cmd - v) / m, k_yaw (w_cmd - w) / Iz), rotated into
    the inertial frame, updates the velocity first and the pose with the new velocity
    (semi-implicit Euler). Neither output depends on the input.

    Args:
        params: the robot (its mass and yaw inertia).
        plugin: the plugin's gains, step and clipping.
    """

    def __init__(self, params: RobotParameters | None = None,
                 plugin: GazeboParameters | None = None):
        super().__init__()
        self.params = params or RobotParameters()
        self.plugin = plugin or GazeboParameters()
        self.kinematics = MecanumDynamics(self.params)
        self.command_input = self.DeclareVectorInputPort("velocity_command", 3)
        self._state_index = self.DeclareDiscreteState(6)
        self.DeclarePeriodicDiscreteUpdateEvent(self.plugin.physics_step, 0.0, self._step)
        self.DeclareVectorOutputPort("state", 6, self._calc_state,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("wheel_speed", NUM_WHEELS, self._calc_wheel_speed,
                                     prerequisites_of_calc={self.xd_ticket()})

    def set_state(self, context, eta, nu) -> None:
        """Set the pose ``eta`` and the body velocity ``nu`` in this body's context."""
        eta = np.array(require_vector("eta", eta, 3))
        nu = np.array(require_vector("nu", nu, 3))
        context.SetDiscreteState(self._state_index,
                                 np.concatenate([eta, to_inertial(eta[2], nu)]))

    def _body(self, context) -> BodyState:
        return BodyState(context.get_discrete_state(self._state_index).value())

    def _planar_state(self, context) -> np.ndarray:
        body = self._body(context)
        return np.concatenate([body.pose, to_body(body.theta, body.velocity)])

    def _step(self, context, discrete_state):
        body = self._body(context)
        command = self.command_input.Eval(context)
        require_finite_signal("ForceBasedMoveBody", "velocity_command", command,
                              context.get_time())
        pose, velocity = force_based_move_step(body.pose, body.velocity, command,
                                               self.params, self.plugin)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            np.concatenate([pose, velocity]))

    def _calc_state(self, context, output: BasicVector):
        output.SetFromVector(self._planar_state(context))

    def _calc_wheel_speed(self, context, output: BasicVector):
        state = PlanarState(self._planar_state(context))
        output.SetFromVector(self.kinematics.wheel_speeds(state.nu))


def add_gazebo_plant(builder, config: SimulationConfig) -> PlantPorts:
    """Add the paper's Gazebo pipeline (this module's systems): the wheel torques become
    a velocity command by an Euler step of the controller's model, and a plugin-driven
    rigid body follows it; the controller measures the body through odometry held at the
    pipeline's rate. It has no disturbance input.

    Args:
        builder: the DiagramBuilder to add to.
        config: the run, whose plant is a :class:`fwmr_drake.core.config.GazeboPlant`; its
            period (> 0) is the Euler step's.
    """
    pipeline = GazeboParameters.of(config.plant)
    body = builder.AddNamedSystem("body", ForceBasedMoveBody(config.robot, pipeline))
    converter = builder.AddNamedSystem("velocity_command", VelocityCommandConverter(
        config.model_robot, config.period, pipeline.integrate_command))
    builder.Connect(converter.GetOutputPort("velocity_command"),
                    body.GetInputPort("velocity_command"))
    measured = body.GetOutputPort("state")
    odometry = None
    if pipeline.odometry_period > 0.0:
        odometry = builder.AddNamedSystem("odometry",
                                          ZeroOrderHold(pipeline.odometry_period, 6))
        builder.Connect(measured, odometry.get_input_port())
        measured = odometry.get_output_port()
    builder.Connect(measured, converter.GetInputPort("state"))

    def set_initial_state(root_context, eta, nu):
        body.set_state(body.GetMyMutableContextFromRoot(root_context), eta, nu)
        if odometry is not None:
            odometry.SetVectorState(odometry.GetMyMutableContextFromRoot(root_context),
                                    np.concatenate([eta, nu]))

    return PlantPorts(measured, body.GetOutputPort("wheel_speed"),
                      converter.GetInputPort("wheel_torque"), None, set_initial_state)
