"""The gain surface: the paper's Fig. 13 (``fig:3dmesh``) and Fig. 14 (``tradeoff``).

A grid over K_eta = diag(l1, l1, l1/2) and K_z = diag(l2, l2, l2/2) on Case 1: the
guaranteed bound T of eq. (27), the measured settling of e and the control effort (the
total variation of tau_bar).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.cases import FINITE_TIME_ALPHA, case_config
from fwmr_drake.core.config import DEFAULT_PERIOD, FiniteTimeBackstepping, SimulationConfig
from fwmr_drake.core.control_law import DISCRETIZATIONS, ControlGains
from fwmr_drake.core.validation import (require_alpha, require_choice, require_non_negative,
                                        require_positive, require_whole)
from fwmr_drake.studies.base import (Finding, Study, StudyResult, case_label, finding_lines,
                                     present, register, strictly_increasing)
from fwmr_drake.studies.runs import MAX_GRID, RunSummary, column, require_grid
from fwmr_drake.viz.tables import format_seconds, markdown_table

DEFAULT_LAMBDAS = tuple(float(x) for x in np.linspace(0.5, 5.0, 15))


@register("gains", help="the gain surface (the paper's Figs. 13 and 14)", order=20,
          title="Gain surface (the paper's Figs. 13 and 14)")
@dataclass(frozen=True)
class GainStudy(Study):
    """The gain surface on a case: K_eta = diag(l1, l1, l1/2), K_z = diag(l2, l2, l2/2)."""

    lambdas_eta: tuple[float, ...] = DEFAULT_LAMBDAS
    lambdas_z: tuple[float, ...] = DEFAULT_LAMBDAS
    alpha: float = FINITE_TIME_ALPHA
    case: str = "case1"
    period: float = DEFAULT_PERIOD
    discretization: str = "explicit"

    def __post_init__(self) -> None:
        object.__setattr__(self, "lambdas_eta", require_grid("lambdas_eta", self.lambdas_eta))
        object.__setattr__(self, "lambdas_z", require_grid("lambdas_z", self.lambdas_z))
        object.__setattr__(self, "alpha", require_alpha(self.alpha))
        require_non_negative("period", self.period)
        require_choice("discretization", self.discretization, DISCRETIZATIONS)

    def configs(self) -> list[SimulationConfig]:
        return [case_config(self.case, period=self.period, gains=ControlGains(
                    self.alpha, (l1, l1, 0.5 * l1), (l2, l2, 0.5 * l2)),
                    controller=FiniteTimeBackstepping(discretization=self.discretization))
                for l1 in self.lambdas_eta for l2 in self.lambdas_z]

    def assemble(self, summaries: list[RunSummary]) -> GainSurface:
        shape = (len(self.lambdas_eta), len(self.lambdas_z))

        def grid(values):
            return column(values).reshape(shape)

        tv = [grid(s.metrics.tv_tau_bar[i] for s in summaries) for i in range(3)]
        return GainSurface(
            study=self, bound_T=grid(s.metrics.bound_T for s in summaries),
            settling_eta=grid(s.metrics.settling_time_eta for s in summaries),
            settling_eta_1e4=grid(s.settling_eta_bands[1] for s in summaries),
            settling_z2_1e4=grid(s.settling_z2_bands[1] for s in summaries),
            tv_total=tv[0] + tv[1] + tv[2])

    @classmethod
    def add_arguments(cls, parser) -> None:
        lambdas = DEFAULT_LAMBDAS
        parser.add_argument("--lambdas", type=float, nargs=3,
                            default=(lambdas[0], lambdas[-1], len(lambdas)),
                            metavar=("LOW", "HIGH", "N"),
                            help="N values of lambda_1 and of lambda_2 in [LOW, HIGH] "
                                 f"(default {lambdas[0]:g} {lambdas[-1]:g} {len(lambdas)})")
        parser.add_argument("--alpha", type=float, default=FINITE_TIME_ALPHA,
                            help="finite-time exponent in (0.5, 1] (default %(default)s)")

    @classmethod
    def from_arguments(cls, args) -> GainStudy:
        low, high, count = args.lambdas
        low, high = (require_positive(f"--lambdas {label}", value)
                     for label, value in (("LOW", low), ("HIGH", high)))
        count = require_whole("--lambdas N", count, 1, MAX_GRID)
        grid = tuple(float(x) for x in np.linspace(low, high, count))
        return cls(grid, grid, alpha=args.alpha)


@dataclass
class GainSurface(StudyResult):
    """Arrays of shape (len(lambdas_eta), len(lambdas_z)); NaN where a run never settled.

    ``settling_eta`` is the settling of e into 1e-6; the ``_1e4`` arrays are the
    settling into 1e-4, which z2 reaches under the sampled law (it chatters above 1e-6).
    """

    study: GainStudy
    bound_T: np.ndarray
    settling_eta: np.ndarray
    settling_eta_1e4: np.ndarray
    settling_z2_1e4: np.ndarray
    tv_total: np.ndarray

    def findings(self) -> list[Finding]:
        return present(bound_falls_with_gains(self), effort_rises_with_gains(self),
                       every_gain_settles(self))

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "gain_surface", surface_figure(self)
        yield "gain_tradeoff", tradeoff_figure(self)

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        l1, l2 = self.study.lambdas_eta, self.study.lambdas_z
        lines = [f"## {self.study.title}", "",
                 f"{len(l1)} x {len(l2)} grid, lambda in [{min(l1):g}, {max(l1):g}], "
                 f"{case_label(self.study.case)}, alpha = {self.study.alpha:g}; the paper "
                 "plots T only.", ""]
        lines += finding_lines(self.findings())
        if np.isfinite(self.settling_eta).any():
            best = np.unravel_index(np.nanargmin(self.settling_eta), self.settling_eta.shape)
            lines.append(f"- Fastest measured settling of e: "
                         f"{format_seconds(self.settling_eta[best])} at lambda = "
                         f"({l1[best[0]]:g}, {l2[best[1]]:g}); at the largest gains "
                         f"{format_seconds(self.settling_eta[-1, -1])}.")
        lines.append("")
        if len(l1) == len(l2):
            lines += ["Along lambda_1 = lambda_2:", ""]
            lines += markdown_table(["lambda", "T", "settling e", "TV"], [
                [f"{l:g}", format_seconds(self.bound_T[k, k]),
                 format_seconds(self.settling_eta[k, k]), f"{self.tv_total[k, k]:.1f}"]
                for k, l in enumerate(l1)])
            lines.append("")
        lines += [f"![{label}]({figure_paths[stem]})" for stem, label in
                  (("gain_surface", "gain surface"), ("gain_tradeoff", "trade-off"))
                  if stem in figure_paths]
        return lines + [""]

    def record(self) -> dict:
        return {"lambdas_eta": list(self.study.lambdas_eta),
                "lambdas_z": list(self.study.lambdas_z), "alpha": self.study.alpha,
                "case": self.study.case, "bound_T": self.bound_T,
                "settling_eta": self.settling_eta,
                "settling_eta_1e4": self.settling_eta_1e4,
                "settling_z2_1e4": self.settling_z2_1e4,
                "tv_total": self.tv_total}


# --------------------------------------------------------------------------- findings


def bound_falls_with_gains(surface: GainSurface) -> Finding:
    bound = surface.bound_T
    holds = bool(np.all(np.diff(bound, axis=0) <= 0.0) and np.all(np.diff(bound, axis=1) <= 0.0))
    return Finding("The bound T falls as either gain rises (Fig. 13)", holds,
                   f"T from {np.nanmax(bound):.2f} s to {np.nanmin(bound):.2f} s over "
                   f"lambda in [{min(surface.study.lambdas_eta):g}, "
                   f"{max(surface.study.lambdas_eta):g}].")


def effort_rises_with_gains(surface: GainSurface) -> Finding | None:
    if surface.tv_total.shape[0] != surface.tv_total.shape[1]:
        return None
    diagonal = np.diag(surface.tv_total)
    return Finding("The control effort (TV) rises with the gains along lambda_1 = lambda_2 "
                   "(the trade-off of Fig. 14)", strictly_increasing(diagonal),
                   f"TV from {diagonal[0]:.1f} to {diagonal[-1]:.1f} along the diagonal; "
                   f"over the whole grid from {np.nanmin(surface.tv_total):.1f} to "
                   f"{np.nanmax(surface.tv_total):.1f}.")


def every_gain_settles(surface: GainSurface) -> Finding:
    never = ~np.isfinite(surface.settling_eta)
    l1, l2 = np.meshgrid(surface.study.lambdas_eta, surface.study.lambdas_z, indexing="ij")
    evidence = f"{int(never.sum())} of {never.size} runs never settle"
    if never.any():
        evidence += (f"; the smallest min(lambda_1, lambda_2) among them is "
                     f"{np.min(np.minimum(l1, l2)[never]):g}")
    return Finding("Every gain of the surface settles e to 1e-6 under the sampled law, so "
                   "the measured time can follow T", not never.any(), evidence + ".")


# --------------------------------------------------------------------------- figures


def surface_figure(surface: GainSurface) -> Figure:
    """The paper's Fig. 13: T and TV over (lambda_1, lambda_2), and our settling."""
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


def tradeoff_figure(surface: GainSurface) -> Figure:
    """The paper's Fig. 14: TV against T over the gain grid."""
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
