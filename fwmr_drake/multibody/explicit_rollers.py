"""An alternative wheel model with explicit rollers, for comparison with the carrier.

Each wheel is a hub on the actuated spin joint carrying N passive rollers, each on a
revolute joint about its own axis, fixed in the hub. Roller k sits at angle 2 pi k / N
about the axle; when it reaches the bottom its axis is the contact roller axis s_i of
the roller-carrier model (45 degrees to the axle), so the wheel has the same handedness
and the same J. No reset is needed: every joint is physical.

The roller's collision shape is an ellipsoid of revolution about its axis, semi-axes
(a, b, b), centred b inside the wheel radius, so that its lowest point at the bottom is
at the wheel radius r. Its curvature along the axis matches the wheel's envelope there
(the cylinder of radius r seen along a 45-degree line): a^2 = 2 r b, at least the
half-distance to the next roller so that the rollers hand over without a gap.

Measured on flat ground with a wheel-speed servo (``benchmarks/bench_multibody.py``),
8 rollers of b = 12.5 mm give nu within 0.1% (body x), 2.4% (body y) and 1.1%
(rotation) of J rho', at a real-time factor of 2 to 6; the roller-carrier model gives
0.02% at 20. Fatter rollers do worse sideways (b = 20 mm: 11% slow), more rollers are
slower to simulate and no better (12 and 16 rollers of 30 mm: 18% and 20% slow
sideways).

Masses and inertias: the chassis is the roller-carrier model's (read from its SDFormat
file), less the transverse inertia that file lumps into it for the wheels, which here
the hubs and rollers carry. Each wheel's 0.3844 kg splits into N rollers of 10 g and
the hub; the hub's spin inertia makes the wheel's total Im.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, Ellipsoid, GeometrySet, SceneGraph
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, RevoluteJoint, RotationalInertia,
                                    SpatialInertia)

from fwmr_drake.model import RobotParameters, wheel_positions
from fwmr_drake.multibody.kinematics import roller_axes, spin_axes
from fwmr_drake.multibody.robot import (ROBOT_URL, WHEEL_PREFIXES, MultibodyRobot,
                                        add_plant_and_terrain, check_rigid_body_matches,
                                        finish_robot, make_parser)
from fwmr_drake.multibody.terrain import Hump
from fwmr_drake.validation import require_positive

ROLLER_MASS = 0.010   # kg, each
WHEEL_MASS = 0.3844   # kg, hub and rollers (the Nexus wheel)


def roller_layout(wheel: int, params: RobotParameters, rollers_per_wheel: int,
                  roller_radius: float):
    """Centres (N, 3) and axes (N, 3) of wheel ``wheel``'s rollers in its hub frame, and
    the ellipsoid's semi-axes (a, b)."""
    r, count = params.wheel_radius, rollers_per_wheel
    half_gap = np.sqrt(2.0) * r * np.sin(np.pi / count)
    length = max(np.sqrt(2.0 * r * roller_radius), 1.05 * half_gap)
    bottom_axis = roller_axes(params)[wheel]
    centres, axes = [], []
    for k in range(count):
        about_axle = RotationMatrix.MakeYRotation(2.0 * np.pi * k / count)
        centres.append(about_axle.multiply(np.array([0.0, 0.0, roller_radius - r])))
        axes.append(about_axle.multiply(bottom_axis))
    return np.array(centres), np.array(axes), (length, roller_radius)


