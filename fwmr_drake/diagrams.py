"""Assembles the closed loop from a :class:`SimulationConfig`, simulates it, and
returns a :class:`Result`.

Closed loop::

    TrajectorySource --(eta_d, eta_d', eta_d'')--> FiniteTimeController
        --wheel_torque_command--> DcMotorStage --wheel_torque--> plant
    plant --state--> FiniteTimeController,  plant --wheel_speed--> DcMotorStage

The plant is chosen by ``config.plant`` from :data:`PLANTS`; every plant variant offers
the ports of :class:`fwmr_drake.systems.plant.MecanumPlant`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import partial
from typing import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, ZeroOrderHold

from fwmr_drake.analysis.metrics import TrackingMetrics, tracking_metrics
from fwmr_drake.cases import SimulationConfig
from fwmr_drake.control_law import control, tracking_errors
from fwmr_drake.model import MecanumDynamics
from fwmr_drake.multibody import add_multibody_robot, advance_with_roller_reset
from fwmr_drake.systems.controller import DEFAULT_PERIOD, FiniteTimeController
from fwmr_drake.systems.gazebo import (ForceBasedMoveBody, GazeboParameters,
                                       VelocityCommandConverter)
from fwmr_drake.systems.motor import DcMotorStage
from fwmr_drake.systems.plant import MecanumPlant
from fwmr_drake.systems.reference import TrajectorySource

# Sampled control: fixed-step RK3 at the control period. Between samples the torque is
# held and the plant is smooth, so one third-order step per period costs three
# derivative evaluations; against error-controlled RK5 at 1e-13 the error in e stays
# below 1e-6 (measured 1e-7 to 9e-7 in the transient where |e| ~ 1, far less once
# settled).
# Continuous control (period 0): error-controlled RK3. The law is not Lipschitz at the
# origin (its slope grows like |e|^(alpha - 1)), so any fixed step eventually goes
# unstable near it (measured: bursts to 1e-5 at 0.25 ms); accuracy 1e-8 resolves z2 to
# 1e-8 in Cases 1 and 2 (2.2 s and 9.8 s of wall time). Where the law chatters even so
# (alpha = 0.6), the step would shrink without end; it stops at 0.1 ms, which bounds a
# 25 s run to about 40 s and leaves z2 in a 2e-6 band there.
INTEGRATION_SCHEME = "runge_kutta3"
CONTINUOUS_CONTROL_ACCURACY = 1e-8
CONTINUOUS_CONTROL_MIN_STEP = 1e-4


@dataclass
class PlantPorts:
    """What the closed loop needs of a plant variant.

    Attributes:
        state: output port of ``(x, y, theta, u, v, omega)``.
        wheel_speed: output port of the four wheel speeds.
        wheel_torque: input port of the four applied wheel torques.
        disturbance_torque: input port of a wheel-torque disturbance, or ``None``.
        set_initial_state: ``f(root_context, eta, nu)`` that sets the plant's state.
        advance: ``f(simulator, t_final)`` for a plant that must act between steps (the
            multibody robot resets its roller angles); ``None`` means ``AdvanceTo``.
        scene_graph: the SceneGraph that holds the plant's own geometry (to draw it),
            or ``None`` for a plant without geometry.
        extra_outputs: further output ports of the plant to log, by name; they appear
            in :attr:`Result.extra` (the multibody robot's ``chassis_position``).
    """

    state: object
    wheel_speed: object
    wheel_torque: object
    disturbance_torque: object | None
    set_initial_state: Callable
    advance: Callable | None = None
    scene_graph: object | None = None
    extra_outputs: dict = field(default_factory=dict)


def add_planar_plant(builder: DiagramBuilder, config: SimulationConfig) -> PlantPorts:
    """Add a :class:`MecanumPlant` with the config's robot parameters."""
    plant = builder.AddNamedSystem("plant", MecanumPlant(config.robot))

    def set_initial_state(root_context, eta, nu):
        plant.set_state(plant.GetMyMutableContextFromRoot(root_context), eta, nu)

    return PlantPorts(plant.GetOutputPort("state"), plant.GetOutputPort("wheel_speed"),
                      plant.GetInputPort("wheel_torque"),
                      plant.GetInputPort("disturbance_torque"), set_initial_state)


def add_multibody_plant(builder: DiagramBuilder, config: SimulationConfig) -> PlantPorts:
    """Add the MultibodyPlant robot (contact, roller-carrier wheels) on the config's
    terrain; it has no disturbance input."""
    robot = add_multibody_robot(builder, config.robot, hump=config.hump)

    def set_initial_state(root_context, eta, nu):
        robot.set_state(robot.plant.GetMyMutableContextFromRoot(root_context), eta, nu)

    def advance(simulator, t_final):
        advance_with_roller_reset(simulator, robot, t_final)

    return PlantPorts(robot.state_output_port(), robot.wheel_speed_output_port(),
                      robot.wheel_torque_input_port(), None, set_initial_state, advance,
                      robot.scene_graph,
                      {"chassis_position": robot.chassis_position_output_port()})


def add_gazebo_plant(builder: DiagramBuilder, config: SimulationConfig,
                     pipeline: GazeboParameters | None = None) -> PlantPorts:
    """Add the paper's Gazebo pipeline (DESIGN.md section 4, :mod:`fwmr_drake.systems.gazebo`):
    the wheel torques become a velocity command by an Euler step of the controller's
    model, and a plugin-driven rigid body follows it; the controller measures the body
    through odometry held at the pipeline's rate. It has no disturbance input.

    Args:
        builder: the builder to add to.
        config: the run; its period (> 0) is the Euler step's.
        pipeline: the plugin and converter settings; the defaults by default.
    """
    pipeline = pipeline or GazeboParameters()
    if any(config.disturbance_torque):
        raise ValueError(f"plant {config.plant!r} has no wheel-torque disturbance input")
    if not config.period > 0.0:
        raise ValueError(f"plant {config.plant!r} needs a sampled controller (period > 0)")
    body = builder.AddNamedSystem("body", ForceBasedMoveBody(config.robot, pipeline))
    converter = builder.AddNamedSystem("velocity_command", VelocityCommandConverter(
        config.model_robot, config.period, pipeline.integrate_command))
    builder.Connect(converter.GetOutputPort("velocity_command"),
                    body.GetInputPort("velocity_command"))
    measured = body.GetOutputPort("state")
    odometry = None
    if pipeline.odometry_period > 0.0:
        odometry = builder.AddNamedSystem("odometry",
                                          ZeroOrderHold(pipeline.odometry_period, 6))
        builder.Connect(measured, odometry.get_input_port())
        measured = odometry.get_output_port()
    builder.Connect(measured, converter.GetInputPort("state"))

    def set_initial_state(root_context, eta, nu):
        body.set_state(body.GetMyMutableContextFromRoot(root_context), eta, nu)
        if odometry is not None:
            odometry.SetVectorState(odometry.GetMyMutableContextFromRoot(root_context),
                                    np.concatenate([eta, nu]))

    return PlantPorts(measured, body.GetOutputPort("wheel_speed"),
                      converter.GetInputPort("wheel_torque"), None, set_initial_state)


PLANTS: dict[str, Callable[[DiagramBuilder, SimulationConfig], PlantPorts]] = {
    "planar": add_planar_plant,
    "multibody": add_multibody_plant,
    "gazebo": add_gazebo_plant,
    "gazebo-clipped": partial(add_gazebo_plant,
                              pipeline=GazeboParameters(clip_commands=True)),
    "gazebo-rebased": partial(add_gazebo_plant,
                              pipeline=GazeboParameters(integrate_command=False)),
}


@dataclass
class ClosedLoop:
    """A built closed-loop diagram and the handles a simulation needs."""

    diagram: Diagram
    plant: PlantPorts
    controller: FiniteTimeController
    loggers: dict
    config: SimulationConfig


def build_closed_loop(config: SimulationConfig, builder: DiagramBuilder | None = None,
                      visualize: Callable[[DiagramBuilder, PlantPorts], object] | None = None
                      ) -> ClosedLoop:
    """Build plant, motor stage, controller, reference and loggers for ``config``.

    Args:
        config: the run's configuration.
        builder: a builder to add to; a new one by default.
        visualize: ``f(builder, plant_ports)``, called just before ``Build`` to add a
            visualization (:func:`fwmr_drake.viz.meshcat.add_multibody_visualizer`).
    """
    if config.plant not in PLANTS:
        raise ValueError(f"plant must be one of {', '.join(PLANTS)}, got {config.plant!r}")
    builder = builder or DiagramBuilder()
    plant = PLANTS[config.plant](builder, config)
    reference = builder.AddNamedSystem("reference", TrajectorySource(config.trajectory))
    controller = builder.AddNamedSystem("controller", FiniteTimeController(
        config.gains, config.model_robot, config.period))
    motors = builder.AddNamedSystem("motors", DcMotorStage(config.motor))

    for name in ("eta_d", "eta_d_dot", "eta_d_ddot"):
        builder.Connect(reference.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(plant.state, controller.GetInputPort("state"))
    builder.Connect(controller.GetOutputPort("wheel_torque_command"),
                    motors.GetInputPort("torque_command"))
    builder.Connect(plant.wheel_speed, motors.GetInputPort("wheel_speed"))
    builder.Connect(motors.GetOutputPort("wheel_torque"), plant.wheel_torque)
    if plant.disturbance_torque is not None and any(config.disturbance_torque):
        disturbance = builder.AddNamedSystem(
            "disturbance", ConstantVectorSource(np.array(config.disturbance_torque)))
        builder.Connect(disturbance.get_output_port(), plant.disturbance_torque)

    log_period = config.period or DEFAULT_PERIOD
    loggers = {
        "state": LogVectorOutput(plant.state, builder, log_period),
        "tau_bar": LogVectorOutput(controller.GetOutputPort("tau_bar"), builder, log_period),
        "wheel_torque": LogVectorOutput(motors.GetOutputPort("wheel_torque"), builder,
                                        log_period),
    }
    for name, port in plant.extra_outputs.items():
        loggers[name] = LogVectorOutput(port, builder, log_period)
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")
    if visualize is not None:
        visualize(builder, plant)
    return ClosedLoop(builder.Build(), plant, controller, loggers, config)


def initial_state(config: SimulationConfig) -> tuple[np.ndarray, np.ndarray]:
    """eta(0) = eta_d(0) + e(0) and nu(0) = z2(0) + Psi(0)."""
    eta_d, eta_d_dot, _ = config.trajectory.evaluate(0.0)
    eta = eta_d + np.array(config.initial_error)
    _, _, psi = tracking_errors(eta, np.zeros(3), eta_d, eta_d_dot, config.gains)
    return eta, np.array(config.initial_z2) + psi


@dataclass
class Result:
    """The time series and metrics of one run, sampled at the control period.

    ``e``, ``z2``, ``tau_bar`` and ``wheel_torque_command`` are the law evaluated at the
    logged states (what the controller computes at each sample); ``wheel_torque`` is
    what the motors applied, logged at the same times. ``extra`` holds the plant's
    :attr:`PlantPorts.extra_outputs`, logged at the same times, as (N, n) arrays.
    """

    config: SimulationConfig
    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    eta_d: np.ndarray
    e: np.ndarray
    z2: np.ndarray
    tau_bar: np.ndarray
    wheel_torque_command: np.ndarray
    wheel_torque: np.ndarray
    logged_tau_bar: np.ndarray
    wall_time: float
    extra: dict = field(default_factory=dict)
    metrics: TrackingMetrics = field(init=False)

    def __post_init__(self) -> None:
        self.metrics = tracking_metrics(self.t, self.e, self.z2, self.tau_bar,
                                        self.wheel_torque, self.config.gains)

    SERIES = ("eta", "nu", "eta_d", "e", "z2", "tau_bar", "wheel_torque_command",
              "wheel_torque", "logged_tau_bar")

    def to_data(self) -> dict:
        """Everything but the config (and the metrics, which follow from the rest) as
        plain data: numpy arrays, a float and a dict of arrays."""
        return {"t": self.t, **{name: getattr(self, name) for name in self.SERIES},
                "wall_time": self.wall_time, "extra": dict(self.extra)}

    @classmethod
    def from_data(cls, config: SimulationConfig, data: dict) -> "Result":
        """The inverse of :meth:`to_data`, checking its schema: the keys, and every
        series a finite float array of shape (N, n) with the N of ``t``.

        Raises:
            ValueError: naming the first entry that does not fit.
        """
        if not isinstance(data, dict) or set(data) != {"t", *cls.SERIES, "wall_time",
                                                       "extra"}:
            raise ValueError(f"a Result has the keys t, {', '.join(cls.SERIES)}, "
                             f"wall_time and extra, got {sorted(data)!r}")
        t = data["t"]
        if not (isinstance(t, np.ndarray) and t.dtype == float and t.ndim == 1
                and np.all(np.isfinite(t))):
            raise ValueError("t must be a finite float array of shape (N,)")
        extra = data["extra"]
        if not isinstance(extra, dict):
            raise ValueError("extra must be a dict of arrays")
        for name, value in [*((n, data[n]) for n in cls.SERIES), *extra.items()]:
            if not (isinstance(value, np.ndarray) and value.dtype == float
                    and value.ndim == 2 and len(value) == len(t)):
                raise ValueError(f"{name} must be a float array of shape ({len(t)}, n)")
        wall_time = data["wall_time"]
        if not isinstance(wall_time, float) or not wall_time > 0.0:
            raise ValueError(f"wall_time must be a float > 0, got {wall_time!r}")
        return cls(config=config, t=t, **{name: data[name] for name in cls.SERIES},
                   wall_time=wall_time, extra=extra)

    @property
    def real_time_factor(self) -> float:
        return self.config.duration / self.wall_time

    def timeseries(self) -> dict[str, np.ndarray]:
        """The columns of ``timeseries.csv``: name -> (N,) array."""
        columns = {"t": self.t}
        groups = {"eta": self.eta, "eta_d": self.eta_d, "e": self.e, "nu": self.nu,
                  "z2": self.z2, "tau_bar": self.tau_bar, "tau": self.wheel_torque,
                  **self.extra}
        for name, values in groups.items():
            for i in range(values.shape[1]):
                columns[f"{name}_{i + 1}"] = values[:, i]
        return columns


def simulate(config: SimulationConfig) -> Result:
    """Build the closed loop for ``config``, run it for ``config.duration`` and return the
    :class:`Result`."""
    return run_closed_loop(build_closed_loop(config))


def run_closed_loop(loop: ClosedLoop, realtime_rate: float = 0.0) -> Result:
    """Simulate a built closed loop from its config's initial state to its duration, at
    a target real-time rate (0: as fast as it can), and return the :class:`Result`."""
    config = loop.config
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(SimulatorConfig(
        integration_scheme=INTEGRATION_SCHEME,
        max_step_size=config.period or DEFAULT_PERIOD,
        accuracy=CONTINUOUS_CONTROL_ACCURACY, use_error_control=config.period == 0.0,
        target_realtime_rate=realtime_rate), simulator)
    if config.period == 0.0:
        integrator = simulator.get_mutable_integrator()
        integrator.set_requested_minimum_step_size(CONTINUOUS_CONTROL_MIN_STEP)
        integrator.set_throw_on_minimum_step_size_violation(False)
    context = simulator.get_mutable_context()
    loop.plant.set_initial_state(context, *initial_state(config))
    start = time.perf_counter()
    simulator.Initialize()
    if loop.plant.advance is None:
        simulator.AdvanceTo(config.duration)
    else:
        loop.plant.advance(simulator, config.duration)
    wall_time = time.perf_counter() - start
    return _result(loop, context, wall_time)


def _result(loop: ClosedLoop, context, wall_time: float) -> Result:
    config = loop.config
    logs = {name: logger.FindLog(context) for name, logger in loop.loggers.items()}
    t = logs["state"].sample_times()
    state = logs["state"].data().T
    eta, nu = state[:, :3], state[:, 3:]
    eta_d, eta_d_dot, eta_d_ddot = config.trajectory.evaluate(t)
    law = control(eta, nu, eta_d, eta_d_dot, eta_d_ddot, config.gains,
                  MecanumDynamics(config.model_robot))
    return Result(config=config, t=t, eta=eta, nu=nu, eta_d=eta_d, e=law.e, z2=law.z2,
                  tau_bar=law.tau_bar, wheel_torque_command=law.wheel_torque,
                  wheel_torque=logs["wheel_torque"].data().T,
                  logged_tau_bar=logs["tau_bar"].data().T, wall_time=wall_time,
                  extra={name: logs[name].data().T for name in loop.plant.extra_outputs})
