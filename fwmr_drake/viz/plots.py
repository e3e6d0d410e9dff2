"""Matplotlib figures of a run. Each function returns a ``Figure`` (no pyplot state).

The figures are laid out with fixed margins (:func:`new_figure`) rather than Matplotlib's
constrained layout, which costs as much as drawing the lines; a log axis takes its floor
from the data (:func:`log_floor`), so that the dips of a chattering error show whole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, NullLocator

from fwmr_drake.core.metrics import SETTLING_DWELL, SETTLING_THRESHOLD, wheel_slip_speed

POSE_LABELS = ("x [m]", "y [m]", "theta [rad]")
VELOCITY_LABELS = ("u [m/s]", "v [m/s]", "omega [rad/s]")
CONTROL_LABELS = ("tau_bar 1 [m/s^2]", "tau_bar 2 [m/s^2]", "tau_bar 3 [rad/s^2]")
ESTIMATE_LABELS = ("d_hat 1 [m/s^2]", "d_hat 2 [m/s^2]", "d_hat 3 [rad/s^2]")
# Magnitudes below this are rounding (the implicit law reaches 1e-300): a log axis
# stops here and draws them on it.
ROUNDING_FLOOR = 1e-16
# Wheels 1 and 2 wide and solid, 3 and 4 narrow and dashed: two wheels whose torques
# coincide (1 and 3, 2 and 4 in a straight run) both stay visible.
WHEEL_STYLES = ({"linestyle": "-", "linewidth": 2.8, "alpha": 0.7},
                {"linestyle": "-", "linewidth": 2.8, "alpha": 0.7},
                {"linestyle": "--", "linewidth": 1.3},
                {"linestyle": "--", "linewidth": 1.3})
BOUND_STYLE = {"color": "r", "linestyle": "--", "linewidth": 1.0}
SETTLED_STYLE = {"color": "g", "linestyle": ":", "linewidth": 1.4}
SHADE_COLOR = "0.88"
COINCIDE = 1e-4   # two wheels' torques within this fraction of the peak "coincide"
PATH_ERROR_FLOOR = 1e-8   # [m] the path's colour scale stops here
PATH_SEGMENTS = 400       # coloured segments of a path, at most
MARGINS_INCHES = {"left": 0.85, "right": 0.2, "top": 0.65, "bottom": 0.55}


def new_figure(width: float, height: float, rows: int = 1, columns: int = 1, **subplots):
    """A figure of ``width`` x ``height`` inches and its grid of axes, with fixed margins."""
    figure = Figure(figsize=(width, height))
    margins = MARGINS_INCHES
    figure.subplots_adjust(left=margins["left"] / width, right=1 - margins["right"] / width,
                           bottom=margins["bottom"] / height, top=1 - margins["top"] / height,
                           hspace=0.12 if subplots.get("sharex") else 0.3, wspace=0.25)
    return figure, figure.subplots(rows, columns, **subplots)


def log_floor(*magnitudes) -> float:
    """The floor of a log axis for ``magnitudes``: the decade below half their smallest
    positive value (so that it shows above the axis), and not below
    :data:`ROUNDING_FLOOR`."""
    values = np.concatenate([np.abs(np.asarray(m, dtype=float)).ravel() for m in magnitudes])
    positive = values[np.isfinite(values) & (values > 0.0)]
    if positive.size == 0:
        return ROUNDING_FLOOR
    return max(10.0 ** math.floor(math.log10(positive.min()) - math.log10(2.0)),
               ROUNDING_FLOOR)


def log_plot(axes, t, magnitude, floor: float, **style):
    """``magnitude`` on the log axis ``axes`` from ``floor`` up, the values below it drawn
    on it (:func:`log_axis`)."""
    lines = axes.semilogy(t, np.maximum(magnitude, floor), **style)
    log_axis(axes, floor)
    return lines


def exponent_labels() -> FuncFormatter:
    """Tick labels of a log axis as ``1e-06``: plain text, which draws faster than math
    text."""
    return FuncFormatter(lambda value, _: f"{value:.0e}")


def log_axis(axes, floor: float) -> None:
    """A log y axis from ``floor`` up, labelled ``1e-06`` at each major tick and grid
    line, without minor ticks: drawing math-text labels and minor ticks takes longer than
    drawing the data."""
    axes.set_ylim(floor, None)
    axes.yaxis.set_major_formatter(exponent_labels())
    axes.yaxis.set_minor_locator(NullLocator())
    axes.grid(True, which="major", alpha=0.3)


@dataclass(frozen=True)
class TimeMarks:
    """What a time plot of an error marks: the bound T (inf: none), the settling time
    into :data:`~fwmr_drake.core.metrics.SETTLING_THRESHOLD` (``None``: never, with the
    ``final_band`` it ends in), and an interval to shade, (start, end, label)."""

    bound_T: float = math.inf
    settling_time: float | None = None
    final_band: float | None = None
    interval: tuple[float, float, str] | None = None


def never_text(final_band: float | None = None) -> str:
    """What "never" settling means (the dwell rule of
    :func:`~fwmr_drake.core.metrics.settling_time`), with the final band if given."""
    band = "" if final_band is None else f"; final band {final_band:.1e}"
    return (f"never: not within {SETTLING_THRESHOLD:g} throughout the run's last "
            f"{SETTLING_DWELL:g} s{band}")


def mark_times(axes, marks: TimeMarks, legend: bool = False) -> None:
    """The shaded interval, the bound T and the settling time of ``marks`` on ``axes``;
    with ``legend``, their labels too."""
    def label(text):
        return {"label": text} if legend else {}

    if marks.interval is not None:
        start, end, text = marks.interval
        axes.axvspan(start, end, color=SHADE_COLOR, zorder=0, **label(text))
    if math.isfinite(marks.bound_T):
        axes.axvline(marks.bound_T, **BOUND_STYLE, **label(f"bound T = {marks.bound_T:.2f} s"))
    if marks.settling_time is not None:
        axes.axvline(marks.settling_time, **SETTLED_STYLE,
                     **label(f"settled at {marks.settling_time:.2f} s"))
    elif legend and marks.final_band is not None:
        axes.plot([], [], " ", color="none", label=never_text(marks.final_band))


def error_figure(t, error, labels, title: str, marks: TimeMarks = TimeMarks()) -> Figure:
    """Each error component against time (top), and its magnitude on a log scale against
    the settling band (bottom), with the bound T, the settling time and ``marks``'
    interval."""
    return _components_and_magnitudes(t, error, labels, "error", title,
                                      band=SETTLING_THRESHOLD, marks=marks)


def _components_and_magnitudes(t, values, labels, name: str, title: str,
                               band: float | None = None, marks: TimeMarks = TimeMarks()
                               ) -> Figure:
    """Each component of ``values`` against time (top) and its magnitude on a log scale
    (bottom), with a dashed line at ``band`` if one is given."""
    figure, (top, bottom) = new_figure(8, 6, 2, 1, sharex=True)
    floor = log_floor(values)
    for axes in (top, bottom):
        mark_times(axes, marks, legend=axes is bottom)
    for i, label in enumerate(labels):
        top.plot(t, values[:, i], color=f"C{i}", label=label)
        log_plot(bottom, t, np.abs(values[:, i]), floor, color=f"C{i}", label=label)
    top.set_ylabel(name)
    top.legend(loc="upper right")
    top.grid(True)
    bottom.set_ylabel(f"|{name}|")
    bottom.set_xlabel("t [s]")
    if band is not None:
        bottom.axhline(band, color="k", linestyle="--", linewidth=0.8,
                       label=f"settling band {band:g}")
    bottom.legend(loc="upper right", fontsize="x-small", ncol=2)
    figure.suptitle(title)
    return figure


def coinciding_wheels(wheel_torque, tolerance: float = 0.05
                      ) -> list[tuple[int, int, float]]:
    """The pairs of wheels, numbered from 1, whose torques agree at every sample within
    ``tolerance`` times the largest torque: (i, j, their largest difference over the
    largest torque)."""
    wheel_torque = np.asarray(wheel_torque, dtype=float)
    peak = max(float(np.max(np.abs(wheel_torque), initial=0.0)), 1e-300)
    count = wheel_torque.shape[1]
    pairs = [(i + 1, j + 1, float(np.max(np.abs(wheel_torque[:, i] - wheel_torque[:, j])))
              / peak) for i in range(count) for j in range(i + 1, count)]
    return [pair for pair in pairs if pair[2] <= tolerance]


def _coincidence_text(pair: tuple[int, int, float]) -> str:
    i, j, difference = pair
    if difference <= COINCIDE:
        return f"wheels {i} and {j} coincide"
    return f"wheels {i} and {j} within {difference:.1%} of the peak"


def plot_wheels(axes, t, wheel_torque) -> None:
    """Each wheel's torque in its own style (:data:`WHEEL_STYLES`), and a legend that
    says which wheels coincide or nearly do."""
    for i in range(wheel_torque.shape[1]):
        axes.plot(t, wheel_torque[:, i], color=f"C{i}",
                  **WHEEL_STYLES[i % len(WHEEL_STYLES)], label=f"wheel {i + 1}")
    note = "\n".join(_coincidence_text(pair) for pair in coinciding_wheels(wheel_torque))
    axes.legend(loc="upper right", ncol=2, fontsize="small", title=note or None,
                title_fontsize="small")
    axes.set_ylabel("wheel torque [N m]")


def control_figure(t, tau_bar, wheel_torque, title: str) -> Figure:
    """The commanded body accelerations tau_bar and the applied wheel torques."""
    figure, (top, bottom) = new_figure(8, 6, 2, 1, sharex=True)
    for i, label in enumerate(CONTROL_LABELS):
        top.plot(t, tau_bar[:, i], label=label)
    top.set_ylabel("tau_bar [m/s^2; rad/s^2]")
    top.legend(loc="upper right")
    top.grid(True)
    plot_wheels(bottom, t, wheel_torque)
    bottom.set_xlabel("t [s]")
    bottom.grid(True)
    figure.suptitle(title)
    return figure


def estimate_figure(t, d_hat, title: str) -> Figure:
    """The disturbance observer's estimate d_hat against time (top), and its magnitude
    on a log scale (bottom)."""
    return _components_and_magnitudes(t, d_hat, ESTIMATE_LABELS, "d_hat", title)


def path_figure(eta, eta_d, e, title: str) -> Figure:
    """The travelled path in the XY plane coloured by the position error ||(e_x, e_y)||,
    its reference drawn over it, and the start, the end and the goal marked."""
    figure, axes = new_figure(8, 5.5)
    error = np.linalg.norm(e[:, :2], axis=1)
    low = max(float(error.min()), PATH_ERROR_FLOOR)
    # one coloured segment per PATH_SEGMENTS-th of the run: as smooth to the eye, and
    # cheaper to draw than a segment per sample
    kept = np.unique(np.r_[np.arange(0, len(eta), max(1, -(-len(eta) // PATH_SEGMENTS))),
                           len(eta) - 1])
    points = eta[kept, None, :2]
    error = error[kept]
    path = LineCollection(np.concatenate([points[:-1], points[1:]], axis=1), linewidths=5,
                          cmap="viridis", norm=LogNorm(low, max(float(error.max()), 10 * low)),
                          zorder=2)
    path.set_array(np.maximum(0.5 * (error[1:] + error[:-1]), low))
    axes.add_collection(path)
    axes.plot([], [], color=path.cmap(0.7), linewidth=5,
              label="robot (colour: its position error)")
    axes.plot(eta_d[:, 0], eta_d[:, 1], color="k", linestyle="--", linewidth=1.2, zorder=3,
              label="reference")
    axes.plot(*eta[0, :2], "o", color="C0", markersize=9, zorder=4, label="start")
    axes.plot(*eta_d[-1, :2], "*", color="r", markersize=15, markeredgecolor="k", zorder=5,
              label="goal (the reference's end)")
    axes.plot(*eta[-1, :2], "s", markerfacecolor="none", markeredgecolor="C1",
              markeredgewidth=2, markersize=13, zorder=6, label="end")
    axes.autoscale_view()
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_aspect("equal", adjustable="datalim")
    axes.grid(True)
    axes.legend(loc="best", fontsize="small")
    colorbar = figure.colorbar(path, ax=axes, label="position error ||(e_x, e_y)|| [m]")
    colorbar.ax.yaxis.set_major_formatter(exponent_labels())
    colorbar.ax.yaxis.set_minor_locator(NullLocator())
    axes.set_title(title)
    return figure


def slip_figure(t, slip_velocity, threshold: float, title: str) -> Figure:
    """Each wheel's sliding speed on a log scale against the slip threshold (top), and
    its two components: across the contact roller and along its free direction."""
    figure, (top, bottom) = new_figure(8, 6, 2, 1, sharex=True)
    speed = wheel_slip_speed(slip_velocity)
    floor = log_floor(speed)
    half = speed.shape[1]
    for i in range(half):
        log_plot(top, t, speed[:, i], floor, label=f"wheel {i + 1}", color=f"C{i}")
        bottom.plot(t, slip_velocity[:, half + i], color=f"C{i}",
                    label=f"wheel {i + 1} across")
        bottom.plot(t, slip_velocity[:, i], color=f"C{i}", linestyle=":",
                    label=f"wheel {i + 1} free")
    top.axhline(threshold, color="k", linestyle="--", linewidth=0.8,
                label=f"threshold {threshold:g} m/s")
    if speed.max() <= threshold:
        top.text(0.5, 0.5, f"no wheel slid: max {speed.max():.2g} m/s, below the "
                 f"{threshold:g} m/s threshold", transform=top.transAxes, ha="center",
                 va="center", fontsize="large",
                 bbox={"facecolor": "white", "edgecolor": "0.5"})
    top.set_ylabel("slip speed [m/s]")
    top.legend(loc="upper right", fontsize="small", ncol=2)
    bottom.set_ylabel("slip velocity [m/s]")
    bottom.set_xlabel("t [s]")
    bottom.legend(loc="upper right", fontsize="x-small", ncol=4)
    bottom.grid(True)
    figure.suptitle(title)
    return figure


def law_comparison_figure(finite, asymptotic, title: str,
                          interval: tuple[float, float, str] | None = None) -> Figure:
    """The paper's central comparison: ||e|| and ||z2|| of the finite-time and the
    asymptotic law on a log scale, the finite-time bound T dashed."""
    figure, panels = new_figure(11, 4.5, 1, 2, sharex=True)
    norms = {name: [np.linalg.norm(getattr(run, name), axis=1) for run in (finite, asymptotic)]
             for name in ("e", "z2")}
    for axes, (name, (ft, asym)) in zip(panels, norms.items()):
        floor = log_floor(ft, asym)
        mark_times(axes, TimeMarks(finite.metrics.bound_T, interval=interval), legend=True)
        log_plot(axes, finite.t, ft, floor, color="C0",
                 label=f"finite time, alpha = {finite.config.gains.alpha:g}")
        log_plot(axes, asymptotic.t, asym, floor, color="C1", linestyle="-.",
                 label=f"asymptotic, alpha = {asymptotic.config.gains.alpha:g}")
        axes.axhline(SETTLING_THRESHOLD, color="k", linestyle=":", linewidth=0.8,
                     label=f"settling band {SETTLING_THRESHOLD:g}")
        axes.set_xlabel("t [s]")
        axes.set_ylabel(f"||{name}||")
    panels[0].legend(loc="upper right", fontsize="small")
    figure.suptitle(title)
    return figure


def error_marks(result, signal: str, interval=None) -> TimeMarks:
    """The :class:`TimeMarks` of ``result``'s ``signal`` (``"eta"`` for e, ``"z2"``)."""
    metrics = result.metrics
    return TimeMarks(metrics.bound_T, getattr(metrics, f"settling_time_{signal}"),
                     getattr(metrics, f"steady_band_{signal}"), interval)


