"""The controller benchmark (beyond the paper): every registered controller through the
same references, plants, conditions and seeds, measured alike, and a leaderboard.

A cell is a controller on a reference (the paper's point of Case 1 and S-curve of Case
2, a circle and a figure-eight), a plant, a condition and a seed:

* plants (:data:`BENCHMARK_PLANTS`): the planar plant, the multibody robot on
  roller-carrier wheels (``multibody``) and on 12 explicit rollers
  (``multibody-rollers12``), and the Gazebo-style plants;
* conditions (:data:`CONDITIONS`): ``nominal``; ``mass+20%`` and ``mass-20%``, the
  controller's model of the mass and the yaw inertia off by that factor
  (``controller_robot``); ``disturbance``, a constant wheel-torque disturbance;
  ``nexus``, the Nexus 4WD's sensors (:data:`fwmr_drake.core.sensors.SENSOR_PRESETS`:
  768-count encoders, a gyro, a one-sample delay) in place of the exact state. Another
  condition is one more entry of :data:`CONDITIONS` (a function of the config).
* seed 0 starts from the reference's own initial error; seed k > 0 scales each of its
  components by a factor drawn from [0.5, 1.5] with a random sign. The seed is also
  the run's noise seed (the gyro's, under ``nexus``).

Each run is measured on its pose error e (:class:`BenchmarkMetrics`); the leaderboard
gives each controller's median of each column over its cells, and the findings say
which controller wins each column. Planar runs of a controller with a batch form run in
the numpy batch (:func:`fwmr_drake.studies.runs.simulate_many`), all others in the
Drake diagram.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Callable, ClassVar, Iterator

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator, NullFormatter
from matplotlib.transforms import blended_transform_factory

from fwmr_drake.core.cases import at_rest_z2, case_config
from fwmr_drake.core.config import PLANTS, MultibodyRobotPlant, SimulationConfig
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.core.metrics import (STEADY_TAIL_FRACTION, settling_time, steady_band,
                                     total_variation)
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.sensors import SENSOR_PRESETS
from fwmr_drake.core.trajectories import CircleReference, FigureEightReference
from fwmr_drake.core.validation import require_choice, require_plain_numbers, require_positive
from fwmr_drake.drake.controllers import CONTROLLERS, controller_spec
from fwmr_drake.drake.diagrams import SimulationFailed
from fwmr_drake.studies.base import Finding, Study, StudyResult, register
from fwmr_drake.studies.runs import simulate_many
from fwmr_drake.viz.plots import exponent_labels
from fwmr_drake.viz.tables import markdown_table

BANDS = (1e-3, 1e-4)   # the settling bands of e the benchmark reports
DEFAULT_DURATION = 15.0
_CIRCLE_ERROR = (0.3, -0.3, 0.4)   # [m, m, rad] the initial error on the paths
DISTURBANCE_TAU_BAR = (0.2, -0.2, 0.5)   # [m/s^2, m/s^2, rad/s^2] the disturbance's


def _on_path(trajectory):
    def config(duration: float) -> SimulationConfig:
        base = case_config("case1", trajectory=trajectory, initial_error=_CIRCLE_ERROR,
                           duration=duration)
        return base.with_changes(initial_z2=at_rest_z2(trajectory, _CIRCLE_ERROR,
                                                       base.gains))
    return config


#: The references: name -> the run of the finite-time law on it, for a duration [s].
REFERENCES: dict[str, Callable[[float], SimulationConfig]] = {
    "point": lambda duration: case_config("case1", duration=duration),
    "s-curve": lambda duration: case_config("case2", duration=duration),
    "circle": _on_path(CircleReference()),
    "figure-eight": _on_path(FigureEightReference()),
}


def _mismatched(factor: float):
    def condition(config: SimulationConfig) -> SimulationConfig:
        robot = config.robot
        return config.with_changes(controller_robot=replace(
            robot, mass=robot.mass * factor, yaw_inertia=robot.yaw_inertia * factor))
    return condition


def _disturbed(config: SimulationConfig) -> SimulationConfig:
    torque = MecanumDynamics(config.robot).wheel_torques(np.array(DISTURBANCE_TAU_BAR))
    return config.with_changes(disturbance_torque=tuple(torque.tolist()))


def _sensed(config: SimulationConfig) -> SimulationConfig:
    return config.with_changes(sensors=SENSOR_PRESETS["nexus"])


#: The conditions: name -> how it changes a run.
CONDITIONS: dict[str, Callable[[SimulationConfig], SimulationConfig]] = {
    "nominal": lambda config: config,
    "mass+20%": _mismatched(1.2),
    "mass-20%": _mismatched(0.8),
    "disturbance": _disturbed,
    "nexus": _sensed,
}


_ROLLERS = MultibodyRobotPlant(wheels="rollers", rollers=12)
#: The plants: the config's, by name, and the multibody robot on 12 explicit rollers.
BENCHMARK_PLANTS = {**PLANTS, _ROLLERS.name: _ROLLERS}


def seeded_error(initial_error, seed: int) -> tuple[float, float, float]:
    """Seed 0: ``initial_error``; seed k: each component scaled by a factor drawn
    uniformly from [0.5, 1.5], with a random sign."""
    if seed == 0:
        return tuple(initial_error)
    rng = np.random.default_rng(seed)
    factors = rng.uniform(0.5, 1.5, 3) * rng.choice([-1.0, 1.0], 3)
    return tuple((np.asarray(initial_error) * factors).tolist())


@dataclass(frozen=True)
class BenchmarkMetrics:
    """One cell's measures of its pose error e (position in m, heading in rad).

    Attributes:
        failed_at: the time [s] a run that diverged or failed stopped at, else ``None``
            (and then every other field is ``None``).
        settling_1e-3, settling_1e-4 (``settling``): the settling times of e into each
            band of :data:`BANDS` [s], ``None``: never.
        rmse: the RMS of ||e|| over the run.
        max_error: the largest ||e|| over the second half of the run (the tracking, once
            the start is forgotten).
        tail_band: the largest |e_i| over the last 10% of the run.
        tv: the total variation of tau_bar, summed over its components.
        peak_torque: the largest |wheel torque| applied [N m].
        energy: the work of the wheel drives, int sum_i |tau_i rho'_i| dt [J].
        compute_median, compute_p99: the controller's compute time per step [s].
    """

    failed_at: float | None = None
    settling: tuple | None = None
    rmse: float | None = None
    max_error: float | None = None
    tail_band: float | None = None
    tv: float | None = None
    peak_torque: float | None = None
    energy: float | None = None
    compute_median: float | None = None
    compute_p99: float | None = None

    def to_data(self) -> dict:
        return asdict(self)

    @classmethod
    def from_data(cls, data) -> "BenchmarkMetrics":
        if not isinstance(data, dict) or set(data) != {f.name for f in fields(cls)}:
            raise ValueError("a benchmark cell has the wrong keys")
        for key, value in data.items():
            require_plain_numbers(key, value)
        return cls(**{key: tuple(value) if isinstance(value, list) else value
                      for key, value in data.items()})


def measure(result) -> BenchmarkMetrics:
    """The :class:`BenchmarkMetrics` of a run's Result."""
    t, e = result.t, result.e
    norm_e = np.linalg.norm(e, axis=1)
    wheel_speed = MecanumDynamics(result.config.robot).wheel_speeds(result.nu)
    power = np.sum(np.abs(result.wheel_torque * wheel_speed), axis=1)
    return BenchmarkMetrics(
        settling=tuple(settling_time(t, e, band) for band in BANDS),
        rmse=float(np.sqrt(np.mean(norm_e**2))),
        max_error=float(np.max(norm_e[len(t) // 2:])),
        tail_band=steady_band(e),
        tv=float(np.sum(total_variation(result.tau_bar))),
        peak_torque=result.metrics.max_abs_wheel_torque,
        energy=float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))),
        compute_median=result.compute.compute_per_step_median,
        compute_p99=result.compute.compute_per_step_p99)


