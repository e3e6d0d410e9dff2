"""The tuning of the baselines (beyond the paper): each baseline's one free parameter on
a small grid, chosen so that its Case 1 settling time of e into 1e-3 is closest to the
finite-time law's (the paper's gains); the baselines' defaults are the values this
study chooses, and its findings check that they still are.

A baseline joins with one entry of :data:`TUNING_GRIDS`: its parameter, the grid, the
spec of a grid value, and the default it ships with.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, ClassVar, Iterator

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator
from matplotlib.transforms import blended_transform_factory

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import ControllerSpec, FiniteTimeBackstepping
from fwmr_drake.drake.controllers import mpc, super_twisting
from fwmr_drake.drake.controllers.pid import TUNED_POLE, Pid, pole_gains
from fwmr_drake.drake.controllers.tvlqr import TUNED_POSE_WEIGHT, Tvlqr
from fwmr_drake.studies.base import Finding, Study, StudyResult, register
from fwmr_drake.studies.benchmark import BANDS, BenchmarkMetrics, BenchmarkRun
from fwmr_drake.viz.tables import format_seconds, markdown_table

TUNING_CASE = "case1"
TUNING_BAND = BANDS.index(1e-3)   # e's settling into 1e-3


@dataclass(frozen=True)
class TuningGrid:
    """One baseline's tuning: ``spec(value)`` for each ``value`` of ``values``, and the
    value its defaults use (``default``)."""

    parameter: str
    values: tuple[float, ...]
    spec: Callable[[float], ControllerSpec]
    default: float


def _pid(pole: float) -> Pid:
    kp, ki, kd = pole_gains(pole)
    return Pid(kp=kp, ki=ki, kd=kd)


#: Each baseline's grid, by controller name.
TUNING_GRIDS: dict[str, TuningGrid] = {
    "pid": TuningGrid("triple pole [rad/s]", (1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0), _pid,
                      TUNED_POLE),
    "tvlqr": TuningGrid("pose weight", (1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0),
                        lambda weight: Tvlqr(pose_weight=(weight,) * 3), TUNED_POSE_WEIGHT),
    "super-twisting": TuningGrid(
        "sliding gain [1/s]", (0.5, 1.0, 2.0, 4.0, 8.0, 16.0),
        lambda gain: super_twisting.SuperTwisting(sliding_gain=(gain,) * 3),
        super_twisting.TUNED_SLIDING_GAIN),
    "mpc": TuningGrid(
        "pose weight", (1.0, 10.0, 100.0, 1000.0, 10000.0),
        lambda weight: mpc.Mpc(position_weight=weight, heading_weight=weight),
        mpc.TUNED_POSE_WEIGHT),
}


def settling(metrics: BenchmarkMetrics) -> float:
    """e's settling time into 1e-3 [s]; inf for a run that never settled or failed."""
    if metrics.failed_at is not None or metrics.settling[TUNING_BAND] is None:
        return float("inf")
    return metrics.settling[TUNING_BAND]


@register("tuning", help="each baseline's parameter chosen on a grid to match the "
          "finite-time law's Case 1 settling time", order=100,
          title="Tuning of the baselines (beyond the paper)")
@dataclass(frozen=True)
class TuningStudy(Study):
    """The finite-time law on Case 1, then each baseline of :data:`TUNING_GRIDS` at each
    value of its grid, ``duration`` [s] each."""

    duration: float = 15.0

    name: ClassVar[str] = "tuning"

    def runs(self) -> list[tuple[str, float | None, ControllerSpec]]:
        """(controller, grid value, spec): the finite-time law first (value ``None``)."""
        return [("finite-time", None, FiniteTimeBackstepping())] + [
            (name, value, grid.spec(value)) for name, grid in TUNING_GRIDS.items()
            for value in grid.values]

    def tasks(self) -> list[BenchmarkRun]:
        return [BenchmarkRun(case_config(TUNING_CASE, duration=self.duration,
                                         controller=spec)) for *_, spec in self.runs()]

    def assemble(self, results: list[BenchmarkMetrics]) -> Tuning:
        target, *grid = (settling(m) for m in results)
        by_controller: dict[str, list[float]] = {name: [] for name in TUNING_GRIDS}
        for (name, _, _), value in zip(self.runs()[1:], grid):
            by_controller[name].append(value)
        return Tuning(study=self, target=target, settling=by_controller)


