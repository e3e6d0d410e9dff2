"""The wiring: assembles the closed loop of a :class:`SimulationConfig` in a Drake
diagram, simulates it, and returns a :class:`~fwmr_drake.results.Result`.

Closed loop::

    ReferenceSource --(eta_d, eta_d', eta_d'')--> FiniteTimeController
        --wheel_torque_command--> ZeroOrderHold --> DcMotorStage --wheel_torque--> plant
    plant --state--> FiniteTimeController,  plant --wheel_speed--> DcMotorStage

The controller is a feedthrough law; for a period > 0 this module puts Drake's
``ZeroOrderHold`` after it (for period 0 the command goes straight to the motors). The
plant is built from the config's plant spec by :data:`PLANT_ADDERS`; every plant offers
the ports of :class:`fwmr_drake.systems.plant.MecanumPlant` (:class:`PlantPorts`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, ZeroOrderHold

from fwmr_drake.config import (DEFAULT_PERIOD, GazeboPlant, MultibodyRobotPlant,
                               PlanarPlant, SimulationConfig)
from fwmr_drake.control_law import control
from fwmr_drake.model import NUM_WHEELS, MecanumDynamics
from fwmr_drake.multibody.plant import add_multibody_plant
from fwmr_drake.results import Result, initial_state
from fwmr_drake.systems.controller import FiniteTimeController
from fwmr_drake.systems.gazebo import add_gazebo_plant
from fwmr_drake.systems.motor import DcMotorStage
from fwmr_drake.systems.plant import PlantPorts, add_planar_plant
from fwmr_drake.systems.reference import ReferenceSource

# Sampled control: fixed-step RK3 at the control period. Between samples the torque is
# held and the plant is smooth, so one third-order step per period costs three
# derivative evaluations (tests/test_diagrams.py bounds its error against
# error-controlled RK5).
# Continuous control (period 0): error-controlled RK3. The law is not Lipschitz at the
# origin (its slope grows like |e|^(alpha - 1)), so any fixed step eventually goes
# unstable near it; accuracy 1e-8 resolves z2 to about that level in Cases 1 and 2.
# Where the law chatters even so (small alpha), the step would shrink without end; it
# stops at 0.1 ms, which bounds the wall time of a run.
INTEGRATION_SCHEME = "runge_kutta3"
CONTINUOUS_CONTROL_ACCURACY = 1e-8
CONTINUOUS_CONTROL_MIN_STEP = 1e-4

# Each plant spec's Drake half, beside its systems: f(builder, config) -> PlantPorts.
PLANT_ADDERS: dict[type, Callable[[DiagramBuilder, SimulationConfig], PlantPorts]] = {
    PlanarPlant: add_planar_plant,
    MultibodyRobotPlant: add_multibody_plant,
    GazeboPlant: add_gazebo_plant,
}


@dataclass
class ClosedLoop:
    """A built closed-loop diagram and the handles a simulation needs.

    Attributes:
        hold: the ``ZeroOrderHold`` between the controller and the motors, or ``None``
            for continuous control.
    """

    diagram: Diagram
    plant: PlantPorts
    controller: FiniteTimeController
    hold: ZeroOrderHold | None
    loggers: dict
    config: SimulationConfig

    def set_initial_state(self, root_context) -> None:
        """Set the plant to the config's initial state and latch the law's command at it
        into the hold, so that the first period already applies it."""
        self.plant.set_initial_state(root_context, *initial_state(self.config))
        if self.hold is not None:
            hold_context = self.hold.GetMyMutableContextFromRoot(root_context)
            self.hold.SetVectorState(hold_context,
                                     self.hold.get_input_port().Eval(hold_context))


def build_closed_loop(config: SimulationConfig, builder: DiagramBuilder | None = None,
                      visualize: Callable[[DiagramBuilder, PlantPorts], object] | None = None
                      ) -> ClosedLoop:
    """Build plant, motor stage, controller (and its hold), reference and loggers for
    ``config``.

    Args:
        config: the run's configuration.
        builder: a builder to add to; a new one by default.
        visualize: ``f(builder, plant_ports)``, called just before ``Build`` to add a
            visualization (:func:`fwmr_drake.viz.meshcat.add_multibody_visualizer`).
    """
    if type(config.plant) not in PLANT_ADDERS:
        raise ValueError(f"plant must be a spec with a Drake builder, one of "
                         f"{', '.join(spec.__name__ for spec in PLANT_ADDERS)}, "
                         f"got {config.plant!r}")
    builder = builder or DiagramBuilder()
    plant = PLANT_ADDERS[type(config.plant)](builder, config)
    reference = builder.AddNamedSystem("reference", ReferenceSource(config.trajectory))
    controller = builder.AddNamedSystem("controller", FiniteTimeController(
        config.gains, config.model_robot))
    motors = builder.AddNamedSystem("motors", DcMotorStage(config.motor))

    for name in ("eta_d", "eta_d_dot", "eta_d_ddot"):
        builder.Connect(reference.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(plant.state, controller.GetInputPort("state"))
    command = controller.GetOutputPort("wheel_torque_command")
    hold = None
    if config.period > 0.0:
        hold = builder.AddNamedSystem("hold", ZeroOrderHold(config.period, NUM_WHEELS))
        builder.Connect(command, hold.get_input_port())
        command = hold.get_output_port()
    builder.Connect(command, motors.GetInputPort("torque_command"))
    builder.Connect(plant.wheel_speed, motors.GetInputPort("wheel_speed"))
    builder.Connect(motors.GetOutputPort("wheel_torque"), plant.wheel_torque)
    if plant.disturbance_torque is not None and any(config.disturbance_torque):
        disturbance = builder.AddNamedSystem(
            "disturbance", ConstantVectorSource(np.array(config.disturbance_torque)))
        builder.Connect(disturbance.get_output_port(), plant.disturbance_torque)

    log_period = config.period or DEFAULT_PERIOD
    loggers = {
        "state": LogVectorOutput(plant.state, builder, log_period),
        "wheel_torque": LogVectorOutput(motors.GetOutputPort("wheel_torque"), builder,
                                        log_period),
    }
    for name, port in plant.extra_outputs.items():
        loggers[name] = LogVectorOutput(port, builder, log_period)
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")
    if visualize is not None:
        visualize(builder, plant)
    return ClosedLoop(builder.Build(), plant, controller, hold, loggers, config)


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
    loop.set_initial_state(context)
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
                  wheel_torque=logs["wheel_torque"].data().T, wall_time=wall_time,
                  extra={name: logs[name].data().T for name in loop.plant.extra_outputs})
