"""The mecanum robot as a discrete MultibodyPlant, and its adapter to the planar state.

``add_multibody_robot`` loads ``package://fwmr_drake/mecanum_robot.sdf`` and
``package://fwmr_drake/ground.sdf`` (plus an optional :class:`Hump`) into a discrete
MultibodyPlant and adds a :class:`MultibodyToPlanarAdapter`, whose ports look like those
of the planar ``MecanumPlant``: the controller and the motor stage connect unchanged.

Contact approximation. The SAP solver's "lagged" approximation by default, "sap" and
"similar" selectable (:data:`fwmr_drake.core.config.DEFAULT_CONTACT_APPROXIMATION` says why),
and TAMSI only where the installed Drake still has it
(:mod:`fwmr_drake.drake.multibody.contact`). All of them hold the model to
nu = J rho' (``tests/test_multibody.py``); ``benchmarks/bench_multibody.py`` compares
their speed and Case 3's tracking at each plant step. SAP runs with
``sap_near_rigid_threshold = 0``: its near-rigid regularization is estimated from the
diagonal of the Delassus operator, which the light roller degree of freedom makes
large, and at the default threshold it shows as slip. Its friction regularization,
R_t = sigma w_i with the same diagonal w_i, leaves a slip proportional to the plant
step, which the choice of the default step (:data:`fwmr_drake.core.config.DEFAULT_PLANT_STEP`)
takes into account.

The roller-carrier wheel needs its passive roller angles reset before they grow
(:func:`advance_with_roller_reset`); a :class:`RollerResetGuard` in the diagram makes a
plain ``AdvanceTo`` fail instead of silently giving wrong sideways motion.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import Adder, ConstantVectorSource, Gain

from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, DEFAULT_PLANT_STEP, Hump,
                                    require_hump_below_axle)
from fwmr_drake.core.model import NUM_WHEELS, RobotParameters, to_inertial, wheel_positions
from fwmr_drake.core.validation import (require_finite_signal, require_positive,
                                        require_vector)
from fwmr_drake.drake.multibody.contact import require_contact_approximation
from fwmr_drake.drake.multibody.kinematics import planar_state, rolling_joint_rates
from fwmr_drake.drake.multibody.terrain import add_hump



def _models_dir() -> Path:
    """The project's models: ``fwmr_drake/models`` in an installed wheel, where setuptools
    maps the top-level ``models/`` (``pyproject.toml``), or ``models/`` beside the package
    in a source tree, an editable install included."""
    package = Path(__file__).resolve().parents[2]   # fwmr_drake/
    installed = package / "models"
    return installed if (installed / "package.xml").is_file() else package.parent / "models"


MODELS_PACKAGE_XML = _models_dir() / "package.xml"
ROBOT_URL = "package://fwmr_drake/mecanum_robot.sdf"
GROUND_URL = "package://fwmr_drake/ground.sdf"
WHEEL_PREFIXES = ("fl", "rl", "rr", "fr")   # paper order: 1 FL, 2 RL, 3 RR, 4 FR
ROLLER_ANGLE_LIMIT = 0.2   # [rad] roller wind-up that shows the reset is missing
#: The largest roller angle [rad] that :func:`advance_with_roller_reset` lets build up.
#: A tilt phi of the spin axis about the roller axis scales the rolling constraint
#: along the roller axis by cos(phi) (the sphere's contact point stays below its
#: centre), so the kinematics stay within 1 - cos(0.05) = 0.125% of nu = J rho'.
MAX_ROLLER_ANGLE = 0.05
#: The longest interval between two resets [s], whatever the roller rates.
MAX_RESET_INTERVAL = 0.02


def make_parser(plant) -> Parser:
    """A Parser for ``plant`` that resolves ``package://fwmr_drake/...`` URLs."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_PACKAGE_XML))
    return parser


