"""The paper's cases on every plant: its Tables 1 and 2, the per-component settling
times of its figure captions, Case 3 over the hump, and the wheels' slip.

Every case runs with the finite-time (alpha = 0.75) and the asymptotic (alpha = 1)
controller in the Drake diagram: Cases 1 and 2 on every plant of :data:`REPORT_PLANTS`
(the planar model, the Gazebo-equivalent pipelines and the MultibodyPlant robot), the
other cases on their own plant. The runs whose figures move with the rounding run again
with e(0) perturbed (:mod:`fwmr_drake.studies.spread`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.bounds import lyapunov, settling_time_bound
from fwmr_drake.core.cases import (ASYMPTOTIC_ALPHA, CASES, FINITE_TIME_ALPHA,
                                   REALISABLE_SCALE, case_config)
from fwmr_drake.core.config import PLANTS, PlanarPlant, SimulationConfig
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.core.metrics import NEIGHBOURHOOD_SIZE, TrackingMetrics
from fwmr_drake.core.results import Result, RunRecord, over_a_hump
from fwmr_drake.core.validation import require_positive
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.drake.systems.gazebo import GazeboParameters
from fwmr_drake.studies.base import (Finding, Study, StudyResult, case_label, format_number,
                                     present, register)
from fwmr_drake.studies.plotting import BAND_FLOOR, settling_line
from fwmr_drake.studies.runs import SimulationChunk, chunk_configs
from fwmr_drake.studies.spread import (PERTURBATION, add_spread_argument, paired, perturbed,
                                       require_spread_runs, spread_note, spread_text)
from fwmr_drake.viz.hump_plots import comparison_figure, run_figures
from fwmr_drake.viz.tables import format_seconds, late_settling_text, markdown_table

# The plants Cases 1 and 2 run on, in the report's column order (those registered).
REPORT_PLANTS = ("planar", "gazebo", "gazebo-clipped", "gazebo-rebased", "multibody")
ALPHAS = (FINITE_TIME_ALPHA, ASYMPTOTIC_ALPHA)
# The runs that run again with e(0) perturbed, by (case, plant, alpha): the planar runs of
# the paper's cases (in the batch simulator, cheaply) and Case 1's asymptotic run on the
# multibody plant, whose z2 crosses 1e-6 at the end of the run.
SPREAD_RUNS = (*((case, "planar", alpha) for case in ("case1", "case2") for alpha in ALPHAS),
               ("case1", "multibody", ASYMPTOTIC_ALPHA))
BOUND_DIGITS = 5e-5        # the paper prints T to 4 decimals: half a unit of the last
SETTLING_TOLERANCE = 0.1   # "reproduces the paper's settling time" within 10%
LEAVES_THE_PATH = NEIGHBOURHOOD_SIZE   # [m] a multibody run "leaves the planar path"
COMPONENTS = {"eta": ("e(1) x", "e(2) y", "e(3) theta"),
              "z2": ("z2(1) u", "z2(2) v", "z2(3) omega")}

Key = tuple[str, str, float]   # (case, plant name, alpha)


@dataclass(frozen=True)
class CaseRun:
    """A task: one run in the Drake diagram, returning its full Result."""

    config: SimulationConfig

    def run(self):
        return simulate(self.config)

    def encode_result(self, result):
        return result.to_data()

    def decode_result(self, data):
        return Result.from_data(self.config, data)


@register("cases", help="the paper's cases with both controllers on every plant (its "
          "Tables 1 and 2, Case 3, the wheels' slip)", order=10,
          title="The paper's cases on every plant")
@dataclass(frozen=True)
class CasesStudy(Study):
    """Every case of ``cases`` with both controllers: the paper's cases (those with
    figures of the paper) on every plant of ``plants`` that is registered, the others
    on their own plant; ``duration`` [s] (``None``: each case's own). The runs of
    ``spread`` run again ``spread_runs`` times with e(0) perturbed."""

    cases: tuple[str, ...] = tuple(CASES)
    plants: tuple[str, ...] = REPORT_PLANTS
    duration: float | None = None
    spread: tuple[Key, ...] = SPREAD_RUNS
    spread_runs: int = 5

    uses = ("sampling",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "cases", tuple(self.cases))
        for case in self.cases:
            case_config(case)   # a known case, or ValueError
        object.__setattr__(self, "plants", tuple(self.plants))
        if self.duration is not None:
            require_positive("duration", self.duration)
        object.__setattr__(self, "spread", tuple((case, plant, float(alpha))
                                                 for case, plant, alpha in self.spread))
        object.__setattr__(self, "spread_runs", require_spread_runs(self.spread_runs))

    def configs(self) -> list[SimulationConfig]:
        """Every case with both controllers, each on its plants."""
        configs = []
        for case in self.cases:
            definition = CASES[case]
            plants = ([PLANTS[p] for p in self.plants if p in PLANTS]
                      if definition.paper is not None else [definition.plant])
            for plant in plants:
                for alpha in ALPHAS:
                    config = case_config(case, alpha=alpha, plant=plant)
                    if self.duration is not None:
                        config = config.with_changes(duration=self.duration)
                    configs.append(config)
        return configs

    def spread_configs(self) -> list[SimulationConfig]:
        """The perturbed runs: ``spread_runs`` of each run of ``spread``, in turn."""
        return [config for config in self.configs() if key_of(config) in self.spread
                for config in perturbed(config, self.spread_runs)]

    def tasks(self) -> list:
        """The runs in the Drake diagram, then the perturbed runs: the planar ones in
        chunks (the batch simulator), the others one per task."""
        spread = self.spread_configs()
        planar = [c for c in spread if isinstance(c.plant, PlanarPlant)]
        others = [c for c in spread if not isinstance(c.plant, PlanarPlant)]
        return ([CaseRun(config) for config in self.configs()] + chunk_configs(planar)
                + [SimulationChunk((config,)) for config in others])

    def assemble(self, results: list) -> CaseRuns:
        configs = self.configs()
        runs = {key_of(config): result for config, result in zip(configs, results)}
        summaries = {}
        for task, chunk in zip(self.tasks()[len(configs):], results[len(configs):]):
            summaries.update(zip(task.configs, chunk))
        spread = {}
        for config in self.spread_configs():
            spread.setdefault(key_of(config), []).append(summaries[config].metrics)
        return CaseRuns(self, runs, {key: tuple(values) for key, values in spread.items()})

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--duration", type=float,
                            help="simulated time of every run [s], > 0 (default: each "
                                 "case's)")
        add_spread_argument(parser, cls.spread_runs, "the planar runs of Cases 1 and 2 and "
                            "of Case 1's asymptotic run on the multibody plant")

    @classmethod
    def from_arguments(cls, args) -> CasesStudy:
        return cls(duration=args.duration, spread_runs=args.spread_runs)


def key_of(config: SimulationConfig) -> Key:
    return (config.case, config.plant.name, config.gains.alpha)


def _kind(alpha: float) -> str:
    return "ft" if alpha < 1.0 else "as"


@dataclass
class CaseRuns(StudyResult):
    """The :class:`~fwmr_drake.core.results.Result` of each run by (case, plant name,
    alpha), and the metrics of the perturbed runs of those the study perturbs."""

    study: CasesStudy
    runs: dict[Key, Result]
    spread: dict[Key, tuple[TrackingMetrics, ...]]

    def run(self, case: str, plant: str, alpha: float) -> Result | None:
        """The run of ``case`` on ``plant`` with ``alpha``, or None if it was not run."""
        return self.runs.get((case, plant, alpha))

    def values(self, key: Key, metric: Callable[[TrackingMetrics], object]) -> list:
        """``metric`` of the run ``key``, then of each of its perturbed runs."""
        return [metric(self.runs[key].metrics),
                *(metric(metrics) for metrics in self.spread.get(key, ()))]

    def cell(self, key: Key, metric: Callable[[TrackingMetrics], object],
             text: Callable[[object], str] = format_seconds) -> str:
        """``metric`` of the run ``key`` as ``text`` prints it, with its spread where
        the rounding moves it (:func:`~fwmr_drake.studies.spread.spread_text`); ``-``
        for a run the study did not make."""
        if key not in self.runs:
            return "-"
        return spread_text(self.values(key, metric), text)

    def paper_cases(self) -> list[str]:
        """The cases with the paper's figures that ran on the planar plant."""
        return [case for case in self.study.cases if CASES[case].paper is not None
                and (case, "planar", FINITE_TIME_ALPHA) in self.runs]

    def findings(self, sampling=None) -> list[Finding]:
        return present(bound_of_case1(self), bound_of_case2(self), settles_within_bound(self),
                       paper_settling_time(self), finite_time_is_faster(self),
                       z2_settles_under_sampling(self, sampling),
                       finite_time_needs_less_effort(self), gazebo_pipeline_settles(self),
                       planar_model_carries_over(self), only_case1_slips(self),
                       asymptotic_case1_is_not_realisable(self),
                       realisable_case1_grips_and_settles(self))

    def figures(self) -> Iterator[tuple[str, Figure]]:
        """The figures of each run on its case's own plant, each case's two laws in one
        figure, then each paper case's runs on every plant in one figure (drawn a run at
        a time)."""
        for (case, plant, alpha), result in self.runs.items():
            if plant == CASES[case].plant.name:
                for stem, figure in run_figures(result).items():
                    yield f"{case}_{_kind(alpha)}_{stem}", figure
        for case in self.study.cases:
            own = [self.run(case, CASES[case].plant.name, alpha) for alpha in ALPHAS]
            if None not in own:
                yield f"{case}_ft_vs_asymptotic", comparison_figure(*own)
        for case in self.paper_cases():
            for alpha in ALPHAS:
                comparison = {plant: result for (c, plant, a), result in self.runs.items()
                              if c == case and a == alpha}
                yield f"{case}_{_kind(alpha)}_plants", plant_comparison_figure(
                    comparison, f"{CASES[case].title}, alpha = {alpha:g}, on each plant")

    def section(self, figure_paths: dict[str, str], sampling=None) -> list[str]:
        lines = []
        for case in self.paper_cases():
            number = "1" if case == "case1" else "2"
            lines += [f"## {CASES[case].title}: the paper's Table {number}", ""]
            lines += self._case_table(case, sampling) + [""]
            first, last = CASES[case].paper.component_figures
            lines += ["Per-component settling times (|.| <= 1e-6) of the paper's figure "
                      f"captions (its Figs. {first} to {last}), beside ours:", ""]
            lines += self._component_table(case) + [""]
            comparison = f"{case}_ft_vs_asymptotic"
            if comparison in figure_paths:
                lines += [f"Finite time against asymptotic on the {CASES[case].plant.name} "
                          f"plant, ||e|| and ||z2|| with the bound T dashed (the paper's Figs. "
                          f"{first} to {last} overlay the two laws a component at a time):",
                          "", f"![{comparison}]({figure_paths[comparison]})", ""]
            for kind in ("ft", "as"):
                for stem in ("plants", "pose_errors", "velocity_errors", "control",
                             "xy_path"):
                    key = f"{case}_{kind}_{stem}"
                    if key in figure_paths:
                        label = f"{case} {kind} on each plant" if stem == "plants" else key
                        lines.append(f"![{label}]({figure_paths[key]})")
            lines.append("")
        if self.spread:
            note = spread_note(self.study.spread_runs, "the sampled law's limit cycle makes "
                               "them move with the rounding (perturbed: " + ", ".join(
                                   f"{case} on {plant} at alpha = {alpha:g}"
                                   for case, plant, alpha in self.spread) + ")")
            lines += [note.strip(), ""]
        lines += self._case3_lines(figure_paths)
        lines += self._slip_lines()
        return lines

    def _case_table(self, case: str, sampling) -> list[str]:
        """Table 1 or 2: every number of the paper beside ours on each plant, with a line
        on each difference."""
        paper = CASES[case].paper
        plants = [p for p in self.study.plants if (case, p, FINITE_TIME_ALPHA) in self.runs]
        ft = {p: (case, p, FINITE_TIME_ALPHA) for p in plants}
        asym = {p: (case, p, ASYMPTOTIC_ALPHA) for p in plants}
        planar_ft, planar_as = ft["planar"], asym["planar"]
        m_ft, m_as = self.runs[planar_ft].metrics, self.runs[planar_as].metrics
        gz = self.runs.get(ft.get("gazebo"))
        config = self.runs[planar_ft].config
        rows = []

        def row(label, paper_value, metric, keys, text=format_seconds, why=""):
            rows.append([label, paper_value, *(self.cell(keys[p], metric, text)
                                               for p in plants), why])

        row("bound T", f"{paper.bound_T:.4f} s", lambda m: m.bound_T, ft,
            lambda v: format_seconds(v, 4), why_bound(m_ft.bound_T, config, paper))
        gz_note = (f"; on the Gazebo pipeline e chatters at {gz.metrics.steady_band_eta:.0e} "
                   f"(velocity P loop lag m/k_xy = {gazebo_lag(gz):.2f} s, "
                   f"{1.0 / GazeboParameters().odometry_period:g} Hz odometry)" if gz else "")
        band_format = "{:.0e}" if m_ft.settling_time_eta is not None else "{:.1e}"
        row("FT settling e (1e-6)", f"{paper.settling_time_eta:.2f} s",
            lambda m: m.settling_time_eta, ft,
            why=why_finite_settling_e(m_ft, config, self.cell(
                planar_ft, lambda m: m.steady_band_eta, band_format.format)) + gz_note)
        fine = ("" if sampling is None else
                f"; in {case_label(sampling.study.case)} z2 reaches 1e-6 only with: "
                f"{sampling.fine_periods_text()}")
        row("FT settling z2 (1e-6)", f"{paper.settling_time_z2:.2f} s",
            lambda m: m.settling_time_z2, ft,
            why=why_finite_settling_z2(self.cell(planar_ft, lambda m: m.steady_band_z2,
                                                 "{:.1e}".format)) + fine)
        for i in range(3):
            ratio = self.cell(planar_ft, lambda m: m.tv_tau_bar[i] / paper.tv_tau_bar[i],
                              "{:.2f}x".format)
            lag = ("-" if "gazebo" not in ft else spread_text(paired(
                lambda slow, ideal: slow / ideal,
                self.values(ft["gazebo"], lambda m: m.tv_tau_bar[i]),
                self.values(planar_ft, lambda m: m.tv_tau_bar[i])), "{:.1f}x".format))
            row(f"FT TV tau_bar({i + 1})", f"{paper.tv_tau_bar[i]:.2f}",
                lambda m: m.tv_tau_bar[i], ft, "{:.2f}".format,
                why_finite_tv(ratio, config) + f"; the plants that lag (gazebo) need {lag} "
                "more effort")
        row("AS settling e (1e-6)", f"{paper.asymptotic_settling_time_eta:.2f} s",
            lambda m: m.settling_time_eta, asym, why=why_asymptotic_settling_e(m_as, paper))
        row("AS settling z2 (1e-6)", f"{paper.asymptotic_settling_time_z2:.2f} s",
            lambda m: m.settling_time_z2, asym, why=why_asymptotic_settling_z2(m_as))
        for i in range(3):
            ft_over_as = spread_text(paired(lambda a, b: a / b,
                                            self.values(planar_ft, lambda m: m.tv_tau_bar[i]),
                                            self.values(planar_as, lambda m: m.tv_tau_bar[i])),
                                     "{:.2f}".format)
            row(f"AS TV tau_bar({i + 1})", f"{paper.asymptotic_tv_tau_bar[i]:.2f}",
                lambda m: m.tv_tau_bar[i], asym, "{:.2f}".format,
                why_asymptotic_tv(m_as, paper, i, ft_over_as))
        return markdown_table(["quantity", "paper (Gazebo)", *plants, "why ours differs"],
                              rows)

    def _component_table(self, case: str) -> list[str]:
        """The per-component settling times of the paper's figure captions beside ours."""
        paper = CASES[case].paper
        rows = []
        shown = ("planar", "gazebo", "multibody")
        for signal, labels in COMPONENTS.items():
            name = f"settling_time_{signal}_components"
            for i, label in enumerate(labels):
                cells = [label, f"{getattr(paper, name)[i]:g} s"]
                cells += [self.cell((case, plant, FINITE_TIME_ALPHA),
                                    lambda m: getattr(m, name)[i]) for plant in shown]
                cells.append(f"{getattr(paper, f'asymptotic_{name}')[i]:g} s")
                cells += [self.cell((case, plant, ASYMPTOTIC_ALPHA),
                                    lambda m: getattr(m, name)[i]) for plant in shown]
                rows.append(cells)
        return markdown_table(["component", "paper FT", *(f"{p} FT" for p in shown),
                               "paper AS", *(f"{p} AS" for p in shown)], rows)

    def _case3_lines(self, figure_paths: dict[str, str]) -> list[str]:
        keys = [k for k in self.runs if over_a_hump(self.runs[k].config)]
        if not keys:
            return ["## Case 3", "", "Not run: this report ran no case over a hump.", ""]
        lines = []
        for case in dict.fromkeys(k[0] for k in keys):
            lines += [f"## {CASES[case].title}", "",
                      "The paper shows Case 3 only in figures (the XZ path over the hump, "
                      "its Fig. 28, and the control effort rising on it, its Fig. 29); it "
                      "prints no numbers. Ours:", ""]
            rows, late = [], []
            for alpha in ALPHAS:
                result = self.runs.get((case, CASES[case].plant.name, alpha))
                if result is None:
                    continue
                record = RunRecord.of(result)
                late.append(late_settling_text(record, f"alpha = {alpha:g}"))
                metrics, hump = record.metrics, record.hump
                rows.append([f"{alpha:g}", format_seconds(metrics.settling_time_eta),
                             ", ".join(format_number(v) for v in hump.peak_abs_eta_error_hump),
                             format_number(hump.rms_position_error),
                             format_number(hump.max_chassis_rise),
                             format_number(hump.estimated_disturbance_peak),
                             format_number(metrics.max_abs_wheel_torque),
                             format_number(metrics.upsilon)])
            lines += markdown_table(["alpha", "settling e", "peak |e| from the hump on",
                                     "RMS position error [m]", "max chassis rise [m]",
                                     "peak estimated ||tau_bar_d|| [m/s^2 and rad/s^2 "
                                     "in one norm]", "max |wheel torque| [N m]",
                                     "Upsilon(0.1, 0.1), eq. (29)"],
                                    rows) + [""]
            lines += [text for text in late if text is not None] + [""]
            lines += [f"![{k}]({v})" for k, v in figure_paths.items()
                      if k.startswith(case)] + [""]
        return lines

    def slip_runs(self) -> list[tuple[Key, Result]]:
        """The runs that log their wheels' slip (the multibody ones)."""
        return [(key, result) for key, result in self.runs.items() if result.slip is not None]

    def _slip_lines(self) -> list[str]:
        slip_runs = self.slip_runs()
        if not slip_runs:
            return []
        threshold = slip_runs[0][1].slip.slip_speed_threshold
        rows = [[case, plant, f"{alpha:g}", result.config.motor,
                 format_number(result.slip.max_slip_speed),
                 format_number(result.slip.max_slip_speed_across),
                 format_number(result.slip.max_slip_speed_free),
                 f"{result.slip.slip_fraction:.1%}", format_number(result.slip.last_slip_time)]
                for (case, plant, alpha), result in slip_runs]
        return (["## Wheel slip on the MultibodyPlant", "",
                 "Each wheel's contact sliding velocity, across its contact roller and along "
                 "the roller's free direction (fwmr_drake.drake.multibody.slip); a wheel slips "
                 f"when it slides faster than {threshold:g} m/s.", ""]
                + markdown_table(["case", "plant", "alpha", "motors", "max slip [m/s]",
                                  "max across [m/s]", "max free [m/s]", "slip fraction",
                                  "last slip [s]"], rows) + [""])

    def record(self) -> dict:
        def entry(key, **fields):
            case, plant, alpha = key
            return {"case": case, "plant": plant, "alpha": alpha, **fields}

        return {"runs": [entry(key, metrics=result.metrics, slip=result.slip,
                               wall_time=result.wall_time)
                         for key, result in self.runs.items()],
                "perturbation": PERTURBATION,
                "spread": [entry(key, metrics=list(metrics))
                           for key, metrics in self.spread.items()]}


def plant_comparison_figure(results: dict[str, Result], title: str) -> Figure:
    """||e|| and ||z2|| against time for the same run on several plants."""
    figure = Figure(figsize=(11, 4.5), layout="constrained")
    panels = figure.subplots(1, 2, sharey=True)
    for name, result in results.items():
        panels[0].semilogy(result.t, np.maximum(np.linalg.norm(result.e, axis=1),
                                                BAND_FLOOR), label=name)
        panels[1].semilogy(result.t, np.maximum(np.linalg.norm(result.z2, axis=1),
                                                BAND_FLOOR), label=name)
    for axes, name in zip(panels, ("||e||", "||z2||")):
        settling_line(axes)
        axes.set_xlabel("t [s]")
        axes.set_title(name)
        axes.set_ylim(1e-12, None)
        axes.grid(True, which="both", alpha=0.3)
    panels[0].legend(fontsize="small")
    figure.suptitle(title)
    return figure


# ------------------------------------------------------- why ours differs from the paper
# The explanations of report.md's Tables 1 and 2, shared with summary.md: each takes
# our metrics and the cells as the caller prints them (with their spread, or not).


def why_bound(bound_T: float, config: SimulationConfig, paper) -> str:
    """Why our bound T is (or is not) the paper's printed one."""
    if abs(bound_T - paper.bound_T) < BOUND_DIGITS:
        return ("same eq. (27) with the inferred gains K = diag(2, 2, 1): equal to the "
                "printed digits")
    ours, theirs = v0(config), v0_for_bound(paper.bound_T, config.gains)
    return (f"the printed initial errors give V0 = {ours:.4f}; the paper's T needs "
            f"V0 = {theirs:.4f} ({ours - theirs:+.4f}), e.g. z2(0) = (-1, 1, 1)")


def why_finite_settling_e(metrics: TrackingMetrics, config: SimulationConfig,
                          band: str) -> str:
    """Why the finite-time e settles when it does, its final band printed as ``band``."""
    if metrics.settling_time_eta is not None:
        return f"ideal model under the {config.period:g} s hold, e's final band {band}"
    return (f"under the {config.period:g} s hold e keeps a band of {band} (the held torque "
            "lags the moving reference)")


def why_finite_settling_z2(band: str) -> str:
    """Why the finite-time z2 stays outside 1e-6, its final band printed as ``band``."""
    return f"the sampled non-Lipschitz law leaves z2 in a {band} limit cycle"


def why_finite_tv(ratio: str, config: SimulationConfig) -> str:
    """Why our finite-time TV differs from the paper's, ``ratio`` ours over theirs."""
    return f"sum of |d tau_bar| over our {config.period:g} s samples is {ratio} the paper's"


def why_asymptotic_settling_e(metrics: TrackingMetrics, paper) -> str:
    if metrics.settling_time_eta:
        return ("linear law: exponential decay at the slowest closed-loop rate; "
                f"{metrics.settling_time_eta / paper.asymptotic_settling_time_eta:.2f}x "
                "the paper's")
    return ("linear law: exponential decay at the slowest closed-loop rate; the held "
            f"torque leaves a {metrics.steady_band_eta:.0e} band")


def why_asymptotic_settling_z2(metrics: TrackingMetrics) -> str:
    if metrics.settling_time_z2:
        return "as for e: the linear law has no sampling limit cycle"
    return f"the moving reference leaves z2 at {metrics.steady_band_z2:.0e} under the hold"


def why_asymptotic_tv(metrics: TrackingMetrics, paper, i: int, ft_over_as: str) -> str:
    """Why our asymptotic TV of component ``i`` differs, ``ft_over_as`` our ratio of the
    two laws' TV."""
    return (f"{metrics.tv_tau_bar[i] / paper.asymptotic_tv_tau_bar[i]:.2f}x the paper's; "
            f"FT/AS ratio ours {ft_over_as}, paper "
            f"{paper.tv_tau_bar[i] / paper.asymptotic_tv_tau_bar[i]:.2f}")


# --------------------------------------------------------------------------- findings


def v0(config) -> float:
    """V0 = (|e(0)|^2 + |z2(0)|^2) / 2 of a run."""
    return float(lyapunov(config.initial_error, config.initial_z2))


def v0_for_bound(bound: float, gains: ControlGains) -> float:
    """The V0 that gives the time bound ``bound`` (the inverse of eq. (27)): T grows as
    V0^(1 - beta), so V0 = (T / T(V0 = 1))^(1 / (1 - beta))."""
    beta = 0.5 * (1.0 + gains.alpha)
    return (bound / settling_time_bound(1.0, gains)) ** (1.0 / (1.0 - beta))


def gazebo_lag(run: Result) -> float:
    """The time constant m / k_xy [s] of the Gazebo plugin's velocity P loop."""
    return run.config.robot.mass / GazeboParameters.of(run.config.plant).velocity_gain_xy


def _ratio(numerator, denominator) -> str:
    if numerator is None or denominator is None or not denominator:
        return "-"
    return f"{numerator / denominator:.1f}x"


def bound_of_case1(runs: CaseRuns) -> Finding | None:
    run = runs.run("case1", "planar", FINITE_TIME_ALPHA)
    if run is None:
        return None
    paper = CASES["case1"].paper
    ours = run.metrics.bound_T
    return Finding(f"Case 1's guaranteed bound T is the paper's {paper.bound_T:.4f} s",
                   abs(ours - paper.bound_T) < BOUND_DIGITS,
                   f"Ours is {ours:.4f} s with alpha = {run.config.gains.alpha:g} and "
                   "K_eta = K_z = diag(2, 2, 1).", headline=True)


def bound_of_case2(runs: CaseRuns) -> Finding | None:
    run = runs.run("case2", "planar", FINITE_TIME_ALPHA)
    if run is None:
        return None
    paper = CASES["case2"].paper
    ours = run.metrics.bound_T
    needed = v0_for_bound(paper.bound_T, run.config.gains)
    return Finding(f"Case 2's printed initial errors give the printed bound "
                   f"{paper.bound_T:.4f} s", abs(ours - paper.bound_T) < BOUND_DIGITS,
                   f"They give {ours:.4f} s: V0 = {v0(run.config):.4f}, where the printed "
                   f"bound needs V0 = {needed:.4f} (a squared norm "
                   f"{2 * (v0(run.config) - needed):+.3f} off).", headline=True)


def settles_within_bound(runs: CaseRuns) -> Finding | None:
    run = runs.run("case1", "planar", FINITE_TIME_ALPHA)
    if run is None:
        return None
    m = run.metrics
    return Finding("In Case 1 the finite-time e settles (1e-6) within the bound T",
                   m.settling_time_eta is not None and m.settling_time_eta <= m.bound_T,
                   f"It settles at {format_seconds(m.settling_time_eta)} against "
                   f"T = {format_seconds(m.bound_T)} ({run.config.period:g} s sampled "
                   "control).", headline=True)


def paper_settling_time(runs: CaseRuns) -> Finding | None:
    run = runs.run("case1", "planar", FINITE_TIME_ALPHA)
    if run is None:
        return None
    paper = CASES["case1"].paper.settling_time_eta
    ours = run.metrics.settling_time_eta
    holds = ours is not None and abs(ours - paper) <= SETTLING_TOLERANCE * paper
    difference = "" if ours is None else f" ({(ours - paper) / paper:+.1%})"
    return Finding(f"Case 1's finite-time settling of e reproduces the paper's {paper} s "
                   f"within {SETTLING_TOLERANCE:.0%}", holds,
                   f"Ours is {format_seconds(ours)}{difference}.", headline=True)


def finite_time_is_faster(runs: CaseRuns) -> Finding | None:
    finite = runs.run("case1", "planar", FINITE_TIME_ALPHA)
    slow = runs.run("case1", "planar", ASYMPTOTIC_ALPHA)
    if finite is None or slow is None:
        return None
    ft, asym = finite.metrics.settling_time_eta, slow.metrics.settling_time_eta
    paper = CASES["case1"].paper
    return Finding("In Case 1 the finite-time law settles e faster than the asymptotic "
                   "one", ft is not None and (asym is None or ft < asym),
                   f"{format_seconds(ft)} against {format_seconds(asym)}: a speed-up of "
                   f"{_ratio(asym, ft)} (paper {paper.settling_time_eta} s against "
                   f"{paper.asymptotic_settling_time_eta} s, "
                   f"{_ratio(paper.asymptotic_settling_time_eta, paper.settling_time_eta)}).",
                   headline=True)


def z2_settles_under_sampling(runs: CaseRuns, sampling=None) -> Finding | None:
    keys = [(case, "planar", FINITE_TIME_ALPHA) for case in ("case1", "case2")]
    if any(key not in runs.runs for key in keys):
        return None
    bands = ", ".join(
        f"{key[0]} {runs.cell(key, lambda m: m.settling_time_z2)} (final band "
        f"{runs.cell(key, lambda m: m.steady_band_z2, '{:.1e}'.format)})" for key in keys)
    evidence = f"Finite-time z2 settling: {bands}."
    if sampling is not None:
        evidence += (f" At alpha = {FINITE_TIME_ALPHA:g} z2 ends within 1e-6 only with: "
                     f"{sampling.fine_periods_text()} (sampling study).")
    period = runs.runs[keys[0]].config.period
    return Finding(f"z2 reaches the paper's 1e-6 under the {period:g} s sampled controller, "
                   "in Cases 1 and 2",
                   all(runs.runs[key].metrics.settling_time_z2 is not None for key in keys),
                   evidence, headline=True)


def finite_time_needs_less_effort(runs: CaseRuns) -> Finding | None:
    pairs, texts = [], []
    for case in ("case1", "case2"):
        finite, slow = ((case, "planar", alpha) for alpha in ALPHAS)
        if finite not in runs.runs or slow not in runs.runs:
            return None
        paper = CASES[case].paper
        pairs.append((sum(runs.runs[finite].metrics.tv_tau_bar),
                      sum(runs.runs[slow].metrics.tv_tau_bar)))
        ours, theirs = (runs.cell(key, lambda m: sum(m.tv_tau_bar), "{:.1f}".format)
                        for key in (finite, slow))
        texts.append(f"{case} ours {ours} against {theirs}"
                     f" (paper {sum(paper.tv_tau_bar):.1f} against "
                     f"{sum(paper.asymptotic_tv_tau_bar):.1f})")
    return Finding("The finite-time law needs less control effort (TV of tau_bar, summed) "
                   "than the asymptotic one, in Cases 1 and 2",
                   all(ft < asym for ft, asym in pairs), "; ".join(texts) + ".",
                   headline=True)


def gazebo_pipeline_settles(runs: CaseRuns) -> Finding | None:
    finite = runs.run("case1", "gazebo", FINITE_TIME_ALPHA)
    slow = runs.run("case1", "gazebo", ASYMPTOTIC_ALPHA)
    if finite is None or slow is None:
        return None
    evidence = (f"Finite time: {format_seconds(finite.metrics.settling_time_eta)} (final "
                f"band {finite.metrics.steady_band_eta:.0e}); asymptotic: "
                f"{format_seconds(slow.metrics.settling_time_eta)}.")
    rebased = runs.run("case1", "gazebo-rebased", ASYMPTOTIC_ALPHA)
    if rebased is not None:
        evidence += (" Re-basing the Euler step on the measured velocity "
                     f"(`gazebo-rebased`) ends {np.linalg.norm(rebased.e[-1]):.2f} m off "
                     "(asymptotic law).")
    return Finding("On the Gazebo-equivalent pipeline (the paper's set-up) Case 1's "
                   "finite-time e reaches 1e-6",
                   finite.metrics.settling_time_eta is not None, evidence, headline=True)


def planar_model_carries_over(runs: CaseRuns) -> Finding | None:
    planar = runs.run("case1", "planar", FINITE_TIME_ALPHA)
    multibody = runs.run("case1", "multibody", FINITE_TIME_ALPHA)
    if planar is None or multibody is None:
        return None
    ours, reference = (run.metrics.settling_time_eta for run in (multibody, planar))
    holds = (ours is not None and reference is not None
             and abs(ours - reference) <= SETTLING_TOLERANCE * reference)
    return Finding("The planar model and its cancellation carry over to the MultibodyPlant "
                   f"robot: Case 1's finite-time e settles within {SETTLING_TOLERANCE:.0%} "
                   "of the planar time", holds,
                   f"Multibody {format_seconds(ours)}, planar {format_seconds(reference)}.",
                   headline=True)


def _slipping(result: Result) -> bool:
    return result.slip.slip_fraction > 0.0


def only_case1_slips(runs: CaseRuns) -> Finding | None:
    """Of the multibody runs, those of Case 1 slip and no other does."""
    slip_runs = runs.slip_runs()
    if not slip_runs:
        return None
    threshold = slip_runs[0][1].slip.slip_speed_threshold
    slipping = [f"{case} alpha = {alpha:g} (max {result.slip.max_slip_speed:.2g} m/s, "
                f"{result.slip.slip_fraction:.1%} of the run, last at "
                f"{result.slip.last_slip_time:.2f} s)"
                for (case, _, alpha), result in slip_runs if _slipping(result)]
    gripping = [f"{case} alpha = {alpha:g}" for (case, _, alpha), result in slip_runs
                if not _slipping(result)]
    cases = {case for (case, _, _), result in slip_runs if _slipping(result)}
    return Finding("On the MultibodyPlant Case 1, whose e(0) asks for more than the wheels' "
                   f"grip, slips and no other case does (a wheel slides faster than "
                   f"{threshold:g} m/s)", cases == {"case1"},
                   "Slipping: " + ("; ".join(slipping) if slipping else "none")
                   + ". Without slip: " + (", ".join(gripping) if gripping else "none") + ".",
                   headline=True)


def asymptotic_case1_is_not_realisable(runs: CaseRuns) -> Finding | None:
    asymptotic = runs.run("case1", "multibody", ASYMPTOTIC_ALPHA)
    planar = runs.run("case1", "planar", ASYMPTOTIC_ALPHA)
    finite = runs.run("case1", "planar", FINITE_TIME_ALPHA)
    if asymptotic is None or planar is None or finite is None:
        return None
    gap = np.max(np.linalg.norm(asymptotic.e[:, :2] - planar.e[:, :2], axis=1))
    yaw = np.max(np.abs(asymptotic.e[:, 2] - planar.e[:, 2]))
    return Finding(
        "Case 1 with alpha = 1 is not realisable on the robot: on the MultibodyPlant "
        f"(mu = 1.5) its wheels slip and the run leaves the planar path by more than "
        f"{LEAVES_THE_PATH:g} m", _slipping(asymptotic) and gap > LEAVES_THE_PATH,
        f"It starts at {np.linalg.norm(planar.nu[0, :2]):.1f} m/s and asks for "
        f"{planar.metrics.max_abs_wheel_torque:.2f} N m per wheel; on the MultibodyPlant "
        f"its wheels slip ({asymptotic.slip.slip_fraction:.1%} of the run) and it leaves "
        f"the planar path by up to {gap:.2f} m and {yaw:.2f} rad; the finite-time run "
        f"({np.linalg.norm(finite.nu[0, :2]):.1f} m/s) slips only at its start.",
        headline=True)


def realisable_case1_grips_and_settles(runs: CaseRuns) -> Finding | None:
    realisable = [runs.run("case1-realisable", "multibody", alpha) for alpha in ALPHAS]
    if any(r is None for r in realisable):
        return None
    ft, asym = realisable
    settles = (ft.metrics.settling_time_eta is not None
               and ft.metrics.settling_time_eta <= ft.metrics.bound_T)
    return Finding(
        f"The realisable Case 1 (Case 1's e(0) scaled by {REALISABLE_SCALE:g}, from rest, "
        "limited motors, MultibodyPlant) does not slip, and its finite-time e settles "
        "(1e-6) within the bound T", not (_slipping(ft) or _slipping(asym)) and settles,
        f"Max slip {max(ft.slip.max_slip_speed, asym.slip.max_slip_speed):.1e} m/s; e "
        f"settles at {format_seconds(ft.metrics.settling_time_eta)} (finite time, bound "
        f"{ft.metrics.bound_T:.2f} s) and {format_seconds(asym.metrics.settling_time_eta)} "
        f"(asymptotic), peak wheel torque {ft.metrics.max_abs_wheel_torque:.2f} and "
        f"{asym.metrics.max_abs_wheel_torque:.2f} N m.", headline=True)
