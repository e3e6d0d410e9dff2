"""Meshcat views of a closed-loop run: the robot, the reference path, the trail, the goal.

How the planar robot is drawn. The planar ``MecanumPlant`` has no geometry, so a
visualization-only MultibodyPlant loads the project's one robot description,
``package://fwmr_drake/mecanum_robot.sdf`` (the multibody robot's own model), with a
``PlanarJoint`` between the world and the chassis. This was chosen over a geometry
LeafSystem that outputs a ``FramePoseVector`` because it keeps one source of robot
geometry, with no second set of shapes, colours and wheel poses to keep in step with
the SDFormat file, and the wheel spin joints come with it. The plant is never
simulated; only its kinematics are used.

The planar robot is drawn after the run, from the logged pose and the wheel angles
integrated from the logged wheel speeds (:func:`wheel_angles`), rather than by a
visualizer inside the closed loop. A visualizer's publish events split the fixed RK3
steps of the planar simulation into steps that differ in round-off, and near the
origin the non-Lipschitz finite-time law amplifies such differences: Case 1's total
variation of tau_bar, which the chatter dominates once settled, would depend on whether
the run was drawn. Drawn afterwards, a run's results do not. Playback can
still be paced at real time for a live viewer.

The multibody robot already lives in a SceneGraph with the ground and the hump, and its
full 3D motion (pitch over the hump, wheel and roller angles) is only in the
simulation, so :func:`add_multibody_visualizer` draws that scene graph from inside the
loop. The plant is discrete, with no continuous state, so publish events change nothing.

Around the robot, :func:`play_run` draws the reference path (a line), the goal pose and
the moving reference pose (robot footprints) and the travelled path (a trail of short
segments, each revealed at its own time in the recording).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import FixedOffsetFrame, PlanarJoint
from pydrake.systems.framework import DiagramBuilder

from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.core.trajectories import Trajectory
from fwmr_drake.core.validation import require_positive
from fwmr_drake.drake.multibody.models import ROBOT_URL, WHEEL_PREFIXES, make_parser

if TYPE_CHECKING:
    from fwmr_drake.core.results import Result
    from fwmr_drake.drake.systems.plant import PlantPorts

FRAME_RATE = 25.0          # [frames/s] of the visualizers and of recordings
TRAIL_PERIOD = 0.2         # [s] between trail points
PATHS_PREFIX = "paths"     # Meshcat path of the paths (the robot is under "visualizer")
LINE_HEIGHT = 0.003        # [m] above the ground, so that the ground does not hide lines
REFERENCE_SAMPLES = 500
REFERENCE_COLOR = Rgba(0.15, 0.35, 0.9, 1.0)
TRAIL_COLOR = Rgba(0.85, 0.1, 0.45, 1.0)
GOAL_COLOR = Rgba(0.1, 0.65, 0.2, 1.0)


class PlanarRobotView:
    """The robot drawn on Meshcat at a planar pose, from the SDFormat robot model.

    A diagram of its own holds the visualization-only MultibodyPlant (chassis on a
    ``PlanarJoint`` at axle height, roller joints at zero), its SceneGraph and a
    MeshcatVisualizer; :meth:`publish` poses the plant and publishes one frame.

    Args:
        meshcat: the Meshcat to draw on.
        wheel_radius: height of the chassis frame (the axle line) above the ground [m].
    """

    def __init__(self, meshcat: Meshcat, wheel_radius: float):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        (robot,) = make_parser(plant).AddModels(url=ROBOT_URL)
        axle_plane = plant.AddFrame(FixedOffsetFrame(
            "axle_plane", plant.world_frame(),
            RigidTransform([0.0, 0.0, require_positive("wheel_radius", wheel_radius)])))
        planar = plant.AddJoint(PlanarJoint(
            "planar", axle_plane, plant.GetBodyByName("chassis", robot).body_frame()))
        plant.Finalize()
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                       MeshcatVisualizerParams(publish_period=1.0 / FRAME_RATE))
        self.plant = plant
        self.scene_graph = scene_graph
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self._pose = slice(planar.position_start(), planar.position_start() + 3)
        self._spin = [plant.GetJointByName(f"{wheel}_spin", robot).position_start()
                      for wheel in WHEEL_PREFIXES]

    def publish(self, t: float, eta, wheel_angle) -> None:
        """Draw the robot at pose ``eta`` = (x, y, theta) with spin angles
        ``wheel_angle`` (4, order of ``WHEEL_PREFIXES``), as the frame at time ``t``."""
        q = np.zeros(self.plant.num_positions())
        q[self._pose] = eta
        q[self._spin] = wheel_angle
        self.plant.SetPositions(self._plant_context, q)
        self.context.SetTime(t)
        self.diagram.ForcedPublish(self.context)


def wheel_angles(t, nu, params: RobotParameters) -> np.ndarray:
    """The wheel spin angles rho(t) = integral of J+ nu, from rho(0) = 0, by the
    trapezoidal rule over the samples ``t`` (N,) of the body velocity ``nu`` (N, 3);
    returns (N, 4)."""
    speed = MecanumDynamics(params).wheel_speeds(nu)
    steps = 0.5 * np.diff(t)[:, None] * (speed[1:] + speed[:-1])
    return np.vstack([np.zeros((1, speed.shape[1])), np.cumsum(steps, axis=0)])


def add_multibody_visualizer(builder: DiagramBuilder, ports: "PlantPorts",
                             meshcat: Meshcat) -> MeshcatVisualizer:
    """Draw a plant's own SceneGraph (the multibody robot, the ground and the hump) on
    ``meshcat`` from inside the closed loop: a ``visualize`` hook of
    :func:`fwmr_drake.drake.diagrams.build_closed_loop`."""
    if ports.scene_graph is None:
        raise ValueError("the plant has no geometry of its own; draw a planar run "
                         "with play_run and a PlanarRobotView")
    return MeshcatVisualizer.AddToBuilder(
        builder, ports.scene_graph, meshcat,
        MeshcatVisualizerParams(publish_period=1.0 / FRAME_RATE))


def footprint(params: RobotParameters) -> np.ndarray:
    """The robot's outline with a heading tick, in the body frame: 3 x 7 vertices at
    ``LINE_HEIGHT``, a closed rectangle around the wheels and a line from the centre
    forward."""
    a = params.half_wheelbase + params.wheel_radius
    b = params.half_track + params.wheel_radius
    xy = np.array([[a, b], [-a, b], [-a, -b], [a, -b], [a, b], [a, 0.0], [0.0, 0.0]])
    return np.vstack([xy.T, np.full(len(xy), LINE_HEIGHT)])


def planar_pose(eta) -> RigidTransform:
    """The pose (x, y, theta) as a RigidTransform in the ground plane."""
    return RigidTransform(RotationMatrix.MakeZRotation(eta[2]), [eta[0], eta[1], 0.0])


def draw_plan(meshcat: Meshcat, trajectory: Trajectory, duration: float,
              params: RobotParameters) -> None:
    """Draw the reference path eta_d([0, duration]) as a line and the goal pose
    eta_d(duration) as a footprint, replacing whatever ``PATHS_PREFIX`` held."""
    meshcat.Delete(PATHS_PREFIX)
    eta_d = trajectory.evaluate(np.linspace(0.0, duration, REFERENCE_SAMPLES))[0]
    path = np.vstack([eta_d[:, :2].T, np.full(len(eta_d), LINE_HEIGHT)])
    meshcat.SetLine(f"{PATHS_PREFIX}/reference_path", path, 2.0, REFERENCE_COLOR)
    meshcat.SetLine(f"{PATHS_PREFIX}/goal", footprint(params), 3.0, GOAL_COLOR)
    meshcat.SetTransform(f"{PATHS_PREFIX}/goal", planar_pose(eta_d[-1]))


def play_run(meshcat: Meshcat, result: "Result", robot: PlanarRobotView | None = None,
             realtime_rate: float = 0.0) -> int:
    """Play a finished run on ``meshcat`` frame by frame at ``FRAME_RATE``.

    It draws the plan (:func:`draw_plan`), moves a reference footprint along eta_d(t),
    lays the trail every ``TRAIL_PERIOD`` (each segment hidden at time 0 and shown at
    its own time, so a recording draws the trail as it goes) and, given a
    :class:`PlanarRobotView`, poses the robot from the logged pose and wheel angles.
    If Meshcat is recording, every frame goes into the recording at its run time.

    Args:
        meshcat: the Meshcat to draw on.
        result: the run.
        robot: the planar robot's view, or ``None`` when the robot is drawn elsewhere
            (the multibody robot, from inside the loop).
        realtime_rate: pace the frames at this multiple of real time; 0 sends them as
            fast as possible.

    Returns:
        the number of frames.
    """
    config = result.config
    draw_plan(meshcat, config.trajectory, config.duration, config.robot)
    meshcat.SetLine(f"{PATHS_PREFIX}/reference_pose", footprint(config.robot), 2.0,
                    REFERENCE_COLOR)
    times = np.arange(0.0, config.duration + 0.5 / FRAME_RATE, 1.0 / FRAME_RATE)
    eta = np.column_stack([np.interp(times, result.t, column) for column in result.eta.T])
    angles = wheel_angles(result.t, result.nu, config.robot)
    angles = np.column_stack([np.interp(times, result.t, column) for column in angles.T])
    eta_d = config.trajectory.evaluate(times)[0]
    trail_stride = max(1, round(TRAIL_PERIOD * FRAME_RATE))
    start = time.perf_counter()
    for k, t in enumerate(times):
        if realtime_rate > 0.0:
            time.sleep(max(0.0, start + t / realtime_rate - time.perf_counter()))
        if robot is not None:
            robot.publish(t, eta[k], angles[k])
        meshcat.SetTransform(f"{PATHS_PREFIX}/reference_pose", planar_pose(eta_d[k]),
                             time_in_recording=t)
        if k > 0 and k % trail_stride == 0:
            path = f"{PATHS_PREFIX}/trail/{k // trail_stride - 1:05d}"
            points = eta[k - trail_stride:k + 1:trail_stride, :2].T
            meshcat.SetLine(path, np.vstack([points, np.full(2, LINE_HEIGHT)]), 2.0,
                            TRAIL_COLOR)
            meshcat.SetProperty(path, "visible", False, time_in_recording=0.0)
            meshcat.SetProperty(path, "visible", True, time_in_recording=t)
    return len(times)


def frame_camera(meshcat: Meshcat, trajectory: Trajectory, duration: float,
                 start_xy) -> None:
    """Aim Meshcat's camera at a run: the reference path and the start ``start_xy``,
    from the south (-y) and above, far enough to see all of it.

    It also hides Meshcat's gradient background, which renders as large grey slabs
    from a camera this far out (seen in headless Chromium); the grid stays.
    """
    eta_d = trajectory.evaluate(np.linspace(0.0, duration, 100))[0][:, :2]
    points = np.vstack([eta_d, start_xy])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = np.array([*(0.5 * (low + high)), 0.0])
    extent = max(float(np.max(high - low)), 1.0)
    meshcat.SetCameraPose(centre + extent * np.array([0.0, -0.55, 0.6]), centre)
    meshcat.SetProperty("/Background", "visible", False)