class MultibodyToPlanarAdapter(LeafSystem):
    """Maps the multibody robot's state to the planar plant's outputs.

    .. pydrake_system::

        name: MultibodyToPlanarAdapter
        input_ports:
        - multibody_state
        output_ports:
        - state
        - wheel_speed
        - chassis_position

    ``multibody_state`` is the MultibodyPlant's full state [q; v]. ``state`` is
    (x, y, theta, u, v, omega): the chassis origin, its heading and the velocity in the
    heading frame (:func:`fwmr_drake.drake.multibody.kinematics.planar_state`); ``theta`` is
    wrapped to (-pi, pi]. ``wheel_speed`` holds the four spin-joint rates rho' [rad/s]
    in the order front-left, rear-left, rear-right, front-right, signed so that
    nu = J rho' on level ground. ``chassis_position`` is the chassis origin in the world
    (x, y, z) [m], for the path over the terrain.
    """

    def __init__(self, plant, model_instance):
        super().__init__()
        chassis = plant.GetBodyByName("chassis", model_instance)
        nq = plant.num_positions()
        q0 = chassis.floating_positions_start()
        v0 = nq + chassis.floating_velocities_start_in_v()
        self._quaternion = slice(q0, q0 + 4)
        self._position = slice(q0 + 4, q0 + 7)
        self._angular_velocity = slice(v0, v0 + 3)
        self._velocity = slice(v0 + 3, v0 + 6)
        self._spin = np.array([nq + plant.GetJointByName(f"{w}_spin", model_instance)
                               .velocity_start() for w in WHEEL_PREFIXES])
        self.multibody_state_input = self.DeclareVectorInputPort(
            "multibody_state", plant.num_multibody_states())
        prerequisite = {self.multibody_state_input.ticket()}
        self.DeclareVectorOutputPort("state", 6, self._calc_state,
                                     prerequisites_of_calc=prerequisite)
        self.DeclareVectorOutputPort("wheel_speed", NUM_WHEELS, self._calc_wheel_speed,
                                     prerequisites_of_calc=prerequisite)
        self.DeclareVectorOutputPort("chassis_position", 3, self._calc_chassis_position,
                                     prerequisites_of_calc=prerequisite)

    def _multibody_state(self, context) -> np.ndarray:
        x = self.multibody_state_input.Eval(context)
        require_finite_signal("MultibodyToPlanarAdapter", "multibody_state", x,
                              context.get_time())
        return x

    def _calc_state(self, context, output: BasicVector):
        x = self._multibody_state(context)
        output.SetFromVector(planar_state(x[self._quaternion], x[self._position],
                                          x[self._angular_velocity], x[self._velocity]))

    def _calc_wheel_speed(self, context, output: BasicVector):
        output.SetFromVector(self._multibody_state(context)[self._spin])

    def _calc_chassis_position(self, context, output: BasicVector):
        output.SetFromVector(self._multibody_state(context)[self._position])


class RollerResetGuard(LeafSystem):
    """Stops the simulation when the passive roller angles are not being reset.

    .. pydrake_system::

        name: RollerResetGuard
        input_ports:
        - multibody_state

    The roller-carrier wheel is a mecanum wheel only while its roller angles stay near
    zero, which :func:`advance_with_roller_reset` ensures by resetting them before they
    exceed :data:`MAX_ROLLER_ANGLE`. A plain ``Simulator.AdvanceTo`` lets them wind up,
    and the sideways motion goes silently wrong. This system's per-step publish event
    raises ``RuntimeError`` once any roller angle exceeds one step's rotation (h times
    the roller rate) by more than ``limit``.
    (It raises rather than returning ``EventStatus.Failed``, which crashes pydrake
    1.51.)

    Args:
        num_multibody_states: the size of the MultibodyPlant's state [q; v].
        roller_positions: the indices of the roller angles in [q; v].
        roller_velocities: the indices of the roller rates in [q; v].
        time_step: the plant's discrete step h [s], > 0.
        limit: the wind-up [rad] allowed beyond one step's rotation, > 0.
    """

    def __init__(self, num_multibody_states: int, roller_positions, roller_velocities,
                 time_step: float, limit: float = ROLLER_ANGLE_LIMIT):
        super().__init__()
        self.roller_positions = np.asarray(roller_positions, dtype=int)
        self.roller_velocities = np.asarray(roller_velocities, dtype=int)
        self.time_step = require_positive("time_step", time_step)
        self.limit = require_positive("limit", limit)
        self.multibody_state_input = self.DeclareVectorInputPort(
            "multibody_state", num_multibody_states)
        self.DeclarePerStepPublishEvent(self._check_roller_angles)

    def _check_roller_angles(self, context):
        x = self.multibody_state_input.Eval(context)
        require_finite_signal("RollerResetGuard", "multibody_state", x, context.get_time())
        wind_up = (np.abs(x[self.roller_positions])
                   - self.time_step * np.abs(x[self.roller_velocities]))
        if wind_up.size and np.max(wind_up) > self.limit:
            raise RuntimeError(
                f"RollerResetGuard: a roller angle wound up by {np.max(wind_up):.3f} rad "
                f"(limit {self.limit:g} rad) at t = {context.get_time():g} s; simulate the "
                "multibody robot with advance_with_roller_reset, which resets the rollers, "
                "not with a plain AdvanceTo")


