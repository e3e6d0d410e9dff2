"""Matplotlib figures of a run. Each function returns a ``Figure`` (no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.metrics import SETTLING_THRESHOLD, wheel_slip_speed

POSE_LABELS = ("x [m]", "y [m]", "theta [rad]")
VELOCITY_LABELS = ("u [m/s]", "v [m/s]", "omega [rad/s]")
CONTROL_LABELS = ("tau_bar 1 [m/s^2]", "tau_bar 2 [m/s^2]", "tau_bar 3 [rad/s^2]")
ESTIMATE_LABELS = ("d_hat 1 [m/s^2]", "d_hat 2 [m/s^2]", "d_hat 3 [rad/s^2]")


def error_figure(t, error, labels, title: str) -> Figure:
    """Each error component against time (top), and its magnitude on a log scale against
    the settling band (bottom)."""
    return _components_and_magnitudes(t, error, labels, "error", title,
                                      band=SETTLING_THRESHOLD)


def _components_and_magnitudes(t, values, labels, name: str, title: str,
                               band: float | None = None) -> Figure:
    """Each component of ``values`` against time (top) and its magnitude on a log scale
    (bottom), with a dashed line at ``band`` if one is given."""
    figure = Figure(figsize=(8, 6), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    for i, label in enumerate(labels):
        top.plot(t, values[:, i], label=label)
        bottom.semilogy(t, np.maximum(np.abs(values[:, i]), 1e-16), label=label)
    top.set_ylabel(name)
    top.legend(loc="upper right")
    top.grid(True)
    bottom.set_ylabel(f"|{name}|")
    bottom.set_xlabel("t [s]")
    bottom.set_ylim(1e-12, None)
    if band is not None:
        bottom.axhline(band, color="k", linestyle="--", linewidth=0.8,
                       label=f"settling band {band:g}")
        bottom.legend(loc="upper right", fontsize="small")
    bottom.grid(True, which="both", alpha=0.3)
    figure.suptitle(title)
    return figure


def control_figure(t, tau_bar, wheel_torque, title: str) -> Figure:
    """The commanded body accelerations tau_bar and the applied wheel torques."""
    figure = Figure(figsize=(8, 6), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    for i, label in enumerate(CONTROL_LABELS):
        top.plot(t, tau_bar[:, i], label=label)
    for i in range(wheel_torque.shape[1]):
        bottom.plot(t, wheel_torque[:, i], label=f"wheel {i + 1}")
    top.set_ylabel("tau_bar")
    top.legend(loc="upper right")
    top.grid(True)
    bottom.set_ylabel("wheel torque [N m]")
    bottom.set_xlabel("t [s]")
    bottom.legend(loc="upper right")
    bottom.grid(True)
    figure.suptitle(title)
    return figure


def estimate_figure(t, d_hat, title: str) -> Figure:
    """The disturbance observer's estimate d_hat against time (top), and its magnitude
    on a log scale (bottom)."""
    return _components_and_magnitudes(t, d_hat, ESTIMATE_LABELS, "d_hat", title)


def path_figure(eta, eta_d, title: str) -> Figure:
    """The travelled path in the XY plane beside its reference."""
    figure = Figure(figsize=(7, 5), layout="constrained")
    axes = figure.subplots()
    axes.plot(eta_d[:, 0], eta_d[:, 1], "k--", label="reference")
    axes.plot(eta[:, 0], eta[:, 1], label="robot")
    axes.plot(eta[0, 0], eta[0, 1], "o", label="start")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_aspect("equal", adjustable="datalim")
    axes.grid(True)
    axes.legend()
    axes.set_title(title)
    return figure


def slip_figure(t, slip_velocity, threshold: float, title: str) -> Figure:
    """Each wheel's sliding speed on a log scale against the slip threshold (top), and
    its two components: across the contact roller and along its free direction."""
    figure = Figure(figsize=(8, 6), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    speed = wheel_slip_speed(slip_velocity)
    half = speed.shape[1]
    for i in range(half):
        top.semilogy(t, np.maximum(speed[:, i], 1e-9), label=f"wheel {i + 1}")
        line, = bottom.plot(t, slip_velocity[:, half + i], label=f"wheel {i + 1} across")
        bottom.plot(t, slip_velocity[:, i], color=line.get_color(), linestyle=":",
                    label=f"wheel {i + 1} free")
    top.axhline(threshold, color="k", linestyle="--", linewidth=0.8,
                label=f"threshold {threshold:g} m/s")
    top.set_ylabel("slip speed [m/s]")
    top.set_ylim(1e-7, None)
    top.legend(loc="upper right", fontsize="small")
    top.grid(True, which="both", alpha=0.3)
    bottom.set_ylabel("slip velocity [m/s]")
    bottom.set_xlabel("t [s]")
    bottom.legend(loc="upper right", fontsize="x-small", ncol=2)
    bottom.grid(True)
    figure.suptitle(title)
    return figure


def result_figures(result) -> dict[str, Figure]:
    """The standard figures of a :class:`fwmr_drake.core.results.Result`, by file stem; a run
    that logs its wheels' slip adds ``wheel_slip``."""
    name = f"{result.config.case}, alpha = {result.config.gains.alpha:g}"
    figures = {
        "pose_errors": error_figure(result.t, result.e, POSE_LABELS,
                                    f"Pose errors e ({name})"),
        "velocity_errors": error_figure(result.t, result.z2, VELOCITY_LABELS,
                                        f"Velocity errors z2 ({name})"),
        "control": control_figure(result.t, result.tau_bar, result.wheel_torque,
                                  f"Control forces and torque ({name})"),
        "xy_path": path_figure(result.eta, result.eta_d, f"XY path ({name})"),
        **({"disturbance_estimate": estimate_figure(
            result.t, result.extra["d_hat"], f"Disturbance estimate d_hat ({name})")}
           if "d_hat" in result.extra else {}),
    }
    if result.slip is not None:
        figures["wheel_slip"] = slip_figure(result.t, result.extra["slip_velocity"],
                                            result.slip.slip_speed_threshold,
                                            f"Wheel slip ({name}, {result.config.plant.name})")
    return figures
