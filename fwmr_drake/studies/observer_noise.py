"""The disturbance observer's filter time T_f against velocity-measurement noise.

A short T_f follows a disturbance quickly but passes the noise of the measured velocity,
differenced over a step, into the estimate and so into the command; a long one filters
it. The study measures the band and the control effort at each T_f against the noise
floor (the same law under the same noise, without disturbance or observer), checks
them against the filter's prediction, and recommends a T_f.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
from matplotlib.figure import Figure

from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import DEFAULT_PERIOD, FiniteTimeBackstepping, SimulationConfig
from fwmr_drake.core.control_law import DISCRETIZATIONS
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.observer import ObserverOptions
from fwmr_drake.core.validation import (require_choice, require_positive, require_vector,
                                        require_whole)
from fwmr_drake.studies.base import (Finding, Study, StudyResult, finding_lines, present,
                                     register)
from fwmr_drake.studies.runs import (MAX_SEED, RunSummary, column, listed, require_grid)
from fwmr_drake.viz.tables import markdown_table

# The study recommends the shortest T_f whose command TV stays within this fraction above
# the noise floor's (the same law under the same noise, without the disturbance and
# without the observer).
OBSERVER_TV_ALLOWANCE = 0.25
NOISE_FLOOR_RATIO = 1.5      # the observer "recovers the noise floor": band within 1.5x
ESTIMATE_NOISE_TOLERANCE = 0.15
ADDED_TV_TOLERANCE = 0.2     # the added-TV rule holds within 20% ...
ADDED_TV_FROM_PERIODS = 5    # ... for T_f of at least 5 sampling periods
DEFAULT_TIME_CONSTANTS = tuple(n * DEFAULT_PERIOD for n in (2, 3, 5, 7, 10, 15, 20))


def require_time_constant(name: str, value, period: float) -> float:
    """A filter time T_f [s]: finite and at least the sampling period (the filter gain
    h / T_f is then at most 1)."""
    value = require_positive(name, value)
    if value < period:
        raise ValueError(f"{name} must be >= the sampling period {period:g} s, "
                         f"got {value!r}")
    return value


def time_constant_text(value: float) -> str:
    """A filter time T_f for the report: ``0.05 s``."""
    return f"{value:g} s"


@register("observer_noise", help="the observer's T_f against velocity-measurement noise",
          order=90, title="The disturbance observer under velocity-measurement noise")
@dataclass(frozen=True)
class ObserverNoiseStudy(Study):
    """The disturbance observer's filter time T_f against velocity-measurement noise,
    on the planar plant (the batch simulator).

    For each noise level (the standard deviation of the noise on the measured nu [m/s,
    m/s, rad/s], one draw per sample; seeded, so every run at a level sees the same
    sequence) and each law discretization, three kinds of run of ``case``:

    * the noise floor: the law under the noise alone (no disturbance, no observer);
    * the law under a constant disturbance ``disturbance`` (a body acceleration d
      [m/s^2, m/s^2, rad/s^2], entering as the wheel torque J^T M_q d), without the
      observer;
    * the same with the observer, at each T_f of ``time_constants`` [s] (each at least
      the sampling period ``period``), its other options the defaults.
    """

    noise_levels: tuple[float, ...] = (1e-4, 1e-3)
    time_constants: tuple[float, ...] = DEFAULT_TIME_CONSTANTS
    discretizations: tuple[str, ...] = DISCRETIZATIONS
    disturbance: tuple[float, float, float] = (0.1, -0.05, 0.2)
    case: str = "case1"
    seed: int = 0
    period: float = DEFAULT_PERIOD

    def __post_init__(self) -> None:
        require_positive("period", self.period)
        object.__setattr__(self, "noise_levels",
                           require_grid("noise_levels", self.noise_levels))
        object.__setattr__(self, "time_constants", require_grid(
            "time_constants", self.time_constants,
            lambda name, value: require_time_constant(name, value, self.period)))
        object.__setattr__(self, "discretizations", tuple(self.discretizations))
        if not self.discretizations:
            raise ValueError("discretizations must not be empty")
        for method in self.discretizations:
            require_choice("discretizations", method, DISCRETIZATIONS)
        object.__setattr__(self, "disturbance",
                           require_vector("disturbance", self.disturbance, 3))
        object.__setattr__(self, "seed", require_whole("seed", self.seed, 0, MAX_SEED))
        case_config(self.case)   # a known case, or ValueError

    @property
    def columns(self) -> list[str]:
        """The label of each run at a noise level and discretization."""
        return ["noise floor", "no observer",
                *(f"T_f = {time_constant_text(t)}" for t in self.time_constants)]

    def _config(self, sigma: float, method: str, disturbed: bool,
                time_constant: float | None) -> SimulationConfig:
        base = case_config(self.case, period=self.period)
        torque = MecanumDynamics(base.robot).wheel_torques(np.array(self.disturbance))
        return base.with_changes(
            velocity_noise=sigma, noise_seed=self.seed,
            disturbance_torque=tuple(torque) if disturbed else (0.0,) * 4,
            controller=FiniteTimeBackstepping(
                discretization=method, observer="none" if time_constant is None else "dob",
                observer_options=ObserverOptions(time_constant)))

    def configs(self) -> list[SimulationConfig]:
        return [config for sigma in self.noise_levels for method in self.discretizations
                for config in (self._config(sigma, method, False, None),
                               self._config(sigma, method, True, None),
                               *(self._config(sigma, method, True, t)
                                 for t in self.time_constants))]

    def assemble(self, summaries: list[RunSummary]) -> ObserverNoiseTradeoff:
        shape = (len(self.noise_levels), len(self.discretizations), len(self.columns))

        def grid(values):
            return column(values).reshape(shape)

        observed = np.array([s.tail_std_d_hat for s in summaries
                             if s.tail_std_d_hat is not None], dtype=float)
        return ObserverNoiseTradeoff(
            study=self, band_e=grid(s.tail_max_norm_e for s in summaries),
            band_z2=grid(s.tail_max_norm_z2 for s in summaries),
            tv_total=grid(sum(s.metrics.tv_tau_bar) for s in summaries),
            settling_eta_1e2=grid(s.settling_eta_bands[2] for s in summaries),
            estimate_noise=observed.reshape(*shape[:2], len(self.time_constants), 3))

    @classmethod
    def add_arguments(cls, parser) -> None:
        parser.add_argument("--noise-levels", type=float, nargs="+", default=cls.noise_levels,
                            metavar="STD", help="standard deviations of the velocity "
                            f"noise, > 0 [m/s, rad/s] (default {listed(cls.noise_levels)})")
        parser.add_argument("--time-constants", type=float, nargs="+",
                            default=cls.time_constants, metavar="T_F",
                            help="the observer's filter times T_f [s], each >= the "
                                 f"sampling period {cls.period:g} s (default "
                                 f"{listed(cls.time_constants)})")
        parser.add_argument("--seed", type=int, default=cls.seed,
                            help="seed of the noise (default %(default)s)")

    @classmethod
    def from_arguments(cls, args) -> ObserverNoiseStudy:
        return cls(tuple(args.noise_levels), tuple(args.time_constants), seed=args.seed)


@dataclass
class ObserverNoiseTradeoff(StudyResult):
    """Arrays of shape (noise levels, discretizations, columns), the columns those of
    ``study.columns`` (noise floor, no observer, then each T_f): ``band_e``,
    ``band_z2`` (max ||e||, ||z2|| over the tail of the run), ``tv_total`` (the TV of
    tau_bar, summed over its components), ``settling_eta_1e2`` (e's settling into 1e-2,
    NaN: never); ``estimate_noise`` (noise levels, discretizations, T_f, 3): the standard
    deviation of d_hat over the tail."""

    study: ObserverNoiseStudy
    band_e: np.ndarray
    band_z2: np.ndarray
    tv_total: np.ndarray
    settling_eta_1e2: np.ndarray
    estimate_noise: np.ndarray

    @property
    def tv_ratio(self) -> np.ndarray:
        """Each column's TV over the noise floor's, (levels, discretizations, columns)."""
        return self.tv_total / self.tv_total[..., :1]

    @property
    def band_ratio(self) -> np.ndarray:
        """Each column's band max ||e|| over the noise floor's."""
        return self.band_e / self.band_e[..., :1]

    @property
    def samples(self) -> int:
        """The samples of each run."""
        return int(round(CASES[self.study.case].duration / self.study.period))

    def recommended_time_constant(self, allowance: float = OBSERVER_TV_ALLOWANCE
                                  ) -> list[list[float | None]]:
        """By noise level and discretization: the shortest T_f [s] of the grid whose TV
        stays within ``1 + allowance`` of the noise floor's, or ``None`` if none does."""
        times = np.array(self.study.time_constants)
        choices = []
        for row in self.tv_ratio[..., 2:]:
            choices.append([float(times[ratio <= 1.0 + allowance].min())
                            if np.any(ratio <= 1.0 + allowance) else None
                            for ratio in row])
        return choices

    def findings(self) -> list[Finding]:
        return present(observer_recovers_the_noise_floor(self),
                       estimate_noise_follows_the_filter(self),
                       observer_tv_follows_the_rule(self))

    def figures(self) -> Iterator[tuple[str, Figure]]:
        yield "observer_noise", tradeoff_figure(self)

    def section(self, figure_paths: dict[str, str]) -> list[str]:
        study = self.study
        lines = [f"## {study.title}", "",
                 f"{CASES[study.case].title} on the planar plant (batch simulator), a "
                 f"constant disturbance d = {tuple(study.disturbance)} (a body "
                 "acceleration), Gaussian noise on the measured nu (one draw per sample, "
                 f"seed {study.seed}, the same at every T_f), sampled every "
                 f"{study.period:g} s. Band: max ||e|| over the last 10% of the run; TV "
                 "of tau_bar summed over its components; the noise floor is the same law "
                 "under the same noise without the disturbance and without the observer. "
                 "d_hat's noise: the mean of its components' standard deviations over the "
                 "tail.", ""]
        rows = []
        for i, sigma in enumerate(study.noise_levels):
            for j, method in enumerate(study.discretizations):
                for k, label in enumerate(study.columns):
                    noise = (f"{np.mean(self.estimate_noise[i, j, k - 2]):.1e}" if k >= 2
                             else "-")
                    rows.append([f"{sigma:g}", method, label, f"{self.band_e[i, j, k]:.1e}",
                                 f"{self.band_z2[i, j, k]:.1e}",
                                 f"{self.tv_total[i, j, k]:.1f}",
                                 f"{self.tv_ratio[i, j, k]:.2f}", noise])
        lines += markdown_table(["noise [m/s]", "law", "run", "band ||e||", "band ||z2||",
                                 "TV", "TV / noise floor's", "d_hat noise"], rows) + [""]
        recommended = self.recommended_time_constant()
        parts = []
        for i, sigma in enumerate(study.noise_levels):
            for j, method in enumerate(study.discretizations):
                rule = added_tv(self.samples, sigma, 1.0) / (
                    OBSERVER_TV_ALLOWANCE * self.tv_total[i, j, 0])
                choice = recommended[i][j]
                parts.append(f"{method} law at {sigma:g} m/s: "
                             + (time_constant_text(choice) if choice is not None
                                else "none on the grid") + f" (the rule: {rule:.3f} s)")
        lines += finding_lines(self.findings())
        lines += ["", f"Recommended T_f: the shortest on the grid whose TV stays within "
                  f"{OBSERVER_TV_ALLOWANCE:.0%} of the noise floor's: " + "; ".join(parts)
                  + ". As a rule, T_f >= (6 / sqrt(pi)) N sigma / (a TV_floor) with "
                  f"a = {OBSERVER_TV_ALLOWANCE:g}, N the run's samples and TV_floor the TV "
                  "of the law under the noise alone: the T_f at which the TV the observer "
                  "adds (finding above) is the fraction a of the floor's. The band does not "
                  "set T_f on a constant disturbance (it stays near the noise floor at "
                  "every T_f); on roller wheels a long T_f lets the breakaway show in the "
                  "settling time (the real-wheel study measures how long a T_f the detent "
                  "allows).", ""]
        if "observer_noise" in figure_paths:
            lines += [f"![observer noise]({figure_paths['observer_noise']})", ""]
        return lines

    def record(self) -> dict:
        study = self.study
        return {"case": study.case, "noise_levels": list(study.noise_levels),
                "discretizations": list(study.discretizations),
                "time_constants": list(study.time_constants),
                "disturbance": list(study.disturbance), "seed": study.seed,
                "period": study.period, "columns": study.columns, "band_e": self.band_e,
                "band_z2": self.band_z2, "tv_total": self.tv_total,
                "tv_ratio": self.tv_ratio, "settling_eta_1e2": self.settling_eta_1e2,
                "estimate_noise": self.estimate_noise,
                "tv_allowance": OBSERVER_TV_ALLOWANCE,
                "recommended_time_constant": self.recommended_time_constant()}