@dataclass
class MultibodyRobot:
    """Handles to the multibody robot inside a DiagramBuilder.

    Attributes:
        plant: the discrete MultibodyPlant (finalized).
        scene_graph: its SceneGraph.
        model_instance: the robot's model instance.
        adapter: the :class:`MultibodyToPlanarAdapter`.
        params: the parameters the planar model shares with this robot.
        time_step: the plant's step [s].
        roller_carrier: True for the roller-carrier wheels, whose roller joints
            (``<wheel>_roller``) the simulation loop resets; False for a model without
            such joints (:mod:`fwmr_drake.drake.multibody.explicit_rollers`).
    """

    plant: object
    scene_graph: object
    model_instance: object
    adapter: MultibodyToPlanarAdapter
    params: RobotParameters
    time_step: float
    roller_carrier: bool = True

    def __post_init__(self) -> None:
        self._rollers = [self.plant.GetJointByName(f"{w}_roller", self.model_instance)
                         for w in WHEEL_PREFIXES] if self.roller_carrier else []
        self._spins = [self.plant.GetJointByName(f"{w}_spin", self.model_instance)
                       for w in WHEEL_PREFIXES]
        self.roller_positions = np.array([j.position_start() for j in self._rollers],
                                         dtype=int)
        self.roller_velocities = self.plant.num_positions() + np.array(
            [j.velocity_start() for j in self._rollers], dtype=int)

    def wheel_torque_input_port(self):
        """The wheel spin actuators' torque input (4, N m, paper wheel order)."""
        return self.plant.get_actuation_input_port(self.model_instance)

    def state_output_port(self):
        """Planar state (x, y, theta, u, v, omega), as ``MecanumPlant``'s ``state``."""
        return self.adapter.GetOutputPort("state")

    def wheel_speed_output_port(self):
        """Spin rates rho' (4), as ``MecanumPlant``'s ``wheel_speed``."""
        return self.adapter.GetOutputPort("wheel_speed")

    def chassis_position_output_port(self):
        """The chassis origin in the world (3) [m]."""
        return self.adapter.GetOutputPort("chassis_position")

    def set_state(self, plant_context, eta, nu) -> None:
        """Place the robot at pose ``eta`` on level ground, rolling at body velocity ``nu``.

        The chassis sits at axle height with every joint angle zero; the spin and roller
        rates are those of rolling without slip (``rolling_joint_rates``), so the run
        starts without a contact transient beyond settling into the ground by a fraction
        of a millimetre. (The explicit-roller robot's ``set_state`` spins its rollers
        too.)
        """
        eta = np.array(require_vector("eta", eta, 3))
        nu = np.array(require_vector("nu", nu, 3))
        plant, chassis = self.plant, self.plant.GetBodyByName("chassis", self.model_instance)
        pose = RigidTransform(RollPitchYaw(0.0, 0.0, eta[2]),
                              [eta[0], eta[1], self.params.wheel_radius])
        plant.SetFreeBodyPose(plant_context, chassis, pose)
        x_dot, y_dot, theta_dot = to_inertial(eta[2], nu)
        plant.SetFreeBodySpatialVelocity(plant_context, chassis, SpatialVelocity(
            w=[0.0, 0.0, theta_dot], v=[x_dot, y_dot, 0.0]))
        spin, roller = rolling_joint_rates(self.params, nu)
        for joint, rate in zip(self._spins, spin):
            joint.set_angle(plant_context, 0.0)
            joint.set_angular_rate(plant_context, rate)
        for joint, rate in zip(self._rollers, roller):
            joint.set_angle(plant_context, 0.0)
            joint.set_angular_rate(plant_context, rate)

    def advance(self, simulator, t_final: float,
                max_interval: float = MAX_RESET_INTERVAL) -> None:
        """Advance ``simulator`` to ``t_final`` with :func:`advance_with_roller_reset`."""
        advance_with_roller_reset(simulator, self, t_final, max_interval)

    def reset_rollers(self, plant_context) -> float:
        """Set the four passive roller angles to zero, keeping every rate.

        The roller angle tilts the spin axis out of the horizontal plane; the next
        roller in contact on a real wheel has its axis back at 45 degrees. The wheel's
        collision shape is a sphere about its centre, on the roller axis, so the reset
        changes no contact geometry and no velocity.

        Returns:
            the largest |roller angle| it cleared [rad].
        """
        q = self.plant.GetPositions(plant_context)
        cleared = float(np.max(np.abs(q[self.roller_positions])))
        q[self.roller_positions] = 0.0
        self.plant.SetPositions(plant_context, q)
        return cleared


