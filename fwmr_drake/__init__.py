"""fwmr-drake: finite-time trajectory tracking of a four-wheeled mecanum robot, on Drake.

The public API for people who write their own diagrams::

    from fwmr_drake import (MecanumPlant, DcMotorStage, FiniteTimeController,
                            TrajectorySource, build_closed_loop, simulate)
"""

from fwmr_drake.cases import CASES, SimulationConfig, case_config
from fwmr_drake.control_law import ControlGains
from fwmr_drake.diagrams import Result, build_closed_loop, simulate
from fwmr_drake.model import MecanumDynamics, RobotParameters
from fwmr_drake.systems.controller import FiniteTimeController
from fwmr_drake.systems.motor import DcMotorParameters, DcMotorStage
from fwmr_drake.systems.plant import MecanumPlant
from fwmr_drake.systems.reference import TrajectorySource
from fwmr_drake.trajectories import (CircleReference, FigureEightReference, LissajousReference,
                                     PointReference, SCurveReference, StraightLineReference,
                                     WaypointReference)

__all__ = [
    "CASES", "CircleReference", "ControlGains", "DcMotorParameters", "DcMotorStage",
    "FigureEightReference", "FiniteTimeController", "LissajousReference", "MecanumDynamics",
    "MecanumPlant", "PointReference", "Result", "RobotParameters", "SCurveReference",
    "SimulationConfig", "StraightLineReference", "TrajectorySource", "WaypointReference",
    "build_closed_loop", "case_config", "simulate",
]
