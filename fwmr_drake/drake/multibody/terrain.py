"""The hump of Case 3 in the MultibodyPlant: a shallow circular segment lying across the
path. Its data is :class:`fwmr_drake.core.config.Hump`.

The ground itself is ``models/ground.sdf``, a box whose top face is the plane z = 0;
:func:`require_path_on_ground` refuses, before a run, a reference that leaves it. The
hump's size and position are run-time parameters, so its geometry is registered here,
on the world body, with the ground's own contact properties (read back from SceneGraph,
so the numbers live in one place).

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

from fwmr_drake.core.config import Hump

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


PATH_MARGIN = 1.0   # [m] kept between the reference path and the ground's edge
PATH_SAMPLE = 0.05  # [s] between the samples of the reference path that are checked


def ground_extent(scene_graph, ground_geometry) -> tuple[np.ndarray, np.ndarray]:
    """The (centre, half size) in x and y of the ground box's top face [m]."""
    inspector = scene_graph.model_inspector()
    box = inspector.GetShape(ground_geometry)
    centre = inspector.GetPoseInFrame(ground_geometry).translation()[:2]
    return np.array(centre), np.array([box.width(), box.depth()]) / 2.0


def require_path_on_ground(scene_graph, ground_geometry, config) -> None:
    """Raise ValueError, before the run, if the robot's reference path (shifted by the
    initial error) comes within :data:`PATH_MARGIN` of the ground's edge during the run;
    the message names the ground's extent and the longest duration that fits."""
    centre, half = ground_extent(scene_graph, ground_geometry)
    samples = max(2, int(np.ceil(config.duration / PATH_SAMPLE)) + 1)
    t = np.linspace(0.0, config.duration, samples)
    path = np.asarray(config.trajectory.evaluate(t)[0])[:, :2]
    reach = np.abs(path - centre) + np.abs(np.array(config.initial_error[:2])) + PATH_MARGIN
    outside = np.nonzero(np.any(reach > half, axis=1))[0]
    ground = (f"the multibody ground (|x - {centre[0]:g}| <= {half[0]:g} m, "
              f"|y - {centre[1]:g}| <= {half[1]:g} m)")
    if outside.size and outside[0] == 0:
        raise ValueError(f"initial_error ({config.initial_error[0]:g}, "
                         f"{config.initial_error[1]:g}) m starts the robot off {ground}")
    if outside.size:
        first = outside[0]
        x, y = path[first]
        raise ValueError(
            f"duration {config.duration:g} s takes the robot off {ground}: its reference "
            f"reaches ({x:.1f}, {y:.1f}) m at t = {t[first]:.1f} s; use a duration of at "
            f"most {t[first - 1]:.1f} s")
