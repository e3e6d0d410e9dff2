"""What one closed-loop run is, as data (pure Python, no Drake): the plant specs, the
hump of Case 3, the controller spec base and the paper's law's spec, the shared
defaults, and :class:`SimulationConfig`.

A plant is a spec: a frozen dataclass of its own options. :data:`PLANTS` names the
specs the command line offers. Each spec's Drake half, the function that adds it to a
``DiagramBuilder``, sits beside its systems (``add_planar_plant`` in
:mod:`fwmr_drake.drake.systems.plant`, ``add_gazebo_plant`` in :mod:`fwmr_drake.drake.systems.gazebo`,
``add_multibody_plant`` in :mod:`fwmr_drake.drake.multibody.plant`), and
:data:`fwmr_drake.drake.diagrams.PLANT_ADDERS` maps each spec type onto it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import ClassVar

import numpy as np

from fwmr_drake.core.control_law import (DISCRETIZATIONS, EXPLICIT, PREDICTIONS,
                                         ControlGains, Discretization)
from fwmr_drake.core.model import DcMotorParameters, RobotParameters
from fwmr_drake.core.observer import OBSERVERS, ObserverOptions
from fwmr_drake.core.sensors import SensorSpec
from fwmr_drake.core.trajectories import Trajectory
from fwmr_drake.core.validation import (require_choice, require_finite, require_flag,
                                        require_instance, require_non_negative,
                                        require_plain_name, require_positive,
                                        require_vector, set_checked)

DEFAULT_PERIOD = 0.01   # [s] the paper's sampling time of the controller
MOTOR_MODES = ("ideal", "limited")   # see fwmr_drake.drake.systems.motor.DcMotorStage
# Drake's discrete contact approximations by their MultibodyPlantConfig names: the SAP
# solver's three ("sap", "similar", "lagged") and TAMSI, which left Drake in 1.57; which
# of them the installed Drake offers is the Drake side's business
# (fwmr_drake.drake.multibody.contact). The default is SAP's "lagged": on rolling wheels it
# tracks Case 3 as "sap" does, and runs faster; on sliding wheels "sap" and "similar"
# turn the sliding into a separating velocity and the robot lifts off the ground
# (tests/test_multibody.py, test_wheel_slip_reads_the_slip_of_wheels_that_spin), which
# "lagged", whose friction bound is the previous step's normal force, does not. (It is
# also MultibodyPlantConfig's own default.)
CONTACT_APPROXIMATIONS = ("sap", "similar", "lagged", "tamsi")
DEFAULT_CONTACT_APPROXIMATION = "lagged"
# [s] the MultibodyPlant's step: the longest that divides DEFAULT_PERIOD and keeps Case
# 3's hump figures within 5% of those at 1 ms, tests (a) to (c) of
# tests/test_multibody.py passing (benchmarks/bench_multibody.py applies the rule).
DEFAULT_PLANT_STEP = 2.5e-3
# The multibody robot's wheel models: roller-carrier wheels (a passive joint about the
# contact roller's axis, reset before it winds up) or N explicit rollers per wheel. More
# than MAX_ROLLERS rollers of 10 g would carry more spin inertia than the whole wheel has.
WHEEL_MODELS = ("carrier", "rollers")
DEFAULT_ROLLERS = 12
MIN_ROLLERS, MAX_ROLLERS = 3, 30
# A sampled controller's period lies in [MIN_PERIOD, MAX_PERIOD]; 0 is continuous control.
# Beyond half a second the loop no longer tracks anything; below 0.1 ms a run takes more
# steps than the continuous-control integrator's smallest one would.
MIN_PERIOD, MAX_PERIOD = 1e-4, 0.5
# The plant's integration step between control samples is at most this [s]: a period of
# P takes ceil(P / MAX_PLANT_STEP) equal substeps (see plant_substeps).
MAX_PLANT_STEP = 0.01
# The MultibodyPlant's step is at least this [s], a tenth of MIN_PERIOD: every step is a
# contact solve, and at a nanosecond step one simulated second would take days.
MIN_MULTIBODY_STEP = 1e-5
# The velocity noise's standard deviation is at most this [m/s, m/s, rad/s]: the paper's
# references move well below 1 m/s and 1 rad/s, so more noise leaves nothing measured.
MAX_VELOCITY_NOISE = 1.0
MAX_SAMPLES = 1_000_000   # logged samples per run: duration / (period or DEFAULT_PERIOD)


def plant_substeps(period: float) -> int:
    """The number of equal plant integration steps per control period: the fewest that
    keep each at most :data:`MAX_PLANT_STEP`, so the paper's 0.01 s period takes one
    (``tests/test_diagrams.py`` measures the error of the substeps at long periods)."""
    if not period > 0.0:
        raise ValueError(f"plant_substeps needs a period > 0, got {period!r}")
    return max(1, int(np.ceil(period / MAX_PLANT_STEP - 1e-9)))


# --------------------------------------------------------------------------- the hump


@dataclass(frozen=True)
class Hump:
    """A smooth hump across the path.

    Attributes:
        height: height of the top above the ground [m], > 0. It must also stay below
            the wheel radius; :class:`MultibodyRobotPlant` checks it against the robot's.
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


