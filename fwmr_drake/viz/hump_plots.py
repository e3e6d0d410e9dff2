"""Case 3 figures: the path over the hump, the effort at the hump, the disturbance; and
:func:`run_figures`, every figure of a run."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.hump_metrics import analyse_hump_run, hump_window
from fwmr_drake.core.results import over_a_hump
from fwmr_drake.viz.plots import (SHADE_COLOR, law_comparison_figure, log_floor, log_plot,
                                  new_figure, plot_wheels, result_figures, run_name)

ON_THE_HUMP = "a wheel on the hump"


def hump_interval(t, chassis_x, window) -> tuple[float, float, str] | None:
    """The time interval (start, end, label) over which the chassis x is within
    ``window`` (some wheel on the hump), or ``None`` if it never is."""
    inside = (chassis_x >= window[0]) & (chassis_x <= window[1])
    if not inside.any():
        return None
    return float(t[inside][0]), float(t[inside][-1]), ON_THE_HUMP


def _shade(axes, interval, legend: bool = True) -> None:
    if interval is not None:
        axes.axvspan(interval[0], interval[1], color=SHADE_COLOR, zorder=0,
                     **({"label": interval[2]} if legend else {}))


def xz_path_figure(chassis_position, hump, title: str) -> Figure:
    """The chassis origin's height against x, above the hump's profile."""
    figure, axes = new_figure(8, 4)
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


def hump_effort_figure(t, wheel_torque, interval, title: str) -> Figure:
    """Wheel torques and the control effort sum |tau_i| against time, the hump's
    ``interval`` shaded."""
    figure, (top, bottom) = new_figure(8, 6, 2, 1, sharex=True)
    for axes in (top, bottom):
        _shade(axes, interval, legend=axes is bottom)
    plot_wheels(top, t, wheel_torque)
    bottom.plot(t, np.sum(np.abs(wheel_torque), axis=1), "k", label="sum |tau_i|")
    bottom.set_ylabel("control effort [N m]")
    bottom.set_xlabel("t [s]")
    bottom.legend(loc="upper right")
    for axes in (top, bottom):
        axes.grid(True)
    figure.suptitle(title)
    return figure


def disturbance_figure(t_mid, disturbance, upsilon: float, interval, title: str) -> Figure:
    """||tau_bar_d|| against time beside the corollary's tolerated bound Upsilon."""
    figure, axes = new_figure(8, 4.2)
    _shade(axes, interval)
    norm = np.linalg.norm(disturbance, axis=1)
    floor = log_floor(norm)
    log_plot(axes, t_mid, norm, floor, label="||tau_bar_d||: measured nu' less the model's")
    axes.axhline(upsilon, color="r", linestyle="--",
                 label=f"Upsilon = {upsilon:.3g}, the corollary's tolerated ||tau_bar_d||")
    axes.set_xlabel("t [s]")
    axes.set_ylabel("||tau_bar_d||\n[m/s^2 and rad/s^2 in one norm]")
    axes.legend(loc="upper right", fontsize="small")
    axes.set_title(title)
    return figure


def hump_figures(result, case3, interval=None) -> dict[str, Figure]:
    """The Case 3 figures of a run, by file stem.

    Args:
        result: the :class:`fwmr_drake.core.results.Result` of a run over a hump.
        case3: its :class:`fwmr_drake.core.hump_metrics.Case3Analysis`.
        interval: the hump's interval (:func:`hump_interval`); computed if not given.
    """
    config = result.config
    name = run_name(config)
    chassis = result.extra["chassis_position"]
    window = hump_window(config.plant.hump, config.robot)
    interval = interval or hump_interval(result.t, chassis[:, 0], window)
    return {
        "xz_path": xz_path_figure(chassis, config.plant.hump,
                                  f"XZ path over the hump ({name})"),
        "hump_effort": hump_effort_figure(result.t, result.wheel_torque, interval,
                                          f"Wheel torques at the hump ({name})"),
        "disturbance": disturbance_figure(case3.t_mid, case3.disturbance,
                                          result.metrics.upsilon, interval,
                                          f"Disturbance seen by the controller ({name})"),
    }


def run_interval(result) -> tuple[float, float, str] | None:
    """The interval to shade on a run's time plots: the hump's, for a run over one."""
    if not over_a_hump(result.config):
        return None
    config = result.config
    return hump_interval(result.t, result.extra["chassis_position"][:, 0],
                         hump_window(config.plant.hump, config.robot))


def run_figures(result, hump_analysis=None) -> dict[str, Figure]:
    """Every figure of a run by file stem: the standard ones (:func:`result_figures`)
    and, for a run over a hump, those of its analysis (``hump_analysis`` if given,
    else analysed here), the hump's interval shaded on all of them."""
    interval = run_interval(result)
    figures = result_figures(result, interval)
    if over_a_hump(result.config):
        figures.update(hump_figures(result, hump_analysis or analyse_hump_run(result),
                                    interval))
    return figures


def comparison_figure(finite, asymptotic) -> Figure:
    """:func:`~fwmr_drake.viz.plots.law_comparison_figure` of a case's finite-time and
    asymptotic runs, the hump's interval shaded for a run over one."""
    config = finite.config
    return law_comparison_figure(
        finite, asymptotic, f"{config.case} on the {config.plant.name} plant: finite time "
        "against asymptotic", run_interval(finite))
