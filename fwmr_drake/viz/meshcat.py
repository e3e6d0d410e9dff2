"""Meshcat views of a closed-loop run: the robot, the reference path, the trail, the goal.

How the planar robot is drawn. The planar ``MecanumPlant`` has no geometry, so a
visualization-only MultibodyPlant loads the project's one robot description,
``package://fwmr_drake/mecanum_robot.sdf`` (the multibody robot's own model), with a
``PlanarJoint`` between the world and the chassis; ``MultibodyPositionToGeometryPose``
turns its positions into the geometry poses SceneGraph draws. This way was chosen over
a geometry LeafSystem that outputs a ``FramePoseVector`` because it keeps one source of
robot geometry, with no second set of shapes, colours and wheel poses to keep in step
with the SDFormat file, and because the wheel spin joints come for free. The plant is
never simulated: only its kinematics are used. Its positions come from two Drake
primitives: the plant's pose (x, y, theta) and the wheel spin angles, which an
``Integrator`` obtains from the plant's ``wheel_speed`` output (the roller joints stay
at zero). The integrator adds four states to the diagram; the plant's own are untouched.

The multibody robot already lives in a SceneGraph, together with the ground and the
hump, so :func:`add_meshcat` draws that scene graph directly.

Around the robot, a :class:`PathDrawer` draws the reference path (a line), the goal pose
and the moving reference pose (robot footprints) and the travelled path (a trail of
short segments, each revealed at its time in a recording).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import (Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Rgba,
                              SceneGraph)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PlanarJoint
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Integrator, MatrixGain, Multiplexer
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from fwmr_drake.multibody.robot import ROBOT_URL, WHEEL_PREFIXES, make_parser
from fwmr_drake.trajectories import Trajectory
from fwmr_drake.validation import require_positive

if TYPE_CHECKING:
    from fwmr_drake.cases import SimulationConfig
    from fwmr_drake.diagrams import PlantPorts

# Frame and trail times are multiples of the default 0.01 s control period, so the
# visualizer's publish events fall on the simulator's step boundaries and leave its
# fixed steps, hence the results, unchanged (to round-off).
FRAME_RATE = 25.0          # [frames/s] of the visualizer and of recordings
TRAIL_PERIOD = 0.1         # [s] between trail points
PATHS_PREFIX = "paths"     # the PathDrawer's Meshcat path (the robot is under "visualizer")
LINE_HEIGHT = 0.003        # [m] above the ground, so lines are not hidden by it
REFERENCE_SAMPLES = 500
REFERENCE_COLOR = Rgba(0.15, 0.35, 0.9, 1.0)
TRAIL_COLOR = Rgba(0.85, 0.1, 0.45, 1.0)
GOAL_COLOR = Rgba(0.1, 0.65, 0.2, 1.0)


def add_planar_robot_geometry(builder: DiagramBuilder, state_port, wheel_speed_port,
                              scene_graph: SceneGraph, wheel_radius: float) -> MultibodyPlant:
    """Draw a planar plant's robot in ``scene_graph``, from the SDFormat robot model.

    Args:
        builder: the DiagramBuilder that holds the plant's ports and ``scene_graph``.
        state_port: output port of ``(x, y, theta, u, v, omega)``.
        wheel_speed_port: output port of the four wheel speeds rho' [rad/s], in the
            order of ``WHEEL_PREFIXES``; their integral turns the wheels.
        scene_graph: the SceneGraph to register the robot's geometry in.
        wheel_radius: height of the chassis frame (the axle line) above the ground [m].

    Returns:
        the visualization-only MultibodyPlant (finalized, not part of the diagram; keep
        it alive as long as the diagram).
    """
    plant = MultibodyPlant(time_step=0.0)
    plant.set_name("robot_geometry")
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    (robot,) = make_parser(plant).AddModels(url=ROBOT_URL)
    axle_plane = plant.AddFrame(FixedOffsetFrame(
        "axle_plane", plant.world_frame(), RigidTransform([0.0, 0.0, wheel_radius])))
    planar = plant.AddJoint(PlanarJoint(
        "planar", axle_plane, plant.GetBodyByName("chassis", robot).body_frame()))
    plant.Finalize()

    # q = S [state; wheel angles]: the pose goes to the planar joint, the angles to the
    # spin joints; the roller joints stay at zero.
    selection = np.zeros((plant.num_positions(), 6 + len(WHEEL_PREFIXES)))
    for i in range(3):
        selection[planar.position_start() + i, i] = 1.0
    for i, wheel in enumerate(WHEEL_PREFIXES):
        selection[plant.GetJointByName(f"{wheel}_spin", robot).position_start(), 6 + i] = 1.0

    wheel_angles = builder.AddNamedSystem("wheel_angles", Integrator(len(WHEEL_PREFIXES)))
    mux = builder.AddNamedSystem("robot_pose_mux", Multiplexer([6, len(WHEEL_PREFIXES)]))
    positions = builder.AddNamedSystem("robot_positions", MatrixGain(selection))
    to_pose = builder.AddNamedSystem("robot_geometry_pose",
                                     MultibodyPositionToGeometryPose(plant))
    builder.Connect(wheel_speed_port, wheel_angles.get_input_port())
    builder.Connect(state_port, mux.get_input_port(0))
    builder.Connect(wheel_angles.get_output_port(), mux.get_input_port(1))
    builder.Connect(mux.get_output_port(), positions.get_input_port())
    builder.Connect(positions.get_output_port(), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(),
                    scene_graph.get_source_pose_port(plant.get_source_id()))
    return plant


def footprint(half_length: float, half_width: float) -> np.ndarray:
    """The robot's outline with a heading tick, in the body frame: 3 x 7 vertices at
    ``LINE_HEIGHT``, as a closed rectangle followed by a line from the centre forward."""
    a, b = half_length, half_width
    xy = np.array([[a, b], [-a, b], [-a, -b], [a, -b], [a, b], [a, 0.0], [0.0, 0.0]])
    return np.vstack([xy.T, np.full(len(xy), LINE_HEIGHT)])


def planar_pose(eta) -> RigidTransform:
    """The pose (x, y, theta) as a RigidTransform in the ground plane."""
    return RigidTransform(RotationMatrix.MakeZRotation(eta[2]), [eta[0], eta[1], 0.0])


class PathDrawer(LeafSystem):
    """Draws the reference path, the goal and reference poses and the travelled path.

    .. pydrake_system::

        name: PathDrawer
        input_ports:
        - state

    ``state`` is the planar ``(x, y, theta, u, v, omega)``. At initialization the
    drawer clears its Meshcat path ``PATHS_PREFIX`` and draws the reference path
    eta_d([0, duration]) as a line and the goal pose eta_d(duration) as a footprint.
    Every ``1 / frame_rate`` s it moves a second footprint to eta_d(t); every
    ``trail_period`` s it adds a trail segment from the previous position to the
    present one. Each trail segment is hidden at time 0 and shown at its own time in
    the recording, if Meshcat is recording, so a replay draws the trail as it goes.

    Args:
        meshcat: the Meshcat to draw on.
        trajectory: the reference eta_d(t).
        duration: the end of the run [s], where the goal pose is taken.
        robot_size: (half length, half width) of the footprint [m].
        frame_rate: rate of the reference pose's updates [1/s].
        trail_period: time between trail points [s].
    """

    def __init__(self, meshcat: Meshcat, trajectory: Trajectory, duration: float,
                 robot_size: tuple[float, float], frame_rate: float = FRAME_RATE,
                 trail_period: float = TRAIL_PERIOD):
        super().__init__()
        self.meshcat = meshcat
        self.trajectory = trajectory
        self.duration = require_positive("duration", duration)
        self.outline = footprint(*robot_size)
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self.DeclareInitializationPublishEvent(self._draw_static)
        self.DeclarePeriodicPublishEvent(1.0 / require_positive("frame_rate", frame_rate),
                                         0.0, self._move_reference)
        self.DeclarePeriodicPublishEvent(require_positive("trail_period", trail_period),
                                         0.0, self._extend_trail)
        self._trail_end = None
        self._trail_count = 0

    def _draw_static(self, context):
        meshcat = self.meshcat
        meshcat.Delete(PATHS_PREFIX)
        eta_d = self.trajectory.evaluate(np.linspace(0.0, self.duration,
                                                     REFERENCE_SAMPLES))[0]
        path = np.vstack([eta_d[:, :2].T, np.full(len(eta_d), LINE_HEIGHT)])
        meshcat.SetLine(f"{PATHS_PREFIX}/reference_path", path, 2.0, REFERENCE_COLOR)
        meshcat.SetLine(f"{PATHS_PREFIX}/goal", self.outline, 3.0, GOAL_COLOR)
        meshcat.SetTransform(f"{PATHS_PREFIX}/goal", planar_pose(eta_d[-1]))
        meshcat.SetLine(f"{PATHS_PREFIX}/reference_pose", self.outline, 2.0, REFERENCE_COLOR)
        self._trail_end = None
        self._trail_count = 0

    def _move_reference(self, context):
        t = context.get_time()
        eta_d = self.trajectory.evaluate(t)[0]
        self.meshcat.SetTransform(f"{PATHS_PREFIX}/reference_pose", planar_pose(eta_d),
                                  time_in_recording=t)

    def _extend_trail(self, context):
        t = context.get_time()
        point = np.array([*self.state_input.Eval(context)[:2], LINE_HEIGHT])
        if self._trail_end is not None:
            path = f"{PATHS_PREFIX}/trail/{self._trail_count:05d}"
            self.meshcat.SetLine(path, np.column_stack([self._trail_end, point]), 2.0,
                                 TRAIL_COLOR)
            self.meshcat.SetProperty(path, "visible", False, time_in_recording=0.0)
            self.meshcat.SetProperty(path, "visible", True, time_in_recording=t)
            self._trail_count += 1
        self._trail_end = point


def add_meshcat(builder: DiagramBuilder, ports: "PlantPorts", config: "SimulationConfig",
                meshcat: Meshcat, frame_rate: float = FRAME_RATE) -> MeshcatVisualizer:
    """Add the robot's geometry (planar plants), a MeshcatVisualizer and a
    :class:`PathDrawer` to a closed loop under construction.

    This is the ``visualize`` hook of :func:`fwmr_drake.diagrams.simulate`.

    Args:
        builder: the closed loop's DiagramBuilder, before ``Build``.
        ports: the plant's ports; ``ports.scene_graph`` is the plant's own SceneGraph
            (multibody), or ``None`` for a plant without geometry (planar).
        config: the run's configuration (reference, duration, robot size).
        meshcat: the Meshcat to draw on.
        frame_rate: publish rate of the visualizer [1/s].
    """
    scene_graph = ports.scene_graph
    if scene_graph is None:
        scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
        add_planar_robot_geometry(builder, ports.state, ports.wheel_speed, scene_graph,
                                  config.robot.wheel_radius)
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder, scene_graph, meshcat,
        MeshcatVisualizerParams(publish_period=1.0 / frame_rate))
    robot = config.robot
    size = (robot.half_wheelbase + robot.wheel_radius, robot.half_track + robot.wheel_radius)
    drawer = builder.AddNamedSystem("path_drawer", PathDrawer(
        meshcat, config.trajectory, config.duration, size, frame_rate))
    builder.Connect(ports.state, drawer.state_input)
    return visualizer


def frame_camera(meshcat: Meshcat, config: "SimulationConfig") -> None:
    """Aim Meshcat's camera at the run: the reference path and the start, from the
    south (-y) and above, far enough to see all of it.

    It also hides Meshcat's gradient background, which renders as large grey slabs
    from a camera this far out (seen in headless Chromium); the grid stays.
    """
    eta_d = config.trajectory.evaluate(np.linspace(0.0, config.duration, 100))[0][:, :2]
    points = np.vstack([eta_d, eta_d[0] + np.array(config.initial_error[:2])])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = np.array([*(0.5 * (low + high)), 0.0])
    extent = max(float(np.max(high - low)), 1.0)
    meshcat.SetCameraPose(centre + extent * np.array([0.0, -0.4, 0.45]), centre)
    meshcat.SetProperty("/Background", "visible", False)
