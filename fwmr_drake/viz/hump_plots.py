"""Case 3 figures: the path over the hump, the effort at the hump, the disturbance."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.hump_metrics import hump_window


def _shade_hump(axes, t, chassis_x, window) -> None:
    inside = (chassis_x >= window[0]) & (chassis_x <= window[1])
    if inside.any():
        axes.axvspan(t[inside][0], t[inside][-1], color="0.85", label="a wheel on the hump")


def xz_path_figure(chassis_position, hump, title: str) -> Figure:
    """The chassis origin's height against x, above the hump's profile."""
    figure = Figure(figsize=(8, 4), layout="constrained")
    axes = figure.subplots()
    x = chassis_position[:, 0]
    ground = np.linspace(min(x.min(), hump.x - hump.length), max(x.max(), hump.x + hump.length),
                         800)
    axes.fill_between(ground, hump.profile(ground), -0.005, color="0.6", label="ground")
    axes.plot(x, chassis_position[:, 2], label="chassis origin (axle height)")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("z [m]")
    axes.set_ylim(-0.005, None)
    axes.grid(True)
    axes.legend(loc="upper right")
    axes.set_title(title)
    return figure


def hump_effort_figure(t, wheel_torque, chassis_x, window, title: str) -> Figure:
    """Wheel torques and the control effort sum |tau_i| against time, the hump shaded."""
    figure = Figure(figsize=(8, 6), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    for axes in (top, bottom):
        _shade_hump(axes, t, chassis_x, window)
    for i in range(wheel_torque.shape[1]):
        top.plot(t, wheel_torque[:, i], label=f"wheel {i + 1}")
    bottom.plot(t, np.sum(np.abs(wheel_torque), axis=1), "k", label="sum |tau_i|")
    top.set_ylabel("wheel torque [N m]")
    bottom.set_ylabel("control effort [N m]")
    bottom.set_xlabel("t [s]")
    for axes in (top, bottom):
        axes.grid(True)
        axes.legend(loc="upper right")
    figure.suptitle(title)
    return figure


def disturbance_figure(t_mid, disturbance, upsilon: float, chassis_x_mid, window,
                       title: str) -> Figure:
    """||tau_bar_d|| against time beside the corollary's tolerated bound Upsilon."""
    figure = Figure(figsize=(8, 4), layout="constrained")
    axes = figure.subplots()
    _shade_hump(axes, t_mid, chassis_x_mid, window)
    axes.semilogy(t_mid, np.maximum(np.linalg.norm(disturbance, axis=1), 1e-8),
                  label="||tau_bar_d||, measured nu' - model")
    axes.axhline(upsilon, color="r", linestyle="--", label=f"Upsilon = {upsilon:.3g}")
    axes.set_xlabel("t [s]")
    axes.set_ylabel("||tau_bar_d||")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend(loc="upper right")
    axes.set_title(title)
    return figure


def hump_figures(result, case3) -> dict[str, Figure]:
    """The Case 3 figures of a run, by file stem.

    Args:
        result: the :class:`fwmr_drake.core.results.Result` of a run over a hump.
        case3: its :class:`fwmr_drake.core.hump_metrics.Case3Analysis`.
    """
    config = result.config
    name = f"{config.case}, alpha = {config.gains.alpha:g}"
    hump = config.plant.hump
    window = hump_window(hump, config.robot)
    chassis = result.extra["chassis_position"]
    return {
        "xz_path": xz_path_figure(chassis, hump, f"XZ path over the hump ({name})"),
        "hump_effort": hump_effort_figure(result.t, result.wheel_torque, chassis[:, 0],
                                          window, f"Wheel torques at the hump ({name})"),
        "disturbance": disturbance_figure(
            case3.t_mid, case3.disturbance, result.metrics.upsilon,
            0.5 * (chassis[1:, 0] + chassis[:-1, 0]), window,
            f"Disturbance seen by the controller ({name})"),
    }
