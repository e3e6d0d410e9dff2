"""Finite time on real rollers: the cases on the MultibodyPlant robot's roller-carrier
wheel (an ideal mecanum wheel, whose rolling radius does not ripple) against wheels of
N explicit rollers, whose rolling radius dips at each roller handover, and each wheel's
detent."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.cases import ASYMPTOTIC_ALPHA, FINITE_TIME_ALPHA, case_config
from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, MultibodyRobotPlant,
                                    SimulationConfig)
from fwmr_drake.core.validation import require_positive
from fwmr_drake.studies.base import Finding, StudyResult, format_number, present, register
from fwmr_drake.studies.plotting import settling_line
from fwmr_drake.studies.roller_runs import (Detent, RollerRun, RollerRunSummary, WheelStudy,
                                            grid)
from fwmr_drake.studies.runs import THRESHOLDS, require_alphas
from fwmr_drake.studies.spread import PERTURBATION, spread_note, spread_text
from fwmr_drake.viz.tables import format_seconds, markdown_table


@register("rollers", help="the explicit-roller study (Cases 1, 2 and the realisable Case 1 "
          "on 12 and 24 rollers per wheel, against the roller-carrier wheel)",
          order=60, title="Finite time on real rollers")
@dataclass(frozen=True)
class RollerStudy(WheelStudy):
    """Finite time on real rollers: cases on the multibody plant's roller-carrier wheel
    and on wheels of N explicit rollers, both controllers, and each wheel's detent.

    ``roller_counts`` lists N; the carrier wheel always runs as the reference. Every
    wheel runs with ``contact_approximation``, by default the multibody plant's (SAP's
    lagged approximation, which every supported Drake has). Every run on explicit
    rollers runs again ``spread_runs`` times with e(0) perturbed
    (:mod:`fwmr_drake.studies.spread`): the detent makes its figures move with the
    rounding.
    """

    cases: tuple[str, ...] = ("case1", "case2", "case1-realisable")
    alphas: tuple[float, ...] = (FINITE_TIME_ALPHA, ASYMPTOTIC_ALPHA)
    roller_counts: tuple[int, ...] = (12, 24)
    duration: float | None = None   # None: each case's own
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION
    spread_runs: int = 3

    def __post_init__(self) -> None:
        for case in self.cases:
            case_config(case)   # a ValueError names an unknown case
        object.__setattr__(self, "cases", tuple(self.cases))
        object.__setattr__(self, "alphas", require_alphas(self.alphas))
        self._check_wheels()
        if self.duration is not None:
            require_positive("duration", self.duration)

    def configs(self) -> list[SimulationConfig]:
        configs = []
        for case in self.cases:
            for alpha in self.alphas:
                for wheel in self.wheels:
                    config = case_config(case, alpha=alpha)
                    plant = config.plant if isinstance(config.plant,
                                                       MultibodyRobotPlant) else wheel
                    config = config.with_changes(plant=replace(
                        plant, wheels=wheel.wheels, rollers=wheel.rollers,
                        contact_approximation=wheel.contact_approximation))
                    if self.duration is not None:
                        config = config.with_changes(duration=self.duration)
                    configs.append(config)
        return configs

    def runs(self) -> list[RollerRun]:
        return [RollerRun(config) for config in self.configs()]

    def assemble(self, results: list) -> RollerEffects:
        summaries, detents, spread = self.results(results)
        shape = (len(self.cases), len(self.alphas), len(self.wheels))
        return RollerEffects(study=self, runs=grid(summaries, shape), detents=detents,
                             spread=grid(spread, shape))

    @classmethod
    def from_arguments(cls, args) -> RollerStudy:
        return cls(**cls.wheel_options(args))


@dataclass
class RollerEffects(StudyResult):
    """``runs[case, alpha, wheel]``: the :class:`RollerRunSummary` of each run (wheel 0
    the carrier, then ``study.roller_counts``); ``detents[k]``: the :class:`Detent` of
    ``study.roller_counts[k]``; ``spread``: the perturbed runs of each cell (none on the
    carrier wheel)."""

    study: RollerStudy
    runs: np.ndarray
    detents: list[Detent]
    spread: np.ndarray

    def _index(self, case: str, alpha: float, wheel: int) -> tuple[int, int, int]:
        return self.study.cases.index(case), self.study.alphas.index(alpha), wheel

    def run(self, case: str, alpha: float, wheel: int) -> RollerRunSummary:
        return self.runs[self._index(case, alpha, wheel)]

    def with_spread(self, case: str, alpha: float, wheel: int) -> list[RollerRunSummary]:
        """The run of :meth:`run`, then its perturbed runs that did not fail."""
        index = self._index(case, alpha, wheel)
        return [self.runs[index], *(run for run in self.spread[index] if not run.failed)]

    def findings(self) -> list[Finding]:
        return present(*(detent_keeps_e_out(self, case, alpha)
                         for case in self.study.cases if case in ("case1", "case1-realisable")
                         for alpha in self.study.alphas))

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "roller_bands", band_figure(self)

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        study = self.study
        lines = [f"## {study.title}", "",
                 "The MultibodyPlant robot on its roller-carrier wheel (`multibody`: an "
                 "ideal mecanum wheel, whose rolling radius does not ripple) and on wheels "
                 "of N explicit rollers (`multibody-rollersN`: ellipsoids whose envelope is "
                 "the rolling cylinder to second order, so the rolling radius dips at each "
                 "roller handover). Final band: max |e_i| (x, y [m], theta [rad]) over the "
                 "last 10% of the run. Breakaway: the smallest commanded body acceleration "
                 "that moves the resting robot out of its detent, from the shape "
                 "(quasi-static) and measured (a slow ramp on the MultibodyPlant). Contact "
                 f"approximation: {study.contact_approximation}, "
                 f"{1e3 * study.wheels[0].time_step:g} ms step." + spread_note(
                     study.spread_runs, "on explicit rollers the detent makes these figures "
                     "move with the rounding"), ""]
        detent_rows = [[f"{n}", f"{100 * d.sideways_deficit:.2f}%", f"{1e6 * d.ripple:.1f}",
                        f"{d.breakaway_predicted[1]:.3f} / {d.breakaway_measured[0]:.3f}",
                        f"{d.breakaway_predicted[2]:.3f} / {d.breakaway_measured[1]:.3f}"]
                       for n, d in zip(study.roller_counts, self.detents)]
        lines += markdown_table(["rollers N", "sideways limit 1 - sinc(pi/N)",
                                 "rolling-radius ripple [um]",
                                 "breakaway sideways [m/s^2] predicted / measured",
                                 "breakaway yaw [rad/s^2] predicted / measured"],
                                detent_rows) + [""]
        rows = []
        for case in study.cases:
            for alpha in study.alphas:
                for k, wheel in enumerate(study.wheels):
                    runs = self.with_spread(case, alpha, k)
                    if runs[0].failed:
                        rows.append([case, f"{alpha:g}", wheel.name,
                                     f"failed at {runs[0].failed_at:.2f} s"] + ["-"] * 4)
                        continue

                    def each(values, text):
                        return spread_text([values(run) for run in runs], text)

                    rows.append([case, f"{alpha:g}", wheel.name,
                                 ", ".join(each(lambda r: r.band_e[i], "{:.1e}".format)
                                           for i in range(3)),
                                 " / ".join(each(lambda r: r.settling_eta_bands[i],
                                                 format_seconds)
                                            for i in range(len(THRESHOLDS))),
                                 each(lambda r: r.max_slip_speed, format_number),
                                 each(lambda r: r.slip_fraction, "{:.1%}".format),
                                 ", ".join(each(lambda r: r.tail_max_abs_tau_bar[i],
                                                "{:.2g}".format) for i in range(3))])
        lines += markdown_table(["case", "alpha", "wheel", "final band e (x, y, theta)",
                                 "e settles to " + " / ".join(f"{t:g}" for t in THRESHOLDS),
                                 "max slip [m/s]", "slip fraction",
                                 "tail max |tau_bar| (x, y, theta)"], rows) + [""]
        if "roller_bands" in figure_paths:
            lines += [f"![roller bands]({figure_paths['roller_bands']})", ""]
        return lines

    def record(self) -> dict:
        study = self.study
        return {"cases": list(study.cases), "alphas": list(study.alphas),
                "wheels": [w.name for w in study.wheels],
                "contact_approximation": study.contact_approximation,
                "thresholds": list(THRESHOLDS), "runs": self.runs.tolist(),
                "detents": dict(zip((str(n) for n in study.roller_counts), self.detents)),
                "perturbation": PERTURBATION, "spread": self.spread.tolist()}


def detent_keeps_e_out(effects: RollerEffects, case: str, alpha: float) -> Finding | None:
    """On the carrier wheel e reaches 1e-6; on explicit rollers the detent keeps it out."""
    study = effects.study
    if not study.roller_counts:
        return None
    carrier = effects.run(case, alpha, 0)
    settles = {k: not run.failed and run.settling_eta_bands[0] is not None
               for k, run in enumerate(effects.runs[study.cases.index(case),
                                                    study.alphas.index(alpha)])}
    parts = []
    for k, n in enumerate(study.roller_counts, start=1):
        run = effects.run(case, alpha, k)
        if run.failed:
            parts.append(f"on {n} rollers the simulation fails at {run.failed_at:.2f} s")
            continue
        limit = effects.detents[k - 1].breakaway_limit()
        stalled = all(run.tail_max_abs_tau_bar[i] < limit[i] for i in range(3))
        parts.append(f"on {n} rollers it ends in a yaw band of {run.band_e[2]:.1e} rad, "
                     f"position {max(run.band_e[:2]):.1e} m ("
                     + ("reaches 1e-6" if settles[k] else "never 1e-6")
                     + ("; the law's tail commands lie below the measured breakaway"
                        if stalled else "") + ")")
    reference = ("fails" if carrier.failed else
                 f"yaw band {carrier.band_e[2]:.1e} rad, e "
                 + ("reaches 1e-6" if settles[0] else "never reaches 1e-6"))
    holds = settles[0] and not any(effects.run(case, alpha, k).failed or settles[k]
                                   for k in range(1, len(study.wheels)))
    return Finding(f"In {case} at alpha = {alpha:g} e reaches 1e-6 on the roller-carrier "
                   "wheel and the detent keeps it out on explicit rollers", holds,
                   f"Roller-carrier wheel: {reference}; " + "; ".join(parts) + ".",
                   headline=True)


def band_figure(effects: RollerEffects) -> Figure:
    """The final yaw band of each case and controller (bars) on each wheel, against the
    1e-6 settling band."""
    study = effects.study
    figure = Figure(figsize=(9, 5), layout="constrained")
    axes = figure.subplots()
    labels = [f"{case}\nalpha={alpha:g}" for case in study.cases for alpha in study.alphas]
    width = 0.8 / len(study.wheels)
    for k, wheel in enumerate(study.wheels):
        bands = [np.nan if run.failed else run.band_e[2]
                 for run in effects.runs[:, :, k].ravel()]
        axes.bar(np.arange(len(labels)) + (k - (len(study.wheels) - 1) / 2) * width,
                 np.nan_to_num(bands, nan=0.0), width, label=wheel.name, log=True)
    settling_line(axes, label="settling band 1e-6")
    axes.set_xticks(np.arange(len(labels)), labels, fontsize="small")
    axes.set_ylabel("final |e_theta| band [rad] (no bar: the run failed)")
    axes.legend(fontsize="small")
    axes.grid(True, axis="y", which="both", alpha=0.3)
    axes.set_title("Finite time on real rollers: the final yaw band on each wheel")
    return figure