def run_name(config) -> str:
    """A run's name in a figure title: its case, alpha and any non-default law."""
    method = config.error_discretization.method
    law = "" if method == "explicit" else f", {method}"
    if config.controller.name != "finite-time":
        law = f", {config.controller.name}"
    return f"{config.case}, alpha = {config.gains.alpha:g}{law}"


def result_figures(result, interval: tuple[float, float, str] | None = None
                   ) -> dict[str, Figure]:
    """The standard figures of a :class:`fwmr_drake.core.results.Result`, by file stem,
    with ``interval`` (start, end, label) shaded on the time plots; a run that logs its
    wheels' slip adds ``wheel_slip``."""
    name = run_name(result.config)
    figures = {
        "pose_errors": error_figure(result.t, result.e, POSE_LABELS,
                                    f"Pose errors e ({name})",
                                    error_marks(result, "eta", interval)),
        "velocity_errors": error_figure(result.t, result.z2, VELOCITY_LABELS,
                                        f"Velocity errors z2 ({name})",
                                        error_marks(result, "z2", interval)),
        "control": control_figure(result.t, result.tau_bar, result.wheel_torque,
                                  f"Commanded accelerations and wheel torques ({name})"),
        "xy_path": path_figure(result.eta, result.eta_d, result.e, f"XY path ({name})"),
        **({"disturbance_estimate": estimate_figure(
            result.t, result.extra["d_hat"], f"Disturbance estimate d_hat ({name})")}
           if "d_hat" in result.extra else {}),
    }
    if result.slip is not None:
        figures["wheel_slip"] = slip_figure(result.t, result.extra["slip_velocity"],
                                            result.slip.slip_speed_threshold,
                                            f"Wheel slip ({name}, {result.config.plant.name})")
    return figures
