"""The mecanum robot as a discrete MultibodyPlant on its terrain.

:func:`add_multibody_robot` loads ``package://fwmr_drake/mecanum_robot.sdf`` and
``package://fwmr_drake/ground.sdf`` (plus an optional :class:`Hump`;
:mod:`fwmr_drake.drake.multibody.models`) into a discrete MultibodyPlant and adds a
:class:`~fwmr_drake.drake.multibody.adapter.MultibodyToPlanarAdapter`, whose ports look
like those of the planar ``MecanumPlant``: the controller and the motor stage connect
unchanged.

Contact approximation. The SAP solver's "lagged" approximation by default, "sap" and
"similar" selectable (:data:`fwmr_drake.core.config.DEFAULT_CONTACT_APPROXIMATION` says
why), and TAMSI only where the installed Drake still has it
(:mod:`fwmr_drake.drake.multibody.contact`). All of them hold the model to
nu = J rho' (``tests/test_multibody.py``); ``benchmarks/bench_multibody.py`` compares
their speed and Case 3's tracking at each plant step. SAP runs with
``sap_near_rigid_threshold = 0``: its near-rigid regularization is estimated from the
diagonal of the Delassus operator, which the light roller degree of freedom makes
large, and at the default threshold it shows as slip. Its friction regularization,
R_t = sigma w_i with the same diagonal w_i, leaves a slip proportional to the plant
step, which the choice of the default step
(:data:`fwmr_drake.core.config.DEFAULT_PLANT_STEP`) takes into account.

The roller-carrier wheel needs its passive roller angles reset before they grow
(:mod:`fwmr_drake.drake.multibody.roller_reset`); the adapter refuses a wound-up state,
so a plain ``AdvanceTo`` fails instead of silently giving wrong sideways motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig

from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, DEFAULT_PLANT_STEP, Hump,
                                    require_hump_below_axle)
from fwmr_drake.core.model import RobotParameters, to_inertial
from fwmr_drake.core.validation import require_positive, require_vector
from fwmr_drake.drake.multibody.adapter import MultibodyToPlanarAdapter
from fwmr_drake.drake.multibody.contact import require_contact_approximation
from fwmr_drake.drake.multibody.kinematics import rolling_joint_rates
from fwmr_drake.drake.multibody.models import (GROUND_URL, ROBOT_URL, WHEEL_PREFIXES,
                                               check_carrier_model_matches, make_parser)
from fwmr_drake.drake.multibody.terrain import add_hump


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
            (``<wheel>_roller``) the simulation resets
            (:mod:`fwmr_drake.drake.multibody.roller_reset`); False for a model without
            such joints (:mod:`fwmr_drake.drake.multibody.explicit_rollers`).
        roller_positions: the roller angles' indices in q (empty without such joints).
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
        plant = self.plant
        chassis = plant.GetBodyByName("chassis", self.model_instance)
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


def add_multibody_robot(builder, params: RobotParameters | None = None,
                        hump: Hump | None = None, time_step: float = DEFAULT_PLANT_STEP,
                        contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION
                        ) -> MultibodyRobot:
    """Add the discrete multibody robot on flat ground (and an optional hump) to
    ``builder``.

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
        :func:`fwmr_drake.drake.multibody.roller_reset.advance_with_roller_reset` (or in
        the closed loop of :func:`fwmr_drake.drake.diagrams.run_closed_loop`).
    """
    params = params or RobotParameters()
    plant, scene_graph = add_plant_and_terrain(builder, params, hump, time_step,
                                               contact_approximation)
    (robot,) = make_parser(plant).AddModels(url=ROBOT_URL)
    for wheel in WHEEL_PREFIXES:
        plant.GetJointByName(f"{wheel}_spin", robot).set_default_damping(
            params.wheel_viscous_friction)
    plant.Finalize()
    check_carrier_model_matches(plant, scene_graph, robot, params)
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
    """Add the :class:`~fwmr_drake.drake.multibody.adapter.MultibodyToPlanarAdapter` to a
    finalized plant and return the :class:`MultibodyRobot`."""
    adapter = builder.AddNamedSystem("multibody_to_planar",
                                     MultibodyToPlanarAdapter(plant, robot))
    builder.Connect(plant.get_state_output_port(), adapter.GetInputPort("multibody_state"))
    return MultibodyRobot(plant, scene_graph, robot, adapter, params, time_step,
                          roller_carrier)
