"""The wiring: assembles the closed loop of a :class:`SimulationConfig` in a Drake
diagram, simulates it, and returns a :class:`~fwmr_drake.core.results.Result`.

Closed loop::

    ReferenceSource --(eta_d, eta_d', eta_d'')--> controller
        --wheel_torque_command--> ZeroOrderHold --> DcMotorStage --wheel_torque--> plant
    plant --state--> controller,  plant --wheel_speed--> DcMotorStage

The controller is the system of the config's controller spec
(:func:`fwmr_drake.drake.controllers.make_controller`): the finite-time law
(:class:`~fwmr_drake.drake.controllers.finite_time.FiniteTimeController`) by default, a
baseline, or a user's own, any LeafSystem with the ports of
:mod:`fwmr_drake.drake.controllers.base`.

With the disturbance observer (the finite-time law's ``observer="dob"``)::

    ZeroOrderHold --> MatrixGain B --held tau_bar--> DisturbanceObserver --d_hat-->
        FiniteTimeController,   plant --state--> DisturbanceObserver

(B, the model's torque map, takes the held wheel torques back to the held tau_bar; the
observer keeps its last sample in its own discrete state). With sensors other than
ideal, controller and observer read the state of the sensing stage
(:func:`fwmr_drake.drake.systems.sensors.add_sensing`: encoders, gyro, pose, a velocity
estimator and a delay, which takes the held command too); with velocity-measurement
noise, controller and observer read the plant's state plus the noise of
:func:`fwmr_drake.core.measurement.run_velocity_noise`, held over each sample (a
piecewise-constant ``TrajectorySource`` and an ``Adder``).

The controller is a feedthrough law; for a period > 0 this module puts Drake's
``ZeroOrderHold`` after it (for period 0 the command goes straight to the motors). The
plant is built from the config's plant spec by :data:`PLANT_ADDERS`; every plant offers
the ports of :class:`fwmr_drake.drake.systems.plant.MecanumPlant` (:class:`PlantPorts`).

Loggers sample, every period, the plant's state, the controller's command (at t_k, the
one the hold takes then), the commanded tau_bar, the motors' torque and the observer's
estimate: the :class:`Result` holds what the loop computed, and only its errors e and z2
are evaluated afterwards, at the logged (true) states. The logged tau_bar is B times the
command for every controller (``MatrixGain`` of the model's torque map B = M_q^-1 J+^T,
the paper's tau_bar = J M^-1 tau), which for the finite-time law's tau = J^T M_q tau_bar
gives its tau_bar back to rounding. The Result's ``compute_times`` are the controller's
timed evaluations of its law (:class:`~fwmr_drake.drake.controllers.base.ControllerSystem`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import (Adder, ConstantVectorSource, LogVectorOutput,
                                        MatrixGain, TrajectorySource, ZeroOrderHold)
from pydrake.trajectories import PiecewisePolynomial

from fwmr_drake.core.config import (DEFAULT_PERIOD, GazeboPlant, MultibodyRobotPlant,
                                    PlanarPlant, SimulationConfig, plant_substeps)
from fwmr_drake.core.control_law import tracking_errors
from fwmr_drake.core.divergence import (CHECK_INTERVAL, DivergenceError, check_state,
                                        divergence_error, divergence_limit, state_norm)
from fwmr_drake.core.measurement import run_velocity_noise
from fwmr_drake.core.model import NUM_WHEELS, MecanumDynamics
from fwmr_drake.core.results import Result, initial_state
from fwmr_drake.core.validation import NonFiniteSignal
from fwmr_drake.drake.multibody.plant import add_multibody_plant
from fwmr_drake.drake.multibody.roller_reset import advance_with_resets
from fwmr_drake.drake.controllers import make_controller
from fwmr_drake.drake.controllers.base import COMMAND_PORT, REFERENCE_PORTS
from fwmr_drake.drake.systems.gazebo import add_gazebo_plant
from fwmr_drake.drake.systems.motor import DcMotorStage
from fwmr_drake.drake.systems.observer import DisturbanceObserver
from fwmr_drake.drake.systems.plant import PlanarState, PlantPorts, add_planar_plant
from fwmr_drake.drake.systems.reference import ReferenceSource
from fwmr_drake.drake.systems.sensors import SensingStage, add_sensing

# Sampled control: fixed-step RK3, plant_substeps(period) equal steps per period (one at
# the paper's 0.01 s). Between samples the torque is held and the plant is smooth, so one
# third-order step costs three derivative evaluations (tests/test_diagrams.py bounds its
# error against error-controlled RK5).
# Continuous control (period 0): error-controlled RK3. The law is not Lipschitz at the
# origin (its slope grows like |e|^(alpha - 1)), so any fixed step eventually goes
# unstable near it; accuracy 1e-8 resolves z2 to about that level in Cases 1 and 2.
# Where the law chatters even so (small alpha), the step would shrink without end; it
# stops at 0.1 ms, which bounds the wall time of a run.
INTEGRATION_SCHEME = "runge_kutta3"
CONTINUOUS_CONTROL_ACCURACY = 1e-8
CONTINUOUS_CONTROL_MIN_STEP = 1e-4

def plant_step(period: float) -> float:
    """The integrator's (maximum) step: the period over its :func:`plant_substeps`, or
    :data:`DEFAULT_PERIOD` for continuous control (whose steps error control picks)."""
    return period / plant_substeps(period) if period > 0.0 else DEFAULT_PERIOD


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
    controller: LeafSystem
    hold: ZeroOrderHold | None
    loggers: dict
    config: SimulationConfig
    sensing: SensingStage | None = None

    def set_initial_state(self, root_context) -> None:
        """Set the plant (and the sensing stage) to the config's initial state and latch
        the law's command at it into the hold, so that the first period already applies
        it."""
        self.plant.set_initial_state(root_context, *initial_state(self.config))
        if self.sensing is not None:
            self.sensing.set_initial_state(root_context, *initial_state(self.config))
        if self.hold is not None:
            hold_context = self.hold.GetMyMutableContextFromRoot(root_context)
            self.hold.SetVectorState(hold_context,
                                     self.hold.get_input_port().Eval(hold_context))


def build_closed_loop(
        config: SimulationConfig, builder: DiagramBuilder | None = None,
        visualize: Callable[[DiagramBuilder, PlantPorts], object] | None = None,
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
    reference = builder.AddNamedSystem("reference", ReferenceSource(
        config.trajectory, lead=config.controller.reference_lead(config.period)))
    controller = builder.AddNamedSystem("controller", make_controller(config))
    motors = builder.AddNamedSystem("motors", DcMotorStage(
        config.motor, config.motor_parameters, torque_limit=config.wheel_torque_limit))

    for name in REFERENCE_PORTS:
        builder.Connect(reference.GetOutputPort(name), controller.GetInputPort(name))
    measured, sensing = plant.state, None
    if config.velocity_noise > 0.0:
        measured = _add_velocity_noise(builder, config, plant.state)
    if not config.sensors.is_ideal:
        sensing = add_sensing(builder, config, plant)
        measured = sensing.state
    builder.Connect(measured, controller.GetInputPort("state"))
    # sent: the command as the controller sends it; command: as the motors receive it.
    sent = command = controller.GetOutputPort(COMMAND_PORT)
    tau_bar = builder.AddNamedSystem("tau_bar", MatrixGain(
        MecanumDynamics(config.model_robot).torque_map))
    builder.Connect(sent, tau_bar.get_input_port())
    hold = None
    if config.period > 0.0:
        hold = builder.AddNamedSystem("hold", ZeroOrderHold(config.period, NUM_WHEELS))
        builder.Connect(sent, hold.get_input_port())
        command = hold.get_output_port()
        if controller.HasInputPort("held_command"):   # a controller that predicts
            builder.Connect(command, controller.GetInputPort("held_command"))
        if sensing is not None:
            sensing.connect_command(builder, command)
            if sensing.d_hat is not None:
                if not controller.HasInputPort("d_hat"):
                    raise ValueError(f"estimator 'kalman-disturbance' gives the controller a "
                                     f"disturbance estimate, which controller "
                                     f"{config.controller.name!r} does not take")
                builder.Connect(sensing.d_hat, controller.GetInputPort("d_hat"))
    observer = _add_observer(builder, config, measured, controller, hold) \
        if config.has_observer else None
    builder.Connect(command, motors.GetInputPort("torque_command"))
    builder.Connect(plant.wheel_speed, motors.GetInputPort("wheel_speed"))
    builder.Connect(motors.GetOutputPort("wheel_torque"), plant.wheel_torque)
    if plant.disturbance_torque is not None and any(config.disturbance_torque):
        disturbance = builder.AddNamedSystem(
            "disturbance", ConstantVectorSource(np.array(config.disturbance_torque)))
        builder.Connect(disturbance.get_output_port(), plant.disturbance_torque)

    log_period = config.period or DEFAULT_PERIOD
    # The command logged at t_k is the one the hold takes then.
    loggers = {name: LogVectorOutput(port, builder, log_period) for name, port in (
        ("state", plant.state), ("command", sent), ("tau_bar", tau_bar.get_output_port()),
        ("wheel_torque", motors.GetOutputPort("wheel_torque")))}
    extra_outputs = dict(plant.extra_outputs)
    if config.velocity_noise > 0.0:
        extra_outputs["measured_state"] = measured
    if observer is not None:
        extra_outputs["d_hat"] = observer.GetOutputPort("d_hat")
    if sensing is not None:
        extra_outputs.update(sensing.logged)
        if sensing.d_hat is not None:
            extra_outputs["d_hat"] = sensing.d_hat
    for name, port in extra_outputs.items():
        loggers[name] = LogVectorOutput(port, builder, log_period)
    for name, logger in loggers.items():
        logger.set_name(f"log_{name}")
    if visualize is not None:
        visualize(builder, plant)
    return ClosedLoop(builder.Build(), plant, controller, hold, loggers, config, sensing)


def _add_velocity_noise(builder: DiagramBuilder, config: SimulationConfig, state):
    """The plant's state plus the run's velocity noise n_k, held on
    [(k - 1/2) period, (k + 1/2) period) so that every sample t_k reads n_k."""
    noise = run_velocity_noise(config)
    breaks = (np.arange(len(noise)) - 0.5) * config.period
    values = np.hstack([np.zeros_like(noise), noise]).T
    source = builder.AddNamedSystem("velocity_noise", TrajectorySource(
        PiecewisePolynomial.ZeroOrderHold(breaks, values)))
    measurement = builder.AddNamedSystem("measurement", Adder(2, 6))
    builder.Connect(state, measurement.get_input_port(0))
    builder.Connect(source.get_output_port(), measurement.get_input_port(1))
    return measurement.get_output_port()


def _add_observer(builder: DiagramBuilder, config: SimulationConfig, measured,
                  controller: LeafSystem, hold: ZeroOrderHold
                  ) -> DisturbanceObserver:
    """The disturbance observer, fed by the measured state and the held tau_bar (B times
    the wheel torques held before the motors), and feeding its estimate back into the
    law."""
    held_tau_bar = builder.AddNamedSystem("held_tau_bar", MatrixGain(
        MecanumDynamics(config.model_robot).torque_map))
    observer = builder.AddNamedSystem("observer", DisturbanceObserver(
        config.model_robot, config.period, config.controller.observer_options))
    builder.Connect(hold.get_output_port(), held_tau_bar.get_input_port())
    builder.Connect(held_tau_bar.get_output_port(), observer.GetInputPort("tau_bar"))
    builder.Connect(measured, observer.GetInputPort("state"))
    builder.Connect(observer.GetOutputPort("d_hat"), controller.GetInputPort("d_hat"))
    return observer


def simulate(config: SimulationConfig,
             progress: Callable[[float], None] | None = None) -> Result:
    """Build the closed loop for ``config``, run it for ``config.duration`` and return the
    :class:`Result`; ``progress`` as in :func:`run_closed_loop`."""
    return run_closed_loop(build_closed_loop(config), progress=progress)


class _Watch:
    """The simulator's monitor, one per run.

    After every step it reports the simulated time to ``progress``; every
    :data:`~fwmr_drake.core.divergence.CHECK_INTERVAL` of simulated time it checks the
    plant's state (:func:`~fwmr_drake.core.divergence.check_state` and the plant's own
    :attr:`PlantPorts.check`); and for a plant with a
    :attr:`~PlantPorts.roller_reset` it stops the simulator when a reset is due
    (``EventStatus.ReachedTermination``), for :func:`advance_with_resets` to make it
    between two steps. Otherwise it only watches: the steps, and so the run, are those
    without it.
    """

    def __init__(self, loop: ClosedLoop, progress: Callable[[float], None] | None,
                 start_time: float) -> None:
        self.config, self.port, self.progress = loop.config, loop.plant.state, progress
        self.plant_check = loop.plant.check
        self.roller_reset = (None if loop.plant.roller_reset is None
                             else loop.plant.roller_reset(start_time))
        self.limit = divergence_limit(loop.config)
        self.next_check = start_time

    def state(self, root_context) -> PlanarState:
        return PlanarState(self.port.Eval(
            self.port.get_system().GetMyContextFromRoot(root_context)))

    def state_norm(self, root_context) -> float:
        """||(e, nu)|| now (:func:`~fwmr_drake.core.divergence.state_norm`); infinite
        where the state is no longer finite, so that its port refuses it."""
        try:
            state = self.state(root_context)
        except NonFiniteSignal:
            return float("inf")
        eta_d = self.config.trajectory.evaluate(root_context.get_time())[0]
        return state_norm(state.eta, state.nu, eta_d)

    def __call__(self, root_context) -> EventStatus:
        now = root_context.get_time()
        if now >= self.next_check:
            self.next_check = now + CHECK_INTERVAL
            state = self.state(root_context)
            check_state(self.config, self.limit, now, state.eta, state.nu,
                        self.config.trajectory.evaluate(now)[0])
            if self.plant_check is not None:
                self.plant_check(root_context)
        if self.progress is not None:
            self.progress(now)
        if self.roller_reset is not None:
            return self.roller_reset.status(now)
        return EventStatus.Succeeded()


def run_closed_loop(loop: ClosedLoop, realtime_rate: float = 0.0,
                    progress: Callable[[float], None] | None = None) -> Result:
    """Simulate a built closed loop from its config's initial state to its duration, at
    a target real-time rate (0: as fast as it can), and return the :class:`Result`.

    Args:
        loop: the built closed loop.
        realtime_rate: the target multiple of real time; 0 runs as fast as it can.
        progress: ``progress(t)``, called with the simulated time after every step
            (a progress bar), or ``None``.

    Raises:
        DivergenceError: if the state grows beyond
            :func:`~fwmr_drake.core.divergence.divergence_limit` or a signal stops being
            finite; its message gives the time, the state norm and a likely cause.
    """
    config = loop.config
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(SimulatorConfig(
        integration_scheme=INTEGRATION_SCHEME,
        max_step_size=plant_step(config.period),
        accuracy=CONTINUOUS_CONTROL_ACCURACY, use_error_control=config.period == 0.0,
        target_realtime_rate=realtime_rate), simulator)
    if config.period == 0.0:
        integrator = simulator.get_mutable_integrator()
        integrator.set_requested_minimum_step_size(CONTINUOUS_CONTROL_MIN_STEP)
        integrator.set_throw_on_minimum_step_size_violation(False)
    context = simulator.get_mutable_context()
    watch = _Watch(loop, progress, context.get_time())
    compute_times = getattr(loop.controller, "compute_times", None)
    if compute_times is not None:
        compute_times.clear()
    simulator.set_monitor(watch)
    start = time.perf_counter()
    try:
        # Overflow becomes a NonFiniteSignal or a failed check, not a warning.
        with np.errstate(over="ignore", invalid="ignore"):
            loop.set_initial_state(context)
            simulator.Initialize()
            advance_with_resets(simulator, config.duration, watch.roller_reset)
    except NonFiniteSignal:
        raise divergence_error(config, context.get_time(), watch.state_norm(context)
                               ) from None
    except DivergenceError:
        raise
    except RuntimeError as error:
        raise SimulationFailed(simulator.get_context().get_time(), str(error)) from error
    wall_time = time.perf_counter() - start
    return _result(loop, context, wall_time)


class SimulationFailed(RuntimeError):
    """A run that Drake could not continue (for example, a plant state that became
    non-finite), with the simulated time it stopped at.

    Attributes:
        time: the simulated time [s] of the failure.
    """

    def __init__(self, time: float, message: str):
        super().__init__(f"the simulation failed at t = {time:.3f} s: {message}")
        self.time, self.reason = float(time), message

    def __reduce__(self):   # a worker process sends it to the parent whole
        return type(self), (self.time, self.reason)


def _result(loop: ClosedLoop, context, wall_time: float) -> Result:
    """The :class:`Result` from the loop's logs: e and z2 of the logged (true) state
    (:func:`~fwmr_drake.core.control_law.tracking_errors`), everything else as logged."""
    config = loop.config
    logs = {name: logger.FindLog(context) for name, logger in loop.loggers.items()}
    t = logs["state"].sample_times()
    state = PlanarState(logs.pop("state").data())   # each field a row of samples
    eta, nu = state.eta.T, state.nu.T
    eta_d, eta_d_dot, _ = config.trajectory.evaluate(t)
    e, z2, _ = tracking_errors(eta, nu, eta_d, eta_d_dot, config.gains,
                               config.error_discretization)
    series = {name: log.data().T for name, log in logs.items()}
    return Result(config=config, t=t, eta=eta, nu=nu, eta_d=eta_d, e=e, z2=z2,
                  tau_bar=series.pop("tau_bar"),
                  wheel_torque_command=series.pop("command"),
                  wheel_torque=series.pop("wheel_torque"), wall_time=wall_time,
                  extra=series,
                  compute_times=np.array(getattr(loop.controller, "compute_times", [])))