# --------------------------------------------------------------------------- plants


class PlantSpec:
    """The base of the plant specs: a frozen dataclass of the plant's options.

    A spec is data. It names itself (:attr:`name`, the label in ``metrics.json`` and the
    reports) and checks the options that depend on the rest of the run
    (:meth:`check`); its Drake half, the ``add_..._plant(builder, config)`` beside its
    systems, builds it.
    """

    has_disturbance_input = True   # whether the plant takes a wheel-torque tau_d

    @property
    def name(self) -> str:
        raise NotImplementedError

    def check(self, config: "SimulationConfig") -> None:
        """Raise ValueError if the plant cannot run ``config``."""
        if not self.has_disturbance_input and any(config.disturbance_torque):
            raise ValueError(f"plant {self.name!r} has no wheel-torque disturbance input")


@dataclass(frozen=True)
class PlanarPlant(PlantSpec):
    """The planar rigid-body model, :class:`fwmr_drake.drake.systems.plant.MecanumPlant`."""

    @property
    def name(self) -> str:
        return "planar"


@dataclass(frozen=True)
class MultibodyRobotPlant(PlantSpec):
    """The MultibodyPlant robot with contact and gravity, on roller-carrier wheels
    (:mod:`fwmr_drake.drake.multibody.robot`) or on wheels of explicit rollers
    (:mod:`fwmr_drake.drake.multibody.explicit_rollers`); every run logs its wheels' slip.

    Attributes:
        hump: a hump on the ground, or ``None`` for flat ground.
        contact_approximation: Drake's discrete contact approximation, one of
            :data:`CONTACT_APPROXIMATIONS` that the installed Drake offers.
        time_step: the MultibodyPlant's discrete step [s], > 0; with a sampled
            controller, the controller's period must be a whole number of steps.
        wheels: the wheel model, one of :data:`WHEEL_MODELS`.
        rollers: rollers per wheel of the explicit-roller wheel (``wheels="rollers"``),
            an integer in [``MIN_ROLLERS``, ``MAX_ROLLERS``].
    """

    hump: Hump | None = None
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION
    time_step: float = DEFAULT_PLANT_STEP
    wheels: str = "carrier"
    rollers: int = DEFAULT_ROLLERS

    def __post_init__(self) -> None:
        require_instance("hump", self.hump, Hump, allow_none=True)
        require_choice("contact_approximation", self.contact_approximation,
                       CONTACT_APPROXIMATIONS)
        set_checked(self, require_positive, "time_step")
        if not MIN_MULTIBODY_STEP <= self.time_step <= MAX_PERIOD:
            raise ValueError(f"time_step must lie in [{MIN_MULTIBODY_STEP:g}, "
                             f"{MAX_PERIOD:g}] s, got {self.time_step:g}")
        require_choice("wheels", self.wheels, WHEEL_MODELS)
        if (isinstance(self.rollers, bool) or not isinstance(self.rollers, (int, np.integer))
                or not MIN_ROLLERS <= self.rollers <= MAX_ROLLERS):
            raise ValueError(f"rollers must be an integer in [{MIN_ROLLERS}, {MAX_ROLLERS}], "
                             f"got {self.rollers!r}")
        object.__setattr__(self, "rollers", int(self.rollers))

    @property
    def name(self) -> str:
        """``multibody`` on roller-carrier wheels, ``multibody-rollers<N>`` on N rollers."""
        return "multibody" if self.wheels == "carrier" else f"multibody-rollers{self.rollers}"

    def check(self, config: "SimulationConfig") -> None:
        super().check(config)
        if self.hump is not None:
            require_hump_below_axle(self.hump, config.robot.wheel_radius)
        # The held command changes on a plant step, and the logs sample a plant state.
        steps = config.period / self.time_step
        if config.period > 0.0 and abs(steps - round(steps)) > 1e-9 * max(steps, 1.0):
            raise ValueError(f"time_step must divide the controller period "
                             f"{config.period:g} s, got {self.time_step:g} s")