def add_multibody_robot(builder, params: RobotParameters | None = None,
                        hump: Hump | None = None, time_step: float = DEFAULT_PLANT_STEP,
                        contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION
                        ) -> MultibodyRobot:
    """Add the discrete multibody robot on flat ground (and an optional hump) to ``builder``.

    Args:
        builder: the DiagramBuilder.
        params: the planar model's parameters. The SDFormat model carries the Nexus
            values; these must match it (checked), and the spin joints take their
            viscous damping D from ``params.wheel_viscous_friction``.
        hump: a :class:`Hump` on the ground, or None for flat ground.
        time_step: the plant's discrete step [s], > 0.
        contact_approximation: one of
            :func:`fwmr_drake.drake.multibody.contact.available_contact_approximations`.

    Returns:
        the :class:`MultibodyRobot` handles. Simulate it with
        :func:`advance_with_roller_reset`.
    """
    params = params or RobotParameters()
    plant, scene_graph = add_plant_and_terrain(builder, params, hump, time_step,
                                               contact_approximation)
    (robot,) = make_parser(plant).AddModels(url=ROBOT_URL)
    for wheel in WHEEL_PREFIXES:
        plant.GetJointByName(f"{wheel}_spin", robot).set_default_damping(
            params.wheel_viscous_friction)
    plant.Finalize()
    _check_model_matches(plant, scene_graph, robot, params)
    return finish_robot(builder, plant, scene_graph, robot, params, time_step)


def add_plant_and_terrain(builder, params: RobotParameters, hump: Hump | None,
                          time_step: float, contact_approximation: str):
    """Validate the options, add the discrete MultibodyPlant and the ground (and hump).

    Returns:
        (plant, scene_graph), the plant not yet finalized.
    """
    require_positive("time_step", time_step)
    require_contact_approximation(contact_approximation)
    if hump is not None:
        require_hump_below_axle(hump, params.wheel_radius)
    # use_sampled_output_ports=False: with sampled ports the plant advances its state in
    # an unrestricted update, which the Simulator runs before the controller's discrete
    # update at the same instant, so the controller would sample the state one plant
    # step ahead of the time it is stamped with (a steady 0.3 mm lag at 0.3 m/s).
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=time_step, contact_model="point",
        discrete_contact_approximation=contact_approximation,
        sap_near_rigid_threshold=0.0, use_sampled_output_ports=False), builder)
    (ground,) = make_parser(plant).AddModels(url=GROUND_URL)
    if hump is not None:
        ground_body = plant.GetBodyByName("ground", ground)
        (ground_geometry,) = plant.GetCollisionGeometriesForBody(ground_body)
        add_hump(plant, scene_graph, ground_geometry, hump)
    return plant, scene_graph


def finish_robot(builder, plant, scene_graph, robot, params: RobotParameters,
                 time_step: float, roller_carrier: bool = True) -> MultibodyRobot:
    """Add the adapter (and, for roller-carrier wheels, the :class:`RollerResetGuard`) to
    a finalized plant and return the :class:`MultibodyRobot`."""
    adapter = builder.AddSystem(MultibodyToPlanarAdapter(plant, robot))
    adapter.set_name("multibody_to_planar")
    builder.Connect(plant.get_state_output_port(), adapter.GetInputPort("multibody_state"))
    handles = MultibodyRobot(plant, scene_graph, robot, adapter, params, time_step,
                             roller_carrier)
    if roller_carrier:
        guard = builder.AddNamedSystem("roller_reset_guard", RollerResetGuard(
            plant.num_multibody_states(), handles.roller_positions,
            handles.roller_velocities, time_step))
        builder.Connect(plant.get_state_output_port(), guard.get_input_port())
    return handles


