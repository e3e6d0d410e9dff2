"""Matplotlib figures of the studies and of the plant comparison (no pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from fwmr_drake.core.metrics import SETTLING_THRESHOLD
from fwmr_drake.studies.base import LAW_VARIANTS


def gain_surface_figure(surface) -> Figure:
    """The paper's ``fig:3dmesh``: T and TV over (lambda_1, lambda_2), and our settling."""
    l1, l2 = np.meshgrid(surface.study.lambdas_eta, surface.study.lambdas_z, indexing="ij")
    figure = Figure(figsize=(15, 4.8), layout="constrained")
    panels = ((surface.bound_T, "guaranteed T [s]"),
              (surface.settling_eta, "measured settling of e to 1e-6 [s]"),
              (surface.tv_total, "TV of tau_bar (sum of 3)"))
    for index, (values, label) in enumerate(panels, start=1):
        axes = figure.add_subplot(1, 3, index, projection="3d")
        axes.plot_surface(l1, l2, np.ma.masked_invalid(values), cmap="viridis",
                          edgecolor="none")
        axes.set_xlabel("lambda_1 (K_eta)")
        axes.set_ylabel("lambda_2 (K_z)")
        axes.set_title(label)
    figure.suptitle(f"Gain surface, {surface.study.case}, alpha = {surface.study.alpha:g}")
    return figure


def tradeoff_figure(surface) -> Figure:
    """The paper's ``tradeoff`` figure: TV against T over the gain grid."""
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    left, right = figure.subplots(1, 2, sharey=True)
    l1 = np.repeat(surface.study.lambdas_eta, len(surface.study.lambdas_z))
    for axes, values, label in ((left, surface.bound_T, "guaranteed T [s]"),
                                (right, surface.settling_eta,
                                 "measured settling of e to 1e-6 [s]")):
        points = axes.scatter(values.ravel(), surface.tv_total.ravel(), c=l1, cmap="viridis")
        axes.set_xlabel(label)
        axes.grid(True, alpha=0.3)
    left.set_ylabel("TV of tau_bar (sum of 3)")
    left.set_yscale("log")
    figure.colorbar(points, ax=right, label="lambda_1")
    figure.suptitle("Trade-off between convergence time and control effort")
    return figure


def alpha_figures(sweep) -> dict[str, Figure]:
    """The paper's ``fig:alphaTV``, ``fig:alphaT`` and ``fig:robust2``."""
    alphas = sweep.alphas
    tv_figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = tv_figure.subplots()
    for i in range(3):
        axes.semilogy(alphas, sweep.tv[:, i], "o-", label=f"TV tau_bar({i + 1})")
    axes.set_xlabel("alpha")
    axes.set_ylabel("TV")
    axes.legend()
    axes.grid(True, which="both", alpha=0.3)
    axes.set_title(f"TV against alpha ({sweep.study.case}, 0.01 s hold)")

    time_figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = time_figure.subplots()
    finite = np.isfinite(sweep.bound_T)
    axes.plot(alphas[finite], sweep.bound_T[finite], "o-", label="guaranteed T")
    axes.plot(alphas, sweep.settling_eta, "s-", label="measured settling of e to 1e-6")
    axes.plot(alphas, sweep.settling_z2_1e4, "^-", label="measured settling of z2 to 1e-4")
    axes.set_xlabel("alpha")
    axes.set_ylabel("time [s]")
    axes.legend()
    axes.grid(True, alpha=0.3)
    axes.set_title("Convergence time against alpha (no marker: never settled)")

    robust_figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = robust_figure.subplots()
    axes.semilogy(alphas, sweep.tv_total, "o-", color="C0", label="TV (sum)")
    axes.set_xlabel("alpha")
    axes.set_ylabel("TV (sum)", color="C0")
    twin = axes.twinx()
    twin.plot(alphas, sweep.upsilon_normalised, "s-", color="C1",
              label="Upsilon / Upsilon(alpha = 1)")
    twin.set_ylabel(f"Upsilon normalised (D = {sweep.study.neighbourhood:g})", color="C1")
    axes.grid(True, alpha=0.3)
    axes.set_title("TV and the normalised disturbance bound against alpha")
    return {"alpha_tv": tv_figure, "alpha_T": time_figure, "alpha_robustness": robust_figure}


def disturbance_figure(robustness) -> Figure:
    """Final ||e|| against ||z2|| of every Monte Carlo run, beside the neighbourhood N."""
    study = robustness.study
    figure = Figure(figsize=(6 * len(study.alphas), 4.8), layout="constrained")
    panels = np.atleast_1d(figure.subplots(1, len(study.alphas)))
    for axes, i, alpha in zip(panels, range(len(study.alphas)), study.alphas):
        tau = robustness.tau_bar_d[i]
        yaw_share = np.abs(tau[:, 2]) / np.maximum(np.linalg.norm(tau, axis=1), 1e-300)
        points = axes.scatter(robustness.final_norm_e[i], robustness.final_norm_z2[i],
                              c=yaw_share, cmap="coolwarm", vmin=0, vmax=1, s=14)
        axes.add_patch(Rectangle((0, 0), study.delta_eta, study.delta_z, fill=False,
                                 edgecolor="k", linestyle="--", label="N"))
        axes.set_xlabel("final ||e||")
        axes.set_ylabel("final ||z2||")
        axes.set_title(f"alpha = {alpha:g}: {100 * robustness.fraction_inside[i]:.0f}% "
                       f"end inside N (||tau_bar_d|| <= {robustness.upsilon[i]:.3f})")
        axes.grid(True, alpha=0.3)
    figure.colorbar(points, ax=panels[-1], label="|yaw component| / ||tau_bar_d||")
    return figure