@dataclass(frozen=True)
class GazeboPlant(PlantSpec):
    """The paper's Gazebo pipeline (:mod:`fwmr_drake.drake.systems.gazebo`):
    torques to a velocity command by an Euler step, a plugin-driven body, 25 Hz odometry.

    Attributes:
        clipped: clip the velocity command from above, as the plugin does.
        rebased: base the Euler step on the measured velocity at each control instant
            instead of on the controller's own integrated velocity.
    """

    clipped: bool = False
    rebased: bool = False

    has_disturbance_input = False

    def __post_init__(self) -> None:
        set_checked(self, require_flag, "clipped", "rebased")

    @property
    def name(self) -> str:
        return "-".join(["gazebo"] + ["clipped"] * self.clipped + ["rebased"] * self.rebased)

    def check(self, config: "SimulationConfig") -> None:
        super().check(config)
        if not config.period > 0.0:
            raise ValueError(f"plant {self.name!r} needs a sampled controller (period > 0)")


PLANTS: dict[str, PlantSpec] = {spec.name: spec for spec in (
    PlanarPlant(), MultibodyRobotPlant(), GazeboPlant(), GazeboPlant(clipped=True),
    GazeboPlant(rebased=True))}


def plant_spec(name: str) -> PlantSpec:
    """The spec of :data:`PLANTS` called ``name``, with its default options."""
    if name not in PLANTS:
        raise ValueError(f"plant must be one of {', '.join(PLANTS)}, got {name!r}")
    return PLANTS[name]


# --------------------------------------------------------------------------- controllers


@dataclass(frozen=True)
class ControllerSpec:
    """The base of the controller specs: a frozen dataclass of the controller's options.

    A spec is data, as a plant spec is: it names itself (:attr:`name`, the label in
    ``metrics.json``, the reports and ``--controller``) and checks the options that
    depend on the rest of the run (:meth:`check`). Its Drake half, a
    ``make(spec, config) -> LeafSystem`` with the controller ports (``state``,
    ``eta_d``, ``eta_d_dot``, ``eta_d_ddot`` in, ``wheel_torque_command`` out), sits
    beside its system in :mod:`fwmr_drake.drake.controllers`, whose registry maps each
    spec type onto it.

    Every controller is measured in the same error coordinates, those of the run's
    :attr:`SimulationConfig.gains`: e = eta - eta_d and z2 = nu - Psi with
    Psi = Q (eta_d' - K_eta sig(e)) (:meth:`error_discretization` says how sig is
    evaluated), so that two controllers on one run start from the same state and have
    their z2 metrics and bound T in the same coordinates.
    """

    name: ClassVar[str] = "controller"
    #: whether the numpy batch simulator (:mod:`fwmr_drake.batch.simulator`) has this law
    has_batch_form: ClassVar[bool] = False
    #: the words each text field accepts, when they are a fixed set (its CLI choices)
    field_choices: ClassVar[dict[str, tuple[str, ...]]] = {}

    def check(self, config: "SimulationConfig") -> None:
        """Raise ValueError if the controller cannot run ``config``."""

    def error_discretization(self, period: float) -> Discretization:
        """How the error coordinates evaluate K_eta sig(e) in Psi: explicitly."""
        return EXPLICIT

    @property
    def has_observer(self) -> bool:
        """Whether the disturbance observer closes the loop with the law."""
        return False

    def reference_lead(self, period: float) -> float:
        """How far ahead of the time the controller reads the reference [s]."""
        return 0.0

    def metrics_fields(self, period: float) -> dict:
        """The controller's options as ``metrics.json`` keys (its fields by default)."""
        return asdict(self)


