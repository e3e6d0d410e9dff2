"""Wheel slip of the multibody robot: how fast each wheel's contact slides on the ground.

A mecanum wheel rolls without slip when the material point of its contact body (the
roller-carrier model's sphere, or the explicit roller that touches) is at rest on the
ground. Its tangential velocity there is the slip. Split along the contact roller's two
tangent directions it reads:

- ``across``: along the roller's axis projected on the contact plane, the direction in
  which the roller cannot roll; the wheel's traction is carried by friction there, and
  slip there means the friction cone is exhausted, i.e. the rolling constraint
  ``rho' = J+ nu`` is violated.
- ``free``: normal to the roller's axis in the contact plane, the direction in which the
  roller rolls freely; the material point slides there only if the roller's own
  spin (inertia, for an explicit roller) cannot keep up.

Each wheel's slip is the normal-force-weighted mean over its contacts (two explicit
rollers touch at a handover), a sticking contact counting zero, and zero when the wheel
is off the ground. A contact slides when its friction force has reached the Coulomb
bound, ||f_t|| >= (1 - :data:`SLIDING_MARGIN`) mu f_n; below it, it sticks, even though
Drake's discrete friction lets it creep: TAMSI below a stiction tolerance of 1e-4 m/s,
SAP at R_t h ||f_t||, with h the plant step and R_t = sigma w_i the regularization of
its friction, which grows with the contact's Delassus diagonal w_i (large here: the
roller degree of freedom is light); it vanishes as the step goes to zero. That
creep is the discretization's, not a slip of the wheel; the slip threshold of the
metrics (:data:`fwmr_drake.core.metrics.SLIP_SPEED_THRESHOLD`) applies to sliding contacts.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import CalcContactFrictionFromSurfaceProperties, ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem

from fwmr_drake.core.model import NUM_WHEELS
from fwmr_drake.core.validation import require_finite_signal
from fwmr_drake.drake.multibody.models import WHEEL_PREFIXES

#: How close to the Coulomb bound mu f_n a contact's friction force must come for the
#: contact to count as sliding.
SLIDING_MARGIN = 0.01

def wheel_contact_bodies(robot) -> list[tuple[int, object, object]]:
    """(wheel index, contact body, roller joint) for every body of ``robot`` that touches
    the ground through a wheel: the roller-carrier model's ``<wheel>_wheel`` with its
    joint ``<wheel>_roller``, or each explicit roller ``<wheel>_roller_<k>`` with its
    own joint."""
    plant, instance = robot.plant, robot.model_instance
    contacts = []
    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index)
        if not plant.GetCollisionGeometriesForBody(body):
            continue
        for wheel, prefix in enumerate(WHEEL_PREFIXES):
            if not body.name().startswith(f"{prefix}_"):
                continue
            joint_name = body.name() if plant.HasJointNamed(body.name(), instance) \
                else f"{prefix}_roller"
            contacts.append((wheel, body, plant.GetJointByName(joint_name, instance)))
    return contacts


class WheelSlip(LeafSystem):
    """Each wheel's contact slip velocity, across and along its contact roller.

    .. pydrake_system::

        name: WheelSlip
        input_ports:
        - contact_results
        - body_poses
        - body_spatial_velocities
        output_ports:
        - slip_velocity

    The inputs are the MultibodyPlant's ports of the same names. ``slip_velocity`` (8)
    is (free_1..free_4, across_1..across_4) [m/s], in the paper's wheel order: the
    tangential velocity of the contact body's material point at the contact point,
    relative to the other body, along the roller's free direction n x s_t and along its
    projected axis s_t (n the contact normal). A kinematic quantity, not one of the
    paper's equations: the paper assumes it zero (its rolling constraint ``rho dot``).
    """

    def __init__(self, plant, contacts, inspector):
        super().__init__()
        self._inspector = inspector
        self._friction = {}   # (GeometryId, GeometryId) -> the pair's dynamic mu
        self._wheel_of = {int(body.index()): wheel for wheel, body, _ in contacts}
        # Roller axis in the joint's child frame M, and M's pose in its body.
        self._axis = {}
        for _, body, joint in contacts:
            frame = joint.frame_on_child()
            self._axis[int(body.index())] = (
                int(frame.body().index()),
                frame.GetFixedPoseInBodyFrame().rotation().multiply(joint.revolute_axis()))
        self.contact_results_input = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self.body_poses_input = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.body_velocities_input = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        prerequisites = {port.ticket() for port in (self.contact_results_input,
                                                    self.body_poses_input,
                                                    self.body_velocities_input)}
        self.DeclareVectorOutputPort("slip_velocity", 2 * NUM_WHEELS, self._calc_slip,
                                     prerequisites_of_calc=prerequisites)

    def _calc_slip(self, context, output: BasicVector) -> None:
        results = self.contact_results_input.Eval(context)
        weighted = np.zeros((NUM_WHEELS, 2))
        load = np.zeros(NUM_WHEELS)
        sliding = []
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            if b in self._wheel_of:
                body, other, sign = b, a, 1.0
            elif a in self._wheel_of:
                body, other, sign = a, b, -1.0
            else:
                continue
            # nhat_BA_W points from B into A; n points out of the ground into the wheel.
            n = -sign * info.point_pair().nhat_BA_W
            force = float(np.dot(info.contact_force(), n) * sign)
            if not force > 0.0:
                continue
            load[self._wheel_of[body]] += force
            if self._slides(info, n, force):
                sliding.append((body, other, n, force, info.contact_point()))
        if sliding:   # the bodies' poses and velocities, only when a contact slides
            poses = self.body_poses_input.Eval(context)
            velocities = self.body_velocities_input.Eval(context)
        for body, other, n, force, point in sliding:
            velocity = (_point_velocity(poses[body], velocities[body], point)
                        - _point_velocity(poses[other], velocities[other], point))
            frame_body, axis_in_body = self._axis[body]
            axis = poses[frame_body].rotation().multiply(axis_in_body)
            across = axis - np.dot(axis, n) * n
            across /= np.linalg.norm(across)
            free = np.cross(n, across)
            weighted[self._wheel_of[body]] += force * np.array([np.dot(velocity, free),
                                                                np.dot(velocity, across)])
        slip = np.divide(weighted, load[:, None], out=np.zeros_like(weighted),
                         where=load[:, None] > 0.0)
        slip_velocity = np.concatenate([slip[:, 0], slip[:, 1]])
        require_finite_signal("WheelSlip", "slip_velocity", slip_velocity,
                              context.get_time())
        output.SetFromVector(slip_velocity)

    def _slides(self, info, normal, normal_force: float) -> bool:
        """Whether the contact's friction force has reached the Coulomb bound."""
        pair = info.point_pair()
        key = (pair.id_A, pair.id_B)
        if key not in self._friction:
            self._friction[key] = CalcContactFrictionFromSurfaceProperties(
                *(self._inspector.GetProximityProperties(geometry).GetProperty(
                    "material", "coulomb_friction") for geometry in key)).dynamic_friction()
        force = info.contact_force()
        tangential = np.linalg.norm(force - np.dot(force, normal) * normal)
        return tangential >= (1.0 - SLIDING_MARGIN) * self._friction[key] * normal_force


def _point_velocity(pose: RigidTransform, velocity: SpatialVelocity, point) -> np.ndarray:
    """Velocity in the world of the body's material point at world position ``point``."""
    return velocity.translational() + np.cross(velocity.rotational(),
                                               point - pose.translation())


def add_wheel_slip(builder, robot) -> object:
    """Add a :class:`WheelSlip` for ``robot`` (a :class:`MultibodyRobot`) to ``builder``
    and return its ``slip_velocity`` output port."""
    plant = robot.plant
    slip = builder.AddNamedSystem("wheel_slip", WheelSlip(
        plant, wheel_contact_bodies(robot), robot.scene_graph.model_inspector()))
    builder.Connect(plant.get_contact_results_output_port(),
                    slip.GetInputPort("contact_results"))
    builder.Connect(plant.get_body_poses_output_port(), slip.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    slip.GetInputPort("body_spatial_velocities"))
    return slip.GetOutputPort("slip_velocity")