def mismatch_figure(mismatch) -> Figure:
    """Tracking error over the run's tail against the controller's mass factor."""
    study = mismatch.study
    figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = figure.subplots()
    for a, alpha in enumerate(study.alphas):
        for j, factor in enumerate(study.inertia_factors):
            axes.semilogy(study.mass_factors, mismatch.tail_max_norm_e[a, :, j],
                          "o-" if a == 0 else "s--", color=f"C{j}",
                          label=f"alpha {alpha:g}, inertia x{factor:g}")
    axes.set_xlabel("controller mass / true mass")
    axes.set_ylabel("max ||e|| over the last 10% of the run")
    axes.legend(fontsize="small")
    axes.grid(True, which="both", alpha=0.3)
    axes.set_title(f"Parametric mismatch, {study.case}")
    return figure


def sampling_figure(effects) -> Figure:
    """The steady chattering band of e and z2 against the control period."""
    study = effects.study
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    panels = figure.subplots(1, 2, sharey=True)
    periods = np.array(study.periods)
    for axes, band, name in ((panels[0], effects.band_eta, "e"),
                             (panels[1], effects.band_z2, "z2")):
        for j, alpha in enumerate(study.alphas):
            axes.semilogy(periods * 1e3, np.maximum(band[:, j], 1e-16), "o-",
                          label=f"alpha {alpha:g}")
        axes.axhline(SETTLING_THRESHOLD, color="k", linestyle="--", linewidth=0.8)
        axes.set_xlabel("control period [ms] (0: continuous)")
        axes.set_title(f"steady band max |{name}| (last 10% of the run)")
        axes.grid(True, which="both", alpha=0.3)
        axes.legend(fontsize="small")
    return figure


# Bands below this are rounding (the implicit law reaches 1e-300); the plots floor them.
BAND_FLOOR = 1e-16


def discretization_band_figure(comparison) -> Figure:
    """The tail bands of e and z2 against the period on log-log axes, explicit against
    implicit (with and without the half-step prediction), with the h^(1/(1-alpha)) and
    h^(alpha/(1-alpha)) lines of the explicit limit cycle through its 10 ms point."""
    study = comparison.study
    alpha = study.period_alpha
    periods = np.array(study.periods)
    figure = Figure(figsize=(11, 4.2 * len(study.cases)), layout="constrained")
    panels = np.atleast_2d(figure.subplots(len(study.cases), 2, sharex=True))
    for c, case in enumerate(study.cases):
        for axes, key, name, degree in (
                (panels[c, 0], "band_eta", "e", 1.0 / (1.0 - alpha)),
                (panels[c, 1], "band_z2", "z2", alpha / (1.0 - alpha))):
            bands = comparison.over_period[key][c]
            for v, (method, prediction) in enumerate(LAW_VARIANTS):
                axes.loglog(periods * 1e3, np.maximum(bands[v], BAND_FLOOR),
                            "o-" if method == "explicit" else "s--",
                            label=f"{method}, prediction {prediction}")
            explicit = bands[comparison.variant("explicit")]
            anchor = int(np.argmin(np.abs(periods - 0.01)))
            if np.isfinite(degree) and explicit[anchor] > 0.0:
                axes.loglog(periods * 1e3,
                            explicit[anchor] * (periods / periods[anchor]) ** degree,
                            "k:", label=f"h^{degree:g} (homogeneity)")
            axes.axhline(SETTLING_THRESHOLD, color="k", linestyle="--", linewidth=0.8)
            axes.set_ylim(BAND_FLOOR / 3, None)
            axes.set_xlabel("control period h [ms]")
            axes.set_title(f"{case}: tail band max |{name}|, alpha = {alpha:g} "
                           f"(floored at {BAND_FLOOR:g})")
            axes.grid(True, which="both", alpha=0.3)
            axes.legend(fontsize="small")
    return figure


def discretization_tv_figure(comparison) -> Figure:
    """The TV of tau_bar over the run against alpha at the default period, explicit
    against implicit, with and without the half-step prediction."""
    study = comparison.study
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    panels = np.atleast_1d(figure.subplots(1, len(study.cases)))
    for c, (axes, case) in enumerate(zip(panels, study.cases)):
        for v, (method, prediction) in enumerate(LAW_VARIANTS):
            axes.semilogy(study.alphas, comparison.over_alpha["tv_total"][c, v],
                          "o-" if method == "explicit" else "s--",
                          label=f"{method}, prediction {prediction}")
        axes.set_xlabel("alpha")
        axes.set_title(f"{case}: TV of tau_bar (sum of 3)")
        axes.grid(True, which="both", alpha=0.3)
        axes.legend(fontsize="small")
    return figure


