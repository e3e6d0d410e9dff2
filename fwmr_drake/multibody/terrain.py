"""The hump of Case 3 in the MultibodyPlant: a shallow circular segment lying across the
path. Its data is :class:`fwmr_drake.config.Hump`.

The ground itself is ``models/ground.sdf``. The hump's size and position are run-time
parameters, so its geometry is registered here, on the world body, with the ground's
own contact properties (read back from SceneGraph, so the numbers live in one place).

The hump is the part above the ground of a cylinder whose axis is parallel to the world
y axis: a circular segment of chord ``length`` and height ``height`` centred at ``x``.
Its radius follows from R = (length^2 / 4 + height^2) / (2 height); the default
(2.5 cm over 0.30 m) gives R = 0.4625 m and a 19 degree slope where it meets the ground.
Point contact between a wheel sphere and a cylinder is analytic, which keeps the step
cheap; a mesh hump would need hydroelastic contact.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder
from pydrake.math import RigidTransform, RotationMatrix

from fwmr_drake.config import Hump

HUMP_COLOR = np.array([0.55, 0.35, 0.2, 1.0])


def add_hump(plant, scene_graph, ground_geometry, hump: Hump) -> None:
    """Register ``hump`` on the world body of ``plant`` (before ``Finalize``).

    Args:
        plant: the MultibodyPlant, registered as a source of ``scene_graph``.
        scene_graph: its SceneGraph.
        ground_geometry: GeometryId of the ground's collision geometry, whose proximity
            properties (friction, stiffness, dissipation) the hump takes over.
        hump: the hump to add.
    """
    inspector = scene_graph.model_inspector()
    proximity = inspector.GetProximityProperties(ground_geometry)
    pose = RigidTransform(RotationMatrix.MakeXRotation(np.pi / 2.0),
                          [hump.x, 0.0, hump.axis_height])
    shape = Cylinder(hump.radius, hump.width)
    world = plant.world_body()
    plant.RegisterCollisionGeometry(world, pose, shape, "hump", proximity)
    plant.RegisterVisualGeometry(world, pose, shape, "hump_visual", HUMP_COLOR)
