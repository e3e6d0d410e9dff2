"""The sensing stage between the plant and the controller: encoders, gyro and pose
(:class:`SensorStage`), the model-based velocity estimator (:class:`WheelKalmanFilter`),
Drake's ``DiscreteTimeDelay`` and the prediction over it (:class:`DelayPredictor`),
assembled by :func:`add_sensing` from a :class:`fwmr_drake.core.sensors.SensorSpec`.

The equations are those of :mod:`fwmr_drake.core.sensors`. Every system samples at the
control period h, at t_k = k h, as the disturbance observer does: each output is a
function of the present inputs and of what the system kept of the last sample (its
discrete state, which a periodic update at t_k stores), so a measurement made at t_k
enters the command held from t_k, and a delay is only the one asked for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import Demultiplexer, DiscreteTimeDelay, Integrator

from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.control_law import wrap_angle
from fwmr_drake.core.model import NUM_WHEELS, MecanumDynamics, wheel_jacobian
from fwmr_drake.core.sensors import (SensorSpec, WheelFilter, cell_innovation,
                                     encoder_counts, gyro_errors, model_wheel_motion,
                                     odometry_step, predict_over_delay)
from fwmr_drake.core.validation import NonFiniteSignal, require_finite_signal
from fwmr_drake.drake.systems.plant import PlanarState, PlantPorts

MEASUREMENT_SIZE = 6 + NUM_WHEELS   # (eta, nu) as measured, then the counts


def _read(system, port, context) -> np.ndarray:
    """The value of ``system``'s input ``port``; :class:`NonFiniteSignal` if it is not
    finite."""
    value = port.Eval(context)
    require_finite_signal(type(system).__name__, port.get_name(), value, context.get_time())
    return value


class SensorMemory(namedview("SensorMemory", (
        "count_1", "count_2", "count_3", "count_4", "x", "y", "theta", "true_theta",
        "sampled"))):
    """The sensor stage's discrete state: the counts, the odometry pose and the true
    heading of the last sample, and ``sampled``, 1 once a sample has been taken."""

    counts = property(lambda self: self._value[:4], doc="c_(k-1).")
    pose = property(lambda self: self._value[4:7], doc="The odometry pose at t_(k-1).")


class SensorStage(LeafSystem):
    """Encoders, gyro and pose, sampled every period h.

    .. pydrake_system::

        name: SensorStage
        input_ports:
        - state
        - wheel_angle (with encoders)
        output_ports:
        - measurement

    ``state`` is the plant's true :class:`~fwmr_drake.drake.systems.plant.PlanarState`;
    ``wheel_angle`` the four wheel angles phi [rad] (the integral of the plant's wheel
    speeds, :func:`add_sensing`). ``measurement`` is the measured pose (3), the measured
    velocity (3) and the counts (4, zero without encoders)::

        c_k     = floor(phi(t_k) / q)
        nu_k    = J (c_k - c_(k-1)) q / h            (exact nu without encoders)
        omega_k = (theta(t_k) - theta(t_(k-1))) / h + b_k + n_k     (with a gyro)
        eta_k   = eta(t_k), or eta_(k-1) + h Q(theta_mid)^T nu_k   (odometry)

    (the encoders and the gyro both give the mean rate over the last sample, the gyro
    the heading's change wrapped to (-pi, pi]) with the gyro's errors of
    :func:`fwmr_drake.core.sensors.gyro_errors`, drawn for the whole run from the seed.
    :meth:`set_initial` starts the memory at the initial state as if the encoders had
    counted the sample before the run at the initial speed.

    Args:
        spec: the sensors.
        params: the robot's parameters (J and the wheel radius of the counts).
        period: h [s], > 0.
        duration: the run's length [s], for the gyro's draws.
        seed: the gyro's seed.
    """

    def __init__(self, spec: SensorSpec, dynamics: MecanumDynamics, period: float,
                 duration: float, seed: int):
        super().__init__()
        self.spec, self.dynamics, self.period = spec, dynamics, period
        self.jacobian = wheel_jacobian(dynamics.params)
        self.gyro = (gyro_errors(spec, period, math.ceil(duration / period) + 2, seed)
                     if spec.has_gyro else None)
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self.angle_input = (self.DeclareVectorInputPort("wheel_angle", NUM_WHEELS)
                            if spec.has_encoders else None)
        self.DeclareDiscreteState(len(SensorMemory.get_fields()))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)
        self.measurement_output = self.DeclareVectorOutputPort(
            "measurement", MEASUREMENT_SIZE, self._calc_measurement,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket(),
                                   self.all_input_ports_ticket()})

    def set_initial(self, context, eta, nu) -> None:
        """The memory of a sample h before the run, at the initial state."""
        counts = np.zeros(NUM_WHEELS)
        if self.spec.has_encoders:
            counts = encoder_counts(-self.period * self.dynamics.wheel_speeds(nu),
                                    self.spec.count_quantum)
        before = eta[2] - self.period * nu[2]
        context.SetDiscreteState(np.concatenate((counts, eta, (before, 0.0))))

    def _calc_measurement(self, context, output: BasicVector) -> None:
        memory = SensorMemory(context.get_discrete_state_vector().value())
        true = PlanarState(_read(self, self.state_input, context))
        nu, counts = np.array(true.nu), np.zeros(NUM_WHEELS)
        if self.angle_input is not None:
            quantum = self.spec.count_quantum
            counts = encoder_counts(_read(self, self.angle_input, context), quantum)
            nu = self.jacobian @ ((counts - memory.counts) * (quantum / self.period))
        if self.gyro is not None:
            turn = wrap_angle(true.theta - memory.true_theta)
            nu[2] = turn / self.period + self.gyro[int(round(context.get_time()
                                                               / self.period))]
        eta = np.array(true.eta)
        if self.spec.pose == "odometry":
            eta = (odometry_step(memory.pose, nu, self.period) if memory.sampled
                   else np.array(memory.pose))
        output.SetFromVector(np.concatenate((eta, nu, counts)))

    def _sample(self, context, discrete_state) -> None:
        """At t_k the memory becomes (c_k, eta_k, theta(t_k), 1)."""
        measured = self.measurement_output.Eval(context)
        theta = PlanarState(_read(self, self.state_input, context)).theta
        discrete_state.set_value(np.concatenate((measured[6:], measured[:3], (theta, 1.0))))


class WheelKalmanFilter(LeafSystem):
    """The steady-state Kalman filter of each wheel's angle and speed (and, with
    ``disturbance``, of a constant wheel acceleration), driven by the command sent.

    .. pydrake_system::

        name: WheelKalmanFilter
        input_ports:
        - measurement
        - wheel_torque
        output_ports:
        - state
        - d_hat (with disturbance)

    ``measurement`` is the :class:`SensorStage`'s; the filter reads its pose and its
    counts c_k. ``wheel_torque`` is the command held over the last sample, u_(k-1). At
    t_k each wheel's estimate x = (phi, phi'[, b]) is carried by the model's motion
    from nu = J phi'_hat under u_(k-1) (one RK3 step of nu' = f(nu) + B u,
    :func:`~fwmr_drake.core.sensors.model_wheel_motion`) and corrected by the count's
    cell (:class:`~fwmr_drake.core.sensors.WheelFilter`)::

        x_k^-    = F x_(k-1) + (J+ int (nu - nu_0), J+ (nu(h) - nu_0)[, 0])
        x_k      = x_k^- + L cell_innovation(phi_k^-, c_k)

    ``state`` is the measured pose and nu_hat = J phi'_hat; ``d_hat`` = J b_hat, the
    disturbance as a body acceleration [m/s^2, m/s^2, rad/s^2] for the law to cancel.
    :meth:`set_initial` starts it at the initial wheel speeds, angle 0 (the angle the
    encoders start from). A non-finite estimate raises
    :class:`~fwmr_drake.core.validation.NonFiniteSignal`.

    Args:
        dynamics: the controller's model.
        filter: the per-wheel filter (its period, its quantum, whether it estimates
            the disturbance).
    """

    def __init__(self, dynamics: MecanumDynamics, filter: WheelFilter):
        super().__init__()
        self.dynamics, self.filter = dynamics, filter
        self.jacobian = wheel_jacobian(dynamics.params)
        self.transition = filter.transition
        self.gain = filter.gain
        self.measurement_input = self.DeclareVectorInputPort("measurement",
                                                             MEASUREMENT_SIZE)
        self.torque_input = self.DeclareVectorInputPort("wheel_torque", NUM_WHEELS)
        # The wheels' estimates as rows (phi, phi'[, b]), then ``sampled``.
        self.DeclareDiscreteState(filter.size * NUM_WHEELS + 1)
        self.DeclarePeriodicDiscreteUpdateEvent(filter.period, 0.0, self._sample)
        self._estimate = self.DeclareCacheEntry(
            "estimate", ValueProducer(allocate=Value[object]().Clone,
                                      calc=self._calc_estimate),
            {self.xd_ticket(), self.all_input_ports_ticket()})
        prerequisites = {self._estimate.ticket()}
        self.DeclareVectorOutputPort("state", 6, self._calc_state,
                                     prerequisites_of_calc=prerequisites)
        if filter.disturbance:
            self.DeclareVectorOutputPort("d_hat", 3, self._calc_d_hat,
                                         prerequisites_of_calc=prerequisites)

    def set_initial(self, context, nu) -> None:
        wheels = np.zeros((self.filter.size, NUM_WHEELS))
        wheels[1] = self.dynamics.wheel_speeds(nu)
        context.SetDiscreteState(np.append(wheels.ravel(), 0.0))

    def _wheels(self, vector) -> np.ndarray:
        return np.asarray(vector[:-1]).reshape(self.filter.size, NUM_WHEELS)

    def _calc_estimate(self, context, value) -> None:
        """The estimate at t_k, laid out as the discrete state."""
        memory = context.get_discrete_state_vector().value()
        if not memory[-1]:   # the initial estimate, at the first sample
            value.set_value(np.append(memory[:-1], 1.0))
            return
        wheels = self._wheels(memory)
        counts = _read(self, self.measurement_input, context)[6:]
        torque = _read(self, self.torque_input, context)
        predicted = self.transition @ wheels
        predicted[:2] += model_wheel_motion(self.dynamics, self.jacobian @ wheels[1], torque,
                                            self.filter.period)
        corrected = predicted + np.outer(self.gain, cell_innovation(
            predicted[0], counts, self.filter.quantum))
        if not np.all(np.isfinite(corrected)):
            raise NonFiniteSignal(f"WheelKalmanFilter: non-finite estimate at "
                                  f"t = {context.get_time()}")
        value.set_value(np.append(corrected.ravel(), 1.0))

    def _calc_state(self, context, output: BasicVector) -> None:
        wheels = self._wheels(self._estimate.Eval(context))
        pose = _read(self, self.measurement_input, context)[:3]
        output.SetFromVector(np.concatenate((pose, self.jacobian @ wheels[1])))

    def _calc_d_hat(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.jacobian @ self._wheels(self._estimate.Eval(context))[2])

    def _sample(self, context, discrete_state) -> None:
        discrete_state.set_value(self._estimate.Eval(context))


class DelayPredictor(LeafSystem):
    """Carries a state measured ``delay`` samples ago over the delay with the model and
    the commands sent since (:func:`fwmr_drake.core.sensors.predict_over_delay`).

    .. pydrake_system::

        name: DelayPredictor
        input_ports:
        - state
        - wheel_torque
        output_ports:
        - state

    ``state`` in is x_(k-d), the output of a ``DiscreteTimeDelay`` of d samples;
    ``wheel_torque`` is the command held over the last sample, u_(k-1). The discrete
    state keeps the d commands held before it, u_(k-d-1) .. u_(k-2) (zero before the
    run), so the output at t_k is x_(k-d) carried under u_(k-d) .. u_(k-1).

    Args:
        dynamics: the controller's model.
        period: h [s].
        delay: d, >= 1.
    """

    def __init__(self, dynamics: MecanumDynamics, period: float, delay: int):
        super().__init__()
        self.dynamics, self.period, self.delay = dynamics, period, delay
        self.state_input = self.DeclareVectorInputPort("state", 6)
        self.torque_input = self.DeclareVectorInputPort("wheel_torque", NUM_WHEELS)
        self.DeclareDiscreteState(NUM_WHEELS * delay)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)
        self.DeclareVectorOutputPort(
            "state", 6, self._calc_state,
            prerequisites_of_calc={self.xd_ticket(), self.all_input_ports_ticket()})

    def _commands(self, context) -> list:
        """u_(k-d) .. u_(k-1), oldest first."""
        kept = context.get_discrete_state_vector().value().reshape(self.delay, NUM_WHEELS)
        return [*kept[1:], _read(self, self.torque_input, context)]

    def _calc_state(self, context, output: BasicVector) -> None:
        output.SetFromVector(predict_over_delay(
            self.dynamics, _read(self, self.state_input, context), self._commands(context),
            self.period))

    def _sample(self, context, discrete_state) -> None:
        discrete_state.set_value(np.concatenate(self._commands(context)))


@dataclass
class SensingStage:
    """The sensing stage in a diagram: what the loop reads and how to start it.

    Attributes:
        state: the port of the state the controller and the observer read.
        d_hat: the port of the filter's disturbance estimate, or ``None``.
        wheel_torque_inputs: the inputs that take the held wheel-torque command.
        logged: ports to log, by name (:attr:`Result.extra`).
    """

    state: object
    d_hat: object | None
    wheel_torque_inputs: list
    logged: dict
    starters: list = field(default_factory=list)

    def connect_command(self, builder: DiagramBuilder, held_command) -> None:
        for port in self.wheel_torque_inputs:
            builder.Connect(held_command, port)

    def set_initial_state(self, root_context, eta, nu) -> None:
        for start in self.starters:
            start(root_context, np.asarray(eta, dtype=float), np.asarray(nu, dtype=float))


def add_sensing(builder: DiagramBuilder, config: SimulationConfig,
                plant: PlantPorts) -> SensingStage:
    """Add the sensing stage of ``config.sensors`` (not ideal) after ``plant``::

        plant --wheel_speed--> Integrator --wheel_angle--> SensorStage <--state-- plant
        SensorStage --measurement--> [WheelKalmanFilter] --> DiscreteTimeDelay
            --> [DelayPredictor] --state--> controller, observer

    (the filter for a model-based estimator; the delay for delay_samples > 0; the
    predictor for both). The wheel angles integrate the plant's wheel speeds, which for
    the planar plant has none of its own and for the MultibodyPlant, piecewise constant
    over its steps, integrates to its joints' angles. The logs: ``measurement`` (the
    sensors' pose, velocity and counts), ``measured_state`` (what the controller reads)
    and, with encoders, ``wheel_angle`` (the true angles the encoders count).
    """
    spec, period = config.sensors, config.period
    model = MecanumDynamics(config.model_robot)
    sensors = builder.AddNamedSystem("sensors", SensorStage(
        spec, MecanumDynamics(config.robot), period, config.duration, config.noise_seed))
    builder.Connect(plant.state, sensors.GetInputPort("state"))
    stage = SensingStage(None, None, [], {"measurement": sensors.get_output_port()})

    def start_sensors(root_context, eta, nu):
        sensors.set_initial(sensors.GetMyMutableContextFromRoot(root_context), eta, nu)

    stage.starters.append(start_sensors)
    if spec.has_encoders:
        angles = builder.AddNamedSystem("wheel_angles", Integrator(NUM_WHEELS))
        builder.Connect(plant.wheel_speed, angles.get_input_port())
        builder.Connect(angles.get_output_port(), sensors.GetInputPort("wheel_angle"))
        stage.logged["wheel_angle"] = angles.get_output_port()
    if spec.is_model_based:
        estimator = builder.AddNamedSystem("velocity_estimator", WheelKalmanFilter(
            model, WheelFilter(period, spec.count_quantum,
                               spec.velocity_estimator == "kalman-disturbance")))
        builder.Connect(sensors.get_output_port(), estimator.GetInputPort("measurement"))
        stage.wheel_torque_inputs.append(estimator.GetInputPort("wheel_torque"))
        state = estimator.GetOutputPort("state")
        if estimator.HasOutputPort("d_hat"):
            stage.d_hat = estimator.GetOutputPort("d_hat")

        def start_estimator(root_context, eta, nu):
            estimator.set_initial(estimator.GetMyMutableContextFromRoot(root_context), nu)

        stage.starters.append(start_estimator)
    else:
        split = builder.AddNamedSystem("measured_state_split",
                                       Demultiplexer([6, NUM_WHEELS]))
        builder.Connect(sensors.get_output_port(), split.get_input_port())
        state = split.get_output_port(0)
    if spec.delay_samples:
        state = _add_delay(builder, stage, "state", state, period, spec.delay_samples)
        if stage.d_hat is not None:
            stage.d_hat = _add_delay(builder, stage, "d_hat", stage.d_hat, period,
                                     spec.delay_samples)
        if spec.is_model_based:
            predictor = builder.AddNamedSystem("delay_predictor", DelayPredictor(
                model, period, spec.delay_samples))
            builder.Connect(state, predictor.GetInputPort("state"))
            stage.wheel_torque_inputs.append(predictor.GetInputPort("wheel_torque"))
            state = predictor.GetOutputPort("state")
    stage.state = state
    stage.logged["measured_state"] = state
    return stage


def _add_delay(builder: DiagramBuilder, stage: SensingStage, name: str, port,
               period: float, samples: int):
    """A delay of ``samples`` control periods after ``port``, so that the hold samples at
    t_k the value of t_(k - samples): Drake's ``DiscreteTimeDelay`` of ``samples - 1``
    steps, since the hold reads it at t_k before its own update there (0 steps is a
    one-sample hold). Its buffer starts full of the port's initial value (the loop at
    rest before t = 0)."""
    size = port.size()
    delay = builder.AddNamedSystem(f"{name}_delay",
                                   DiscreteTimeDelay(period, samples - 1, size))
    builder.Connect(port, delay.get_input_port())

    def start_delay(root_context, eta, nu):
        value = port.Eval(port.get_system().GetMyContextFromRoot(root_context))
        delay.GetMyMutableContextFromRoot(root_context).SetDiscreteState(
            np.tile(value, samples))

    stage.starters.append(start_delay)
    return delay.get_output_port()
