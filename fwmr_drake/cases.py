"""The paper's cases as data, and the configuration of one closed-loop run."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from fwmr_drake.control_law import ControlGains
from fwmr_drake.model import RobotParameters
from fwmr_drake.multibody.terrain import Hump, require_hump_below_axle
from fwmr_drake.systems.controller import DEFAULT_PERIOD
from fwmr_drake.systems.motor import MOTOR_MODES
from fwmr_drake.trajectories import (PointReference, SCurveReference, StraightLineReference,
                                     Trajectory)
from fwmr_drake.validation import (require_instance, require_non_negative, require_positive,
                                   require_vector)

FINITE_TIME_ALPHA = 0.75
ASYMPTOTIC_ALPHA = 1.0


@dataclass(frozen=True)
class PaperFigures:
    """What the paper reports for a case (its Tables 1 and 2, measured in Gazebo)."""

    bound_T: float
    settling_time_eta: float
    settling_time_z2: float
    tv_tau_bar: tuple[float, float, float]
    asymptotic_settling_time_eta: float
    asymptotic_settling_time_z2: float
    asymptotic_tv_tau_bar: tuple[float, float, float]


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
        gains: alpha, K_eta and K_z.
        period: the controller's sampling period [s]; 0 for continuous control.
        motor: the DC-motor stage mode, ``ideal`` or ``limited``.
        plant: which plant model closes the loop (see ``diagrams.PLANTS``).
        robot: the true robot's parameters (the plant's).
        controller_robot: the controller's model of the robot; ``None`` means the
            plant's (a matched model).
        disturbance_torque: a constant wheel-torque disturbance tau_d [N m] (4).
        hump: a hump on the ground (multibody plant only), or ``None`` for flat ground.
    """

    case: str
    trajectory: Trajectory
    initial_error: tuple[float, float, float]
    initial_z2: tuple[float, float, float]
    duration: float
    gains: ControlGains = field(default_factory=ControlGains)
    period: float = DEFAULT_PERIOD
    motor: str = "ideal"
    plant: str = "planar"
    robot: RobotParameters = field(default_factory=RobotParameters)
    controller_robot: RobotParameters | None = None
    disturbance_torque: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    hump: Hump | None = None

    def __post_init__(self) -> None:
        for name, kind in (("case", str), ("plant", str), ("motor", str),
                           ("trajectory", Trajectory), ("gains", ControlGains),
                           ("robot", RobotParameters)):
            require_instance(name, getattr(self, name), kind)
        require_instance("controller_robot", self.controller_robot, RobotParameters,
                         allow_none=True)
        require_instance("hump", self.hump, Hump, allow_none=True)
        object.__setattr__(self, "initial_error",
                           require_vector("initial_error", self.initial_error, 3))
        object.__setattr__(self, "initial_z2",
                           require_vector("initial_z2", self.initial_z2, 3))
        object.__setattr__(self, "disturbance_torque",
                           require_vector("disturbance_torque", self.disturbance_torque, 4))
        object.__setattr__(self, "duration", require_positive("duration", self.duration))
        object.__setattr__(self, "period", require_non_negative("period", self.period))
        if self.hump is not None:
            if self.plant != "multibody":
                raise ValueError(f"hump needs plant 'multibody', got plant {self.plant!r}")
            require_hump_below_axle(self.hump, self.robot.wheel_radius)
        if self.motor not in MOTOR_MODES:
            raise ValueError(f"motor must be one of {', '.join(MOTOR_MODES)}, "
                             f"got {self.motor!r}")

    @property
    def model_robot(self) -> RobotParameters:
        """The robot parameters the controller believes in."""
        return self.controller_robot or self.robot

    def with_changes(self, **changes) -> "SimulationConfig":
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)


@dataclass(frozen=True)
class CaseDefinition:
    """A named scenario of the paper: reference, initial errors, duration, figures."""

    title: str
    trajectory: Trajectory
    initial_error: tuple[float, float, float]
    initial_z2: tuple[float, float, float]
    duration: float
    paper: PaperFigures | None = None
    plant: str = "planar"
    hump: Hump | None = None


CASES: dict[str, CaseDefinition] = {
    "case1": CaseDefinition(
        title="Case 1: point stabilization",
        trajectory=PointReference(),
        initial_error=(5.0, -4.0, math.pi / 4),
        initial_z2=(1.0, 0.5, -0.5),
        duration=25.0,
        paper=PaperFigures(
            bound_T=6.4031, settling_time_eta=4.24, settling_time_z2=4.51,
            tv_tau_bar=(56.11, 55.98, 55.83),
            asymptotic_settling_time_eta=10.03, asymptotic_settling_time_z2=12.62,
            asymptotic_tv_tau_bar=(116.76, 115.21, 113.62))),
    "case2": CaseDefinition(
        title="Case 2: S-curve tracking",
        trajectory=SCurveReference(speed=0.3, amplitude=1.0, period=20.0),
        initial_error=(-1.0, -2.0, math.pi / 4),
        initial_z2=(-1.0, 2.0, 1.0),
        duration=25.0,
        paper=PaperFigures(
            bound_T=5.2357, settling_time_eta=4.38, settling_time_z2=4.58,
            tv_tau_bar=(11.45, 14.19, 2.37),
            asymptotic_settling_time_eta=14.50, asymptotic_settling_time_z2=12.54,
            asymptotic_tv_tau_bar=(30.16, 36.19, 11.90))),
    "case3": CaseDefinition(
        title="Case 3: straight line over a hump (MultibodyPlant)",
        trajectory=StraightLineReference(velocity=(0.3, 0.0)),
        initial_error=(0.0, 0.0, 0.0),
        initial_z2=(-0.3, 0.0, 0.0),   # nu(0) = z2(0) + Psi(0) = 0: starts at rest
        duration=15.0,
        plant="multibody",
        hump=Hump(height=0.025, length=0.30, x=1.5)),
}


def case_config(case: str, **overrides) -> SimulationConfig:
    """The configuration of a named case, with any :class:`SimulationConfig` field
    overridden (``alpha`` is accepted as a shortcut that replaces the gains' alpha)."""
    if case not in CASES:
        raise ValueError(f"case must be one of {', '.join(CASES)}, got {case!r}")
    definition = CASES[case]
    gains = overrides.pop("gains", ControlGains())
    if "alpha" in overrides:
        gains = replace(gains, alpha=overrides.pop("alpha"))
    fields = {"trajectory": definition.trajectory, "initial_error": definition.initial_error,
              "initial_z2": definition.initial_z2, "duration": definition.duration,
              "plant": definition.plant, "hump": definition.hump}
    return SimulationConfig(case=case, gains=gains, **{**fields, **overrides})