# --------------------------------------------------------------------------- findings


def estimate_noise(gamma, sigma: float, period: float):
    """The standard deviation of each component of d_hat under white velocity noise of
    ``sigma`` per sample, for the filter gain gamma = h / T_f: the noise differenced over
    a step, sqrt(2) sigma / h, through the first-order filter,
    gamma sigma / h sqrt(2 / (2 - gamma))."""
    gamma = np.asarray(gamma, dtype=float)
    return gamma * sigma / period * np.sqrt(2.0 / (2.0 - gamma))


def added_tv(samples: int, sigma: float, time_constant):
    """The TV the observer adds to tau_bar over ``samples`` samples, for T_f [s] >> h:
    each sample moves each of the 3 components of d_hat by gamma times the differenced
    noise, whose mean magnitude is sqrt(2 / pi) sqrt(2) sigma / h, so the sum is
    (6 / sqrt(pi)) samples sigma / T_f."""
    return 6.0 / np.sqrt(np.pi) * samples * sigma / np.asarray(time_constant, dtype=float)


def observer_recovers_the_noise_floor(trade: ObserverNoiseTradeoff) -> Finding:
    observed, plain = trade.band_ratio[..., 2:], trade.band_ratio[..., 1]
    return Finding("Under velocity noise and a constant disturbance, the observer ends e "
                   f"within {NOISE_FLOOR_RATIO:g} times the band of the noise alone, at "
                   "every T_f", bool(np.all(observed <= NOISE_FLOOR_RATIO)),
                   f"Its band max ||e|| is {observed.min():.2f} to {observed.max():.2f} "
                   f"times the noise floor's, against {plain.min():.0f} to "
                   f"{plain.max():.0f} times without the observer.")


