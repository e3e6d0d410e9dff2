"""``python run.py paper``: every case on every plant, every study, and
``results/report.md`` with its PNGs, the paper's numbers beside ours.

The runner, :func:`reproduce`, returns a typed :class:`Reproduction`; the renderer,
:func:`render_report`, turns it into Markdown, with the findings of
:mod:`fwmr_drake.studies.findings` computed from it and every table from
:func:`fwmr_drake.viz.tables.markdown_table`.

Every run goes through an :class:`~fwmr_drake.app.execution.Execution`, so the
report runs in parallel, on a Dask cluster if asked, and reuses cached runs. The case
runs use the Drake diagram (:func:`fwmr_drake.drake.diagrams.simulate`); the studies use the
batch simulator, which matches it (``tests/test_batch.py``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fwmr_drake.app.execution import Execution
from fwmr_drake.app.files import RunFolder, write_text_atomic
from fwmr_drake.app.outputs import run_figures, save_figure, write_json
from fwmr_drake.core.cases import (ASYMPTOTIC_ALPHA, CASES, FINITE_TIME_ALPHA,
                                   REALISABLE_SCALE, case_config)
from fwmr_drake.core.config import DEFAULT_PERIOD, PLANTS, SimulationConfig
from fwmr_drake.core.results import Result, RunRecord
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.drake.systems.gazebo import GazeboParameters
from fwmr_drake.studies import findings
from fwmr_drake.studies.base import (OBSERVER_TV_ALLOWANCE, THRESHOLDS, AlphaStudy,
                                     DiscretizationStudy, DisturbanceStudy, GainStudy,
                                     MismatchStudy, ObserverNoiseStudy, RealWheelStudy,
                                     RollerStudy, SamplingStudy, run_study)
from fwmr_drake.studies.findings import (PAPER_RECOMMENDED_ALPHA, Finding, fine_periods,
                                         periods_text, v0, v0_for_bound)
from fwmr_drake.viz.tables import format_seconds as _s, markdown_table as _table

# The plants Cases 1 and 2 run on, in the report's column order (those registered).
REPORT_PLANTS = ("planar", "gazebo", "gazebo-clipped", "gazebo-rebased", "multibody")
ALPHAS = (FINITE_TIME_ALPHA, ASYMPTOTIC_ALPHA)

# The per-component settling times (|.| <= 1e-6) in the captions of the paper's figures
# fig:POE_stab ... fig:VE_stabc3: (finite time, asymptotic), each (x, y, theta) or (u, v, w).
PAPER_FIGURE_SETTLING = {
    "case1": {"e": ((4.35, 4.24, 4.12), (10.2, 10.1, 9.8)),
              "z2": ((4.56, 4.6, 4.37), (12.8, 12.65, 12.4))},
    "case2": {"e": ((4.42, 4.56, 4.17), (14.45, 14.84, 14.2)),
              "z2": ((4.85, 4.73, 4.15), (13.24, 12.85, 11.54))},
}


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


def report_studies() -> dict:
    """The studies of the report, at their default sizes."""
    return {"gains": GainStudy(), "alpha": AlphaStudy(), "disturbance": DisturbanceStudy(),
            "disturbance_common": DisturbanceStudy(bound_alpha=1.0),
            "disturbance_observer": DisturbanceStudy(observer="dob"),
            "mismatch": MismatchStudy(), "sampling": SamplingStudy(),
            "discretization": DiscretizationStudy(),
            "observer_noise": ObserverNoiseStudy()}


def case_configs() -> list:
    """Every case with both controllers, Cases 1 and 2 on every registered plant of
    :data:`REPORT_PLANTS` and the other cases on their own plant."""
    configs = []
    for case, definition in CASES.items():
        plants = ([PLANTS[p] for p in REPORT_PLANTS if p in PLANTS]
                  if definition.paper is not None else [definition.plant])
        configs += [case_config(case, alpha=alpha, plant=plant)
                    for plant in plants for alpha in ALPHAS]
    return configs


@dataclass
class Reproduction:
    """Everything ``run.py paper`` computes, typed: the case runs, the studies and how
    long they took.

    Attributes:
        runs: the :class:`~fwmr_drake.core.results.Result` of each case run by
            (case, plant name, alpha).
        studies: each study's result by name (:func:`report_studies`).
        case_seconds: the wall time of the case runs [s].
        study_seconds: the wall time of each study [s].
        total_seconds: the whole reproduction's wall time [s].
    """

    runs: dict
    studies: dict
    case_seconds: float
    study_seconds: dict
    total_seconds: float

    def run(self, case: str, plant: str, alpha: float) -> Result | None:
        """The run of ``case`` on ``plant`` with ``alpha``, or None if it was not run."""
        return self.runs.get((case, plant, alpha))


def reproduce(execution: Execution | None = None, rollers: bool = False) -> Reproduction:
    """The runner: every case run of :func:`case_configs` and every study of
    :func:`report_studies` (with ``rollers`` also the explicit-roller studies,
    :class:`RollerStudy` and :class:`RealWheelStudy`, minutes of MultibodyPlant runs),
    through ``execution``."""
    execution = execution or Execution()
    start = time.perf_counter()
    configs = case_configs()
    runs = dict(zip(((c.case, c.plant.name, c.gains.alpha) for c in configs),
                    execution.map([CaseRun(c) for c in configs], "cases")))
    case_seconds = time.perf_counter() - start
    studies, study_seconds = {}, {}
    chosen = report_studies()
    if rollers:
        chosen.setdefault("rollers", RollerStudy())
        chosen.setdefault("real_wheels", RealWheelStudy())
    for name, study in chosen.items():
        began = time.perf_counter()
        studies[name] = run_study(study, execution)
        study_seconds[name] = time.perf_counter() - began
    return Reproduction(runs, studies, case_seconds, study_seconds,
                        time.perf_counter() - start)


def write_report(out: Path = Path("results"), execution: Execution | None = None,
                 rollers: bool = False) -> Path:
    """Run everything (:func:`reproduce`) and write ``out/report.md``,
    ``out/report/*.png`` and ``out/report/studies.json``."""
    reproduction = reproduce(execution, rollers)
    figures_dir = out / "report"
    figures = _write_figures(reproduction, figures_dir)
    write_json({name: result.record() for name, result in reproduction.studies.items()},
               figures_dir / "studies.json")
    path = out / "report.md"
    write_text_atomic(path, "\n".join(render_report(reproduction, figures)) + "\n")
    return path


def write_study(name: str, study, out: Path, execution: Execution) -> Path:
    """Run one study and write its JSON and figures under ``out/studies/<name>``."""
    folder = RunFolder(out / "studies" / name)   # checked before the study runs
    with folder:
        result = run_study(study, execution)
        write_json(result.record(), folder.path(f"{name}.json"))
        for stem, figure in _study_figures(name, result).items():
            save_figure(figure, folder.path(f"{stem}.png"))
    return folder.directory


# --------------------------------------------------------------------------- figures


def _study_figures(name: str, result) -> dict:
    from fwmr_drake.studies import figures as plots
    if name == "gains":
        return {"gain_surface": plots.gain_surface_figure(result),
                "gain_tradeoff": plots.tradeoff_figure(result)}
    if name == "alpha":
        return plots.alpha_figures(result)
    if name.startswith("disturbance"):
        return {name: plots.disturbance_figure(result)}
    if name == "mismatch":
        return {"mismatch": plots.mismatch_figure(result)}
    if name == "rollers":
        return {"roller_bands": plots.roller_band_figure(result)}
    if name == "real_wheels":
        return {"real_wheels": plots.real_wheel_figure(result)}
    if name == "observer_noise":
        return {"observer_noise": plots.observer_noise_figure(result)}
    if name == "discretization":
        return {"discretization_bands": plots.discretization_band_figure(result),
                "discretization_tv": plots.discretization_tv_figure(result)}
    return {"sampling": plots.sampling_figure(result)}


def _write_figures(reproduction: Reproduction, directory: Path) -> dict:
    """Save every figure under ``directory``; return the file names by key."""
    runs, studies = reproduction.runs, reproduction.studies
    directory.mkdir(parents=True, exist_ok=True)
    from fwmr_drake.studies.figures import plant_comparison_figure

    figures = {}

    def save(key, figure):
        figures[key] = f"report/{key}.png"
        save_figure(figure, directory / f"{key}.png", dpi=100)

    for (case, plant, alpha), result in runs.items():
        kind = "ft" if alpha < 1.0 else "as"
        if plant == CASES[case].plant.name:
            for stem, figure in run_figures(result).items():
                save(f"{case}_{kind}_{stem}", figure)
    for case, definition in CASES.items():
        if definition.paper is None:
            continue
        for alpha in ALPHAS:
            kind = "ft" if alpha < 1.0 else "as"
            comparison = {plant: result for (c, plant, a), result in runs.items()
                          if c == case and a == alpha}
            save(f"{case}_{kind}_plants", plant_comparison_figure(
                comparison, f"{definition.title}, alpha = {alpha:g}, on each plant"))
    for name, result in studies.items():
        for stem, figure in _study_figures(name, result).items():
            save(stem, figure)
    return figures


# --------------------------------------------------------------------------- text


def _g(value, digits=3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}g}"


def _case_table(case: str, runs: dict, sampling) -> list[str]:
    """Table 1 or 2: every number of the paper beside ours on each plant, with a line
    on each difference."""
    paper = CASES[case].paper
    plants = [p for p in REPORT_PLANTS if (case, p, FINITE_TIME_ALPHA) in runs]
    ft = {p: runs[(case, p, FINITE_TIME_ALPHA)] for p in plants}
    asym = {p: runs[(case, p, ASYMPTOTIC_ALPHA)] for p in plants}
    planar_ft, planar_as = ft["planar"], asym["planar"]
    m_ft, m_as = planar_ft.metrics, planar_as.metrics
    gz = ft.get("gazebo")
    config = planar_ft.config
    v0_ours = v0(config)
    v0_paper = v0_for_bound(paper.bound_T, config.gains)
    rows = []

    def row(label, paper_value, values, why):
        rows.append([label, paper_value, *values, why])

    if abs(m_ft.bound_T - paper.bound_T) < findings.BOUND_DIGITS:
        why_T = "same eq. (time) with the inferred gains K = diag(2, 2, 1): equal to the printed digits"
    else:
        why_T = (f"the printed initial errors give V0 = {v0_ours:.4f}; the paper's T needs "
                 f"V0 = {v0_paper:.4f} ({v0_ours - v0_paper:+.4f}), e.g. z2(0) = (-1, 1, 1)")
    row("bound T", f"{paper.bound_T:.4f} s", [_s(ft[p].metrics.bound_T, 4) for p in plants],
        why_T)
    gz_note = (f"; on the Gazebo pipeline e chatters at {gz.metrics.steady_band_eta:.0e} "
               f"(velocity P loop lag m/k_xy = {_gazebo_lag(gz):.2f} s, "
               f"{1.0 / GazeboParameters().odometry_period:g} Hz odometry)" if gz else "")
    why = (f"ideal model under the 0.01 s hold, e's final band {m_ft.steady_band_eta:.0e}"
           + gz_note if m_ft.settling_time_eta is not None else
           f"under the 0.01 s hold e keeps a band of {m_ft.steady_band_eta:.1e} "
           "(the held torque lags the moving reference)" + gz_note)
    row("FT settling e (1e-6)", f"{paper.settling_time_eta:.2f} s",
        [_s(ft[p].metrics.settling_time_eta) for p in plants], why)
    row("FT settling z2 (1e-6)", f"{paper.settling_time_z2:.2f} s",
        [_s(ft[p].metrics.settling_time_z2) for p in plants],
        f"the sampled non-Lipschitz law leaves z2 in a {m_ft.steady_band_z2:.1e} limit "
        f"cycle; in Case 1 z2 reaches 1e-6 only with: {periods_text(fine_periods(sampling))}")
    for i in range(3):
        ours = m_ft.tv_tau_bar[i]
        row(f"FT TV tau_bar({i + 1})", f"{paper.tv_tau_bar[i]:.2f}",
            [f"{ft[p].metrics.tv_tau_bar[i]:.2f}" for p in plants],
            f"sum of |d tau_bar| over our 0.01 s samples is {ours / paper.tv_tau_bar[i]:.2f}x "
            f"the paper's; the plants that lag (gazebo) need {_ratio(ft, 'gazebo', i, ours)} "
            "more effort")
    row("AS settling e (1e-6)", f"{paper.asymptotic_settling_time_eta:.2f} s",
        [_s(asym[p].metrics.settling_time_eta) for p in plants],
        "linear law: exponential decay at the slowest closed-loop rate; "
        + (f"{m_as.settling_time_eta / paper.asymptotic_settling_time_eta:.2f}x the paper's"
           if m_as.settling_time_eta else f"the held torque leaves a {m_as.steady_band_eta:.0e} band"))
    row("AS settling z2 (1e-6)", f"{paper.asymptotic_settling_time_z2:.2f} s",
        [_s(asym[p].metrics.settling_time_z2) for p in plants],
        "as for e: the linear law has no sampling limit cycle" if m_as.settling_time_z2
        else f"the moving reference leaves z2 at {m_as.steady_band_z2:.0e} under the hold")
    for i in range(3):
        ours = m_as.tv_tau_bar[i]
        row(f"AS TV tau_bar({i + 1})", f"{paper.asymptotic_tv_tau_bar[i]:.2f}",
            [f"{asym[p].metrics.tv_tau_bar[i]:.2f}" for p in plants],
            f"{ours / paper.asymptotic_tv_tau_bar[i]:.2f}x the paper's; FT/AS ratio ours "
            f"{m_ft.tv_tau_bar[i] / ours:.2f}, paper "
            f"{paper.tv_tau_bar[i] / paper.asymptotic_tv_tau_bar[i]:.2f}")
    return _table(["quantity", "paper (Gazebo)", *plants, "why ours differs"], rows)


def _gazebo_lag(run) -> float:
    """The time constant m / k_xy [s] of the Gazebo plugin's velocity P loop."""
    return run.config.robot.mass / GazeboParameters.of(run.config.plant).velocity_gain_xy


def _ratio(runs_by_plant, plant, i, reference) -> str:
    if plant not in runs_by_plant:
        return "-"
    return f"{runs_by_plant[plant].metrics.tv_tau_bar[i] / reference:.1f}x"


def _figure_table(case: str, runs: dict) -> list[str]:
    """The per-component settling times of the paper's figure captions beside ours."""
    rows = []
    labels = {"e": ("e(1) x", "e(2) y", "e(3) theta"), "z2": ("z2(1) u", "z2(2) v",
                                                           "z2(3) omega")}
    for signal, (paper_ft, paper_as) in PAPER_FIGURE_SETTLING[case].items():
        key = ("settling_time_eta_components" if signal == "e"
               else "settling_time_z2_components")
        for i, label in enumerate(labels[signal]):
            cells = [label, f"{paper_ft[i]:g} s"]
            for plant in ("planar", "gazebo", "multibody"):
                run = runs.get((case, plant, FINITE_TIME_ALPHA))
                cells.append(_s(getattr(run.metrics, key)[i]) if run else "-")
            cells.append(f"{paper_as[i]:g} s")
            for plant in ("planar", "gazebo", "multibody"):
                run = runs.get((case, plant, ASYMPTOTIC_ALPHA))
                cells.append(_s(getattr(run.metrics, key)[i]) if run else "-")
            rows.append(cells)
    return _table(["component", "paper FT", "planar FT", "gazebo FT", "multibody FT",
                   "paper AS", "planar AS", "gazebo AS", "multibody AS"], rows)


def _finding_lines(found) -> list[str]:
    return [f"- {finding.markdown()}" for finding in found]


def render_report(reproduction: Reproduction, figures: dict) -> list[str]:
    """The renderer: the lines of ``report.md`` for a reproduction whose figures were
    saved under the names ``figures`` gives by key."""
    runs, studies = reproduction.runs, reproduction.studies
    lines = ["# Reproduction report: finite-time tracking of the four-wheeled mecanum robot",
             "",
             "Written by `python run.py paper`. The paper's numbers were measured in "
             "Gazebo-ROS; ours come from Drake: the planar model (`planar`), the "
             "Gazebo-equivalent pipeline of DESIGN.md section 4 (`gazebo`: Euler "
             "torque-to-velocity step, force-based-move body at 1 ms, 25 Hz odometry; "
             "`gazebo-clipped` adds the plugin's 0.6 m/s, 0.5 rad/s limits; "
             "`gazebo-rebased` re-bases the Euler step on the measured velocity), and the "
             "MultibodyPlant robot with roller-carrier wheels (`multibody`). Controller: "
             "alpha = 0.75 (FT) and 1 (AS), K_eta = K_z = diag(2, 2, 1), sampled every "
             "0.01 s. \"never\" means still outside the 1e-6 band at the end of the run.",
             "",
             f"Wall time {reproduction.total_seconds:.1f} s (cases "
             f"{reproduction.case_seconds:.1f} s; studies "
             + ", ".join(f"{k} {v:.1f} s" for k, v in reproduction.study_seconds.items())
             + ").", ""]
    lines += ["## Headline findings", "",
              "Each finding is computed from the runs and studies below; \"holds\" and "
              "\"does not hold\" are the outcome of its test on them.", ""]
    lines += _finding_lines(findings.evaluate(reproduction, findings.HEADLINE))
    lines += [f"- {line}" for line in _slip_findings(runs)]
    if "rollers" in studies:
        lines += [f"- {line}" for line in _roller_findings(studies["rollers"])]
    lines.append("")
    for case, definition in CASES.items():
        if definition.paper is None:
            continue
        number = "1" if case == "case1" else "2"
        lines += [f"## {definition.title}: the paper's Table {number}", ""]
        lines += _case_table(case, runs, studies["sampling"]) + [""]
        lines += ["Per-component settling times (|.| <= 1e-6) of the paper's figure "
                  "captions, beside ours:", ""] + _figure_table(case, runs) + [""]
        for kind in ("ft", "as"):
            lines.append(f"![{case} {kind} on each plant]({figures[f'{case}_{kind}_plants']})")
            for stem in ("pose_errors", "velocity_errors", "control", "xy_path"):
                key = f"{case}_{kind}_{stem}"
                if key in figures:
                    lines.append(f"![{key}]({figures[key]})")
        lines.append("")
    lines += _case3_lines(runs, figures)
    lines += _gain_lines(reproduction, figures)
    lines += _alpha_lines(reproduction, figures)
    lines += _robustness_lines(studies, figures)
    lines += _sampling_lines(studies["sampling"], figures)
    lines += _slip_lines(runs)
    lines += (_roller_lines(studies["rollers"], figures) if "rollers" in studies else
              ["## Finite time on real rollers", "",
               "Not run in this report: `python run.py paper --rollers` adds the "
               "explicit-roller study (Cases 1, 2 and the realisable Case 1 on 12 and 24 "
               "rollers per wheel, against the roller-carrier wheel).", ""])
    if "discretization" in studies:
        lines += _discretization_lines(studies["discretization"], figures)
    lines += (_real_wheel_lines(studies["real_wheels"], figures, studies.get("observer_noise"))
              if "real_wheels" in studies
              else ["## Finite time on real wheels: the roller detent and the disturbance "
                    "observer (issue 14)", "",
                    "Not run in this report: `python run.py paper --rollers` adds the "
                    "paper's law against the implicit law with the disturbance observer on "
                    "the carrier wheel and on 12 and 24 explicit rollers, Cases 1 and 2 "
                    "(or `python run.py study real-wheels`).", ""])
    if "observer_noise" in studies:
        lines += _observer_noise_lines(studies["observer_noise"], figures)
    return lines


# --------------------------------------------------------------------------- slip, rollers


def _slipping(result) -> bool:
    return result.slip.slip_fraction > 0.0


def _slip_runs(runs) -> list:
    """The multibody runs (they log slip), as (case, plant, alpha, result)."""
    return [(case, plant, alpha, result) for (case, plant, alpha), result in runs.items()
            if result.slip is not None]


def _slip_findings(runs) -> list[str]:
    slip_runs = _slip_runs(runs)
    if not slip_runs:
        return []
    threshold = slip_runs[0][3].slip.slip_speed_threshold
    slipping = [f"{case} alpha = {alpha:g} (max {result.slip.max_slip_speed:.2g} m/s, "
                f"{result.slip.slip_fraction:.1%} of the run, last at "
                f"{result.slip.last_slip_time:.2f} s)"
                for case, _, alpha, result in slip_runs if _slipping(result)]
    gripping = [f"{case} alpha = {alpha:g}" for case, _, alpha, result in slip_runs
                if not _slipping(result)]
    findings = [f"Wheel slip on the MultibodyPlant (a wheel slides faster than "
                f"{threshold:g} m/s): " + ("; ".join(slipping) if slipping else "none")
                + ". Without slip: " + (", ".join(gripping) if gripping else "none") + "."]
    asymptotic = runs.get(("case1", "multibody", ASYMPTOTIC_ALPHA))
    planar = runs.get(("case1", "planar", ASYMPTOTIC_ALPHA))
    if asymptotic is not None and planar is not None:
        gap = np.max(np.linalg.norm(asymptotic.e[:, :2] - planar.e[:, :2], axis=1))
        yaw = np.max(np.abs(asymptotic.e[:, 2] - planar.e[:, 2]))
        findings.append(
            f"Case 1 with alpha = 1 is not realisable on the robot: it starts at "
            f"{np.linalg.norm(planar.nu[0, :2]):.1f} m/s and asks for "
            f"{planar.metrics.max_abs_wheel_torque:.2f} N m per wheel, so on the "
            f"MultibodyPlant (mu = 1.5) its wheels slip and the run leaves the planar "
            f"path by up to {gap:.2f} m and {yaw:.2f} rad; the finite-time run "
            f"({np.linalg.norm(runs[('case1', 'planar', FINITE_TIME_ALPHA)].nu[0, :2]):.1f}"
            " m/s) slips only at its start.")
    realisable = [runs.get(("case1-realisable", "multibody", alpha)) for alpha in ALPHAS]
    if all(r is not None for r in realisable):
        ft, asym = realisable
        findings.append(
            f"The realisable Case 1 (Case 1's e(0) scaled by {REALISABLE_SCALE:g}, from rest, "
            f"limited motors, MultibodyPlant) "
            + ("does not slip" if not (_slipping(ft) or _slipping(asym)) else "slips")
            + f" (max {max(ft.slip.max_slip_speed, asym.slip.max_slip_speed):.1e} m/s); "
            f"e settles (1e-6) at {_s(ft.metrics.settling_time_eta)} (finite time, bound "
            f"{ft.metrics.bound_T:.2f} s) and {_s(asym.metrics.settling_time_eta)} "
            f"(asymptotic), peak wheel torque {ft.metrics.max_abs_wheel_torque:.2f} and "
            f"{asym.metrics.max_abs_wheel_torque:.2f} N m.")
    return findings


def _slip_lines(runs) -> list[str]:
    slip_runs = _slip_runs(runs)
    if not slip_runs:
        return []
    threshold = slip_runs[0][3].slip.slip_speed_threshold
    rows = [[case, plant, f"{alpha:g}", result.config.motor, _g(result.slip.max_slip_speed),
             _g(result.slip.max_slip_speed_across), _g(result.slip.max_slip_speed_free),
             f"{result.slip.slip_fraction:.1%}", _g(result.slip.last_slip_time)]
            for case, plant, alpha, result in slip_runs]
    return (["## Wheel slip on the MultibodyPlant", "",
             "Each wheel's contact sliding velocity, across its contact roller and along "
             "the roller's free direction (fwmr_drake.drake.multibody.slip); a wheel slips when "
             f"it slides faster than {threshold:g} m/s.", ""]
            + _table(["case", "plant", "alpha", "motors", "max slip [m/s]",
                      "max across [m/s]", "max free [m/s]", "slip fraction",
                      "last slip [s]"], rows) + [""])


def _band(run) -> str:
    if run["failed_at"] is not None:
        return f"failed at {run['failed_at']:.2f} s"
    return ", ".join(f"{v:.1e}" for v in run["band_e"])


def _roller_lines(effects, figures) -> list[str]:
    study = effects.study
    lines = ["## Finite time on real rollers", "",
             "The MultibodyPlant robot on its roller-carrier wheel (`multibody`: an ideal "
             "mecanum wheel, whose rolling radius does not ripple) and on wheels of N "
             "explicit rollers (`multibody-rollersN`: ellipsoids whose envelope is the "
             "rolling cylinder to second order, so the rolling radius dips at each roller "
             "handover). Final band: max |e_i| (x, y [m], theta [rad]) over the last 10% of "
             "the run. Breakaway: the smallest commanded body acceleration that moves the "
             "resting robot out of its detent, from the shape (quasi-static) and measured "
             "(a slow ramp on the MultibodyPlant). Contact approximation: "
             f"{study.contact_approximation}, {1e3 * study.wheels[0].time_step:g} ms step.",
             ""]
    detent_rows = [[f"{n}", f"{100 * d['sideways_deficit']:.2f}%", f"{1e6 * d['ripple']:.1f}",
                    f"{d['breakaway_predicted'][1]:.3f} / {d['breakaway_measured'][0]:.3f}",
                    f"{d['breakaway_predicted'][2]:.3f} / {d['breakaway_measured'][1]:.3f}"]
                   for n, d in zip(study.roller_counts, effects.detents)]
    lines += _table(["rollers N", "sideways limit 1 - sinc(pi/N)", "rolling-radius ripple [um]",
                     "breakaway sideways [m/s^2] predicted / measured",
                     "breakaway yaw [rad/s^2] predicted / measured"], detent_rows) + [""]
    rows = []
    for case in study.cases:
        for alpha in study.alphas:
            for k, wheel in enumerate(study.wheels):
                run = effects.run(case, alpha, k)
                failed = run["failed_at"] is not None
                rows.append([case, f"{alpha:g}", wheel.name, _band(run),
                             "-" if failed else " / ".join(
                                 _s(x) for x in run["settling_eta_bands"]),
                             "-" if failed else _g(run["max_slip_speed"]),
                             "-" if failed else f"{run['slip_fraction']:.1%}",
                             "-" if failed else ", ".join(
                                 f"{v:.2g}" for v in run["tail_max_abs_tau_bar"])])
    lines += _table(["case", "alpha", "wheel", "final band e (x, y, theta)",
                     "e settles to " + " / ".join(f"{t:g}" for t in THRESHOLDS),
                     "max slip [m/s]", "slip fraction", "tail max |tau_bar| (x, y, theta)"],
                    rows) + [""]
    lines += [f"![roller bands]({figures['roller_bands']})", ""] if "roller_bands" in figures \
        else []
    return lines


def _roller_findings(effects) -> list[str]:
    study = effects.study
    findings = []
    for case in study.cases:
        if case not in ("case1", "case1-realisable"):
            continue
        for alpha in study.alphas:
            carrier = effects.run(case, alpha, 0)
            parts = []
            for k, n in enumerate(study.roller_counts, start=1):
                run = effects.run(case, alpha, k)
                if run["failed_at"] is not None:
                    parts.append(f"on {n} rollers the simulation fails at "
                                 f"{run['failed_at']:.2f} s")
                    continue
                detent = effects.detents[k - 1]
                limit = [detent["breakaway_measured"][0]] * 2 + [detent["breakaway_measured"][1]]
                stalled = all(run["tail_max_abs_tau_bar"][i] < limit[i] for i in range(3))
                parts.append(f"on {n} rollers it ends in a yaw band of "
                             f"{run['band_e'][2]:.1e} rad, position "
                             f"{max(run['band_e'][:2]):.1e} m ("
                             + ("reaches 1e-6" if run["settling_eta_bands"][0] is not None
                                else "never 1e-6")
                             + ("; the law's tail commands lie below the measured breakaway"
                                if stalled else "") + ")")
            reference = ("fails" if carrier["failed_at"] is not None else
                         f"yaw band {carrier['band_e'][2]:.1e} rad, e "
                         + ("reaches 1e-6" if carrier["settling_eta_bands"][0] is not None
                            else "never reaches 1e-6"))
            findings.append(f"{case}, alpha = {alpha:g}, roller-carrier wheel: {reference}; "
                            + "; ".join(parts) + ".")
    return findings


def _case3_lines(runs, figures) -> list[str]:
    keys = [k for k in runs if getattr(CASES[k[0]].plant, "hump", None) is not None]
    if not keys:
        return ["## Case 3", "",
                "Not run: no case over a hump is registered (needs the multibody plant).",
                ""]
    lines = []
    for case in dict.fromkeys(k[0] for k in keys):
        lines += [f"## {CASES[case].title}", "",
                  "The paper shows Case 3 only in figures (the XZ path over the hump, "
                  "fig:XZ, and the control effort rising on it, fig:torqueG); it prints no "
                  "numbers. Ours:", ""]
        rows = []
        for alpha in ALPHAS:
            result = runs.get((case, CASES[case].plant.name, alpha))
            if result is None:
                continue
            record = RunRecord.of(result)
            metrics, hump = record.metrics, record.hump
            rows.append([f"{alpha:g}", _s(metrics.settling_time_eta),
                         ", ".join(_g(v) for v in hump.peak_abs_eta_error_hump),
                         _g(hump.rms_position_error), _g(hump.max_chassis_rise),
                         _g(hump.estimated_disturbance_peak),
                         _g(metrics.max_abs_wheel_torque), _g(metrics.upsilon)])
        lines += _table(["alpha", "settling e", "peak |e| from the hump on",
                         "RMS position error [m]", "max chassis rise [m]",
                         "peak ||tau_bar_d|| (estimated)", "max |wheel torque| [N m]",
                         "Upsilon(0.1, 0.1)"], rows) + [""]
        lines += [f"![{k}]({v})" for k, v in figures.items() if k.startswith(case)] + [""]
    return lines


def _gain_lines(reproduction: Reproduction, figures) -> list[str]:
    surface = reproduction.studies["gains"]
    l1, l2 = surface.study.lambdas_eta, surface.study.lambdas_z
    diagonal = np.diag(surface.settling_eta) if len(l1) == len(l2) else None
    lines = ["## Gain surface (the paper's fig:3dmesh and tradeoff)", "",
             f"{len(l1)} x {len(l2)} grid, lambda in [{min(l1):g}, {max(l1):g}], Case 1, "
             f"alpha = {surface.study.alpha:g}; the paper plots T only.", ""]
    lines += _finding_lines(findings.evaluate(reproduction, findings.GAIN_SURFACE))
    if np.isfinite(surface.settling_eta).any():
        best = np.unravel_index(np.nanargmin(surface.settling_eta), surface.settling_eta.shape)
        lines.append(f"- Fastest measured settling of e: {_s(surface.settling_eta[best])} at "
                     f"lambda = ({l1[best[0]]:g}, {l2[best[1]]:g}); at the largest gains "
                     f"{_s(surface.settling_eta[-1, -1])}.")
    lines.append("")
    if diagonal is not None:
        lines += ["Along lambda_1 = lambda_2:", ""]
        lines += _table(["lambda", "T", "settling e", "TV"],
                        [[f"{l:g}", _s(surface.bound_T[k, k]), _s(surface.settling_eta[k, k]),
                          f"{surface.tv_total[k, k]:.1f}"] for k, l in enumerate(l1)])
        lines.append("")
    lines += [f"![gain surface]({figures['gain_surface']})",
              f"![trade-off]({figures['gain_tradeoff']})", ""]
    return lines


def _alpha_lines(reproduction: Reproduction, figures) -> list[str]:
    sweep = reproduction.studies["alpha"]
    rows = [[f"{a:.3g}", _s(t), _s(s), _s(z), f"{tv:.1f}", f"{band:.1e}", f"{u:.3f}",
             f"{n:.2f}"]
            for a, t, s, z, tv, band, u, n in zip(
                sweep.alphas, sweep.bound_T, sweep.settling_eta, sweep.settling_z2_1e4,
                sweep.tv_total, sweep.steady_band_z2, sweep.upsilon,
                sweep.upsilon_normalised)]
    return (["## alpha (the paper's fig:alphaTV, fig:alphaT and fig:robust2)", "",
             "The paper plots these curves without numbers; its claims, tested on ours:", ""]
            + _finding_lines(findings.evaluate(reproduction, findings.ALPHA_SWEEP)) + [""]
            + _table(["alpha", "bound T", "settling e (1e-6)", "settling z2 (1e-4)",
                      "TV (sum)", "final band z2", "Upsilon(0.1, 0.1)",
                      "Upsilon / Upsilon(1)"], rows)
            + ["", f"![TV against alpha]({figures['alpha_tv']})",
               f"![T against alpha]({figures['alpha_T']})",
               f"![TV and Upsilon against alpha]({figures['alpha_robustness']})", ""])


def _robustness_lines(studies, figures) -> list[str]:
    lines = ["## Robustness", ""]
    for name, label in (("disturbance", "each alpha within its own Upsilon"),
                        ("disturbance_common", "both within Upsilon at alpha = 1")):
        rob = studies[name]
        study = rob.study
        lines += [f"Constant tau_bar_d, {study.samples} per alpha, uniform in the ball "
                  f"({label}), seed {study.seed}, Case 1, N: ||e|| <= {study.delta_eta:g}, "
                  f"||z2|| <= {study.delta_z:g}:", ""]
        # the third column: the same disturbances, with the disturbance observer
        observed = studies.get("disturbance_observer") if name == "disturbance" else None
        lines += _table(["alpha", "Upsilon", "end inside N",
                         *(["end inside N with the observer"] if observed else []),
                         "worst final ||e||", "worst final ||z2||",
                         *(["worst final ||e||, observer"] if observed else [])],
                        [[f"{a:g}", f"{rob.upsilon[i]:.3f}", f"{rob.fraction_inside[i]:.1%}",
                          *([f"{observed.fraction_inside[i]:.1%}"] if observed else []),
                          f"{rob.final_norm_e[i].max():.4f}",
                          f"{rob.final_norm_z2[i].max():.4f}",
                          *([f"{observed.final_norm_e[i].max():.1e}"] if observed else [])]
                         for i, a in enumerate(study.alphas)])
        lines += ["", f"![{name}]({figures[name]})", ""]
    mismatch = studies["mismatch"]
    study = mismatch.study
    lines += [f"Parametric mismatch, {study.case}: the controller's mass and yaw inertia "
              "scaled, the plant true. Max ||e|| over the last 10% of the run:", ""]
    rows = []
    for a, alpha in enumerate(study.alphas):
        for m, fm in enumerate(study.mass_factors):
            rows.append([f"{alpha:g}", f"{fm:g}"] + [f"{mismatch.tail_max_norm_e[a, m, i]:.2e}"
                                                    for i in range(len(study.inertia_factors))])
    lines += _table(["alpha", "mass factor"] + [f"inertia x{f:g}" for f in study.inertia_factors],
                    rows)
    lines += ["", f"![mismatch]({figures['mismatch']})", ""]
    return lines


def _sampling_lines(effects, figures) -> list[str]:
    study = effects.study
    rows = []
    for p, period in enumerate(study.periods):
        for a, alpha in enumerate(study.alphas):
            rows.append([f"{period * 1e3:g}" if period else "continuous (1 ms RK3)",
                         f"{alpha:g}", f"{effects.band_eta[p, a]:.1e}",
                         f"{effects.band_z2[p, a]:.1e}"]
                        + [_s(effects.settling_eta[p, a, k]) for k in range(len(THRESHOLDS))]
                        + [_s(effects.settling_z2[p, a, k]) for k in range(len(THRESHOLDS))])
    bands = [f"e {b:g}" for b in THRESHOLDS] + [f"z2 {b:g}" for b in THRESHOLDS]
    return (["## Sampling study (beyond the paper)", "",
             f"Case 1, {study.duration:g} s; band = max |component| over the last 10% of "
             "the run; settling into each band.", ""]
            + _table(["period [ms]", "alpha", "band e", "band z2"]
                     + [f"settling {b}" for b in bands], rows)
            + ["", f"![sampling]({figures['sampling']})", ""])


# --------------------------------------------------------------------------- issue 8

# The independent reference of issue 8 (a separate implementation on the planar model,
# RK4 with 10 substeps a sample), per row of the report's table: e settles, z2 settles,
# tail max e / z2, TV against explicit. Its figures, to compare with ours.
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


def _implicit_table(comparison) -> list[str]:
    """Issue 8's reference table, our runs beside its figures."""
    rows = []
    for (case, alpha, period, method, prediction), reference in IMPLICIT_REFERENCE.items():
        from_sweep = "alpha" if period == DEFAULT_PERIOD else "period"
        if not comparison.has(from_sweep, case, alpha if from_sweep == "alpha" else period):
            continue
        run = comparison.at(from_sweep, case, method, prediction,
                            alpha if from_sweep == "alpha" else period)
        explicit = comparison.at(from_sweep, case, "explicit", "none",
                                 alpha if from_sweep == "alpha" else period)
        duration = (comparison.study.period_duration if from_sweep == "period"
                    else CASES[case].duration)
        rows.append([f"{case}, alpha {alpha:g}, h = {period * 1e3:g} ms, {method}"
                     + (f" + {prediction} prediction" if prediction != "none" else ""),
                     _s(_nan_none(run["settling_eta"])), _s(_nan_none(run["settling_z2"])),
                     f"{run['band_eta']:.1e} / {run['band_z2']:.1e}",
                     f"{run['tv_total'] / explicit['tv_total']:.2f} ({duration:g} s run)",
                     " / ".join(reference)])
    return _table(["run", "e settles (1e-6)", "z2 settles", "tail max e / z2",
                   "TV against explicit", "reference: e, z2, tails, TV ratio"], rows)


def _nan_none(value: float):
    return None if math.isnan(value) else value


def _implicit_findings(comparison) -> list[Finding]:
    study = comparison.study
    findings = []
    paper1, paper2 = CASES["case1"].paper, CASES["case2"].paper
    for case, paper in (("case1", paper1), ("case2", paper2)):
        if not all(comparison.has("alpha", case, a) for a in ALPHAS):
            continue
        best = {variant: comparison.at("alpha", case, *variant, FINITE_TIME_ALPHA)
                for variant in (("explicit", "none"), ("implicit", "none"),
                                ("implicit", "half-step"))}
        reached = {v: not math.isnan(r["settling_z2"]) and not math.isnan(r["settling_eta"])
                   and max(r["settling_eta"], r["settling_z2"]) <= r["bound_T"]
                   for v, r in best.items()}
        chosen = next((v for v in best if reached[v]), ("implicit", "half-step"))
        run = best[chosen]
        findings.append(Finding(
            f"{case}: e and z2 to 1e-6 within T = {run['bound_T']:.2f} s at 0.01 s (paper "
            f"{paper.settling_time_eta:g} s and {paper.settling_time_z2:g} s) is reachable",
            reached[chosen],
            f"{chosen[0]}{', half-step prediction' if chosen[1] != 'none' else ''}: e "
            f"{_s(_nan_none(run['settling_eta']))}, z2 {_s(_nan_none(run['settling_z2']))}, "
            f"tail bands {run['band_eta']:.1e} / {run['band_z2']:.1e}; explicit: e "
            f"{_s(_nan_none(best[('explicit', 'none')]['settling_eta']))}, z2 "
            f"{_s(_nan_none(best[('explicit', 'none')]['settling_z2']))} (band "
            f"{best[('explicit', 'none')]['band_z2']:.1e})"))
    if all(comparison.has("alpha", "case1", a) for a in ALPHAS):
        c = study.cases.index("case1")
        alphas = np.array(study.alphas)
        recommended = (alphas >= PAPER_RECOMMENDED_ALPHA[0] - 1e-9) & (
            alphas <= PAPER_RECOMMENDED_ALPHA[1] + 1e-9)
        sweep = comparison.over_alpha

        def settled(method):
            row = comparison.variant(method)
            return (np.isfinite(sweep["settling_z2"][c, row])
                    & (np.fmax(sweep["settling_eta"][c, row], sweep["settling_z2"][c, row])
                       <= sweep["bound_T"][c, row]))

        implicit, explicit = settled("implicit"), settled("explicit")
        tv = sweep["tv_total"][c]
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
        ft = comparison.at("alpha", "case1", "implicit", "none", FINITE_TIME_ALPHA)
        asym = comparison.at("alpha", "case1", "implicit", "none", ASYMPTOTIC_ALPHA)
        findings.append(Finding(
            "finite time needs less control effort than asymptotic (Case 1, paper "
            f"{sum(paper1.tv_tau_bar) / sum(paper1.asymptotic_tv_tau_bar):.2f}x)",
            ft["tv_total"] < asym["tv_total"],
            f"implicit TV {ft['tv_total']:.1f} against {asym['tv_total']:.1f} at alpha = 1 "
            f"({ft['tv_total'] / asym['tv_total']:.2f}x)"))
    return findings


# "The same neighbourhood": implicit's worst tail norms within this factor of explicit's,
# and its share of runs that end inside N within this many points.
SAME_NEIGHBOURHOOD_RATIO = 1.25
SAME_NEIGHBOURHOOD_POINTS = 0.05


def _robustness_comparison(comparison) -> tuple[list[str], Finding]:
    """The robustness rows by discretization, and the finding whether implicit ends in
    the same neighbourhood as explicit (:data:`SAME_NEIGHBOURHOOD_RATIO`,
    :data:`SAME_NEIGHBOURHOOD_POINTS`)."""
    rows, ratios, points = [], [], []
    explicit, implicit = (comparison.disturbance[m] for m in ("explicit", "implicit"))
    for i, alpha in enumerate(explicit.study.alphas):
        cells = []
        for result in (explicit, implicit):
            cells += [f"{result.fraction_inside[i]:.1%}",
                      f"{result.tail_max_norm_e[i].max():.2e}",
                      f"{result.tail_max_norm_z2[i].max():.2e}"]
        rows.append([f"disturbance, Case 1, alpha {alpha:g}"] + cells)
        points.append(abs(explicit.fraction_inside[i] - implicit.fraction_inside[i]))
        ratios += [implicit.tail_max_norm_e[i].max() / explicit.tail_max_norm_e[i].max(),
                   implicit.tail_max_norm_z2[i].max() / explicit.tail_max_norm_z2[i].max()]
    mismatch = {m: comparison.mismatch[m] for m in ("explicit", "implicit")}
    rows.append([f"mismatch +-20%, {mismatch['explicit'].study.case}, alpha "
                 f"{mismatch['explicit'].study.alphas[0]:g}", "-",
                 f"{mismatch['explicit'].tail_max_norm_e.max():.2e}", "-", "-",
                 f"{mismatch['implicit'].tail_max_norm_e.max():.2e}", "-"])
    ratios.append(mismatch["implicit"].tail_max_norm_e.max()
                  / mismatch["explicit"].tail_max_norm_e.max())
    case1 = comparison.mismatch_case1
    rows.append([f"mass and inertia x{comparison.study.mismatch_case1:g}, Case 1", "-",
                 f"{case1['explicit'].metrics.steady_band_eta:.2e}",
                 f"{case1['explicit'].metrics.steady_band_z2:.2e}", "-",
                 f"{case1['implicit'].metrics.steady_band_eta:.2e}",
                 f"{case1['implicit'].metrics.steady_band_z2:.2e}"])
    table = _table(["runs", "explicit: inside N", "worst tail e", "worst tail z2",
                    "implicit: inside N", "worst tail e", "worst tail z2"], rows)
    finding = Finding(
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
    return table, finding


def _discretization_lines(comparison, figures) -> list[str]:
    lines = ["## Implicit discretization at the paper's 0.01 s (issue 8)", "",
             "The same law with each singular feedback K sig(x) replaced by its "
             "implicit-Euler (resolvent) form s_lambda, lambda = 2 h, in both layers; "
             "optionally evaluated at the state and reference half a sample ahead "
             "(predictor and corrector under the controller's model). Batch simulator "
             "(equal to the Drake diagram), planar model.", "",
             "Which of the claims become reachable at 0.01 s with the implicit law:", ""]
    lines += [f"- {finding.markdown()}" for finding in _implicit_findings(comparison)]
    table, robustness = _robustness_comparison(comparison)
    lines += [f"- {robustness.markdown()}", ""]
    lines += ["Issue 8's reference table, from our runs (the TV ratio of a chattering "
              "explicit run grows with the run's length, as the chattering keeps adding "
              "to it after settling):", ""]
    lines += _implicit_table(comparison) + [""]
    lines += ["Robustness, explicit against implicit (tail: max norm over the last 10% of "
              "the run):", ""] + table + [""]
    lines += [f"![tail bands against h]({figures['discretization_bands']})",
              f"![TV against alpha]({figures['discretization_tv']})", ""]
    return lines


# --------------------------------------------------------------------------- issue 14

# Issue 14's prototype, in a second physics engine (12- and 24-roller wheels, 0.01 s
# hold, ideal motors, mu = 1.5, 15 s runs, band = max |e| over the last 2.5 s): by
# (case, rollers (0: the ideal wheel), law) the band, the time to 1e-3 and the time to
# 1e-4 (None: never; Case 2's cells give the band only).
PROTOTYPE_LAWS = {("explicit", "none"): "plain (today's law)",
                  ("implicit", "dob"): "implicit law + speed-gated disturbance observer"}
PROTOTYPE = {
    ("case1", 0, ("explicit", "none")): (9e-8, 3.5, 3.8),
    ("case1", 12, ("explicit", "none")): (1e-2, None, None),
    ("case1", 24, ("explicit", "none")): (5e-3, None, None),
    ("case1", 0, ("implicit", "dob")): (1e-16, 3.6, 3.9),
    ("case1", 12, ("implicit", "dob")): (8e-8, 3.5, 4.5),
    ("case1", 24, ("implicit", "dob")): (5e-9, 3.5, 5.5),
    ("case2", 0, ("explicit", "none")): (1e-6,),
    ("case2", 12, ("explicit", "none")): (1e-3,),
    ("case2", 24, ("explicit", "none")): (1e-4,),
    ("case2", 0, ("implicit", "dob")): (2e-6,),
    ("case2", 12, ("implicit", "dob")): (3e-4,),
    ("case2", 24, ("implicit", "dob")): (1e-4,),
}
# The prototype's detent with 12 rollers: the breakaway body acceleration in translation
# [m/s^2] and in yaw [rad/s^2].
PROTOTYPE_DETENT_12 = (0.07, 0.43)
LAW_LABELS = {("explicit", "none"): "plain (the paper's law)",
              ("implicit", "none"): "implicit law",
              ("implicit", "dob"): "implicit law + observer"}


def _law_label(law) -> str:
    return LAW_LABELS.get(tuple(law), " + ".join(law))


def _time(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def _real_wheel_cell(run: dict) -> str:
    if run["failed_at"] is not None:
        return f"failed at {run['failed_at']:.2f} s"
    return ", ".join([f"{max(run['band_e']):.1e}",
                      *(_time(t) for t in run["settling_eta_bands"][:2])])


def _prototype_cell(figures) -> str:
    return ", ".join([f"{figures[0]:.0e}", *(_time(t) for t in figures[1:])])


def _real_wheel_lines(effects, figures, noise=None) -> list[str]:
    """The real-wheel section: each law on the carrier wheel and on explicit rollers,
    beside issue 14's prototype, with the detent, the observer's T_f on rollers (against
    the T_f the noise study ``noise`` asks for, if given) and the findings."""
    from fwmr_drake.core.model import RobotParameters
    from fwmr_drake.drake.multibody.explicit_rollers import (DEFAULT_ROLLER_RADIUS,
                                                             breakaway_acceleration,
                                                             rolling_radius_ripple)
    study = effects.study
    wheels = ["ideal"] + [str(n) for n in study.roller_counts]
    lines = ["## Finite time on real wheels: the roller detent and the disturbance observer "
             "(issue 14)", "",
             f"Cases {' and '.join(c[-1] for c in study.cases)} at alpha = {study.alpha:g} on "
             "the MultibodyPlant robot, on the roller-carrier wheel (\"ideal\": its rolling "
             "radius does not ripple) and on wheels of N explicit rollers; sampled every "
             "0.01 s, ideal motors, mu = 1.5, "
             f"{study.duration:g} s runs, contact approximation "
             f"{study.contact_approximation} at a {1e3 * study.wheels[0].time_step:g} ms "
             "step. Each cell: the band (max |e_i| over the last "
             f"{study.tail_seconds:g} s), the time to 1e-3, the time to 1e-4 [s]; \"-\" is "
             "never. The observer runs with its defaults (T_f = 5 h, s_c = 1 m/s, "
             "d_max = (0.5, 0.5, 2)). Issue 14's prototype (a second physics engine, the "
             "same set-up) beside ours; it did not run the implicit law alone, and its PI "
             "and super-twisting rows are not implemented here.", ""]
    header = ["law"] + [f"{CASES[case].title}, alpha {study.alpha:g}: "
                        + " / ".join(wheels) for case in study.cases]
    rows = []
    for law in study.laws:
        rows.append([f"{_law_label(law)}, ours"] + [
            " / ".join(_real_wheel_cell(effects.run(case, w, law))
                       for w in range(len(study.wheels))) for case in study.cases])
        if tuple(law) in PROTOTYPE_LAWS:
            rows.append([f"{PROTOTYPE_LAWS[tuple(law)]}, prototype"] + [
                " / ".join(_prototype_cell(PROTOTYPE[(case, n, tuple(law))])
                           if (case, n, tuple(law)) in PROTOTYPE else "?"
                           for n in (0, *study.roller_counts)) for case in study.cases])
    lines += _table(header, rows) + [""]
    lines += ["Control effort and torque: TV of tau_bar (summed over its components), peak "
              "|wheel torque| [N m], max |tau_bar_i| over the tail (x, y [m/s^2], theta "
              "[rad/s^2]) and the wheels' largest slip speed [m/s]:", ""]
    rows = []
    for case in study.cases:
        for w, wheel in enumerate(study.wheels):
            for law in study.laws:
                run = effects.run(case, w, law)
                if run["failed_at"] is not None:
                    rows.append([case, wheel.name, _law_label(law)] + ["-"] * 4)
                    continue
                rows.append([case, wheel.name, _law_label(law), f"{sum(run['tv_tau_bar']):.1f}",
                             f"{run['max_abs_wheel_torque']:.3f}",
                             ", ".join(f"{v:.2g}" for v in run["tail_max_abs_tau_bar"]),
                             _g(run["max_slip_speed"], 2)])
    lines += _table(["case", "wheel", "law", "TV", "peak |tau|", "tail max |tau_bar|",
                     "max slip"], rows) + [""]
    params = RobotParameters()
    rows = []
    for n, detent in zip(study.roller_counts, effects.detents):
        rows.append([f"{n}", f"{1e6 * detent['ripple']:.1f}",
                     f"{detent['breakaway_predicted'][1]:.3f} / "
                     f"{detent['breakaway_measured'][0]:.3f}",
                     f"{detent['breakaway_predicted'][2]:.3f} / "
                     f"{detent['breakaway_measured'][1]:.3f}",
                     "0.07 / 0.43" if n == 12 else "-"])
    lines += ["The detent (the wheels' rolling radius dips at each roller handover): the "
              "ripple and the body acceleration that breaks the resting robot away, "
              "predicted from the shape (quasi-static) / measured on the MultibodyPlant "
              "(a slow ramp), beside the prototype's:", ""]
    lines += _table(["rollers", "ripple [um]", "breakaway sideways [m/s^2]",
                     "breakaway yaw [rad/s^2]", "prototype (translation / yaw)"], rows) + [""]
    lines += ["Where ours differ from the prototype's, and why:", ""]
    if 12 in study.roller_counts:
        ours = effects.detents[study.roller_counts.index(12)]
        fattest = 0.5 * params.wheel_radius
        fat = breakaway_acceleration(params, 12, fattest)
        lines.append(f"- The detent: with 12 rollers ours breaks away at "
                     f"{ours['breakaway_measured'][0]:.2f} m/s^2 and "
                     f"{ours['breakaway_measured'][1]:.2f} rad/s^2 ({1e6 * ours['ripple']:.0f}"
                     f" um of ripple, rollers of radius {1e3 * DEFAULT_ROLLER_RADIUS:g} mm), "
                     f"the prototype at {PROTOTYPE_DETENT_12[0]:g} and "
                     f"{PROTOTYPE_DETENT_12[1]:g}. Even the fattest rollers of our shape "
                     f"(radius r / 2 = {1e3 * fattest:g} mm) would break away at {fat[0]:.3f} "
                     f"m/s^2 and {fat[2]:.2f} rad/s^2 "
                     f"({1e6 * rolling_radius_ripple(params, 12, fattest):.0f} um of "
                     "ripple): the prototype's rollers are fatter than ours, its detent "
                     "shallower. Where the paper's law stalls depends on how the robot comes "
                     "into the detent, not only on its depth, so the bands differ in both "
                     "directions.")
    lines.append(f"- The contact solver: ours is Drake's {study.contact_approximation} "
                 "approximation, the prototype's another engine's; the friction coefficient "
                 "is the same (mu = 1.5). Where the paper's law stalls depends on the "
                 "solver: `python run.py study real-wheels --contact sap` (or tamsi, on "
                 "Drake before 1.57) reruns this table with another one (README).")
    lines.append("- The band is max |e_i| (the largest component), settling is every "
                 "component inside the threshold and staying there for 1 s to the end of "
                 "the run (`metrics.settling_time`).")
    lines += [""] + _time_constant_lines(effects, noise)
    lines += [""] + _finding_lines(findings.evaluate(_with(effects), findings.REAL_WHEELS))
    if "real_wheels" in figures:
        lines += ["", f"![real wheels]({figures['real_wheels']})"]
    return lines + [""]


def _time_constant_lines(effects, noise) -> list[str]:
    """The observer's T_f on roller wheels: Case 1's settling and TV at each T_f, and the
    T_f that both the detent and the velocity noise allow."""
    study = effects.study
    if effects.sweep.size == 0:
        return []
    rows = []
    for k, n in enumerate(study.roller_counts):
        for j, t in enumerate(study.time_constants):
            run = effects.sweep[k, j]
            rows.append([f"{n}", f"{t:g} h", _real_wheel_cell(run),
                         _time(None if run["failed_at"] else run["settling_eta_bands"][2]),
                         "-" if run["failed_at"] else f"{sum(run['tv_tau_bar']):.1f}"])
    lines = ["The observer's filter time on roller wheels: Case 1, implicit law with the "
             "observer, at each T_f (band, time to 1e-3, to 1e-4; then to 1e-6; TV):", ""]
    lines += _table(["rollers", "T_f", "band, to 1e-3, to 1e-4", "to 1e-6", "TV"], rows)
    longest = [t for t in findings.longest_time_constant(effects) if t is not None]
    if not longest or noise is None or "implicit" not in noise.study.discretizations:
        return lines
    limit = min(longest)
    method = noise.study.discretizations.index("implicit")
    parts = []
    for i, sigma in enumerate(noise.study.noise_levels):
        needed = noise.recommended_time_constant()[i][method]
        if needed is not None and needed <= limit:
            parts.append(f"{sigma:g} m/s: {needed:g} h (the noise asks for at least "
                         f"{needed:g} h, the detent allows up to {limit:g} h)")
            continue
        at_limit = (f"; at {limit:g} h the TV is "
                    f"{noise.tv_ratio[i, method, 2 + noise.study.time_constants.index(limit)]:.2f}"
                    " times the noise floor's" if limit in noise.study.time_constants else "")
        parts.append(f"{sigma:g} m/s: no T_f meets both (the noise asks for "
                     + (f"{needed:g} h" if needed is not None else "more than the grid")
                     + f", the detent allows up to {limit:g} h){at_limit}")
    return lines + ["", "The T_f for the implicit law with the observer on roller wheels, "
                    "the longest the detent allows (settling to 1e-4 within "
                    f"{findings.LATE_SETTLING:.0%} of the default's) against the shortest "
                    "the velocity noise allows (TV within "
                    f"{OBSERVER_TV_ALLOWANCE:.0%} of the noise floor's, planar study): "
                    + "; ".join(parts) + "."]


def _with(result, name: str = "real_wheels") -> Reproduction:
    """A reproduction holding only one study's result, for its findings."""
    return Reproduction(runs={}, studies={name: result}, case_seconds=0.0, study_seconds={},
                        total_seconds=0.0)


def _observer_noise_lines(trade, figures) -> list[str]:
    """The observer's T_f against velocity-measurement noise, its findings, and the T_f
    the data recommend."""
    study = trade.study
    samples = int(round(CASES[study.case].duration / study.period))
    lines = ["## The disturbance observer under velocity-measurement noise (issue 14)", "",
             f"{CASES[study.case].title} on the planar plant (batch simulator), a constant "
             f"disturbance d = {tuple(study.disturbance)} (a body acceleration), Gaussian "
             "noise on the measured nu (one draw per sample, seed "
             f"{study.seed}, the same at every T_f). Band: max ||e|| over the last 10% of "
             "the run; TV of tau_bar summed over its components; the noise floor is the "
             "same law under the same noise without the disturbance and without the "
             "observer. d_hat's noise: the mean of its components' standard deviations over "
             "the tail.", ""]
    rows = []
    for i, sigma in enumerate(study.noise_levels):
        for j, method in enumerate(study.discretizations):
            for k, column in enumerate(study.columns):
                noise = (f"{np.mean(trade.estimate_noise[i, j, k - 2]):.1e}" if k >= 2
                         else "-")
                rows.append([f"{sigma:g}", method, column, f"{trade.band_e[i, j, k]:.1e}",
                             f"{trade.band_z2[i, j, k]:.1e}", f"{trade.tv_total[i, j, k]:.1f}",
                             f"{trade.tv_ratio[i, j, k]:.2f}", noise])
    lines += _table(["noise [m/s]", "law", "run", "band ||e||", "band ||z2||", "TV",
                     "TV / noise floor's", "d_hat noise"], rows) + [""]
    recommended = trade.recommended_time_constant()
    parts = []
    for i, sigma in enumerate(study.noise_levels):
        for j, method in enumerate(study.discretizations):
            rule = findings.added_tv(samples, sigma, 1.0) / (
                OBSERVER_TV_ALLOWANCE * trade.tv_total[i, j, 0]) / study.period
            choice = recommended[i][j]
            parts.append(f"{method} law at {sigma:g} m/s: "
                         + (f"{choice:g} h" if choice is not None else "none on the grid")
                         + f" (the rule: {rule:.1f} h)")
    lines += _finding_lines(findings.evaluate(_with(trade, "observer_noise"),
                                              findings.OBSERVER_NOISE))
    lines += ["", f"Recommended T_f: the shortest on the grid whose TV stays within "
              f"{OBSERVER_TV_ALLOWANCE:.0%} of the noise floor's: " + "; ".join(parts)
              + ". As a rule, T_f >= (6 / sqrt(pi)) N sigma / (a TV_floor) with "
              f"a = {OBSERVER_TV_ALLOWANCE:g}, N the run's samples and TV_floor the TV of "
              "the law under the noise alone: the T_f at which the TV the observer adds "
              "(finding above) is the fraction a of the floor's. The band "
              "does not set T_f on a constant disturbance (it stays near the noise floor at "
              "every T_f); on roller wheels a long T_f lets the breakaway show in the "
              "settling time (issue 14: keep T_f within 3 h to 10 h).", ""]
    if "observer_noise" in figures:
        lines += [f"![observer noise]({figures['observer_noise']})", ""]
    return lines
