"""The paper's cases as data (pure Python, no Drake)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from fwmr_drake.core.config import (Hump, MultibodyRobotPlant, PlanarPlant, PlantSpec,
                                    SimulationConfig)
from fwmr_drake.core.control_law import ControlGains, tracking_errors
from fwmr_drake.core.trajectories import (PointReference, SCurveReference,
                                          StraightLineReference, Trajectory)

FINITE_TIME_ALPHA = 0.75
ASYMPTOTIC_ALPHA = 1.0
#: The realisable Case 1 scales Case 1's pose error by this factor: the largest of
#: (0.2, 0.1, 0.08, 0.06, 0.05) at which the planar run from rest, both alphas, asks for
#: no more than half of what the limited motor stage delivers at its wheel speed and the
#: wheels' grip at mu = 1.5 transmits (tests/test_cases.py checks it holds at this
#: factor). Case 1's own e(0) from rest asks for many times the motors' no-load speed.
REALISABLE_SCALE = 0.06
CASE1_ERROR = (5.0, -4.0, math.pi / 4)
#: The range of alpha the paper recommends (its Section 5, after Fig. 17).
PAPER_RECOMMENDED_ALPHA = (0.6, 0.8)


@dataclass(frozen=True)
class PaperFigures:
    """What the paper reports for a case, measured in Gazebo: its Table 1 or 2 (the
    bound T, the settling times of e and z2 into 1e-6, the TV of each component of
    tau_bar) and, in the captions of its per-component figures, the settling time of
    each component of e (x, y, theta) and of z2 (u, v, omega) into 1e-6.

    Attributes:
        component_figures: the numbers of the paper's first and last figure whose
            captions give the per-component settling times (e's three, then z2's).
    """

    bound_T: float
    settling_time_eta: float
    settling_time_z2: float
    tv_tau_bar: tuple[float, float, float]
    asymptotic_settling_time_eta: float
    asymptotic_settling_time_z2: float
    asymptotic_tv_tau_bar: tuple[float, float, float]
    settling_time_eta_components: tuple[float, float, float]
    settling_time_z2_components: tuple[float, float, float]
    asymptotic_settling_time_eta_components: tuple[float, float, float]
    asymptotic_settling_time_z2_components: tuple[float, float, float]
    component_figures: tuple[int, int]


@dataclass(frozen=True)
class CaseDefinition:
    """A named scenario: reference, initial errors, duration, the paper's figures, and
    the plant and motor stage it runs on by default.

    ``initial_z2`` ``None`` starts the robot at rest: :func:`case_config` sets
    z2(0) = -Psi(0) for the run's gains.
    """

    title: str
    trajectory: Trajectory
    initial_error: tuple[float, float, float]
    initial_z2: tuple[float, float, float] | None
    duration: float
    paper: PaperFigures | None = None
    plant: PlantSpec = PlanarPlant()
    motor: str = "ideal"


CASES: dict[str, CaseDefinition] = {
    "case1": CaseDefinition(
        title="Case 1: point stabilization",
        trajectory=PointReference(),
        initial_error=CASE1_ERROR,
        initial_z2=(1.0, 0.5, -0.5),
        duration=25.0,
        paper=PaperFigures(
            bound_T=6.4031, settling_time_eta=4.24, settling_time_z2=4.51,
            tv_tau_bar=(56.11, 55.98, 55.83),
            asymptotic_settling_time_eta=10.03, asymptotic_settling_time_z2=12.62,
            asymptotic_tv_tau_bar=(116.76, 115.21, 113.62),
            settling_time_eta_components=(4.35, 4.24, 4.12),
            settling_time_z2_components=(4.56, 4.6, 4.37),
            asymptotic_settling_time_eta_components=(10.2, 10.1, 9.8),
            asymptotic_settling_time_z2_components=(12.8, 12.65, 12.4),
            component_figures=(6, 11))),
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
            asymptotic_tv_tau_bar=(30.16, 36.19, 11.90),
            settling_time_eta_components=(4.42, 4.56, 4.17),
            settling_time_z2_components=(4.85, 4.73, 4.15),
            asymptotic_settling_time_eta_components=(14.45, 14.84, 14.2),
            asymptotic_settling_time_z2_components=(13.24, 12.85, 11.54),
            component_figures=(20, 25))),
    "case3": CaseDefinition(
        title="Case 3: straight line over a hump (MultibodyPlant)",
        trajectory=StraightLineReference(velocity=(0.3, 0.0)),
        initial_error=(0.0, 0.0, 0.0),
        initial_z2=(-0.3, 0.0, 0.0),   # nu(0) = z2(0) + Psi(0) = 0: starts at rest
        duration=15.0,
        plant=MultibodyRobotPlant(hump=Hump(height=0.025, length=0.30, x=1.5))),
    "case1-realisable": CaseDefinition(
        title=f"Case 1 realisable: Case 1's pose error scaled by {REALISABLE_SCALE:g}, "
              "from rest, limited motors (MultibodyPlant)",
        trajectory=PointReference(),
        initial_error=tuple(REALISABLE_SCALE * e for e in CASE1_ERROR),
        initial_z2=None,
        duration=25.0,
        plant=MultibodyRobotPlant(),
        motor="limited"),
}


def case_config(case: str, **overrides) -> SimulationConfig:
    """The configuration of a named case, with any :class:`SimulationConfig` field
    overridden (``alpha`` is accepted as a shortcut that replaces the gains' alpha).

    A case that starts at rest gets z2(0) = -Psi(0) for the gains, reference and e(0)
    of the run, unless ``initial_z2`` is overridden.
    """
    if case not in CASES:
        raise ValueError(f"case must be one of {', '.join(CASES)}, got {case!r}")
    definition = CASES[case]
    gains = overrides.pop("gains", ControlGains())
    if "alpha" in overrides:
        gains = replace(gains, alpha=overrides.pop("alpha"))
    fields = {"trajectory": definition.trajectory, "initial_error": definition.initial_error,
              "initial_z2": definition.initial_z2, "duration": definition.duration,
              "plant": definition.plant, "motor": definition.motor, **overrides}
    if fields["initial_z2"] is None:
        fields["initial_z2"] = at_rest_z2(fields["trajectory"], fields["initial_error"],
                                          gains)
    return SimulationConfig(case=case, gains=gains, **fields)


def at_rest_z2(trajectory: Trajectory, initial_error, gains: ControlGains
               ) -> tuple[float, float, float]:
    """z2(0) = -Psi(0): the velocity error of a robot at rest at eta_d(0) + e(0)."""
    eta_d, eta_d_dot, _ = trajectory.evaluate(0.0)
    _, _, psi = tracking_errors(eta_d + np.asarray(initial_error, dtype=float),
                                np.zeros(3), eta_d, eta_d_dot, gains)
    return tuple(float(x) for x in -psi)