@dataclass(frozen=True)
class BenchmarkRun:
    """A task: one cell's run, measured (:func:`measure`); a diverged or failed run is
    kept as the time it stopped at."""

    config: SimulationConfig

    def run(self) -> BenchmarkMetrics:
        try:
            return measure(simulate_many([self.config])[0])
        except DivergenceError as error:
            return BenchmarkMetrics(failed_at=error.time)
        except SimulationFailed as failure:
            return BenchmarkMetrics(failed_at=failure.time)

    def encode_result(self, metrics: BenchmarkMetrics) -> dict:
        return metrics.to_data()

    def decode_result(self, data) -> BenchmarkMetrics:
        return BenchmarkMetrics.from_data(data)


#: The leaderboard's columns: (label, how a cell gives it; lower is better).
COLUMNS: dict[str, Callable[[BenchmarkMetrics], float | None]] = {
    "settling 1e-3 [s]": lambda m: m.settling[0],
    "settling 1e-4 [s]": lambda m: m.settling[1],
    "RMSE ||e||": lambda m: m.rmse,
    "max ||e|| (2nd half)": lambda m: m.max_error,
    "tail band": lambda m: m.tail_band,
    "TV tau_bar": lambda m: m.tv,
    "peak torque [N m]": lambda m: m.peak_torque,
    "energy [J]": lambda m: m.energy,
    "compute median [s]": lambda m: m.compute_median,
    "compute p99 [s]": lambda m: m.compute_p99,
}


@register("benchmark", help="every registered controller on the same references, plants "
          "and conditions: a leaderboard", order=110,
          title="Controller benchmark (beyond the paper)")
