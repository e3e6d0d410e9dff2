"""The alpha sweep: the paper's Figs. 15, 16 and 17 (``fig:alphaTV``, ``fig:alphaT``,
``fig:robust2``).

Case 1 with the paper's gains at each alpha: the guaranteed bound T of eq. (27), the
measured settling, the control effort and the disturbance bound Upsilon of eq. (29).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.bounds import disturbance_bound
from fwmr_drake.core.cases import PAPER_RECOMMENDED_ALPHA, case_config
from fwmr_drake.core.config import DEFAULT_PERIOD, SimulationConfig
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.core.metrics import NEIGHBOURHOOD_SIZE
from fwmr_drake.core.validation import require_non_negative, require_positive
from fwmr_drake.studies.base import (Finding, Study, StudyResult, finding_lines, present,
                                     register, strictly_increasing)
from fwmr_drake.studies.runs import RunSummary, column, require_alphas
from fwmr_drake.viz.tables import format_seconds, markdown_table

DEFAULT_ALPHAS = tuple(float(x) for x in np.linspace(0.55, 1.0, 10))


@register("alpha", help="the alpha sweep (the paper's Figs. 15, 16 and 17)", order=30,
          title="alpha (the paper's Figs. 15, 16 and 17)")
@dataclass(frozen=True)
class AlphaStudy(Study):
    """The alpha sweep on a case with the paper's gains."""

    alphas: tuple[float, ...] = DEFAULT_ALPHAS
    case: str = "case1"
    period: float = DEFAULT_PERIOD
    neighbourhood: float = NEIGHBOURHOOD_SIZE

    def __post_init__(self) -> None:
        object.__setattr__(self, "alphas", require_alphas(self.alphas))
        require_non_negative("period", self.period)
        require_positive("neighbourhood", self.neighbourhood)

    def configs(self) -> list[SimulationConfig]:
        return [case_config(self.case, alpha=alpha, period=self.period)
                for alpha in self.alphas]

    def assemble(self, summaries: list[RunSummary]) -> AlphaSweep:
        delta = self.neighbourhood
        upsilon = np.array([disturbance_bound(delta, delta, ControlGains(alpha))
                            for alpha in self.alphas])
        asymptotic = disturbance_bound(delta, delta, ControlGains(1.0))
        tv = np.stack([column(s.metrics.tv_tau_bar[i] for s in summaries)
                       for i in range(3)], axis=1)
        return AlphaSweep(
            study=self, alphas=np.array(self.alphas),
            bound_T=column(s.metrics.bound_T for s in summaries),
            settling_eta=column(s.metrics.settling_time_eta for s in summaries),
            settling_z2_1e4=column(s.settling_z2_bands[1] for s in summaries),
            tv=tv, upsilon=upsilon, upsilon_normalised=upsilon / asymptotic,
            steady_band_z2=column(s.metrics.steady_band_z2 for s in summaries))

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--alphas", type=float, nargs="*", default=DEFAULT_ALPHAS,
                            help="values of alpha in (0.5, 1] (default: "
                                 f"{len(DEFAULT_ALPHAS)} in [{DEFAULT_ALPHAS[0]:g}, "
                                 f"{DEFAULT_ALPHAS[-1]:g}])")

    @classmethod
    def from_arguments(cls, args) -> AlphaStudy:
        return cls(tuple(args.alphas))


@dataclass
class AlphaSweep(StudyResult):
    """One entry per alpha. ``upsilon`` is Upsilon(D, D) with D the study's
    neighbourhood, ``upsilon_normalised`` the same over its value at alpha = 1."""

    study: AlphaStudy
    alphas: np.ndarray
    bound_T: np.ndarray
    settling_eta: np.ndarray
    settling_z2_1e4: np.ndarray
    tv: np.ndarray          # (n, 3)
    upsilon: np.ndarray
    upsilon_normalised: np.ndarray
    steady_band_z2: np.ndarray

    @property
    def tv_total(self) -> np.ndarray:
        return self.tv.sum(axis=1)

    def findings(self) -> list[Finding]:
        return present(recommended_alphas_settle(self), bound_grows_with_alpha(self),
                       effort_rises_with_alpha(self), upsilon_falls_with_alpha(self))

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "alpha_tv", tv_figure(self)
        yield "alpha_T", time_figure(self)
        yield "alpha_robustness", robustness_figure(self)

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        rows = [[f"{a:.3g}", format_seconds(t), format_seconds(s), format_seconds(z),
                 f"{tv:.1f}", f"{band:.1e}", f"{u:.3f}", f"{n:.2f}"]
                for a, t, s, z, tv, band, u, n in zip(
                    self.alphas, self.bound_T, self.settling_eta, self.settling_z2_1e4,
                    self.tv_total, self.steady_band_z2, self.upsilon,
                    self.upsilon_normalised)]
        lines = [f"## {self.study.title}", "",
                 "The paper plots these curves without numbers; its claims, tested on ours:",
                 ""]
        lines += finding_lines(f for f in self.findings() if not f.headline) + [""]
        lines += markdown_table(["alpha", "bound T", "settling e (1e-6)",
                                 "settling z2 (1e-4)", "TV (sum)", "final band z2",
                                 "Upsilon(0.1, 0.1)", "Upsilon / Upsilon(1)"], rows) + [""]
        lines += [f"![{label}]({figure_paths[stem]})" for stem, label in (
            ("alpha_tv", "TV against alpha"), ("alpha_T", "T against alpha"),
            ("alpha_robustness", "TV and Upsilon against alpha")) if stem in figure_paths]
        return lines + [""]

    def record(self) -> dict:
        return {"case": self.study.case, "neighbourhood": self.study.neighbourhood,
                "alphas": self.alphas, "bound_T": self.bound_T,
                "settling_eta": self.settling_eta,
                "settling_z2_1e4": self.settling_z2_1e4, "tv": self.tv,
                "tv_total": self.tv_total, "upsilon": self.upsilon,
                "upsilon_normalised": self.upsilon_normalised,
                "steady_band_z2": self.steady_band_z2}


