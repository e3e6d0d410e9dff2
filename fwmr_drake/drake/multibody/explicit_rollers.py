"""An alternative wheel model with explicit rollers, for comparison with the carrier.

Each wheel is a hub on the actuated spin joint carrying N passive rollers, each on a
revolute joint about its own axis, fixed in the hub. Roller k sits at angle 2 pi k / N
about the axle; when it reaches the bottom its axis is the contact roller axis s_i of
the roller-carrier model (45 degrees to the axle), so the wheel has the same handedness
and the same J. No reset is needed: every joint is physical.

Roller shape. A mecanum wheel rolls like a cylinder of radius r when its rollers'
envelope is that cylinder. Each roller's collision shape is an ellipsoid of revolution
about its axis, semi-axes (a, b, b), centred at d = r - b from the axle. Turned by phi
about the axle from the bottom, its lowest point lies

    r_eff(phi) = d cos(phi) + sqrt(b^2 + (a^2 - b^2) sin(phi)^2 / 2)

below the axle (:func:`rolling_radius`; the turned roller axis has
``(s . z)^2 = sin(phi)^2 / 2``). With a^2 = b (2 r - b) the
envelope is the cylinder to second order in phi (r_eff = r - r d phi^4 / (8 b) + ...);
the old rule a^2 = 2 r b, the envelope's curvature along the roller's vertical section,
leaves the roller bulging out of the cylinder by (a^2 - b (2 r - b)) phi^2 / (4 b).
What is left is a dip of the rolling radius at each handover (phi = pi / N), the
wheel's detent: :func:`rolling_radius_ripple` and :func:`breakaway_acceleration`.

Kinematic limit. Even with an exact envelope, the contact roller's axis is tilted by
the wheel's turn phi out of the ground plane, so its projection on the ground turns
away from 45 degrees: the no-slip condition along it reads
``u_hub - r rho' = -(s_y / s_x) v_hub / cos(phi)``. Averaged over a roller pitch the
sideways speed is r rho' sin(pi / N) / (pi / N), short of J rho' by
:func:`sideways_speed_deficit` ~ (pi / N)^2 / 6; forward motion has no such deficit, and
rotation about half of it. ``benchmarks/bench_rollers.py`` measures the wheel against
this limit for N = 8 to 24; ``tests/test_multibody.py`` checks it at N = 12.

Masses and inertias: the chassis is the roller-carrier model's (read from its SDFormat
file), less the transverse inertia that file lumps into it for the wheels, which here
the hubs and rollers carry. Each wheel's 0.3844 kg splits into N rollers of 10 g and
the hub; the hub's spin inertia makes the wheel's total Im. The rollers' spin about
their own axes is inertia that the planar model does not have
(:func:`roller_spin_inertia`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, Ellipsoid, GeometrySet, SceneGraph
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial
from pydrake.multibody.tree import (FixedOffsetFrame, RevoluteJoint, RotationalInertia,
                                    SpatialInertia)

from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, DEFAULT_PLANT_STEP,
                                    DEFAULT_ROLLERS, Hump)
from fwmr_drake.core.model import MecanumDynamics, RobotParameters, wheel_positions
from fwmr_drake.core.validation import require_positive
from fwmr_drake.drake.multibody.kinematics import (roller_axes, rolling_joint_rates,
                                                   spin_axes)
from fwmr_drake.drake.multibody.models import (ROBOT_URL, WHEEL_PREFIXES,
                                               check_rigid_body_matches, make_parser)
from fwmr_drake.drake.multibody.robot import (MultibodyRobot, add_plant_and_terrain,
                                              finish_robot)

ROLLER_MASS = 0.010   # kg, each
DEFAULT_ROLLER_RADIUS = 0.0125   # m, b
WHEEL_MASS = 0.3844   # kg, hub and rollers (the Nexus wheel)


def roller_semi_axes(params: RobotParameters, roller_radius: float) -> tuple[float, float]:
    """The rollers' ellipsoid semi-axes (a, b): b = ``roller_radius``, a^2 = b (2 r - b),
    the shape whose envelope is the rolling cylinder to second order."""
    b = roller_radius
    return float(np.sqrt(b * (2.0 * params.wheel_radius - b))), float(b)


def rolling_radius(phi, params: RobotParameters, rollers_per_wheel: int,
                   roller_radius: float) -> np.ndarray:
    """The depth r_eff [m] of the wheel's lowest point below its axle, at spin angle(s)
    ``phi`` [rad] (0: roller 0 at the bottom), for rigid rollers on flat ground."""
    a, b = roller_semi_axes(params, roller_radius)
    pitch = 2.0 * np.pi / rollers_per_wheel
    # The nearest roller is the lowest: r_eff falls monotonically over (0, pi).
    off = np.remainder(np.asarray(phi, dtype=float) + 0.5 * pitch, pitch) - 0.5 * pitch
    d = params.wheel_radius - b
    return d * np.cos(off) + np.sqrt(b * b + (a * a - b * b) * np.sin(off) ** 2 / 2.0)


def rolling_radius_ripple(params: RobotParameters, rollers_per_wheel: int,
                          roller_radius: float) -> float:
    """Peak-to-peak ripple [m] of :func:`rolling_radius` over a roller pitch: its dip at
    the handover, where two rollers touch the ground together."""
    pitch = 2.0 * np.pi / rollers_per_wheel
    ends = rolling_radius(np.array([0.0, 0.5 * pitch]), params, rollers_per_wheel,
                          roller_radius)
    return float(ends[0] - ends[1])


def breakaway_acceleration(params: RobotParameters, rollers_per_wheel: int,
                           roller_radius: float, gravity: float = 9.81) -> np.ndarray:
    """The body accelerations (forward or sideways [m/s^2], yaw [rad/s^2]) that, commanded
    through the matched law's wheel torques tau = J^T M_q tau_bar, lift the resting robot
    out of its detent, quasi-statically.

    At rest the four wheels sit in the handover's dip with the same phase. Moving by dx
    forward or sideways turns each wheel by dx / r, by L dtheta / r in yaw, and lifts the
    chassis by r_eff'(phi) dphi; the work m g dz must come from the torques, whose
    generalized force is M_q tau_bar. So the breakaway tau_bar is
    (m g max|r_eff'| / r) / m_eff along x and y and (m g max|r_eff'| L / r) / Iz_eff in
    yaw, where m_eff, Iz_eff are the diagonal of M_q.
    """
    pitch = 2.0 * np.pi / rollers_per_wheel
    phi = np.linspace(0.0, 0.5 * pitch, 4001)
    slope = np.max(np.abs(np.gradient(
        rolling_radius(phi, params, rollers_per_wheel, roller_radius), phi)))
    force = params.mass * gravity * slope / params.wheel_radius
    m_q = np.diag(MecanumDynamics(params).inertia)
    return force * np.array([1.0, 1.0, params.lever_arm]) / m_q


def sideways_speed_deficit(rollers_per_wheel: int) -> float:
    """1 - sin(pi / N) / (pi / N): how far a wheel of N rollers falls short of J rho'
    sideways, from the tilt of the contact roller's axis alone (the module's
    "Kinematic limit"); about (pi / N)^2 / 6."""
    half_pitch = np.pi / rollers_per_wheel
    return float(1.0 - np.sin(half_pitch) / half_pitch)


def roller_spin_inertia(roller_radius: float) -> float:
    """One roller's moment of inertia about its own axis [kg m^2]: a solid ellipsoid of
    ``ROLLER_MASS`` and equatorial radius ``roller_radius``."""
    return 0.4 * ROLLER_MASS * roller_radius**2


def roller_layout(wheel: int, params: RobotParameters, rollers_per_wheel: int,
                  roller_radius: float):
    """Centres (N, 3) and axes (N, 3) of wheel ``wheel``'s rollers in its hub frame, and
    the ellipsoid's semi-axes (a, b) (:func:`roller_semi_axes`)."""
    r, count = params.wheel_radius, rollers_per_wheel
    bottom_axis = roller_axes(params)[wheel]
    centres, axes = [], []
    for k in range(count):
        about_axle = RotationMatrix.MakeYRotation(2.0 * np.pi * k / count)
        centres.append(about_axle.multiply(np.array([0.0, 0.0, roller_radius - r])))
        axes.append(about_axle.multiply(bottom_axis))
    return np.array(centres), np.array(axes), roller_semi_axes(params, roller_radius)