@dataclass(frozen=True)
class BenchmarkStudy(Study):
    """Controllers x references x plants x conditions x seeds (module docstring), each
    run ``duration`` [s]."""

    controllers: tuple[str, ...] = tuple(CONTROLLERS)
    references: tuple[str, ...] = tuple(REFERENCES)
    plants: tuple[str, ...] = ("planar",)
    conditions: tuple[str, ...] = tuple(CONDITIONS)
    seeds: tuple[int, ...] = (0,)
    duration: float = DEFAULT_DURATION

    name: ClassVar[str] = "benchmark"

    def __post_init__(self) -> None:
        for field_name, known in (("controllers", CONTROLLERS), ("references", REFERENCES),
                                  ("plants", BENCHMARK_PLANTS), ("conditions", CONDITIONS)):
            values = getattr(self, field_name)
            if not values:
                raise ValueError(f"{field_name} must name at least one")
            for value in values:
                require_choice(field_name.removesuffix("s"), value, tuple(known))
            object.__setattr__(self, field_name, tuple(values))
        if not self.seeds or not all(isinstance(s, int) and s >= 0 for s in self.seeds):
            raise ValueError(f"seeds must be integers >= 0, got {self.seeds!r}")
        object.__setattr__(self, "seeds", tuple(self.seeds))
        require_positive("duration", self.duration)

    def cells(self) -> list[tuple[str, str, str, str, int]]:
        """(controller, reference, plant, condition, seed) of every run, in order."""
        return [(c, r, p, k, s) for c in self.controllers for r in self.references
                for p in self.plants for k in self.conditions for s in self.seeds]

    def config(self, controller: str, reference: str, plant: str, condition: str,
               seed: int) -> SimulationConfig:
        base = REFERENCES[reference](self.duration)
        error = seeded_error(base.initial_error, seed)
        config = base.with_changes(
            case=reference, initial_error=error, plant=BENCHMARK_PLANTS[plant],
            initial_z2=at_rest_z2(base.trajectory, error, base.gains) if seed else
            base.initial_z2, controller=controller_spec(controller), noise_seed=seed)
        return CONDITIONS[condition](config)

    def tasks(self) -> list[BenchmarkRun]:
        return [BenchmarkRun(self.config(*cell)) for cell in self.cells()]

    def assemble(self, results: list[BenchmarkMetrics]) -> Benchmark:
        return Benchmark(study=self, cells=self.cells(), results=list(results))

    @classmethod
    def add_arguments(cls, parser) -> None:
        for name, kind in (("controllers", str), ("references", str), ("plants", str),
                           ("conditions", str), ("seeds", int)):
            parser.add_argument(f"--{name}", type=kind, nargs="+",
                                default=getattr(cls, name),
                                help=f"the {name} (default "
                                     f"{' '.join(map(str, getattr(cls, name)))})"
                                .replace("%", "%%"))
        parser.add_argument("--duration", type=float, default=cls.duration,
                            help=f"each run's duration [s] (default {cls.duration:g})")

    @classmethod
    def from_arguments(cls, args) -> BenchmarkStudy:
        return cls(tuple(args.controllers), tuple(args.references), tuple(args.plants),
                   tuple(args.conditions), tuple(args.seeds), args.duration)


def _median(values) -> float | None:
    finite = [v for v in values if v is not None]
    return float(np.median(finite)) if finite else None


