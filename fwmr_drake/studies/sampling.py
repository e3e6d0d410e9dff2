"""The sampling study (beyond the paper): the control period against alpha.

The paper's law is continuous; it runs here under a zero-order hold of period h
(0 is continuous control, integrated at 1 ms by RK3). Under the hold the non-Lipschitz
law leaves e and z2 in a band that grows with h; the study measures the band and the
settling into each of :data:`~fwmr_drake.studies.runs.THRESHOLDS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.cases import FINITE_TIME_ALPHA, case_config
from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.metrics import SETTLING_THRESHOLD
from fwmr_drake.core.validation import require_non_negative, require_positive
from fwmr_drake.studies.base import Study, StudyResult, case_label, register
from fwmr_drake.studies.plotting import BAND_FLOOR, settling_line
from fwmr_drake.studies.runs import (THRESHOLDS, RunSummary, column, listed, require_alphas,
                                     require_grid)
from fwmr_drake.viz.tables import format_seconds, markdown_table


@register("sampling", help="the control period against alpha", order=50,
          title="Sampling study (beyond the paper)")
@dataclass(frozen=True)
class SamplingStudy(Study):
    """The control period [s] (0 is continuous control) against alpha, on a case."""

    periods: tuple[float, ...] = (0.0, 0.002, 0.005, 0.01, 0.015, 0.02)
    alphas: tuple[float, ...] = (0.6, 0.75, 0.9, 1.0)
    case: str = "case1"
    duration: float = 20.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "periods",
                           require_grid("periods", self.periods, require_non_negative))
        object.__setattr__(self, "alphas", require_alphas(self.alphas))
        require_positive("duration", self.duration)

    def configs(self) -> list[SimulationConfig]:
        return [case_config(self.case, alpha=alpha, period=period, duration=self.duration)
                for period in self.periods for alpha in self.alphas]

    def assemble(self, summaries: list[RunSummary]) -> SamplingEffects:
        shape = (len(self.periods), len(self.alphas))

        def grid(values):
            return column(values).reshape(shape)

        return SamplingEffects(
            study=self, band_eta=grid(s.metrics.steady_band_eta for s in summaries),
            band_z2=grid(s.metrics.steady_band_z2 for s in summaries),
            settling_eta=np.stack([grid(s.settling_eta_bands[i] for s in summaries)
                                   for i in range(len(THRESHOLDS))], axis=-1),
            settling_z2=np.stack([grid(s.settling_z2_bands[i] for s in summaries)
                                  for i in range(len(THRESHOLDS))], axis=-1))

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--periods", type=float, nargs="*", default=cls.periods,
                            help="control periods [s], 0 for continuous "
                                 f"(default {listed(cls.periods)})")
        parser.add_argument("--alphas", type=float, nargs="*", default=cls.alphas,
                            help=f"values of alpha (default {listed(cls.alphas)})")

    @classmethod
    def from_arguments(cls, args) -> SamplingStudy:
        return cls(tuple(args.periods), tuple(args.alphas))


@dataclass
class SamplingEffects(StudyResult):
    """``band_*``: (len(periods), len(alphas)), the largest |component| over the tail of
    the run. ``settling_*``: (..., len(THRESHOLDS)), NaN where never settled."""

    study: SamplingStudy
    band_eta: np.ndarray
    band_z2: np.ndarray
    settling_eta: np.ndarray
    settling_z2: np.ndarray

    def fine_periods(self, alpha: float = FINITE_TIME_ALPHA) -> list[float]:
        """The periods at which z2's band is within 1e-6 for ``alpha`` (none if the
        study has no such alpha)."""
        if alpha not in self.study.alphas:
            return []
        band = self.band_z2[:, self.study.alphas.index(alpha)]
        return [p for p, b in zip(self.study.periods, band) if b <= SETTLING_THRESHOLD]

    def fine_periods_text(self, alpha: float = FINITE_TIME_ALPHA) -> str:
        """:meth:`fine_periods` in prose: ``continuous, 2 ms``."""
        return ", ".join("continuous" if p == 0 else f"{p * 1e3:g} ms"
                         for p in self.fine_periods(alpha)) or "none"

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "sampling", band_figure(self)

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        study = self.study
        rows = []
        for p, period in enumerate(study.periods):
            for a, alpha in enumerate(study.alphas):
                rows.append([f"{period * 1e3:g}" if period else "continuous (1 ms RK3)",
                             f"{alpha:g}", f"{self.band_eta[p, a]:.1e}",
                             f"{self.band_z2[p, a]:.1e}"]
                            + [format_seconds(self.settling_eta[p, a, k])
                               for k in range(len(THRESHOLDS))]
                            + [format_seconds(self.settling_z2[p, a, k])
                               for k in range(len(THRESHOLDS))])
        bands = [f"e {b:g}" for b in THRESHOLDS] + [f"z2 {b:g}" for b in THRESHOLDS]
        lines = [f"## {study.title}", "",
                 f"{case_label(study.case)}, {study.duration:g} s; band = max |component| "
                 "over the last 10% of the run; settling into each band.", ""]
        lines += markdown_table(["period [ms]", "alpha", "band e", "band z2"]
                                + [f"settling {b}" for b in bands], rows)
        if "sampling" in figure_paths:
            lines += ["", f"![sampling]({figure_paths['sampling']})"]
        return lines + [""]

    def record(self) -> dict:
        study = self.study
        return {"case": study.case, "periods": list(study.periods),
                "alphas": list(study.alphas), "thresholds": list(THRESHOLDS),
                "band_eta": self.band_eta, "band_z2": self.band_z2,
                "settling_eta": self.settling_eta,
                "settling_z2": self.settling_z2}


def band_figure(effects: SamplingEffects) -> Figure:
    """The steady chattering band of e and z2 against the control period."""
    study = effects.study
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    panels = figure.subplots(1, 2, sharey=True)
    periods = np.array(study.periods)
    for axes, band, name in ((panels[0], effects.band_eta, "e"),
                             (panels[1], effects.band_z2, "z2")):
        for j, alpha in enumerate(study.alphas):
            axes.semilogy(periods * 1e3, np.maximum(band[:, j], BAND_FLOOR), "o-",
                          label=f"alpha {alpha:g}")
        settling_line(axes)
        axes.set_xlabel("control period [ms] (0: continuous)")
        axes.set_title(f"steady band max |{name}| (last 10% of the run)")
        axes.grid(True, which="both", alpha=0.3)
        axes.legend(fontsize="small")
    return figure