def add_explicit_roller_robot(builder, params: RobotParameters | None = None,
                              hump: Hump | None = None,
                              time_step: float = DEFAULT_PLANT_STEP,
                              contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION,
                              rollers_per_wheel: int = DEFAULT_ROLLERS,
                              roller_radius: float = DEFAULT_ROLLER_RADIUS,
                              ) -> MultibodyRobot:
    """Add the explicit-roller robot on flat ground (and an optional hump) to ``builder``.

    Args:
        builder, params, hump, time_step, contact_approximation: as for
            :func:`fwmr_drake.drake.multibody.add_multibody_robot`.
        rollers_per_wheel: N >= 3.
        roller_radius: b, the rollers' largest radius [m], in (0, wheel radius / 2].

    Returns:
        the :class:`ExplicitRollerRobot` handles (``roller_carrier`` False), with the
        ports and joint names of the roller-carrier robot.
    """
    params = params or RobotParameters()
    if int(rollers_per_wheel) != rollers_per_wheel or rollers_per_wheel < 3:
        raise ValueError(f"rollers_per_wheel must be an integer >= 3, "
                         f"got {rollers_per_wheel!r}")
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
                                                RigidTransform([*centre, 0.0])))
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
    handles = finish_robot(builder, plant, scene_graph, robot, params, time_step,
                           roller_carrier=False)
    return ExplicitRollerRobot(handles.plant, handles.scene_graph, handles.model_instance,
                               handles.adapter, params, time_step, roller_carrier=False,
                               roller_radius=roller_radius)


