"""The explicit law against its implicit discretization at the paper's 0.01 s.

The implicit law replaces each singular feedback K sig(x) by its implicit-Euler
(resolvent) form s_lambda, lambda = 2 h, in both layers; optionally it evaluates the law
at the state and reference half a sample ahead (predictor and corrector under the
controller's model). The study runs every variant (:data:`LAW_VARIANTS`) over alpha,
over the period, and under the robustness study's disturbances and mismatch.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.cases import (ASYMPTOTIC_ALPHA, CASES, FINITE_TIME_ALPHA,
                                   PAPER_RECOMMENDED_ALPHA, case_config)
from fwmr_drake.core.config import DEFAULT_PERIOD, FiniteTimeBackstepping, SimulationConfig
from fwmr_drake.core.control_law import DISCRETIZATIONS, PREDICTIONS
from fwmr_drake.core.validation import require_alpha, require_positive
from fwmr_drake.studies.alpha import DEFAULT_ALPHAS
from fwmr_drake.studies.base import Finding, Study, StudyResult, finding_lines, register
from fwmr_drake.studies.plotting import BAND_FLOOR, settling_line
from fwmr_drake.studies.robustness import (DisturbanceRobustness, DisturbanceStudy,
                                           MismatchStudy, ParametricMismatch)
from fwmr_drake.studies.runs import (RunSummary, column, listed, require_alphas,
                                     require_grid)
from fwmr_drake.viz.tables import format_seconds, markdown_table

# The law's variants the study compares: (discretization, prediction).
LAW_VARIANTS = tuple((method, prediction) for method in DISCRETIZATIONS
                     for prediction in PREDICTIONS)

# "The same neighbourhood": implicit's worst tail norms within this factor of explicit's,
# and its share of runs that end inside N within this many points.
SAME_NEIGHBOURHOOD_RATIO = 1.25
SAME_NEIGHBOURHOOD_POINTS = 0.05

#: An independent implementation of the implicit law (on the planar model, RK4 with 10
#: substeps a sample), as reference data: by (case, alpha, period [s], discretization,
#: prediction), its settling of e and of z2 into 1e-6, its tail max |e| / |z2| and its
#: TV against the explicit law's, as it reported them.
IMPLICIT_REFERENCE = {
    ("case1", 0.75, 0.01, "explicit", "none"): ("4.04 s", "never", "6e-8 / 2e-5", "1"),
    ("case1", 0.75, 0.01, "implicit", "none"): ("4.1-4.2 s", "4.1-4.2 s", "< 1e-14",
                                                "0.65-0.8"),
    ("case1", 0.6, 0.01, "explicit", "none"): ("never", "never", "3e-5 / 8e-3", "1"),
    ("case1", 0.6, 0.01, "implicit", "none"): ("3.1 s", "3.2 s", "< 1e-12", "about 0.01"),
    ("case1", 0.75, 0.05, "explicit", "none"): ("never", "never", "4e-5 / 4e-3", "1"),
    ("case1", 0.75, 0.05, "implicit", "none"): ("4.6 s", "4.8 s", "< 1e-14", "about 0.5"),
    ("case2", 0.75, 0.01, "explicit", "half-step"): ("4.1 s", "never", "1.3e-7 / 1.5e-5",
                                                     "-"),
}


@register("discretization", help="explicit against implicit law, with and without the "
          "half-step prediction", order=70,
          title="Implicit discretization at the paper's 0.01 s")
@dataclass(frozen=True)
class DiscretizationStudy(Study):
    """The explicit law against its implicit discretization, each without and with the
    half-step prediction (:data:`LAW_VARIANTS`), on each case:

    * over ``alphas`` at the case's default period, for the full case duration;
    * over ``periods`` at ``period_alpha``, for ``period_duration`` (long enough for the
      explicit law's limit cycle to set in; the h = 1 ms runs are 10 times dearer);
    * under the robustness study's disturbances (:class:`DisturbanceStudy`, Case 1) and
      parametric mismatch (:class:`MismatchStudy`, Case 2, at ``period_alpha``), and
      with the mass and yaw inertia ``mismatch_case1`` times the true ones in Case 1,
      for both discretizations without prediction.
    """

    alphas: tuple[float, ...] = DEFAULT_ALPHAS
    periods: tuple[float, ...] = (0.001, 0.005, 0.01, 0.02, 0.05)
    cases: tuple[str, ...] = ("case1", "case2")
    period_alpha: float = FINITE_TIME_ALPHA
    period_duration: float = 12.0
    disturbance_samples: int = DisturbanceStudy.samples
    mass_factors: tuple[float, ...] = MismatchStudy.mass_factors
    inertia_factors: tuple[float, ...] = MismatchStudy.inertia_factors
    mismatch_case1: float = 1.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "alphas", require_alphas(self.alphas))
        object.__setattr__(self, "periods", require_grid("periods", self.periods))
        object.__setattr__(self, "cases", tuple(self.cases))
        for case in self.cases:
            case_config(case)   # a known case, or ValueError
        require_alpha(self.period_alpha)
        require_positive("period_duration", self.period_duration)
        require_positive("mismatch_case1", self.mismatch_case1)
        self.disturbance_studies()   # they check the sample count and the factors
        self.mismatch_studies()

    def disturbance_studies(self) -> dict[str, DisturbanceStudy]:
        return {method: DisturbanceStudy(samples=self.disturbance_samples,
                                         discretization=method)
                for method in DISCRETIZATIONS}

    def mismatch_studies(self) -> dict[str, MismatchStudy]:
        return {method: MismatchStudy(self.mass_factors, self.inertia_factors,
                                      alphas=(self.period_alpha,), discretization=method)
                for method in DISCRETIZATIONS}

    def _alpha_configs(self) -> list[SimulationConfig]:
        return [case_config(case, alpha=alpha, controller=FiniteTimeBackstepping(
                    discretization=method, prediction=prediction))
                for case in self.cases for method, prediction in LAW_VARIANTS
                for alpha in self.alphas]

    def _period_configs(self) -> list[SimulationConfig]:
        return [case_config(case, alpha=self.period_alpha, period=period,
                            duration=self.period_duration,
                            controller=FiniteTimeBackstepping(discretization=method,
                                                              prediction=prediction))
                for case in self.cases for method, prediction in LAW_VARIANTS
                for period in self.periods]

    def _mismatch_case1_configs(self) -> list[SimulationConfig]:
        robot = case_config("case1").robot
        model = replace(robot, mass=robot.mass * self.mismatch_case1,
                        yaw_inertia=robot.yaw_inertia * self.mismatch_case1)
        return [case_config("case1", alpha=self.period_alpha, controller_robot=model,
                            controller=FiniteTimeBackstepping(discretization=method))
                for method in DISCRETIZATIONS]

    def _parts(self) -> list[tuple[str, list[SimulationConfig]]]:
        parts = [("alpha", self._alpha_configs()), ("period", self._period_configs())]
        parts += [(f"disturbance {m}", s.configs()) for m, s in self.disturbance_studies().items()]
        parts += [(f"mismatch {m}", s.configs()) for m, s in self.mismatch_studies().items()]
        return parts + [("mismatch case1", self._mismatch_case1_configs())]

    def configs(self) -> list[SimulationConfig]:
        return [config for _, configs in self._parts() for config in configs]

    def assemble(self, summaries: list[RunSummary]) -> DiscretizationComparison:
        by_part, start = {}, 0
        for name, configs in self._parts():
            by_part[name] = summaries[start:start + len(configs)]
            start += len(configs)

        def sweep(part, size) -> LawSweep:
            shape = (len(self.cases), len(LAW_VARIANTS), size)

            def grid(values):
                return column(values).reshape(shape)

            runs = by_part[part]
            return LawSweep(
                settling_eta=grid(s.metrics.settling_time_eta for s in runs),
                settling_z2=grid(s.metrics.settling_time_z2 for s in runs),
                band_eta=grid(s.metrics.steady_band_eta for s in runs),
                band_z2=grid(s.metrics.steady_band_z2 for s in runs),
                tv_total=sum(grid(s.metrics.tv_tau_bar[i] for s in runs) for i in range(3)),
                bound_T=grid(s.metrics.bound_T for s in runs))

        return DiscretizationComparison(
            study=self, over_alpha=sweep("alpha", len(self.alphas)),
            over_period=sweep("period", len(self.periods)),
            disturbance={m: s.assemble(by_part[f"disturbance {m}"])
                         for m, s in self.disturbance_studies().items()},
            mismatch={m: s.assemble(by_part[f"mismatch {m}"])
                      for m, s in self.mismatch_studies().items()},
            mismatch_case1={m: summary for m, summary in
                            zip(DISCRETIZATIONS, by_part["mismatch case1"])})

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--alphas", type=float, nargs="*", default=cls.alphas,
                            help=f"values of alpha at the default period (default: "
                                 f"{len(cls.alphas)} in [{cls.alphas[0]:g}, "
                                 f"{cls.alphas[-1]:g}])")
        parser.add_argument("--periods", type=float, nargs="*", default=cls.periods,
                            help="control periods [s], > 0, at alpha "
                                 f"{cls.period_alpha:g} (default {listed(cls.periods)})")
        parser.add_argument("--samples", type=int, default=cls.disturbance_samples,
                            help="disturbances per alpha (default %(default)s)")

    @classmethod
    def from_arguments(cls, args) -> DiscretizationStudy:
        return cls(tuple(args.alphas), tuple(args.periods),
                   disturbance_samples=args.samples)


@dataclass
class LawSweep:
    """One sweep of the study by metric: arrays of shape (len(cases),
    len(LAW_VARIANTS), grid size) (settling times NaN where never reached; bands the
    largest |component| over the tail; the TV of tau_bar summed over its components),
    or their values at one point (:meth:`DiscretizationComparison.at`)."""

    settling_eta: np.ndarray
    settling_z2: np.ndarray
    band_eta: np.ndarray
    band_z2: np.ndarray
    tv_total: np.ndarray
    bound_T: np.ndarray

    def __getitem__(self, index) -> LawSweep:
        return LawSweep(*(getattr(self, f.name)[index] for f in fields(self)))


@dataclass
class DiscretizationComparison(StudyResult):
    """``over_alpha`` and ``over_period``: the two sweeps. ``disturbance`` and
    ``mismatch``: the robustness studies' results by discretization;
    ``mismatch_case1``: the run summary of Case 1 with the model's mass and inertia
    off, by discretization."""

    study: DiscretizationStudy
    over_alpha: LawSweep
    over_period: LawSweep
    disturbance: dict[str, DisturbanceRobustness]
    mismatch: dict[str, ParametricMismatch]
    mismatch_case1: dict[str, RunSummary]

    def variant(self, method: str, prediction: str = "none") -> int:
        """The index of a law variant along the arrays' second axis."""
        return LAW_VARIANTS.index((method, prediction))

    def _grid_index(self, sweep: str, value: float) -> int | None:
        axis = np.array(self.study.alphas if sweep == "alpha" else self.study.periods)
        matches = np.flatnonzero(np.abs(axis - value) <= 1e-9 * max(1.0, abs(value)))
        return int(matches[0]) if len(matches) else None

    def has(self, sweep: str, case: str, value: float) -> bool:
        """Whether the sweep (``alpha`` or ``period``) ran ``case`` at ``value``."""
        return case in self.study.cases and self._grid_index(sweep, value) is not None

    def at(self, sweep: str, case: str, method: str, prediction: str,
           value: float) -> LawSweep:
        """One run of a sweep (``alpha`` or ``period``): its metrics as floats."""
        if not self.has(sweep, case, value):
            raise ValueError(f"{case} at {value!r} is not on the study's {sweep} grid")
        arrays = self.over_alpha if sweep == "alpha" else self.over_period
        return arrays[self.study.cases.index(case), self.variant(method, prediction),
                      self._grid_index(sweep, value)]

    def findings(self) -> list[Finding]:
        return implicit_findings(self) + [same_neighbourhood(self)]

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "discretization_bands", band_figure(self)
        yield "discretization_tv", tv_figure(self)

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        lines = [f"## {self.study.title}", "",
                 "The same law with each singular feedback K sig(x) replaced by its "
                 "implicit-Euler (resolvent) form s_lambda, lambda = 2 h, in both layers; "
                 "optionally evaluated at the state and reference half a sample ahead "
                 "(predictor and corrector under the controller's model). Batch simulator "
                 "(equal to the Drake diagram), planar model.", "",
                 "Which of the claims become reachable at 0.01 s with the implicit law:", ""]
        lines += finding_lines(self.findings()) + [""]
        lines += ["An independent implementation's table (the reference column), from our "
                  "runs (the TV ratio of a chattering explicit run grows with the run's "
                  "length, as the chattering keeps adding to it after settling):", ""]
        lines += self._reference_table() + [""]
        lines += ["Robustness, explicit against implicit (tail: max norm over the last 10% "
                  "of the run):", ""] + self._robustness_table() + [""]
        lines += [f"![{label}]({figure_paths[stem]})" for stem, label in (
            ("discretization_bands", "tail bands against h"),
            ("discretization_tv", "TV against alpha")) if stem in figure_paths]
        return lines + [""]

    def _reference_table(self) -> list[str]:
        """The reference implementation's table, our runs beside its figures."""
        rows = []
        for (case, alpha, period, method, prediction), reference in IMPLICIT_REFERENCE.items():
            sweep, value = (("alpha", alpha) if period == DEFAULT_PERIOD
                            else ("period", period))
            if not self.has(sweep, case, value):
                continue
            run = self.at(sweep, case, method, prediction, value)
            explicit = self.at(sweep, case, "explicit", "none", value)
            duration = (self.study.period_duration if sweep == "period"
                        else CASES[case].duration)
            rows.append([f"{case}, alpha {alpha:g}, h = {period * 1e3:g} ms, {method}"
                         + (f" + {prediction} prediction" if prediction != "none" else ""),
                         format_seconds(run.settling_eta), format_seconds(run.settling_z2),
                         f"{run.band_eta:.1e} / {run.band_z2:.1e}",
                         f"{run.tv_total / explicit.tv_total:.2f} ({duration:g} s run)",
                         " / ".join(reference)])
        return markdown_table(["run", "e settles (1e-6)", "z2 settles", "tail max e / z2",
                               "TV against explicit", "reference: e, z2, tails, TV ratio"],
                              rows)

    def _robustness_table(self) -> list[str]:
        rows = []
        explicit, implicit = (self.disturbance[m] for m in ("explicit", "implicit"))
        for i, alpha in enumerate(explicit.study.alphas):
            cells = []
            for result in (explicit, implicit):
                cells += [f"{result.fraction_inside[i]:.1%}",
                          f"{result.tail_max_norm_e[i].max():.2e}",
                          f"{result.tail_max_norm_z2[i].max():.2e}"]
            rows.append([f"disturbance, Case 1, alpha {alpha:g}"] + cells)
        mismatch = self.mismatch
        rows.append([f"mismatch +-20%, {mismatch['explicit'].study.case}, alpha "
                     f"{mismatch['explicit'].study.alphas[0]:g}", "-",
                     f"{mismatch['explicit'].tail_max_norm_e.max():.2e}", "-", "-",
                     f"{mismatch['implicit'].tail_max_norm_e.max():.2e}", "-"])
        case1 = self.mismatch_case1
        rows.append([f"mass and inertia x{self.study.mismatch_case1:g}, Case 1", "-",
                     f"{case1['explicit'].metrics.steady_band_eta:.2e}",
                     f"{case1['explicit'].metrics.steady_band_z2:.2e}", "-",
                     f"{case1['implicit'].metrics.steady_band_eta:.2e}",
                     f"{case1['implicit'].metrics.steady_band_z2:.2e}"])
        return markdown_table(["runs", "explicit: inside N", "worst tail e", "worst tail z2",
                               "implicit: inside N", "worst tail e", "worst tail z2"], rows)

    def record(self) -> dict:
        study = self.study
        return {
            "cases": list(study.cases), "variants": [list(v) for v in LAW_VARIANTS],
            "alphas": list(study.alphas), "periods": list(study.periods),
            "period_alpha": study.period_alpha, "period_duration": study.period_duration,
            "over_alpha": self.over_alpha, "over_period": self.over_period,
            "disturbance": {m: r.record() for m, r in self.disturbance.items()},
            "mismatch": {m: r.record() for m, r in self.mismatch.items()},
            "mismatch_case1": {
                m: {"factor": study.mismatch_case1,
                    "steady_band_eta": s.metrics.steady_band_eta,
                    "steady_band_z2": s.metrics.steady_band_z2,
                    "settling_time_eta": s.metrics.settling_time_eta,
                    "settling_time_z2": s.metrics.settling_time_z2}
                for m, s in self.mismatch_case1.items()}}


# --------------------------------------------------------------------------- findings


def _settled_within_bound(run: LawSweep) -> bool:
    return bool(np.isfinite(run.settling_z2) and np.isfinite(run.settling_eta)
                and max(run.settling_eta, run.settling_z2) <= run.bound_T)


def implicit_findings(comparison: DiscretizationComparison) -> list[Finding]:
    """Which of the paper's claims the implicit law makes reachable at 0.01 s: each
    case's settling within T, the recommended alpha, and the effort against alpha = 1."""
    study = comparison.study
    findings = []
    alphas_run = (FINITE_TIME_ALPHA, ASYMPTOTIC_ALPHA)
    for case in ("case1", "case2"):
        if not all(comparison.has("alpha", case, a) for a in alphas_run):
            continue
        paper = CASES[case].paper
        best = {variant: comparison.at("alpha", case, *variant, FINITE_TIME_ALPHA)
                for variant in (("explicit", "none"), ("implicit", "none"),
                                ("implicit", "half-step"))}
        reached = {v: _settled_within_bound(r) for v, r in best.items()}
        chosen = next((v for v in best if reached[v]), ("implicit", "half-step"))
        run, explicit = best[chosen], best[("explicit", "none")]
        findings.append(Finding(
            f"{case}: e and z2 to 1e-6 within T = {run.bound_T:.2f} s at 0.01 s (paper "
            f"{paper.settling_time_eta:g} s and {paper.settling_time_z2:g} s) is reachable",
            reached[chosen],
            f"{chosen[0]}{', half-step prediction' if chosen[1] != 'none' else ''}: e "
            f"{format_seconds(run.settling_eta)}, z2 {format_seconds(run.settling_z2)}, "
            f"tail bands {run.band_eta:.1e} / {run.band_z2:.1e}; explicit: e "
            f"{format_seconds(explicit.settling_eta)}, z2 "
            f"{format_seconds(explicit.settling_z2)} (band {explicit.band_z2:.1e})"))
    if all(comparison.has("alpha", "case1", a) for a in alphas_run):
        c = study.cases.index("case1")
        alphas = np.array(study.alphas)
        recommended = (alphas >= PAPER_RECOMMENDED_ALPHA[0] - 1e-9) & (
            alphas <= PAPER_RECOMMENDED_ALPHA[1] + 1e-9)
        sweep = comparison.over_alpha

        def settled(method):
            row = sweep[c, comparison.variant(method)]
            return (np.isfinite(row.settling_z2)
                    & (np.fmax(row.settling_eta, row.settling_z2) <= row.bound_T))

        implicit, explicit = settled("implicit"), settled("explicit")
        tv = sweep.tv_total[c]
        findings.append(Finding(
            f"the recommended alpha {PAPER_RECOMMENDED_ALPHA[0]:g} to "
            f"{PAPER_RECOMMENDED_ALPHA[1]:g} is usable at 0.01 s (Case 1, e and z2 to 1e-6 "
            "within T)", bool(np.all(implicit[recommended])),
            "implicit settles within T at alpha = "
            + (", ".join(f"{a:g}" for a in alphas[implicit]) or "none")
            + "; explicit at alpha = " + (", ".join(f"{a:g}" for a in alphas[explicit])
                                          or "none")
            + f"; TV at alpha = {alphas[0]:g}: implicit "
            f"{tv[comparison.variant('implicit'), 0]:.1f}, explicit "
            f"{tv[comparison.variant('explicit'), 0]:.1f}"))
        paper = CASES["case1"].paper
        ft = comparison.at("alpha", "case1", "implicit", "none", FINITE_TIME_ALPHA)
        asym = comparison.at("alpha", "case1", "implicit", "none", ASYMPTOTIC_ALPHA)
        findings.append(Finding(
            "finite time needs less control effort than asymptotic (Case 1, paper "
            f"{sum(paper.tv_tau_bar) / sum(paper.asymptotic_tv_tau_bar):.2f}x)",
            bool(ft.tv_total < asym.tv_total),
            f"implicit TV {ft.tv_total:.1f} against {asym.tv_total:.1f} at alpha = 1 "
            f"({ft.tv_total / asym.tv_total:.2f}x)"))
    return findings


def same_neighbourhood(comparison: DiscretizationComparison) -> Finding:
    """Whether implicit ends in the same neighbourhood as explicit
    (:data:`SAME_NEIGHBOURHOOD_RATIO`, :data:`SAME_NEIGHBOURHOOD_POINTS`)."""
    ratios, points = [], []
    explicit, implicit = (comparison.disturbance[m] for m in ("explicit", "implicit"))
    for i in range(len(explicit.study.alphas)):
        points.append(abs(explicit.fraction_inside[i] - implicit.fraction_inside[i]))
        ratios += [implicit.tail_max_norm_e[i].max() / explicit.tail_max_norm_e[i].max(),
                   implicit.tail_max_norm_z2[i].max() / explicit.tail_max_norm_z2[i].max()]
    mismatch = comparison.mismatch
    ratios.append(mismatch["implicit"].tail_max_norm_e.max()
                  / mismatch["explicit"].tail_max_norm_e.max())
    case1 = comparison.mismatch_case1
    return Finding(
        "implicit ends in the same neighbourhood as explicit under the robustness study's "
        f"disturbances and +-20% mismatch (worst tails within {SAME_NEIGHBOURHOOD_RATIO:g}x, "
        f"share inside N within {SAME_NEIGHBOURHOOD_POINTS:.0%})",
        bool(max(ratios) <= SAME_NEIGHBOURHOOD_RATIO
             and max(points) <= SAME_NEIGHBOURHOOD_POINTS),
        f"worst-tail ratios implicit/explicit {min(ratios):.2f} to {max(ratios):.2f}, "
        f"share inside N differs by up to {max(points):.1%}: to balance the same "
        "disturbance the implicit law needs a larger error, as s_lambda(x) is K sig at "
        "y = x - lambda s_lambda(x), nearer 0 than x; with mass and inertia "
        f"x{comparison.study.mismatch_case1:g} in Case 1 implicit converges (z2 "
        f"{case1['implicit'].metrics.steady_band_z2:.0e}) where explicit cycles "
        f"({case1['explicit'].metrics.steady_band_z2:.1e})")


# --------------------------------------------------------------------------- figures


def band_figure(comparison: DiscretizationComparison) -> Figure:
    """The tail bands of e and z2 against the period on log-log axes, explicit against
    implicit (with and without the half-step prediction), with the h^(1/(1-alpha)) and
    h^(alpha/(1-alpha)) lines of the explicit limit cycle through its 10 ms point."""
    study = comparison.study
    alpha = study.period_alpha
    periods = np.array(study.periods)
    figure = Figure(figsize=(11, 4.2 * len(study.cases)), layout="constrained")
    panels = np.atleast_2d(figure.subplots(len(study.cases), 2, sharex=True))
    for c, case in enumerate(study.cases):
        for axes, bands, name, degree in (
                (panels[c, 0], comparison.over_period.band_eta[c], "e", 1.0 / (1.0 - alpha)),
                (panels[c, 1], comparison.over_period.band_z2[c], "z2",
                 alpha / (1.0 - alpha))):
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
            settling_line(axes)
            axes.set_ylim(BAND_FLOOR / 3, None)
            axes.set_xlabel("control period h [ms]")
            axes.set_title(f"{case}: tail band max |{name}|, alpha = {alpha:g} "
                           f"(floored at {BAND_FLOOR:g})")
            axes.grid(True, which="both", alpha=0.3)
            axes.legend(fontsize="small")
    return figure


def tv_figure(comparison: DiscretizationComparison) -> Figure:
    """The TV of tau_bar over the run against alpha at the default period, explicit
    against implicit, with and without the half-step prediction."""
    study = comparison.study
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    panels = np.atleast_1d(figure.subplots(1, len(study.cases)))
    for c, (axes, case) in enumerate(zip(panels, study.cases)):
        for v, (method, prediction) in enumerate(LAW_VARIANTS):
            axes.semilogy(study.alphas, comparison.over_alpha.tv_total[c, v],
                          "o-" if method == "explicit" else "s--",
                          label=f"{method}, prediction {prediction}")
        axes.set_xlabel("alpha")
        axes.set_title(f"{case}: TV of tau_bar (sum of 3)")
        axes.grid(True, which="both", alpha=0.3)
        axes.legend(fontsize="small")
    return figure