@dataclass(frozen=True)
class FiniteTimeBackstepping(ControllerSpec):
    """The paper's finite-time backstepping law
    (:class:`fwmr_drake.drake.controllers.finite_time.FiniteTimeController`), the default.

    Its gains alpha, K_eta and K_z are the run's :attr:`SimulationConfig.gains`: the
    gains that define the error coordinates (z2 = nu - Psi), the initial state and the
    time bound T are the law's own, as in the paper.

    Attributes:
        discretization: how the sampled law evaluates K sig: ``explicit`` (the paper's
            law, the default) or ``implicit`` (its resolvent form); implicit needs
            period > 0.
        implicit_step: the implicit step lambda [s], > 0; ``None`` is two periods.
            Implicit only.
        prediction: ``none``, or ``half-step``: evaluate the law at the state and
            reference half a period ahead
            (:func:`fwmr_drake.core.control_law.predicted_control`); needs period > 0.
        observer: ``"none"`` (the paper's law) or ``"dob"``, the speed-gated disturbance
            observer (:mod:`fwmr_drake.core.observer`), whose estimate the law
            subtracts; it needs a sampled controller (period > 0).
        observer_options: the observer's T_f, s_c and d_max.
    """

    name: ClassVar[str] = "finite-time"
    has_batch_form: ClassVar[bool] = True

    discretization: str = "explicit"
    implicit_step: float | None = None
    prediction: str = "none"
    observer: str = "none"
    observer_options: ObserverOptions = ObserverOptions()

    def __post_init__(self) -> None:
        require_choice("discretization", self.discretization, DISCRETIZATIONS)
        require_choice("prediction", self.prediction, PREDICTIONS)
        require_choice("observer", self.observer, OBSERVERS)
        require_instance("observer_options", self.observer_options, ObserverOptions)
        if self.implicit_step is not None:
            set_checked(self, require_positive, "implicit_step")
        if self.has_observer and self.prediction != "none":
            raise ValueError(f"prediction {self.prediction!r} does not combine with observer "
                             f"{self.observer!r}: the prediction integrates the model, which "
                             "does not hold the observer's estimate")

    def check(self, config: "SimulationConfig") -> None:
        period = config.period
        if self.has_observer:
            if not period > 0.0:
                raise ValueError("observer 'dob' needs a sampled controller (period > 0), "
                                 "got period 0")
            self.observer_options.filter_time(period)
        sampled_only = [f"discretization {self.discretization!r}"] * (
            self.discretization != "explicit") + [f"prediction {self.prediction!r}"] * (
            self.prediction != "none")
        if sampled_only and not period > 0.0:
            raise ValueError(f"{' and '.join(sampled_only)} "
                             f"need{'s' * (len(sampled_only) == 1)} a sampled controller "
                             "(period > 0); continuous control evaluates the paper's law")
        # raises ValueError for an implicit_step given with the explicit law
        self.error_discretization(period)

    @property
    def has_observer(self) -> bool:
        return self.observer != "none"

    def reference_lead(self, period: float) -> float:
        """Half a period with the half-step prediction (whose system then reads the
        held command on its ``held_command`` input), else 0."""
        return period / 2 if self.prediction == "half-step" and period > 0.0 else 0.0

    def error_discretization(self, period: float) -> Discretization:
        """The :class:`Discretization` of the law, its implicit step resolved: the error
        coordinates are the law's own."""
        return Discretization.for_period(self.discretization, period, self.implicit_step)

    def metrics_fields(self, period: float) -> dict:
        return {"discretization": self.discretization,
                "implicit_step": self.error_discretization(period).step,
                "prediction": self.prediction, "observer": self.observer}


