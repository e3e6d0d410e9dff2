"""The project's SDFormat models: where they are, how to load them, and the check that a
loaded robot carries the planar model's parameters.

The models form the ROS package ``fwmr_drake`` (``models/package.xml``):
``package://fwmr_drake/mecanum_robot.sdf``, the robot on roller-carrier wheels, and
``package://fwmr_drake/ground.sdf``, a box whose top face is the plane z = 0. The
robot's wheel bodies (``<wheel>_carrier``, ``<wheel>_wheel``) and joints
(``<wheel>_spin``, the actuated axle; ``<wheel>_roller``, the passive contact roller) are
named by the prefixes of :data:`WHEEL_PREFIXES`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser

from fwmr_drake.core.model import RobotParameters, wheel_positions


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


def make_parser(plant) -> Parser:
    """A Parser for ``plant`` that resolves ``package://fwmr_drake/...`` URLs."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_PACKAGE_XML))
    return parser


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


def check_carrier_model_matches(plant, scene_graph, robot, params: RobotParameters) -> None:
    """Raise ValueError unless the loaded roller-carrier model carries ``params``' values:
    those of :func:`check_rigid_body_matches`, the wheel radius and the spin inertia."""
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
                             f"{np.round(model_value, 6).tolist()}, got {value!r} (the "
                             f"model is {ROBOT_URL}, the file "
                             f"{MODELS_PACKAGE_XML.parent / ROBOT_URL.rsplit('/', 1)[1]}: "
                             "change it there to simulate another robot on the multibody "
                             "plant)")