def add_wheel_speed_servo(builder, robot: MultibodyRobot, wheel_speeds, gain: float) -> None:
    """Drive ``robot``'s wheels toward constant ``wheel_speeds`` [rad/s] with the torque
    tau = gain (rho'_target - rho') [N m], from stock systems: an open-loop test drive.

    Args:
        builder: the builder that holds ``robot``.
        robot: the robot whose wheel-torque input to drive.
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


def advance_with_roller_reset(simulator, robot: MultibodyRobot, t_final: float,
                              max_interval: float = MAX_RESET_INTERVAL) -> None:
    """Advance ``simulator`` to ``t_final``, resetting the roller angles before any of
    them exceeds :data:`MAX_ROLLER_ANGLE`.

    A stepping loop rather than a Simulator monitor: a monitor receives the context
    after a step as read-only (``const`` in C++), and changing state from it would
    bypass the Simulator's bookkeeping. Each ``AdvanceTo`` stops on a plant step
    boundary, before the discrete update scheduled there, so the update starts from a
    reset roller angle. A reset every step would cost one Python round trip per step;
    instead the loop runs as many steps between resets as take the angle to half the
    limit at the rate it grew by since the last reset, which leaves room for that rate
    to double within the interval (and at most twice as many steps as the last time,
    at most ``max_interval``). A robot without roller-carrier joints just advances.

    Args:
        simulator: the Simulator of a diagram that holds ``robot``.
        robot: the multibody robot.
        t_final: the time to advance to [s].
        max_interval: the longest interval between two resets [s]; one plant step or
            less resets every step.
    """
    if not robot.roller_carrier:
        simulator.AdvanceTo(t_final)
        return
    context = simulator.get_mutable_context()
    plant_context = robot.plant.GetMyMutableContextFromRoot(context)
    step = robot.time_step
    n = int(np.floor((context.get_time() + 0.5 * step) / step))
    n_final = int(np.floor(t_final / step + 1e-9))
    max_stride = max(1, int(max_interval / step + 1e-9))
    stride = 1
    while n < n_final:
        n = min(n + stride, n_final)
        simulator.AdvanceTo(n * step)
        cleared = robot.reset_rollers(plant_context)
        room = (max_stride if cleared == 0.0
                else int(0.5 * stride * MAX_ROLLER_ANGLE / cleared))
        stride = max(1, min(room, 2 * stride, max_stride))
    if simulator.get_context().get_time() < t_final:
        simulator.AdvanceTo(t_final)


def check_rigid_body_matches(plant, robot, params: RobotParameters) -> None:
    """Raise ValueError unless the robot's mass, yaw inertia, centre of mass and wheel
    centres (the spin joints' child bodies) are ``params``' values."""
    context = plant.CreateDefaultContext()
    chassis = plant.GetBodyByName("chassis", robot)
    inertia = plant.CalcSpatialInertia(context, chassis.body_frame(),
                                       plant.GetBodyIndices(robot))
    about_com = inertia.Shift(inertia.get_com()).CalcRotationalInertia()
    hubs = [plant.GetJointByName(f"{w}_spin", robot).child_body() for w in WHEEL_PREFIXES]
    centres = np.array([plant.CalcRelativeTransform(context, chassis.body_frame(),
                                                    hub.body_frame()).translation()[:2]
                        for hub in hubs])
    if np.linalg.norm(inertia.get_com()[:2]) > 1e-4:
        raise ValueError(f"the multibody model's centre of mass must lie on the chassis "
                         f"z axis, as the planar model's does, got {inertia.get_com()}")
    _require_matches({
        "mass": (inertia.get_mass(), params.mass),
        "yaw_inertia": (about_com[2, 2], params.yaw_inertia),
        "half_wheelbase and half_track": (centres, wheel_positions(params)),
    })


def _check_model_matches(plant, scene_graph, robot, params: RobotParameters) -> None:
    """Raise ValueError unless the loaded roller-carrier model carries ``params``' values."""
    check_rigid_body_matches(plant, robot, params)
    inspector = scene_graph.model_inspector()
    wheels = [plant.GetBodyByName(f"{w}_wheel", robot) for w in WHEEL_PREFIXES]
    radii = [inspector.GetShape(plant.GetCollisionGeometriesForBody(w)[0]).radius()
             for w in wheels]
    # Spin inertia: the wheel body's own about the axle plus the actuator's rotor inertia.
    spin_inertia = [w.default_rotational_inertia().get_moments()[1]
                    + plant.GetJointActuatorByName(f"{name}_spin", robot)
                    .default_reflected_inertia()
                    for name, w in zip(WHEEL_PREFIXES, wheels)]
    _require_matches({
        "wheel_radius": (np.array(radii), params.wheel_radius),
        "wheel_spin_inertia": (np.array(spin_inertia), params.wheel_spin_inertia),
    })


def _require_matches(checks: dict) -> None:
    for name, (model_value, value) in checks.items():
        if not np.allclose(model_value, value, rtol=1e-3, atol=0.0):
            raise ValueError(f"{name} must match the multibody model's "
                             f"{np.round(model_value, 6).tolist()}, got {value!r}")