@dataclass
class Benchmark(StudyResult):
    """The cells and their measures, in the order of :meth:`BenchmarkStudy.cells`."""

    study: BenchmarkStudy
    cells: list
    results: list

    def of(self, controller: str) -> list[BenchmarkMetrics]:
        return [m for cell, m in zip(self.cells, self.results) if cell[0] == controller]

    def leaderboard(self) -> dict[str, dict[str, float | None]]:
        """controller -> column -> the median over its cells that ran to the end and
        reached the value (a settling that never happened is left out; see
        :meth:`settled_fraction`)."""
        return {c: {label: _median(get(m) for m in self.of(c) if m.failed_at is None)
                    for label, get in COLUMNS.items()} for c in self.study.controllers}

    def settled_fraction(self, controller: str, band: int = 0) -> float:
        """The fraction of a controller's cells whose e settled into BANDS[band]."""
        cells = self.of(controller)
        return sum(m.failed_at is None and m.settling[band] is not None
                   for m in cells) / len(cells)

    def winners(self) -> dict[str, str | None]:
        """column -> the controller with the lowest median (``None`` if no one has a
        value)."""
        board = self.leaderboard()
        best = {}
        for label in COLUMNS:
            scored = {c: row[label] for c, row in board.items() if row[label] is not None}
            best[label] = min(scored, key=scored.get) if scored else None
        return best

    def findings(self) -> list[Finding]:
        board, winners = self.leaderboard(), self.winners()
        paper = "finite-time"
        found = []
        for label, winner in winners.items():
            if paper not in board or winner is None:
                continue
            found.append(Finding(
                claim=f"The finite-time law has the best median {label} of the "
                      "controllers benchmarked",
                holds=winner == paper,
                evidence=f"best {winner} ({board[winner][label]:.3g}); finite-time "
                         + (f"{board[paper][label]:.3g}" if board[paper][label] is not None
                            else "no value"),
                headline=label.startswith("settling 1e-3")))
        failed = [c for c in self.study.controllers
                  if any(m.failed_at is not None for m in self.of(c))]
        found.append(Finding(claim="Every controller finishes every cell of the benchmark",
                             holds=not failed,
                             evidence=f"failed: {', '.join(failed)}" if failed
                             else f"{len(self.cells)} runs"))
        return found

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "benchmark", leaderboard_figure(self)

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        study = self.study
        board = self.leaderboard()
        header = ["controller", "settled 1e-3"] + list(COLUMNS)
        rows = [[c, f"{self.settled_fraction(c):.0%}"]
                + [f"{v:.3g}" if v is not None else "-" for v in board[c].values()]
                for c in study.controllers]
        lines = [f"## {study.title}", "",
                 f"{len(self.cells)} runs of {study.duration:g} s: controllers "
                 f"{', '.join(study.controllers)} on references "
                 f"{', '.join(study.references)}, plants {', '.join(study.plants)}, "
                 f"conditions {', '.join(study.conditions)}, seeds "
                 f"{', '.join(map(str, study.seeds))}. Each entry is the controller's "
                 "median over its cells (e is the pose error; a settling that never "
                 "happened is left out of the median and counted in the settled column). "
                 "Lower is better in every column.", ""]
        lines += markdown_table(header, rows)
        lines += ["", "Best per column: " + ", ".join(
            f"{label}: {winner}" for label, winner in self.winners().items()
            if winner is not None) + "."]
        if "benchmark" in figure_paths:
            lines += ["", f"![benchmark]({figure_paths['benchmark']})"]
        return lines + [""]

    def record(self) -> dict:
        return {"cells": [list(cell) for cell in self.cells],
                "results": [m.to_data() for m in self.results],
                "leaderboard": self.leaderboard(), "winners": self.winners()}


def leaderboard_figure(benchmark: Benchmark) -> Figure:
    """Each controller's median of each column, one panel a column: a marker per
    controller and a star on the column's best (:meth:`Benchmark.winners`), on a log
    scale (labelled at 1, 2 and 5 of each decade) where the medians span more than a
    decade. Markers, not bars: a bar's length on a log axis is set by where the axis
    starts. A controller without a median in a column (no cell settled, or every cell
    failed) is marked "none"."""
    board, winners = benchmark.leaderboard(), benchmark.winners()
    controllers = list(board)
    positions = np.arange(len(controllers))
    figure = Figure(figsize=(14, 6.5), layout="constrained")
    for axes, label in zip(figure.subplots(2, 5).ravel(), COLUMNS):
        values = np.array([np.nan if board[c][label] is None else board[c][label]
                           for c in controllers])
        known = np.isfinite(values)
        axes.plot(positions[known], values[known], "o", color="C0", markersize=7,
                  linestyle="none")
        if winners[label] is not None:
            best = controllers.index(winners[label])
            axes.plot(best, values[best], "*", color="C3", markeredgecolor="k",
                      markersize=16, linestyle="none")
        for position in positions[~known]:
            axes.text(position, 0.05, "none", ha="center", fontsize="x-small",
                      transform=blended_transform_factory(axes.transData, axes.transAxes))
        shown = values[known]
        if shown.size and shown.min() > 0.0 and shown.max() > 10.0 * shown.min():
            axes.set_yscale("log")   # labelled at 1, 2 and 5 of each decade
            axes.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            axes.yaxis.set_major_formatter(exponent_labels())
            axes.yaxis.set_minor_formatter(NullFormatter())
        axes.margins(y=0.12)   # the markers at the extremes whole
        axes.set_xticks(positions, controllers, rotation=45, fontsize="small")
        axes.set_xlim(-0.6, len(controllers) - 0.4)
        axes.set_title(label, fontsize="small")
        axes.grid(True, axis="y", alpha=0.3)
    figure.suptitle(
        f"Controller benchmark: each controller's median over its "
        f"{len(benchmark.cells) // len(controllers)} cells; lower is better, a star marks "
        "the best\n||e||: the norm of (e_x [m], e_y [m], e_theta [rad]) as numbers; tail "
        f"band: max |e_i| over the last {STEADY_TAIL_FRACTION:.0%} of a run; TV: of "
        "tau_bar's three components [m/s^2, m/s^2, rad/s^2], summed", fontsize="medium")
    return figure