# --------------------------------------------------------------------------- findings


def bound_grows_with_alpha(sweep: AlphaSweep) -> Finding:
    order = np.argsort(sweep.alphas)
    finite = [(a, t) for a, t in zip(sweep.alphas[order], sweep.bound_T[order])
              if np.isfinite(t)]
    return Finding("The bound T grows with alpha (Fig. 16)",
                   len(finite) > 1 and strictly_increasing([t for _, t in finite]),
                   ", ".join(f"alpha {a:.3g}: {t:.2f} s" for a, t in finite) + ".")


def recommended_alphas_settle(sweep: AlphaSweep) -> Finding | None:
    low, high = PAPER_RECOMMENDED_ALPHA
    inside = [(a, s) for a, s in zip(sweep.alphas, sweep.settling_eta) if low <= a <= high]
    if not inside:
        return None
    settled = [a for a, s in inside if np.isfinite(s)]
    failed = [a for a, s in inside if not np.isfinite(s)]
    evidence = (f"Of the swept alphas in [{low:g}, {high:g}], "
                f"{', '.join(f'{a:.3g}' for a in settled) or 'none'} settle and "
                f"{', '.join(f'{a:.3g}' for a in failed) or 'none'} do not.")
    return Finding(f"Every alpha of the paper's recommended {low:g} to {high:g} settles e "
                   "to 1e-6 under the 0.01 s sampled controller", not failed, evidence,
                   headline=True)


def effort_rises_with_alpha(sweep: AlphaSweep) -> Finding | None:
    if len(sweep.alphas) < 2:
        return None
    order = np.argsort(sweep.alphas)
    tv = sweep.tv_total[order]
    lowest = sweep.alphas[order][int(np.nanargmin(tv))]
    return Finding("The control effort (TV) rises with alpha, smallest at the lowest alpha "
                   "(Fig. 15)", strictly_increasing(tv),
                   f"TV is smallest at alpha = {lowest:.3g}; it is "
                   f"{tv[0]:.1f} at alpha = {sweep.alphas[order][0]:.3g} and "
                   f"{tv[-1]:.1f} at alpha = {sweep.alphas[order][-1]:.3g}.")


def upsilon_falls_with_alpha(sweep: AlphaSweep) -> Finding | None:
    if len(sweep.alphas) < 2:
        return None
    order = np.argsort(sweep.alphas)
    return Finding("The disturbance bound Upsilon falls as alpha rises (Fig. 17)",
                   strictly_increasing(-sweep.upsilon[order]),
                   f"Upsilon(0.1, 0.1) from {sweep.upsilon[order][0]:.3f} at alpha = "
                   f"{sweep.alphas[order][0]:.3g} to {sweep.upsilon[order][-1]:.3f} at "
                   f"alpha = {sweep.alphas[order][-1]:.3g}.")


# --------------------------------------------------------------------------- figures


def tv_figure(sweep: AlphaSweep) -> Figure:
    """The paper's Fig. 15: TV against alpha."""
    figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = figure.subplots()
    for i in range(3):
        axes.semilogy(sweep.alphas, sweep.tv[:, i], "o-", label=f"TV tau_bar({i + 1})")
    axes.set_xlabel("alpha")
    axes.set_ylabel("TV")
    axes.legend()
    axes.grid(True, which="both", alpha=0.3)
    axes.set_title(f"TV against alpha ({sweep.study.case}, {sweep.study.period:g} s hold)")
    return figure


def time_figure(sweep: AlphaSweep) -> Figure:
    """The paper's Fig. 16: the bound T against alpha, beside our settling times."""
    figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = figure.subplots()
    finite = np.isfinite(sweep.bound_T)
    axes.plot(sweep.alphas[finite], sweep.bound_T[finite], "o-", label="guaranteed T")
    axes.plot(sweep.alphas, sweep.settling_eta, "s-", label="measured settling of e to 1e-6")
    axes.plot(sweep.alphas, sweep.settling_z2_1e4, "^-",
              label="measured settling of z2 to 1e-4")
    axes.set_xlabel("alpha")
    axes.set_ylabel("time [s]")
    axes.legend()
    axes.grid(True, alpha=0.3)
    axes.set_title("Convergence time against alpha (no marker: never settled)")
    return figure


def robustness_figure(sweep: AlphaSweep) -> Figure:
    """The paper's Fig. 17: TV and the normalised disturbance bound against alpha."""
    figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = figure.subplots()
    axes.semilogy(sweep.alphas, sweep.tv_total, "o-", color="C0", label="TV (sum)")
    axes.set_xlabel("alpha")
    axes.set_ylabel("TV (sum)", color="C0")
    twin = axes.twinx()
    twin.plot(sweep.alphas, sweep.upsilon_normalised, "s-", color="C1",
              label="Upsilon / Upsilon(alpha = 1)")
    twin.set_ylabel(f"Upsilon normalised (D = {sweep.study.neighbourhood:g})", color="C1")
    axes.grid(True, alpha=0.3)
    axes.set_title("TV and the normalised disturbance bound against alpha")
    return figure
