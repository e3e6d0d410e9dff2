"""The hump of Case 3: a shallow circular segment lying across the path.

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

import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Cylinder
from pydrake.math import RigidTransform, RotationMatrix

from fwmr_drake.validation import require_finite, require_positive

HUMP_COLOR = np.array([0.55, 0.35, 0.2, 1.0])


@dataclass(frozen=True)
class Hump:
    """A smooth hump across the path.

    Attributes:
        height: height of the top above the ground [m], > 0. It must also stay below
            the wheel radius; :func:`fwmr_drake.multibody.add_multibody_robot` checks it.
        length: chord, the hump's extent along x on the ground [m], > 2 * height.
        x: position of the top along the world x axis [m].
        width: extent along the world y axis [m], > 0.
    """

    height: float = 0.025
    length: float = 0.30
    x: float = 1.5
    width: float = 2.0

    def __post_init__(self) -> None:
        for field_name, label in (("height", "hump_height"), ("length", "hump_length"),
                                  ("width", "hump_width")):
            object.__setattr__(self, field_name,
                               require_positive(label, getattr(self, field_name)))
        object.__setattr__(self, "x", require_finite("hump_x", self.x))
        if not self.length > 2.0 * self.height:
            raise ValueError(f"hump_length must be > 2 * hump_height = {2 * self.height:g} m "
                             f"(a circular segment flatter than a half cylinder), "
                             f"got {self.length!r}")

    @property
    def radius(self) -> float:
        """Radius R of the cylinder [m]."""
        return (0.25 * self.length**2 + self.height**2) / (2.0 * self.height)

    @property
    def axis_height(self) -> float:
        """Height of the cylinder's axis, height - R (below the ground) [m]."""
        return self.height - self.radius

    def profile(self, x):
        """Ground height z(x) [m] along the hump's centre line, shape of ``x``."""
        dx = np.asarray(x, dtype=float) - self.x
        inside = np.abs(dx) < 0.5 * self.length
        return np.where(inside, np.sqrt(np.maximum(self.radius**2 - dx**2, 0.0))
                        + self.axis_height, 0.0)


def require_hump_below_axle(hump: Hump, wheel_radius: float) -> None:
    """A hump at least as high as the wheel radius would meet the wheel above its axle."""
    if not hump.height < wheel_radius:
        raise ValueError(f"hump_height must lie in (0, {wheel_radius:g}) m, below the "
                         f"wheel radius, got {hump.height!r}")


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