@dataclass
class Tuning(StudyResult):
    """The finite-time law's settling time ``target`` [s] and each baseline's over its
    grid (``settling[name]``, in the grid's order; inf: never)."""

    study: TuningStudy
    target: float
    settling: dict

    def chosen(self, name: str) -> float:
        """The grid value whose settling time is closest to the target (the first of
        equals)."""
        grid = TUNING_GRIDS[name]
        distance = [abs(value - self.target) for value in self.settling[name]]
        return grid.values[int(np.argmin(distance))]

    def findings(self) -> list[Finding]:
        return [Finding(
            claim=f"The {name} defaults use the grid's {grid.parameter} whose Case 1 "
                  "settling time to 1e-3 is closest to the finite-time law's",
            holds=self.chosen(name) == grid.default,
            evidence=f"chosen {self.chosen(name):g}, default {grid.default:g}; settling "
                     f"{format_seconds(self.settling[name][grid.values.index(self.chosen(name))])}"
                     f" against {format_seconds(self.target)}")
            for name, grid in TUNING_GRIDS.items()]

    def figures(self) -> Iterator[tuple[str, Figure]]:
        """Each baseline's settling time over its grid (a cross at the top: the run
        never settled), the finite-time law's, and the value chosen."""
        figure = Figure(figsize=(5 * len(TUNING_GRIDS), 3.9), layout="constrained")
        for axes, (name, grid) in zip(np.atleast_1d(figure.subplots(1, len(TUNING_GRIDS))),
                                      TUNING_GRIDS.items()):
            values, chosen = np.array(self.settling[name]), self.chosen(name)
            settled = np.isfinite(values)
            axes.semilogx(grid.values, np.where(settled, values, np.nan), "o-",
                          label="settling time")
            if not settled.all():
                axes.plot(np.array(grid.values)[~settled], np.full((~settled).sum(), 0.95),
                          "x", color="C0", markersize=9, label="never settled",
                          transform=blended_transform_factory(axes.transData,
                                                              axes.transAxes))
            axes.axhline(self.target, color="k", linewidth=0.8,
                         label=f"finite-time law: {format_seconds(self.target)}")
            axes.axvline(chosen, color="C3", linestyle="--", label=f"chosen: {chosen:g}")
            axes.set_xticks(grid.values, [f"{value:g}" for value in grid.values])
            axes.xaxis.set_minor_locator(NullLocator())
            axes.set_xlabel(grid.parameter)
            axes.set_ylabel("Case 1 settling of e to 1e-3 [s]")
            axes.set_title(name)
            axes.legend(fontsize="small")
        figure.suptitle("Tuning of the baselines: each takes the grid value whose Case 1 "
                        "settling time to 1e-3 is closest to the finite-time law's")
        yield "tuning", figure

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        lines = [f"## {self.study.title}", "",
                 f"Case 1, {self.study.duration:g} s. The finite-time law (the paper's "
                 f"gains) settles e into 1e-3 in {format_seconds(self.target)}; each "
                 "baseline takes the grid value closest to it.", ""]
        rows = [[name, grid.parameter, f"{value:g}",
                 format_seconds(settle if np.isfinite(settle) else None),
                 "chosen" if value == self.chosen(name) else ""]
                for name, grid in TUNING_GRIDS.items()
                for value, settle in zip(grid.values, self.settling[name])]
        lines += markdown_table(["controller", "parameter", "value", "settling 1e-3", ""],
                                rows)
        if "tuning" in figure_paths:
            lines += ["", f"![tuning]({figure_paths['tuning']})"]
        return lines + [""]

    def record(self) -> dict:
        return {"target": self.target,
                "settling": {name: list(values) for name, values in self.settling.items()},
                "chosen": {name: self.chosen(name) for name in TUNING_GRIDS}}