@dataclass
class ExplicitRollerRobot(MultibodyRobot):
    """:class:`MultibodyRobot` handles of the explicit-roller robot; ``set_state`` also
    spins every roller at its rolling rate.

    Attributes:
        roller_radius: b [m], the rollers' largest radius.
    """

    roller_radius: float = DEFAULT_ROLLER_RADIUS

    def set_state(self, plant_context, eta, nu) -> None:
        """As :meth:`MultibodyRobot.set_state`, and each roller spins about its own axis at
        the rate that keeps its contact point at rest when it reaches the bottom:
        r phi'_i / b, with phi'_i the roller-carrier model's rate (the carrier's sphere
        has radius r, the roller b)."""
        super().set_state(plant_context, eta, nu)
        _, roller_rates = rolling_joint_rates(self.params, np.asarray(nu, dtype=float))
        scale = self.params.wheel_radius / self.roller_radius
        for index in self.plant.GetJointIndices(self.model_instance):
            joint = self.plant.get_joint(index)
            for wheel, prefix in enumerate(WHEEL_PREFIXES):
                if joint.name().startswith(f"{prefix}_roller_"):
                    joint.set_angle(plant_context, 0.0)
                    joint.set_angular_rate(plant_context, scale * roller_rates[wheel])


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
    if not spin > 0.0:
        raise ValueError(f"rollers_per_wheel must be small enough that the rollers' spin "
                         f"inertia about the axle stays below wheel_spin_inertia "
                         f"{params.wheel_spin_inertia:g}, got {len(centres)} rollers "
                         f"with {rollers[1, 1]:.3g} kg m^2")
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


#: How fast :func:`measure_breakaway_acceleration` ramps the commanded body acceleration,
#: relative to the quasi-static prediction per second.
BREAKAWAY_RAMP_RATE = 0.25
BREAKAWAY_SETTLE_TIME = 0.3   # s at rest in the detent before the ramp starts


def measure_breakaway_acceleration(motion: int, params: RobotParameters | None = None,
                                   rollers_per_wheel: int = 12,
                                   roller_radius: float = DEFAULT_ROLLER_RADIUS,
                                   contact_approximation: str = "sap") -> float:
    """The commanded body acceleration at which the resting robot leaves its detent.

    The robot starts at rest with every wheel at a handover (spin angle pi / N, the dip
    of the rolling radius) and settles for ``BREAKAWAY_SETTLE_TIME``. Then the wheel
    torques tau = J^T M_q tau_bar follow a ramp of tau_bar along body axis ``motion``
    (0 forward, 1 sideways, 2 yaw) at ``BREAKAWAY_RAMP_RATE`` times the quasi-static
    :func:`breakaway_acceleration` per second. Breakaway is the first time a wheel has
    turned a quarter pitch from its resting angle; the result is tau_bar then (an upper
    bound: the ramp keeps rising while the wheel turns).

    Returns:
        tau_bar along ``motion`` at breakaway [m/s^2 or rad/s^2].
    """
    params = params or RobotParameters()
    if motion not in (0, 1, 2):
        raise ValueError(f"motion must be 0 (forward), 1 (sideways) or 2 (yaw), "
                         f"got {motion!r}")
    predicted = breakaway_acceleration(params, rollers_per_wheel, roller_radius)[motion]
    rate = BREAKAWAY_RAMP_RATE * predicted
    duration = BREAKAWAY_SETTLE_TIME + 2.0 / BREAKAWAY_RAMP_RATE   # up to 2x predicted
    direction = np.zeros(3)
    direction[motion] = 1.0
    ramp_time = duration - BREAKAWAY_SETTLE_TIME
    torque = MecanumDynamics(params).wheel_torques(direction * rate * ramp_time)
    builder = DiagramBuilder()
    robot = add_explicit_roller_robot(builder, params, rollers_per_wheel=rollers_per_wheel,
                                      roller_radius=roller_radius,
                                      contact_approximation=contact_approximation)
    ramp = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(
        [0.0, BREAKAWAY_SETTLE_TIME, duration],
        np.stack([np.zeros(4), np.zeros(4), torque], 1))))
    builder.Connect(ramp.get_output_port(), robot.wheel_torque_input_port())
    simulator = Simulator(builder.Build())
    plant_context = robot.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    robot.set_state(plant_context, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    spins = [robot.plant.GetJointByName(f"{w}_spin", robot.model_instance)
             for w in WHEEL_PREFIXES]
    half_pitch = np.pi / rollers_per_wheel
    for joint in spins:
        joint.set_angle(plant_context, half_pitch)
    simulator.Initialize()
    simulator.AdvanceTo(BREAKAWAY_SETTLE_TIME)
    rest = np.array([joint.get_angle(plant_context) for joint in spins])
    step = 2e-3
    while simulator.get_context().get_time() < duration:
        simulator.AdvanceTo(simulator.get_context().get_time() + step)
        turned = np.array([joint.get_angle(plant_context) for joint in spins]) - rest
        if np.max(np.abs(turned)) >= 0.5 * half_pitch:
            ramped = simulator.get_context().get_time() - BREAKAWAY_SETTLE_TIME
            return float(rate * ramped)
    raise RuntimeError(f"no breakaway up to {2.0 * predicted:g}, twice the quasi-static "
                       f"prediction")