def add_explicit_roller_robot(builder, params: RobotParameters | None = None,
                              hump: Hump | None = None, time_step: float = 1e-3,
                              contact_approximation: str = "tamsi",
                              rollers_per_wheel: int = 8,
                              roller_radius: float = 0.0125) -> MultibodyRobot:
    """Add the explicit-roller robot on flat ground (and an optional hump) to ``builder``.

    Args:
        builder, params, hump, time_step, contact_approximation: as for
            :func:`fwmr_drake.multibody.add_multibody_robot`.
        rollers_per_wheel: N >= 3.
        roller_radius: b, the rollers' largest radius [m], in (0, wheel radius / 2].

    Returns:
        the :class:`MultibodyRobot` handles (``roller_carrier`` False), with the ports
        and joint names of the roller-carrier robot.
    """
    params = params or RobotParameters()
    if int(rollers_per_wheel) != rollers_per_wheel or rollers_per_wheel < 3:
        raise ValueError(f"rollers_per_wheel must be an integer >= 3, got {rollers_per_wheel!r}")
    require_positive("roller_radius", roller_radius)
    if roller_radius > 0.5 * params.wheel_radius:
        raise ValueError(f"roller_radius must lie in (0, {0.5 * params.wheel_radius:g}] m, "
                         f"got {roller_radius!r}")
    plant, scene_graph = add_plant_and_terrain(builder, params, hump, time_step,
                                               contact_approximation)
    reference, link_moments, chassis_geometry, wheel_contact = _reference_model()
    robot = plant.AddModelInstance("mecanum_robot_explicit_rollers")
    layouts = [roller_layout(i, params, rollers_per_wheel, roller_radius) for i in range(4)]
    length, radius = layouts[0][2]
    roller_inertia = SpatialInertia.SolidEllipsoidWithMass(ROLLER_MASS, length, radius,
                                                           radius)
    hub_inertia, transverse = _hub_inertia(params, layouts[0], roller_inertia)
    # The reference chassis lumps the wheels' transverse inertia, less what its wheel
    # links carry; here the hubs and rollers carry it.
    lumped = 4.0 * (transverse - link_moments[[0, 2]])
    chassis = plant.AddRigidBody("chassis", robot, _less_moments(reference, lumped))
    for pose, shape, name, properties in chassis_geometry:
        plant.RegisterCollisionGeometry(chassis, pose, shape, name, properties)
    for i, (name, centre, axle) in enumerate(zip(WHEEL_PREFIXES, wheel_positions(params),
                                                 spin_axes())):
        hub = plant.AddRigidBody(f"{name}_hub", robot, hub_inertia)
        mount = plant.AddFrame(FixedOffsetFrame(f"{name}_mount", chassis.body_frame(),
                                                RigidTransform([centre[0], centre[1], 0.0])))
        spin = plant.AddJoint(RevoluteJoint(f"{name}_spin", mount, hub.body_frame(), axle,
                                            params.wheel_viscous_friction))
        plant.AddJointActuator(f"{name}_spin", spin)
        centres, axes, _ = layouts[i]
        for k, (roller_centre, roller_axis) in enumerate(zip(centres, axes)):
            along = RotationMatrix.MakeFromOneVector(roller_axis, 0)
            roller = plant.AddRigidBody(f"{name}_roller_{k}", robot,
                                        roller_inertia.ReExpress(along))
            seat = plant.AddFrame(FixedOffsetFrame(f"{name}_roller_{k}_seat",
                                                   hub.body_frame(),
                                                   RigidTransform(roller_centre)))
            plant.AddJoint(RevoluteJoint(f"{name}_roller_{k}", seat, roller.body_frame(),
                                         roller_axis, 0.0))
            plant.RegisterCollisionGeometry(roller, RigidTransform(along, np.zeros(3)),
                                            Ellipsoid(length, radius, radius),
                                            f"{name}_roller_{k}", wheel_contact)
            plant.RegisterVisualGeometry(roller, RigidTransform(along, np.zeros(3)),
                                         Ellipsoid(length, radius, radius),
                                         f"{name}_roller_{k}_visual", [0.2, 0.2, 0.2, 1.0])
    plant.Finalize()
    own = [g for b in plant.GetBodyIndices(robot)
           for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(own)))
    check_rigid_body_matches(plant, robot, params)
    return finish_robot(builder, plant, scene_graph, robot, params, time_step,
                        roller_carrier=False)


def _reference_model():
    """From the roller-carrier model: the chassis' spatial inertia, the principal moments
    of its wheel links, the chassis' collision geometry and the wheels' contact
    properties."""
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    (robot,) = make_parser(plant).AddModels(url=ROBOT_URL)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    chassis = plant.GetBodyByName("chassis", robot)
    geometry = [(inspector.GetPoseInFrame(g), inspector.GetShape(g), inspector.GetName(g),
                 inspector.GetProximityProperties(g))
                for g in plant.GetCollisionGeometriesForBody(chassis)]
    wheel = plant.GetBodyByName("fl_wheel", robot)
    (wheel_geometry,) = plant.GetCollisionGeometriesForBody(wheel)
    return (chassis.default_spatial_inertia(),
            wheel.default_rotational_inertia().get_moments(), geometry,
            inspector.GetProximityProperties(wheel_geometry))


def _hub_inertia(params: RobotParameters, layout, roller_inertia):
    """The hub's spatial inertia, and the wheel's transverse moments (x, z) about its
    centre, hub and rollers together."""
    centres, axes, _ = layout
    rollers = np.zeros((3, 3))
    for centre, axis in zip(centres, axes):
        placed = roller_inertia.ReExpress(RotationMatrix.MakeFromOneVector(axis, 0))
        rollers += placed.Shift(-centre).CalcRotationalInertia().CopyToFullMatrix3()
    spin = params.wheel_spin_inertia - rollers[1, 1]
    hub = RotationalInertia(0.5 * spin, spin, 0.5 * spin)
    hub_mass = WHEEL_MASS - len(centres) * ROLLER_MASS
    return (SpatialInertia.MakeFromCentralInertia(hub_mass, np.zeros(3), hub),
            np.array([0.5 * spin + rollers[0, 0], 0.5 * spin + rollers[2, 2]]))


def _less_moments(inertia: SpatialInertia, less_xz) -> SpatialInertia:
    """``inertia`` with its central moments about x and z reduced by ``less_xz``."""
    com = inertia.get_com()
    moments = inertia.Shift(com).CalcRotationalInertia().get_moments()
    moments = moments - np.array([less_xz[0], 0.0, less_xz[1]])
    return SpatialInertia.MakeFromCentralInertia(inertia.get_mass(), com,
                                                 RotationalInertia(*moments))