# --------------------------------------------------------------------------- a run


@dataclass(frozen=True)
class SimulationConfig:
    """Everything that defines one closed-loop run. It pickles, so workers can rebuild it.

    The initial state is eta(0) = eta_d(0) + e(0) and nu(0) = z2(0) + Psi(0).

    Attributes:
        case: the case's name, for reports.
        trajectory: the reference eta_d(t).
        initial_error: e(0) = eta(0) - eta_d(0).
        initial_z2: z2(0) = nu(0) - Psi(0).
        duration: simulated time [s], > 0.
        gains: alpha, K_eta and K_z: the error coordinates z2 = nu - Psi of every
            controller (and so the initial state and the bound T), and the gains of
            the finite-time law.
        period: the controller's sampling period [s]; 0 for continuous control.
        motor: the DC-motor stage mode, ``ideal`` or ``limited``.
        plant: the plant spec that closes the loop (:class:`PlanarPlant`,
            :class:`MultibodyRobotPlant` or :class:`GazeboPlant`), with its options.
        robot: the true robot's parameters (the plant's).
        controller_robot: the controller's model of the robot; ``None`` means the
            plant's (a matched model).
        disturbance_torque: a constant wheel-torque disturbance tau_d [N m] (4).
        velocity_noise: the standard deviation of the noise on the measured body
            velocity nu [m/s, m/s, rad/s], >= 0; one draw per controller sample
            (:mod:`fwmr_drake.core.measurement`). The pose is measured exactly.
        noise_seed: the seed of that noise, an integer >= 0.
        sensors: what the controller and the observer measure
            (:class:`fwmr_drake.core.sensors.SensorSpec`): the exact state by default;
            anything else needs a sampled controller, no velocity_noise, and a
            ``kalman-disturbance`` estimator no observer.
        wheel_torque_limit: the drives' torque limit [N m], > 0, which scales the four
            commanded torques together (:func:`fwmr_drake.core.model.limit_wheel_torques`);
            ``None``: none.
        battery_resistance: the internal resistance [ohm] of the battery that feeds the
            limited motors (:class:`fwmr_drake.core.model.DcMotorParameters`); 0 is a
            stiff supply.
        controller: the controller spec (:class:`FiniteTimeBackstepping`, the paper's
            law, by default; the baselines of :mod:`fwmr_drake.drake.controllers`, or a
            user's own), with its options.
    """

    case: str
    trajectory: Trajectory
    initial_error: tuple[float, float, float]
    initial_z2: tuple[float, float, float]
    duration: float
    gains: ControlGains = field(default_factory=ControlGains)
    period: float = DEFAULT_PERIOD
    motor: str = "ideal"
    plant: PlantSpec = PlanarPlant()
    robot: RobotParameters = field(default_factory=RobotParameters)
    controller_robot: RobotParameters | None = None
    disturbance_torque: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    velocity_noise: float = 0.0
    noise_seed: int = 0
    sensors: SensorSpec = SensorSpec()
    wheel_torque_limit: float | None = None
    battery_resistance: float = 0.0
    controller: ControllerSpec = FiniteTimeBackstepping()

    def __post_init__(self) -> None:
        for name, kind in (("case", str), ("motor", str), ("trajectory", Trajectory),
                           ("gains", ControlGains), ("robot", RobotParameters)):
            require_instance(name, getattr(self, name), kind)
        require_plain_name("case", self.case)   # it names the run's output folder
        require_instance("controller_robot", self.controller_robot, RobotParameters,
                         allow_none=True)
        object.__setattr__(self, "initial_error",
                           require_vector("initial_error", self.initial_error, 3))
        object.__setattr__(self, "initial_z2",
                           require_vector("initial_z2", self.initial_z2, 3))
        object.__setattr__(self, "disturbance_torque",
                           require_vector("disturbance_torque", self.disturbance_torque, 4))
        object.__setattr__(self, "duration", require_positive("duration", self.duration))
        object.__setattr__(self, "period", require_non_negative("period", self.period))
        if self.period != 0.0 and not MIN_PERIOD <= self.period <= MAX_PERIOD:
            raise ValueError(f"period must be 0 (continuous control) or lie in "
                             f"[{MIN_PERIOD:g}, {MAX_PERIOD:g}] s, got {self.period!r}")
        samples = self.duration / (self.period or DEFAULT_PERIOD)
        if samples > MAX_SAMPLES:
            raise ValueError(f"duration {self.duration:g} s at a period of "
                             f"{self.period or DEFAULT_PERIOD:g} s makes {samples:.3g} "
                             f"samples; at most {MAX_SAMPLES} are allowed (duration <= "
                             f"{MAX_SAMPLES * (self.period or DEFAULT_PERIOD):g} s)")
        if not isinstance(self.plant, PlantSpec):
            raise ValueError(f"plant must be a plant spec, one of "
                             f"{', '.join(type(spec).__name__ for spec in PLANTS.values())}, "
                             f"got {self.plant!r}")
        self.plant.check(self)
        if self.motor not in MOTOR_MODES:
            raise ValueError(f"motor must be one of {', '.join(MOTOR_MODES)}, "
                             f"got {self.motor!r}")
        set_checked(self, require_non_negative, "velocity_noise")
        if self.velocity_noise > MAX_VELOCITY_NOISE:
            raise ValueError(f"velocity_noise must lie in [0, {MAX_VELOCITY_NOISE:g}], "
                             f"got {self.velocity_noise:g}")
        if self.velocity_noise > 0.0 and not self.period > 0.0:
            raise ValueError("velocity_noise needs a sampled controller (period > 0), "
                             "got period 0")
        if (isinstance(self.noise_seed, (bool, np.bool_))
                or not isinstance(self.noise_seed, (int, np.integer)) or self.noise_seed < 0):
            raise ValueError(f"noise_seed must be an integer >= 0, got {self.noise_seed!r}")
        object.__setattr__(self, "noise_seed", int(self.noise_seed))
        if not isinstance(self.controller, ControllerSpec):
            raise ValueError(f"controller must be a controller spec (a ControllerSpec: "
                             f"FiniteTimeBackstepping, a baseline, FunctionController or "
                             f"SystemController), got {self.controller!r}")
        self.controller.check(self)
        self._check_sensors()
        if self.wheel_torque_limit is not None:
            set_checked(self, require_positive, "wheel_torque_limit")
        set_checked(self, require_non_negative, "battery_resistance")
        if self.battery_resistance:
            if self.motor != "limited":
                raise ValueError("battery_resistance needs motor 'limited' (ideal motors "
                                 "draw no current)")
            self.motor_parameters   # raises ValueError for a resistance out of range

    @property
    def motor_parameters(self) -> DcMotorParameters:
        """The limited motors' parameters, with the run's battery."""
        return DcMotorParameters(battery_resistance=self.battery_resistance)

    def _check_sensors(self) -> None:
        require_instance("sensors", self.sensors, SensorSpec)
        if self.sensors.is_ideal:
            return
        if not self.period > 0.0:
            raise ValueError("sensors other than ideal need a sampled controller "
                             "(period > 0), got period 0")
        if self.velocity_noise > 0.0:
            raise ValueError("velocity_noise applies to ideal sensors only; the sensors' "
                             "own noise is the gyro's")
        if self.sensors.estimator == "kalman-disturbance" and self.has_observer:
            raise ValueError("estimator 'kalman-disturbance' estimates the disturbance "
                             "itself and replaces observer 'dob'; give one of them")

    @property
    def has_observer(self) -> bool:
        """Whether the disturbance observer closes the loop with the law."""
        return self.controller.has_observer

    @property
    def error_discretization(self) -> Discretization:
        """How Psi of the error coordinates evaluates K_eta sig(e): the finite-time
        law's own discretization, explicit for every other controller."""
        return self.controller.error_discretization(self.period)

    @property
    def model_robot(self) -> RobotParameters:
        """The robot parameters the controller believes in."""
        return self.controller_robot or self.robot

    def with_changes(self, **changes) -> "SimulationConfig":
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)
