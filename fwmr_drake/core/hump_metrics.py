"""Case 3 metrics: the hump crossing, the disturbance the controller sees (pure numpy).

The controller cancels the nominal model nu' = f(nu) + B tau. Whatever else moves the
robot (the hump's slope and the chassis pitching over it, contact, the plant's timing)
appears to the controller as a body-frame disturbance tau_bar_d, the difference between
the measured nu' and the model's prediction. It is estimated here per control period,
where the commanded torque is held: tau_bar_d = (nu_{k+1} - nu_k) / h - f(nu_mid) - B tau_k,
with nu_mid the interval's mean velocity. On the planar plant the residual is the
midpoint rule's error alone, and on flat ground with the MultibodyPlant it stays small
after the start transient (``tests/test_multibody_case3.py`` bounds both).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwmr_drake.core.config import Hump
from fwmr_drake.core.model import MecanumDynamics, RobotParameters


def estimated_disturbance(t, nu, interval_torque, dynamics: MecanumDynamics):
    """tau_bar_d on each sampling interval.

    Args:
        t: sample times (N,).
        nu: body velocities at those times (N, 3).
        interval_torque: the wheel torques held on each interval [t_k, t_k+1] (N-1, 4).
        dynamics: the nominal model.

    Returns:
        (t_mid, tau_bar_d): the interval midpoints (N-1,) and the estimate (N-1, 3).
    """
    t = np.asarray(t, dtype=float)
    nu = np.asarray(nu, dtype=float)
    measured = np.diff(nu, axis=0) / np.diff(t)[:, None]
    midpoint = 0.5 * (nu[1:] + nu[:-1])
    predicted = np.asarray(dynamics.acceleration(midpoint, interval_torque), dtype=float)
    return 0.5 * (t[1:] + t[:-1]), measured - predicted


def hump_window(hump: Hump, params: RobotParameters) -> tuple[float, float]:
    """The chassis x range over which some wheel touches the hump [m].

    A wheel sphere meets the hump's circular segment while its centre is within
    length/2 + r of the hump's top (a slight overestimate: contact starts a little
    later on the shallow edge), and the wheels sit l1 ahead of and behind the chassis.
    """
    reach = 0.5 * hump.length + params.wheel_radius + params.half_wheelbase
    return hump.x - reach, hump.x + reach


@dataclass(frozen=True)
class HumpMetrics:
    """What Case 3 reports beyond the tracking metrics.

    Attributes:
        peak_abs_eta_error_hump: max |e| per component from the first wheel's contact
            with the hump to the end of the run.
        rms_position_error: sqrt(mean(e_x^2 + e_y^2)) over the whole run [m].
        max_chassis_rise: the chassis origin's largest height above its height at the
            start [m].
        estimated_disturbance_peak: max ||tau_bar_d|| over the same span as the peak
            errors (the start, where the law's sig'(e) is singular at e = 0, would
            otherwise dominate).
    """

    peak_abs_eta_error_hump: list
    rms_position_error: float
    max_chassis_rise: float
    estimated_disturbance_peak: float


def hump_metrics(t, e, chassis_position, disturbance, hump: Hump,
                 params: RobotParameters) -> HumpMetrics:
    """Compute :class:`HumpMetrics`.

    Args:
        t: sample times (N,).
        e: pose errors (N, 3).
        chassis_position: the chassis origin in the world (N, 3).
        disturbance: tau_bar_d on the sampling intervals (N-1, 3).
        hump: the hump that was crossed.
        params: the robot's parameters.
    """
    e = np.asarray(e, dtype=float)
    chassis_position = np.asarray(chassis_position, dtype=float)
    start, _ = hump_window(hump, params)
    reached = np.flatnonzero(chassis_position[:, 0] >= start)
    entry = reached[0] if reached.size else len(e)
    peak = np.max(np.abs(e[entry:]), axis=0) if entry < len(e) else np.zeros(3)
    disturbance = np.asarray(disturbance, dtype=float)[entry:]
    return HumpMetrics(
        peak_abs_eta_error_hump=peak.tolist(),
        rms_position_error=float(np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1)))),
        max_chassis_rise=float(np.max(chassis_position[:, 2] - chassis_position[0, 2])),
        estimated_disturbance_peak=float(np.max(np.linalg.norm(disturbance, axis=1),
                                                initial=0.0)),
    )


@dataclass(frozen=True)
class Case3Analysis:
    """The disturbance estimate and the hump metrics of one run."""

    t_mid: np.ndarray
    disturbance: np.ndarray
    metrics: HumpMetrics


def analyse_hump_run(result) -> Case3Analysis:
    """Analyse a :class:`fwmr_drake.core.results.Result` of a run over a hump.

    The nominal model is the controller's. The wheel torque logged at t_k+1 is the one
    held on [t_k, t_k+1]: loggers publish before the hold's update at the same time.
    (On the planar plant this alignment leaves only the midpoint rule's residual.)
    """
    config = result.config
    t_mid, disturbance = estimated_disturbance(
        result.t, result.nu, result.wheel_torque[1:], MecanumDynamics(config.model_robot))
    metrics = hump_metrics(result.t, result.e, result.extra["chassis_position"],
                           disturbance, config.plant.hump, config.robot)
    return Case3Analysis(t_mid, disturbance, metrics)