def estimate_noise_follows_the_filter(trade: ObserverNoiseTradeoff) -> Finding:
    study = trade.study
    gamma = study.period / np.array(study.time_constants)
    predicted = np.array([estimate_noise(gamma, sigma, study.period)
                          for sigma in study.noise_levels])[:, None, :, None]
    error = trade.estimate_noise / predicted - 1.0
    return Finding("The estimate's noise is the velocity noise differenced over a step and "
                   "filtered: gamma sigma / h sqrt(2 / (2 - gamma)) per component, within "
                   f"{ESTIMATE_NOISE_TOLERANCE:.0%}",
                   bool(np.all(np.abs(error) <= ESTIMATE_NOISE_TOLERANCE)),
                   f"Measured over predicted: {1 + error.min():.2f} to {1 + error.max():.2f} "
                   f"over {error.size} components and runs.")


def observer_tv_follows_the_rule(trade: ObserverNoiseTradeoff) -> Finding | None:
    study = trade.study
    times = np.array(study.time_constants)
    shortest = ADDED_TV_FROM_PERIODS * study.period
    long = times >= shortest
    if not long.any():
        return None
    measured = (trade.tv_total[..., 2:] - trade.tv_total[..., :1])[..., long]
    predicted = np.array([added_tv(trade.samples, sigma, times[long])
                          for sigma in study.noise_levels])[:, None, :]
    ratio = measured / predicted
    return Finding("The TV the observer adds to the noise floor's is (6 / sqrt(pi)) N sigma "
                   f"/ T_f (N samples) within {ADDED_TV_TOLERANCE:.0%}, for T_f >= "
                   f"{time_constant_text(shortest)} ({ADDED_TV_FROM_PERIODS} sampling "
                   "periods)", bool(np.all(np.abs(ratio - 1.0) <= ADDED_TV_TOLERANCE)),
                   f"Measured over predicted: {ratio.min():.2f} to {ratio.max():.2f}.")


# --------------------------------------------------------------------------- figures


def tradeoff_figure(trade: ObserverNoiseTradeoff) -> Figure:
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
        axes.set_xlabel("T_f [s]")
        axes.set_ylabel(f"{name} / the noise floor's")
        axes.grid(True, alpha=0.3)
        axes.legend(fontsize="small")
    figure.suptitle(f"Disturbance observer under velocity noise, {study.case}")
    return figure