def plant_comparison_figure(results: dict, title: str) -> Figure:
    """||e|| and ||z2|| against time for the same run on several plants."""
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    panels = figure.subplots(1, 2, sharey=True)
    for name, result in results.items():
        panels[0].semilogy(result.t, np.maximum(np.linalg.norm(result.e, axis=1), 1e-16),
                           label=name)
        panels[1].semilogy(result.t, np.maximum(np.linalg.norm(result.z2, axis=1), 1e-16),
                           label=name)
    for axes, name in zip(panels, ("||e||", "||z2||")):
        axes.axhline(SETTLING_THRESHOLD, color="k", linestyle="--", linewidth=0.8)
        axes.set_xlabel("t [s]")
        axes.set_title(name)
        axes.set_ylim(1e-12, None)
        axes.grid(True, which="both", alpha=0.3)
    panels[0].legend(fontsize="small")
    figure.suptitle(title)
    return figure


def roller_band_figure(effects) -> Figure:
    """The final yaw band of each case and controller (bars) on each wheel, against the
    1e-6 settling band, beside the breakaway yaw acceleration's share of the tail's
    commanded yaw acceleration."""
    study = effects.study
    figure = Figure(figsize=(9, 5), layout="constrained")
    axes = figure.subplots()
    labels = [f"{case}\nalpha={alpha:g}" for case in study.cases for alpha in study.alphas]
    width = 0.8 / len(study.wheels)
    for k, wheel in enumerate(study.wheels):
        bands = [np.nan if run["failed_at"] is not None else run["band_e"][2]
                 for run in effects.runs[:, :, k].ravel()]
        axes.bar(np.arange(len(labels)) + (k - (len(study.wheels) - 1) / 2) * width,
                 np.nan_to_num(bands, nan=0.0), width, label=wheel.name, log=True)
    axes.axhline(SETTLING_THRESHOLD, color="k", linestyle="--", linewidth=0.8,
                 label="settling band 1e-6")
    axes.set_xticks(np.arange(len(labels)), labels, fontsize="small")
    axes.set_ylabel("final |e_theta| band [rad] (no bar: the run failed)")
    axes.legend(fontsize="small")
    axes.grid(True, axis="y", which="both", alpha=0.3)
    axes.set_title("Finite time on real rollers: the final yaw band on each wheel")
    return figure


def real_wheel_figure(effects) -> Figure:
    """The band max |e_i| over the tail of each law (bars) on each wheel, one panel per
    case, against the 1e-6 settling band (log scale; no bar: the run failed)."""
    study = effects.study
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    panels = figure.subplots(1, len(study.cases), squeeze=False)[0]
    positions = np.arange(len(study.wheels))
    width = 0.8 / len(study.laws)
    bands = effects.bands()
    for c, (axes, case) in enumerate(zip(panels, study.cases)):
        for k, law in enumerate(study.laws):
            axes.bar(positions + (k - 0.5 * (len(study.laws) - 1)) * width,
                     np.nan_to_num(np.maximum(bands[c, :, k], 1e-16), nan=0.0), width,
                     label=" + ".join(law), log=True)
        axes.axhline(SETTLING_THRESHOLD, color="k", linestyle="--", linewidth=0.8)
        axes.set_xticks(positions, [w.name for w in study.wheels], fontsize="small")
        axes.set_ylabel(f"max |e_i| over the last {study.tail_seconds:g} s")
        axes.set_title(f"{case}, alpha = {study.alpha:g}")
        axes.grid(True, which="both", axis="y", alpha=0.3)
        axes.legend(fontsize="small")
    figure.suptitle("Finite time on real wheels: the paper's law against the observer")
    return figure


def observer_noise_figure(trade) -> Figure:
    """The observer's T_f against velocity noise: the TV over the noise floor's (left)
    and the band max ||e|| over the noise floor's (right), one line per noise level and
    discretization."""
    study = trade.study
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    left, right = figure.subplots(1, 2)
    for i, sigma in enumerate(study.noise_levels):
        for j, method in enumerate(study.discretizations):
            label = f"{method}, noise {sigma:g} m/s"
            left.plot(study.time_constants, trade.tv_ratio[i, j, 2:], "o-", label=label)
            right.plot(study.time_constants, trade.band_ratio[i, j, 2:], "o-", label=label)
    for axes, name in ((left, "TV"), (right, "band max ||e||")):
        axes.set_xlabel("T_f [sampling periods]")
        axes.set_ylabel(f"{name} / the noise floor's")
        axes.grid(True, alpha=0.3)
        axes.legend(fontsize="small")
    figure.suptitle(f"Disturbance observer under velocity noise, {study.case}")
    return figure
