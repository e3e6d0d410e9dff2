"""The paper's parameter studies, and a sampling study beyond it.

Each study is a frozen dataclass of its parameters (validated on construction). Its
``configs()`` lists the closed-loop runs, :func:`run_study` simulates them through an
:class:`~fwmr_drake.app.execution.Execution` (in chunks, batched where the runs
share a batch key) and its ``assemble()`` turns the per-run summaries into a result
dataclass of arrays whose ``record()`` holds what is written to JSON.

* :class:`GainStudy`: the ``fig:3dmesh`` and ``tradeoff`` figures, a grid over
  K_eta = diag(l1, l1, l1/2), K_z = diag(l2, l2, l2/2) on Case 1.
* :class:`AlphaStudy`: the ``fig:alphaTV``, ``fig:alphaT`` and ``fig:robust2`` figures.
* :class:`DisturbanceStudy`: Monte Carlo over constant tau_bar_d with
  ||tau_bar_d|| <= Upsilon(D_eta, D_z), testing the corollary (eq. ``normbound``).
* :class:`MismatchStudy`: the controller's mass and yaw inertia off by up to 20%.
* :class:`SamplingStudy`: the control period against alpha.
* :class:`RollerStudy`: the cases on explicit-roller wheels against the roller-carrier
  wheel, and each wheel's detent (issue 12).
* :class:`DiscretizationStudy`: the explicit law against its implicit discretization,
  with and without the half-step prediction (issue 8).
* :class:`RealWheelStudy`: the paper's law against the implicit law with the disturbance
  observer on the carrier wheel and on explicit rollers (issue 14).
* :class:`ObserverNoiseStudy`: the observer's filter time T_f against velocity noise
  (issue 14).
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, fields, replace
from typing import Sequence

import numpy as np

from fwmr_drake.batch.simulator import MIN_BATCH, batch_key, simulate_batch
from fwmr_drake.core.bounds import disturbance_bound
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, DEFAULT_PERIOD,
                                    MultibodyRobotPlant, PlanarPlant, SimulationConfig)
from fwmr_drake.core.control_law import DISCRETIZATIONS, PREDICTIONS, ControlGains
from fwmr_drake.core.metrics import (NEIGHBOURHOOD_SIZE, TrackingMetrics, final_seconds,
                                     settling_time, steady_tail, wheel_slip_speed)
from fwmr_drake.core.model import MecanumDynamics, RobotParameters
from fwmr_drake.core.observer import OBSERVERS, ObserverOptions
from fwmr_drake.core.results import Result
from fwmr_drake.core.validation import (require_alpha, require_choice, require_non_negative,
                                        require_plain_numbers, require_positive,
                                        require_vector, require_whole)
from fwmr_drake.drake.diagrams import SimulationFailed, simulate
from fwmr_drake.drake.multibody.explicit_rollers import (DEFAULT_ROLLER_RADIUS,
                                                         breakaway_acceleration,
                                                         measure_breakaway_acceleration,
                                                         rolling_radius_ripple,
                                                         sideways_speed_deficit)

THRESHOLDS = (1e-6, 1e-4, 1e-2)   # the settling bands the summaries report
CHUNK_SIZE = 64                   # runs per task: one batch, and one cache entry
DEFAULT_LAMBDAS = tuple(float(x) for x in np.linspace(0.5, 5.0, 15))
DEFAULT_ALPHAS = tuple(float(x) for x in np.linspace(0.55, 1.0, 10))
MAX_GRID = 100                    # values along one axis of a study's grid
MAX_SAMPLES = 10_000              # disturbances per alpha
MAX_SEED = 2**32 - 1              # numpy's default_rng takes any seed in [0, MAX_SEED]
MAX_RUNS = 100_000                # runs in one study
LONG_STUDY = 1_000                # runs from which a study says up front how many


# --------------------------------------------------------------------------- runs


def simulate_many(configs: Sequence[SimulationConfig],
                  min_batch: int = MIN_BATCH) -> list[Result]:
    """Simulate any list of configurations with the faster driver for each; the results
    come back in the order of ``configs``.

    Planar configurations that share :func:`~fwmr_drake.batch.simulator.batch_key` run together in
    :func:`~fwmr_drake.batch.simulator.simulate_batch`, or one by one there if fewer than
    ``min_batch`` share it; other plants run in the Drake diagram
    (:func:`fwmr_drake.drake.diagrams.simulate`).
    """
    configs = list(configs)
    groups: dict[tuple, list[int]] = {}
    for index, config in enumerate(configs):
        groups.setdefault(batch_key(config), []).append(index)
    results: list[Result | None] = [None] * len(configs)
    for indices in groups.values():
        members = [configs[i] for i in indices]
        if not isinstance(members[0].plant, PlanarPlant):
            group_results = [simulate(config) for config in members]
        elif len(members) >= min_batch:
            group_results = simulate_batch(members)
        else:
            group_results = [simulate_batch([config])[0] for config in members]
        for index, result in zip(indices, group_results):
            results[index] = result
    return results


@dataclass(frozen=True)
class RunSummary:
    """What the studies keep of a run: its metrics and a few norms.

    Attributes:
        metrics: the run's :class:`~fwmr_drake.core.metrics.TrackingMetrics`.
        settling_eta_bands, settling_z2_bands: the settling times of e and z2 into
            each band of :data:`THRESHOLDS` (``None``: never).
        final_norm_e, final_norm_z2: ||e|| and ||z2|| at the end of the run.
        tail_max_norm_e, tail_max_norm_z2: their largest value over the tail of the
            run (its last ``STEADY_TAIL_FRACTION``).
        tail_rms_norm_e: the RMS of ||e|| over the tail.
        wall_time: the run's wall time [s].
        tail_std_d_hat: the standard deviation of each component of the observer's
            estimate d_hat over the tail (the estimate's noise), ``None`` for a run
            without the observer.
    """

    metrics: TrackingMetrics
    settling_eta_bands: tuple
    settling_z2_bands: tuple
    final_norm_e: float
    final_norm_z2: float
    tail_max_norm_e: float
    tail_max_norm_z2: float
    tail_rms_norm_e: float
    wall_time: float
    tail_std_d_hat: tuple | None = None

    @classmethod
    def of(cls, result: Result) -> "RunSummary":
        t, e, z2 = result.t, result.e, result.z2
        norm_e, norm_z2 = np.linalg.norm(e, axis=1), np.linalg.norm(z2, axis=1)
        tail = steady_tail(len(t))
        return cls(
            metrics=result.metrics,
            settling_eta_bands=tuple(settling_time(t, e, band) for band in THRESHOLDS),
            settling_z2_bands=tuple(settling_time(t, z2, band) for band in THRESHOLDS),
            final_norm_e=float(norm_e[-1]),
            final_norm_z2=float(norm_z2[-1]),
            tail_max_norm_e=float(norm_e[tail].max()),
            tail_max_norm_z2=float(norm_z2[tail].max()),
            tail_rms_norm_e=float(np.sqrt(np.mean(norm_e[tail] ** 2))),
            wall_time=result.wall_time,
            tail_std_d_hat=(tuple(np.std(result.extra["d_hat"][tail], axis=0).tolist())
                            if "d_hat" in result.extra else None))

    def to_data(self) -> dict:
        """Plain data for the cache: the metrics' fields beside the others."""
        data = {name: getattr(self, name) for name in _SUMMARY_FIELDS}
        return {**asdict(self.metrics), **data}

    @classmethod
    def from_data(cls, data) -> "RunSummary":
        """The inverse of :meth:`to_data`; ``ValueError`` if ``data`` does not fit."""
        metric_fields = [f.name for f in fields(TrackingMetrics)]
        if not isinstance(data, dict) or set(data) != {*metric_fields, *_SUMMARY_FIELDS}:
            raise ValueError("a run summary has the wrong keys")
        for key, value in data.items():
            require_plain_numbers(key, value)
        metrics = TrackingMetrics(**{name: data[name] for name in metric_fields})
        return cls(metrics, **{name: tuple(data[name]) if isinstance(data[name], list)
                               else data[name] for name in _SUMMARY_FIELDS})


_SUMMARY_FIELDS = ("settling_eta_bands", "settling_z2_bands", "final_norm_e",
                   "final_norm_z2", "tail_max_norm_e", "tail_max_norm_z2",
                   "tail_rms_norm_e", "wall_time", "tail_std_d_hat")


@dataclass(frozen=True)
class SimulationChunk:
    """A task: simulate these runs (batched where it pays) and summarise each."""

    configs: tuple[SimulationConfig, ...]

    def run(self) -> list[RunSummary]:
        return [RunSummary.of(result) for result in simulate_many(self.configs)]

    def encode_result(self, summaries: list[RunSummary]) -> list[dict]:
        return [summary.to_data() for summary in summaries]

    def decode_result(self, data) -> list[RunSummary]:
        """One :class:`RunSummary` per config from ``data``, else ``ValueError``."""
        if not isinstance(data, list) or len(data) != len(self.configs):
            raise ValueError(f"expected a list of {len(self.configs)} run summaries")
        return [RunSummary.from_data(summary) for summary in data]


def chunk_configs(configs: Sequence[SimulationConfig],
                  size: int = CHUNK_SIZE) -> list[SimulationChunk]:
    """Split runs into tasks of at most ``size`` runs that share a batch key, in a
    deterministic order (so the same study always makes the same tasks)."""
    groups: dict[tuple, list[SimulationConfig]] = {}
    for config in configs:
        groups.setdefault(batch_key(config), []).append(config)
    return [SimulationChunk(tuple(group[i:i + size]))
            for group in groups.values() for i in range(0, len(group), size)]


def run_configs(configs: Sequence[SimulationConfig], execution,
                description: str = "runs") -> list[RunSummary]:
    """The :class:`RunSummary` of every run, in the order of ``configs``."""
    configs = list(configs)
    chunks = chunk_configs(configs)
    summaries: dict[SimulationConfig, RunSummary] = {}
    for chunk, results in zip(chunks, execution.map(chunks, description)):
        summaries.update(zip(chunk.configs, results))
    return [summaries[config] for config in configs]


def run_study(study, execution):
    """Run every configuration of ``study`` (or, for a study with ``tasks()`` of its
    own, those tasks) and return its assembled result.

    Raises:
        ValueError: if the study has more than :data:`MAX_RUNS` runs.
    """
    if hasattr(study, "tasks"):
        return study.assemble(execution.map(study.tasks(), study.name))
    configs = study.configs()
    if len(configs) > MAX_RUNS:
        raise ValueError(f"study {study.name} has {len(configs)} runs; at most {MAX_RUNS} "
                         "are allowed")
    if len(configs) >= LONG_STUDY and execution.progress:
        print(f"study {study.name}: {len(configs)} runs in {len(chunk_configs(configs))} "
              "tasks; the progress bar estimates the time", file=sys.stderr, flush=True)
    return study.assemble(run_configs(configs, execution, study.name))


def _require_grid(name: str, values, check=require_positive) -> tuple[float, ...]:
    """``values`` as a non-empty tuple of floats, each passed through
    ``check(name, value)`` (by default: finite and > 0)."""
    values = tuple(values)
    if not 1 <= len(values) <= MAX_GRID:
        raise ValueError(f"{name} must not be empty" if not values else
                         f"{name} must hold 1 to {MAX_GRID} values, got {len(values)}")
    return tuple(check(name, value) for value in values)


def _require_alphas(values) -> tuple[float, ...]:
    return _require_grid("alphas", values, lambda name, alpha: require_alpha(alpha, name))


def _column(values, none=np.nan) -> np.ndarray:
    """``values`` as a float array, None becoming ``none`` (NaN for a settling that never
    happened)."""
    return np.array([none if v is None else v for v in values], dtype=float)


# --------------------------------------------------------------------------- gains


@dataclass(frozen=True)
class GainStudy:
    """The gain surface on a case: K_eta = diag(l1, l1, l1/2), K_z = diag(l2, l2, l2/2)."""

    lambdas_eta: tuple[float, ...] = DEFAULT_LAMBDAS
    lambdas_z: tuple[float, ...] = DEFAULT_LAMBDAS
    alpha: float = 0.75
    case: str = "case1"
    period: float = DEFAULT_PERIOD
    discretization: str = "explicit"

    name = "gains"

    def __post_init__(self) -> None:
        object.__setattr__(self, "lambdas_eta", _require_grid("lambdas_eta", self.lambdas_eta))
        object.__setattr__(self, "lambdas_z", _require_grid("lambdas_z", self.lambdas_z))
        object.__setattr__(self, "alpha", require_alpha(self.alpha))
        require_non_negative("period", self.period)
        require_choice("discretization", self.discretization, DISCRETIZATIONS)

    def configs(self) -> list[SimulationConfig]:
        return [case_config(self.case, period=self.period, gains=ControlGains(
                    self.alpha, (l1, l1, 0.5 * l1), (l2, l2, 0.5 * l2)),
                    discretization=self.discretization)
                for l1 in self.lambdas_eta for l2 in self.lambdas_z]

    def assemble(self, summaries: list[RunSummary]) -> "GainSurface":
        shape = (len(self.lambdas_eta), len(self.lambdas_z))

        def grid(values):
            return _column(values).reshape(shape)

        tv = [grid(s.metrics.tv_tau_bar[i] for s in summaries) for i in range(3)]
        return GainSurface(
            study=self, bound_T=grid(s.metrics.bound_T for s in summaries),
            settling_eta=grid(s.metrics.settling_time_eta for s in summaries),
            settling_eta_1e4=grid(s.settling_eta_bands[1] for s in summaries),
            settling_z2_1e4=grid(s.settling_z2_bands[1] for s in summaries),
            tv_total=tv[0] + tv[1] + tv[2])


@dataclass
class GainSurface:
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

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
        return {"lambdas_eta": list(self.study.lambdas_eta),
                "lambdas_z": list(self.study.lambdas_z), "alpha": self.study.alpha,
                "case": self.study.case, "bound_T": self.bound_T,
                "settling_eta": self.settling_eta,
                "settling_eta_1e4": self.settling_eta_1e4,
                "settling_z2_1e4": self.settling_z2_1e4,
                "tv_total": self.tv_total}


# --------------------------------------------------------------------------- alpha


@dataclass(frozen=True)
class AlphaStudy:
    """The alpha sweep on a case with the paper's gains."""

    alphas: tuple[float, ...] = DEFAULT_ALPHAS
    case: str = "case1"
    period: float = DEFAULT_PERIOD
    neighbourhood: float = NEIGHBOURHOOD_SIZE

    name = "alpha"

    def __post_init__(self) -> None:
        object.__setattr__(self, "alphas", _require_alphas(self.alphas))
        require_non_negative("period", self.period)
        require_positive("neighbourhood", self.neighbourhood)

    def configs(self) -> list[SimulationConfig]:
        return [case_config(self.case, alpha=alpha, period=self.period)
                for alpha in self.alphas]

    def assemble(self, summaries: list[RunSummary]) -> "AlphaSweep":
        delta = self.neighbourhood
        upsilon = np.array([disturbance_bound(delta, delta, ControlGains(alpha))
                            for alpha in self.alphas])
        asymptotic = disturbance_bound(delta, delta, ControlGains(1.0))
        tv = np.stack([_column(s.metrics.tv_tau_bar[i] for s in summaries)
                       for i in range(3)], axis=1)
        return AlphaSweep(
            study=self, alphas=np.array(self.alphas),
            bound_T=_column(s.metrics.bound_T for s in summaries),
            settling_eta=_column(s.metrics.settling_time_eta for s in summaries),
            settling_z2_1e4=_column(s.settling_z2_bands[1] for s in summaries),
            tv=tv, upsilon=upsilon, upsilon_normalised=upsilon / asymptotic,
            steady_band_z2=_column(s.metrics.steady_band_z2 for s in summaries))


@dataclass
class AlphaSweep:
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

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
        return {"case": self.study.case, "neighbourhood": self.study.neighbourhood,
                "alphas": self.alphas, "bound_T": self.bound_T,
                "settling_eta": self.settling_eta,
                "settling_z2_1e4": self.settling_z2_1e4, "tv": self.tv,
                "tv_total": self.tv_total, "upsilon": self.upsilon,
                "upsilon_normalised": self.upsilon_normalised,
                "steady_band_z2": self.steady_band_z2}


# --------------------------------------------------------------------------- robustness


@dataclass(frozen=True)
class DisturbanceStudy:
    """Constant body-frame disturbances tau_bar_d drawn uniformly in the ball
    ||tau_bar_d|| <= scale * Upsilon(D_eta, D_z), for each alpha (seeded). With
    ``bound_alpha`` set, every alpha faces the ball of Upsilon at that alpha instead
    (the same disturbances for all, to compare the controllers).

    A disturbance tau_bar_d = B tau_d enters the plant as the wheel torque
    tau_d = J^T M_q tau_bar_d. A run "ends inside N" when ||e|| <= D_eta and
    ||z2|| <= D_z over the whole tail of the run (its last ``STEADY_TAIL_FRACTION``).
    With ``observer="dob"`` the law cancels the disturbance observer's estimate
    (:mod:`fwmr_drake.core.observer`, default options).
    """

    alphas: tuple[float, ...] = (0.75, 1.0)
    samples: int = 200
    delta_eta: float = NEIGHBOURHOOD_SIZE
    delta_z: float = NEIGHBOURHOOD_SIZE
    scale: float = 1.0
    seed: int = 0
    case: str = "case1"
    period: float = DEFAULT_PERIOD
    bound_alpha: float | None = None
    discretization: str = "explicit"
    observer: str = "none"

    name = "disturbance"

    def __post_init__(self) -> None:
        object.__setattr__(self, "alphas", _require_alphas(self.alphas))
        object.__setattr__(self, "samples", require_whole("samples", self.samples, 1,
                                                          MAX_SAMPLES))
        object.__setattr__(self, "seed", require_whole("seed", self.seed, 0, MAX_SEED))
        for name in ("delta_eta", "delta_z", "scale"):
            require_positive(name, getattr(self, name))
        require_non_negative("period", self.period)
        if self.bound_alpha is not None:
            require_alpha(self.bound_alpha)
        require_choice("discretization", self.discretization, DISCRETIZATIONS)
        require_choice("observer", self.observer, OBSERVERS)

    def upsilon(self, alpha: float) -> float:
        """The radius of the disturbance ball the controller with ``alpha`` faces."""
        return disturbance_bound(self.delta_eta, self.delta_z,
                                 ControlGains(self.bound_alpha or alpha))

    def disturbances(self) -> np.ndarray:
        """tau_bar_d, shape (len(alphas), samples, 3): the same unit directions and
        radii for every alpha, scaled by each alpha's Upsilon."""
        rng = np.random.default_rng(self.seed)
        directions = rng.normal(size=(self.samples, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        radii = rng.uniform(size=(self.samples, 1)) ** (1.0 / 3.0)
        return np.stack([self.scale * self.upsilon(alpha) * radii * directions
                         for alpha in self.alphas])

    def configs(self) -> list[SimulationConfig]:
        base = case_config(self.case, period=self.period)
        to_wheels = MecanumDynamics(base.robot).wheel_torques
        return [case_config(self.case, alpha=alpha, period=self.period,
                            disturbance_torque=tuple(to_wheels(tau_bar_d)),
                            discretization=self.discretization,
                            observer=self.observer)
                for alpha, row in zip(self.alphas, self.disturbances()) for tau_bar_d in row]

    def assemble(self, summaries: list[RunSummary]) -> "DisturbanceRobustness":
        shape = (len(self.alphas), self.samples)
        tail_e = _column(s.tail_max_norm_e for s in summaries).reshape(shape)
        tail_z2 = _column(s.tail_max_norm_z2 for s in summaries).reshape(shape)
        return DisturbanceRobustness(
            study=self, tau_bar_d=self.disturbances(),
            upsilon=np.array([self.upsilon(a) for a in self.alphas]),
            inside=(tail_e <= self.delta_eta) & (tail_z2 <= self.delta_z),
            final_norm_e=_column(s.final_norm_e for s in summaries).reshape(shape),
            final_norm_z2=_column(s.final_norm_z2 for s in summaries).reshape(shape),
            tail_max_norm_e=tail_e, tail_max_norm_z2=tail_z2)


@dataclass
class DisturbanceRobustness:
    """Arrays of shape (len(alphas), samples) (``tau_bar_d``: (..., 3))."""

    study: DisturbanceStudy
    tau_bar_d: np.ndarray
    upsilon: np.ndarray
    inside: np.ndarray
    final_norm_e: np.ndarray
    final_norm_z2: np.ndarray
    tail_max_norm_e: np.ndarray
    tail_max_norm_z2: np.ndarray

    @property
    def fraction_inside(self) -> np.ndarray:
        return self.inside.mean(axis=1)

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
        study = self.study
        return {
            "case": study.case, "alphas": list(study.alphas), "samples": study.samples,
            "seed": study.seed, "delta_eta": study.delta_eta, "delta_z": study.delta_z,
            "scale": study.scale, "bound_alpha": study.bound_alpha,
            "observer": study.observer, "upsilon": self.upsilon,
            "fraction_inside": self.fraction_inside,
            "worst_final_norm_e": self.final_norm_e.max(axis=1),
            "worst_final_norm_z2": self.final_norm_z2.max(axis=1),
            "worst_tail_norm_e": self.tail_max_norm_e.max(axis=1),
            "worst_tail_norm_z2": self.tail_max_norm_z2.max(axis=1)}


@dataclass(frozen=True)
class MismatchStudy:
    """The controller's model with the mass and the yaw inertia scaled by factors (the
    plant keeps the true values), on Case 2."""

    mass_factors: tuple[float, ...] = (0.8, 0.9, 1.0, 1.1, 1.2)
    inertia_factors: tuple[float, ...] = (0.8, 1.0, 1.2)
    alphas: tuple[float, ...] = (0.75, 1.0)
    case: str = "case2"
    period: float = DEFAULT_PERIOD
    discretization: str = "explicit"

    name = "mismatch"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass_factors",
                           _require_grid("mass_factors", self.mass_factors))
        object.__setattr__(self, "inertia_factors",
                           _require_grid("inertia_factors", self.inertia_factors))
        object.__setattr__(self, "alphas", _require_alphas(self.alphas))
        require_non_negative("period", self.period)
        require_choice("discretization", self.discretization, DISCRETIZATIONS)

    def configs(self) -> list[SimulationConfig]:
        robot = case_config(self.case).robot
        return [case_config(self.case, alpha=alpha, period=self.period,
                            controller_robot=replace(robot, mass=robot.mass * fm,
                                                     yaw_inertia=robot.yaw_inertia * fi),
                            discretization=self.discretization)
                for alpha in self.alphas for fm in self.mass_factors
                for fi in self.inertia_factors]

    def assemble(self, summaries: list[RunSummary]) -> "ParametricMismatch":
        shape = (len(self.alphas), len(self.mass_factors), len(self.inertia_factors))
        return ParametricMismatch(
            study=self,
            tail_max_norm_e=_column(s.tail_max_norm_e for s in summaries).reshape(shape),
            tail_rms_norm_e=_column(s.tail_rms_norm_e for s in summaries).reshape(shape),
            settling_eta_1e2=_column(s.settling_eta_bands[2] for s in summaries
                                     ).reshape(shape))


@dataclass
class ParametricMismatch:
    """Arrays of shape (len(alphas), len(mass_factors), len(inertia_factors)): the
    tracking error over the tail of the run, and the settling of e into 1e-2."""

    study: MismatchStudy
    tail_max_norm_e: np.ndarray
    tail_rms_norm_e: np.ndarray
    settling_eta_1e2: np.ndarray

    def matched(self) -> tuple[int, int]:
        """The indices of the matched model (factors 1, 1), if on the grid."""
        return (self.study.mass_factors.index(1.0), self.study.inertia_factors.index(1.0))

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
        study = self.study
        return {"case": study.case, "alphas": list(study.alphas),
                "mass_factors": list(study.mass_factors),
                "inertia_factors": list(study.inertia_factors),
                "tail_max_norm_e": self.tail_max_norm_e,
                "tail_rms_norm_e": self.tail_rms_norm_e,
                "settling_eta_1e2": self.settling_eta_1e2}


# --------------------------------------------------------------------------- sampling


@dataclass(frozen=True)
class SamplingStudy:
    """The control period (0 is continuous control) against alpha, on a case."""

    periods: tuple[float, ...] = (0.0, 0.002, 0.005, 0.01, 0.015, 0.02)
    alphas: tuple[float, ...] = (0.6, 0.75, 0.9, 1.0)
    case: str = "case1"
    duration: float = 20.0

    name = "sampling"

    def __post_init__(self) -> None:
        object.__setattr__(self, "periods",
                           _require_grid("periods", self.periods, require_non_negative))
        object.__setattr__(self, "alphas", _require_alphas(self.alphas))
        require_positive("duration", self.duration)

    def configs(self) -> list[SimulationConfig]:
        return [case_config(self.case, alpha=alpha, period=period, duration=self.duration)
                for period in self.periods for alpha in self.alphas]

    def assemble(self, summaries: list[RunSummary]) -> "SamplingEffects":
        shape = (len(self.periods), len(self.alphas))

        def grid(values):
            return _column(values).reshape(shape)

        return SamplingEffects(
            study=self, band_eta=grid(s.metrics.steady_band_eta for s in summaries),
            band_z2=grid(s.metrics.steady_band_z2 for s in summaries),
            settling_eta=np.stack([grid(s.settling_eta_bands[i] for s in summaries)
                                   for i in range(len(THRESHOLDS))], axis=-1),
            settling_z2=np.stack([grid(s.settling_z2_bands[i] for s in summaries)
                                  for i in range(len(THRESHOLDS))], axis=-1))


@dataclass
class SamplingEffects:
    """``band_*``: (len(periods), len(alphas)), the largest |component| over the tail of
    the run. ``settling_*``: (..., len(THRESHOLDS)), NaN where never settled."""

    study: SamplingStudy
    band_eta: np.ndarray
    band_z2: np.ndarray
    settling_eta: np.ndarray
    settling_z2: np.ndarray

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
        study = self.study
        return {"case": study.case, "periods": list(study.periods),
                "alphas": list(study.alphas), "thresholds": list(THRESHOLDS),
                "band_eta": self.band_eta, "band_z2": self.band_z2,
                "settling_eta": self.settling_eta,
                "settling_z2": self.settling_z2}



# --------------------------------------------------------------------------- observer

# The observer-noise study recommends the shortest T_f whose command TV stays within this
# fraction above the noise floor's (the same law under the same noise, without the
# disturbance and without the observer).
OBSERVER_TV_ALLOWANCE = 0.25


@dataclass(frozen=True)
class ObserverNoiseStudy:
    """The disturbance observer's filter time T_f against velocity-measurement noise
    (issue 14), on the planar plant (the batch simulator).

    For each noise level (the standard deviation of the noise on the measured nu [m/s,
    m/s, rad/s], one draw per sample; seeded, so every run at a level sees the same
    sequence) and each law discretization, three kinds of run of ``case``:

    * the noise floor: the law under the noise alone (no disturbance, no observer);
    * the law under a constant disturbance ``disturbance`` (a body acceleration d
      [m/s^2, m/s^2, rad/s^2], entering as the wheel torque J^T M_q d), without the
      observer;
    * the same with the observer, at each T_f of ``time_constants`` (in sampling
      periods, >= 1), its other options the defaults.
    """

    noise_levels: tuple[float, ...] = (1e-4, 1e-3)
    time_constants: tuple[float, ...] = (2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0)
    discretizations: tuple[str, ...] = DISCRETIZATIONS
    disturbance: tuple[float, float, float] = (0.1, -0.05, 0.2)
    case: str = "case1"
    seed: int = 0
    period: float = DEFAULT_PERIOD

    name = "observer_noise"

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_levels",
                           _require_grid("noise_levels", self.noise_levels))
        object.__setattr__(self, "time_constants", _require_grid(
            "time_constants", self.time_constants, _require_at_least_one))
        object.__setattr__(self, "discretizations", tuple(self.discretizations))
        if not self.discretizations:
            raise ValueError("discretizations must not be empty")
        for method in self.discretizations:
            require_choice("discretizations", method, DISCRETIZATIONS)
        object.__setattr__(self, "disturbance",
                           require_vector("disturbance", self.disturbance, 3))
        object.__setattr__(self, "seed", require_whole("seed", self.seed, 0, MAX_SEED))
        require_positive("period", self.period)
        case_config(self.case)   # a known case, or ValueError

    @property
    def columns(self) -> list[str]:
        """The label of each run at a noise level and discretization."""
        return ["noise floor", "no observer",
                *(f"T_f = {n:g} h" for n in self.time_constants)]

    def _config(self, sigma: float, method: str, disturbed: bool,
                time_constant: float | None) -> SimulationConfig:
        base = case_config(self.case, period=self.period)
        torque = MecanumDynamics(base.robot).wheel_torques(np.array(self.disturbance))
        return base.with_changes(
            velocity_noise=sigma, noise_seed=self.seed, discretization=method,
            disturbance_torque=tuple(torque) if disturbed else (0.0,) * 4,
            observer="none" if time_constant is None else "dob",
            observer_options=ObserverOptions(
                None if time_constant is None else time_constant * self.period))

    def configs(self) -> list[SimulationConfig]:
        return [config for sigma in self.noise_levels for method in self.discretizations
                for config in (self._config(sigma, method, False, None),
                               self._config(sigma, method, True, None),
                               *(self._config(sigma, method, True, n)
                                 for n in self.time_constants))]

    def assemble(self, summaries: list[RunSummary]) -> "ObserverNoiseTradeoff":
        shape = (len(self.noise_levels), len(self.discretizations), len(self.columns))

        def grid(values):
            return _column(values).reshape(shape)

        observed = np.array([s.tail_std_d_hat for s in summaries
                             if s.tail_std_d_hat is not None], dtype=float)
        return ObserverNoiseTradeoff(
            study=self, band_e=grid(s.tail_max_norm_e for s in summaries),
            band_z2=grid(s.tail_max_norm_z2 for s in summaries),
            tv_total=grid(sum(s.metrics.tv_tau_bar) for s in summaries),
            settling_eta_1e2=grid(s.settling_eta_bands[2] for s in summaries),
            estimate_noise=observed.reshape(*shape[:2], len(self.time_constants), 3))


def _require_at_least_one(name: str, value) -> float:
    value = require_positive(name, value)
    if value < 1.0:
        raise ValueError(f"{name} must be >= 1 sampling period, got {value!r}")
    return value


@dataclass
class ObserverNoiseTradeoff:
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

    def recommended_time_constant(self, allowance: float = OBSERVER_TV_ALLOWANCE
                                  ) -> list[list[float | None]]:
        """By noise level and discretization: the shortest T_f [sampling periods] of the
        grid whose TV stays within ``1 + allowance`` of the noise floor's, or ``None``
        if none does."""
        times = np.array(self.study.time_constants)
        choices = []
        for row in self.tv_ratio[..., 2:]:
            choices.append([float(times[ratio <= 1.0 + allowance].min())
                            if np.any(ratio <= 1.0 + allowance) else None
                            for ratio in row])
        return choices

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
        study = self.study
        return {"case": study.case, "noise_levels": list(study.noise_levels),
                "discretizations": list(study.discretizations),
                "time_constants_periods": list(study.time_constants),
                "disturbance": list(study.disturbance), "seed": study.seed,
                "period": study.period, "columns": study.columns, "band_e": self.band_e,
                "band_z2": self.band_z2, "tv_total": self.tv_total,
                "tv_ratio": self.tv_ratio, "settling_eta_1e2": self.settling_eta_1e2,
                "estimate_noise": self.estimate_noise,
                "tv_allowance": OBSERVER_TV_ALLOWANCE,
                "recommended_time_constant_periods": self.recommended_time_constant()}


# --------------------------------------------------------------------------- rollers


@dataclass(frozen=True)
class RollerRun:
    """A task: one closed-loop run on the multibody plant, summarised for the roller
    studies; a run that Drake cannot finish is kept as the time it failed at.

    The summary's bands (max |e_i|, max |z2_i|, max |tau_bar_i| per component) are taken
    over the run's tail: its last ``tail_seconds``, or with ``None`` its last
    ``STEADY_TAIL_FRACTION``; ``settling_eta_bands`` are e's settling times into each
    band of ``thresholds`` (``None``: never); ``tail_mean_d_hat`` is the observer's mean
    estimate over the tail (``None`` without the observer), ``tail_mean_slip_speed`` the
    wheels' mean sliding speed over the tail (their creep, [m/s]).
    """

    config: SimulationConfig
    thresholds: tuple[float, ...] = THRESHOLDS
    tail_seconds: float | None = None

    KEYS = ("failed_at", "band_e", "band_z2", "tail_max_abs_tau_bar", "settling_eta_bands",
            "tv_tau_bar", "max_abs_wheel_torque", "tail_mean_d_hat", "max_slip_speed",
            "max_slip_speed_across", "slip_fraction", "tail_mean_slip_speed", "wall_time")

    def __post_init__(self) -> None:
        object.__setattr__(self, "thresholds", _require_grid("thresholds", self.thresholds))
        if self.tail_seconds is not None:
            require_positive("tail_seconds", self.tail_seconds)

    def run(self) -> dict:
        try:
            result = simulate(self.config)
        except SimulationFailed as failure:
            return {"failed_at": failure.time}
        tail = (steady_tail(len(result.t)) if self.tail_seconds is None
                else final_seconds(result.t, self.tail_seconds))
        return {"failed_at": None,
                "band_e": np.max(np.abs(result.e[tail]), axis=0).tolist(),
                "band_z2": np.max(np.abs(result.z2[tail]), axis=0).tolist(),
                "tail_max_abs_tau_bar": np.max(np.abs(result.tau_bar[tail]),
                                               axis=0).tolist(),
                "settling_eta_bands": [settling_time(result.t, result.e, band)
                                       for band in self.thresholds],
                "tv_tau_bar": result.metrics.tv_tau_bar,
                "max_abs_wheel_torque": result.metrics.max_abs_wheel_torque,
                "tail_mean_d_hat": (np.mean(result.extra["d_hat"][tail], axis=0).tolist()
                                    if "d_hat" in result.extra else None),
                "max_slip_speed": result.slip.max_slip_speed,
                "max_slip_speed_across": result.slip.max_slip_speed_across,
                "slip_fraction": result.slip.slip_fraction,
                "tail_mean_slip_speed": float(np.mean(wheel_slip_speed(
                    result.extra["slip_velocity"][tail]))),
                "wall_time": result.wall_time}

    def encode_result(self, summary: dict) -> dict:
        return summary

    def decode_result(self, data) -> dict:
        """``data`` if it is a summary of :meth:`run`, else ``ValueError``."""
        keys = ({"failed_at"} if isinstance(data, dict) and data.get("failed_at") is not None
                else set(self.KEYS))
        if not isinstance(data, dict) or set(data) != keys:
            raise ValueError("a roller-run summary has the wrong keys")
        for key, value in data.items():
            require_plain_numbers(key, value)
        return data


def band(run: dict) -> float:
    """A :class:`RollerRun` summary's band: max |e_i| over the tail and the components
    (NaN for a failed run)."""
    return float("nan") if run["failed_at"] is not None else max(run["band_e"])


@dataclass(frozen=True)
class DetentTask:
    """A task: the detent of a wheel of N explicit rollers, from its shape and measured
    on the MultibodyPlant with ``contact_approximation``
    (:mod:`fwmr_drake.drake.multibody.explicit_rollers`): ``breakaway_predicted`` forward,
    sideways, yaw; ``breakaway_measured`` sideways, yaw (forward and sideways share the
    prediction)."""

    rollers: int
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION

    def run(self) -> dict:
        params = RobotParameters()
        b = DEFAULT_ROLLER_RADIUS
        return {"ripple": rolling_radius_ripple(params, self.rollers, b),
                "sideways_deficit": sideways_speed_deficit(self.rollers),
                "breakaway_predicted": breakaway_acceleration(params, self.rollers,
                                                              b).tolist(),
                "breakaway_measured": [measure_breakaway_acceleration(
                    axis, params, self.rollers, b, self.contact_approximation)
                    for axis in (1, 2)]}

    def encode_result(self, summary: dict) -> dict:
        return summary

    def decode_result(self, data) -> dict:
        if not isinstance(data, dict) or set(data) != {"ripple", "sideways_deficit",
                                                       "breakaway_predicted",
                                                       "breakaway_measured"}:
            raise ValueError("a detent summary has the wrong keys")
        for key, value in data.items():
            require_plain_numbers(key, value)
        return data


def roller_wheels(roller_counts: Sequence[int], contact_approximation: str
                  ) -> tuple[MultibodyRobotPlant, ...]:
    """The wheels the roller studies compare: the roller-carrier wheel (the ideal,
    ripple-free wheel), then N explicit rollers for each of ``roller_counts``, all with
    ``contact_approximation`` and the multibody plant's default step."""
    return (MultibodyRobotPlant(contact_approximation=contact_approximation),
            *(MultibodyRobotPlant(wheels="rollers", rollers=n,
                                  contact_approximation=contact_approximation)
              for n in roller_counts))


def _roller_counts(values) -> tuple[int, ...]:
    """Roller counts as a tuple of ints, each checked by the plant spec."""
    return tuple(MultibodyRobotPlant(wheels="rollers", rollers=n).rollers for n in values)


def _split_detents(summaries: list, roller_counts) -> tuple[list, list]:
    """The run summaries and the detent summaries of a roller study's tasks (the
    :class:`DetentTask` of each roller count comes last)."""
    runs = len(summaries) - len(roller_counts)
    return list(summaries[:runs]), list(summaries[runs:])


@dataclass(frozen=True)
class RollerStudy:
    """Finite time on real rollers: cases on the multibody plant's roller-carrier wheel
    and on wheels of N explicit rollers, both controllers, and each wheel's detent.

    ``roller_counts`` lists N; the carrier wheel always runs as the reference. Every
    wheel runs with ``contact_approximation``, by default the multibody plant's (SAP's
    lagged approximation, which every supported Drake has).
    """

    cases: tuple[str, ...] = ("case1", "case2", "case1-realisable")
    alphas: tuple[float, ...] = (0.75, 1.0)
    roller_counts: tuple[int, ...] = (12, 24)
    duration: float | None = None   # None: each case's own
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION

    name = "rollers"

    def __post_init__(self) -> None:
        for case in self.cases:
            case_config(case)   # a ValueError names an unknown case
        object.__setattr__(self, "cases", tuple(self.cases))
        object.__setattr__(self, "alphas", _require_alphas(self.alphas))
        object.__setattr__(self, "roller_counts", _roller_counts(self.roller_counts))
        if self.duration is not None:
            require_positive("duration", self.duration)
        MultibodyRobotPlant(contact_approximation=self.contact_approximation)   # checks it

    @property
    def wheels(self) -> tuple[MultibodyRobotPlant, ...]:
        """The wheel of each column: the carrier, then N explicit rollers."""
        return roller_wheels(self.roller_counts, self.contact_approximation)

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

    def tasks(self) -> list:
        return ([RollerRun(config) for config in self.configs()]
                + [DetentTask(n, self.contact_approximation) for n in self.roller_counts])

    def assemble(self, summaries: list) -> "RollerEffects":
        runs, detents = _split_detents(summaries, self.roller_counts)
        shape = (len(self.cases), len(self.alphas), len(self.wheels))
        return RollerEffects(study=self, runs=np.array(runs, dtype=object).reshape(shape),
                             detents=detents)


@dataclass
class RollerEffects:
    """``runs[case, alpha, wheel]``: the :class:`RollerRun` summary (wheel 0 the carrier,
    then ``study.roller_counts``); ``detents[k]``: the :class:`DetentTask` summary of
    ``study.roller_counts[k]``."""

    study: RollerStudy
    runs: np.ndarray
    detents: list

    def run(self, case: str, alpha: float, wheel: int) -> dict:
        study = self.study
        return self.runs[study.cases.index(case), study.alphas.index(alpha), wheel]

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
        study = self.study
        return {"cases": list(study.cases), "alphas": list(study.alphas),
                "wheels": [w.name for w in study.wheels],
                "contact_approximation": study.contact_approximation,
                "thresholds": list(THRESHOLDS), "runs": self.runs.tolist(),
                "detents": dict(zip((str(n) for n in study.roller_counts), self.detents))}


# The laws the real-wheel study compares, as (discretization, observer): the paper's law,
# its implicit discretization alone, and the implicit law cancelling the observer's
# estimate (issue 14's design).
REAL_WHEEL_LAWS = (("explicit", "none"), ("implicit", "none"), ("implicit", "dob"))
REAL_WHEEL_THRESHOLDS = (1e-3, 1e-4, 1e-6)   # e's settling bands the real-wheel study reports


@dataclass(frozen=True)
class RealWheelStudy:
    """Finite time on real wheels (issue 14): each law of ``laws`` on the multibody
    plant's roller-carrier wheel (ideal) and on wheels of N explicit rollers, Cases 1 and
    2 at ``alpha``, sampled at the case's 0.01 s with ideal motors, ``duration`` seconds
    per run, the band taken over the last ``tail_seconds``; and each wheel's detent.

    ``laws`` holds (discretization, observer) pairs (:data:`REAL_WHEEL_LAWS`); the
    observer runs with its default options (:class:`fwmr_drake.core.observer.ObserverOptions`).
    Besides, on each explicit-roller wheel, Case 1 with the implicit law and the
    observer at each filter time T_f of ``time_constants`` (in sampling periods): how
    long a T_f the detent allows.
    """

    cases: tuple[str, ...] = ("case1", "case2")
    roller_counts: tuple[int, ...] = (12, 24)
    laws: tuple[tuple[str, str], ...] = REAL_WHEEL_LAWS
    time_constants: tuple[float, ...] = (2.0, 3.0, 5.0, 10.0, 20.0)
    alpha: float = 0.75
    duration: float = 15.0
    tail_seconds: float = 2.5
    contact_approximation: str = DEFAULT_CONTACT_APPROXIMATION

    name = "real_wheels"

    def __post_init__(self) -> None:
        object.__setattr__(self, "cases", tuple(self.cases))
        if not self.cases:
            raise ValueError("cases must not be empty")
        for case in self.cases:
            require_choice("case", case, ("case1", "case2"))
        object.__setattr__(self, "roller_counts", _roller_counts(self.roller_counts))
        object.__setattr__(self, "laws", tuple(tuple(law) for law in self.laws))
        if not self.laws:
            raise ValueError("laws must not be empty")
        for discretization, observer in self.laws:
            require_choice("discretization", discretization, DISCRETIZATIONS)
            require_choice("observer", observer, OBSERVERS)
        object.__setattr__(self, "time_constants", tuple(
            _require_at_least_one("time_constants", n) for n in self.time_constants))
        object.__setattr__(self, "alpha", require_alpha(self.alpha))
        require_positive("duration", self.duration)
        require_positive("tail_seconds", self.tail_seconds)
        if not self.duration > self.tail_seconds:
            raise ValueError(f"duration must be longer than the tail of "
                             f"{self.tail_seconds:g} s the band is taken over, got "
                             f"{self.duration!r}")
        MultibodyRobotPlant(contact_approximation=self.contact_approximation)   # checks it

    @property
    def wheels(self) -> tuple[MultibodyRobotPlant, ...]:
        """The wheel of each column: the carrier, then N explicit rollers."""
        return roller_wheels(self.roller_counts, self.contact_approximation)

    def configs(self) -> list[SimulationConfig]:
        return [case_config(case, alpha=self.alpha, duration=self.duration, plant=wheel,
                            discretization=discretization, observer=observer)
                for case in self.cases for wheel in self.wheels
                for discretization, observer in self.laws]

    def sweep_configs(self) -> list[SimulationConfig]:
        """Case 1 on each explicit-roller wheel, implicit law and observer, each T_f."""
        return [case_config("case1", alpha=self.alpha, duration=self.duration, plant=wheel,
                            discretization="implicit", observer="dob",
                            observer_options=ObserverOptions(n * DEFAULT_PERIOD))
                for wheel in self.wheels[1:] for n in self.time_constants]

    def tasks(self) -> list:
        return ([RollerRun(config, REAL_WHEEL_THRESHOLDS, self.tail_seconds)
                 for config in self.configs() + self.sweep_configs()]
                + [DetentTask(n, self.contact_approximation) for n in self.roller_counts])

    def assemble(self, summaries: list) -> "RealWheelEffects":
        runs, detents = _split_detents(summaries, self.roller_counts)
        shape = (len(self.cases), len(self.wheels), len(self.laws))
        main = int(np.prod(shape))
        return RealWheelEffects(
            study=self, runs=np.array(runs[:main], dtype=object).reshape(shape),
            detents=detents, sweep=np.array(runs[main:], dtype=object).reshape(
                len(self.roller_counts), len(self.time_constants)))


@dataclass
class RealWheelEffects:
    """``runs[case, wheel, law]``: the :class:`RollerRun` summary (wheel 0 the carrier,
    then ``study.roller_counts``; laws as ``study.laws``); ``detents[k]``: the
    :class:`DetentTask` summary of ``study.roller_counts[k]``; ``sweep[k, j]``: Case 1
    on ``study.roller_counts[k]`` rollers with the observer at T_f
    ``study.time_constants[j]``."""

    study: RealWheelStudy
    runs: np.ndarray
    detents: list
    sweep: np.ndarray

    def run(self, case: str, wheel: int, law: tuple[str, str]) -> dict:
        """The summary of ``case`` on wheel column ``wheel`` under ``law``."""
        study = self.study
        return self.runs[study.cases.index(case), wheel, study.laws.index(tuple(law))]

    def bands(self) -> np.ndarray:
        """The band (:func:`band`) of every run, shape (cases, wheels, laws)."""
        return np.vectorize(band, otypes=[float])(self.runs)

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
        study = self.study
        return {"cases": list(study.cases), "alpha": study.alpha,
                "duration": study.duration, "tail_seconds": study.tail_seconds,
                "wheels": [w.name for w in study.wheels],
                "laws": [list(law) for law in study.laws],
                "contact_approximation": study.contact_approximation,
                "time_step": study.wheels[0].time_step,
                "thresholds": list(REAL_WHEEL_THRESHOLDS), "bands": self.bands(),
                "runs": self.runs.tolist(),
                "detents": dict(zip((str(n) for n in study.roller_counts), self.detents)),
                "time_constants_periods": list(study.time_constants),
                "time_constant_sweep": self.sweep.tolist()}


# --------------------------------------------------------------------------- discretization

# The law's variants the discretization study compares: (discretization, prediction).
LAW_VARIANTS = tuple((method, prediction) for method in DISCRETIZATIONS
                     for prediction in PREDICTIONS)


@dataclass(frozen=True)
class DiscretizationStudy:
    """The explicit law against its implicit discretization (issue 8), each without and
    with the half-step prediction (:data:`LAW_VARIANTS`), on each case:

    * over ``alphas`` at the case's default period, for the full case duration;
    * over ``periods`` at ``period_alpha``, for ``period_duration`` (long enough for the
      explicit law's limit cycle to set in; the h = 1 ms runs are 10 times dearer);
    * under the robustness study's disturbances (:class:`DisturbanceStudy`, Case 1) and
      parametric mismatch (:class:`MismatchStudy`, Case 2, at ``period_alpha``), and
      with the mass and yaw inertia 10% high in Case 1 (the issue's reference run), for
      both discretizations without prediction.
    """

    alphas: tuple[float, ...] = DEFAULT_ALPHAS
    periods: tuple[float, ...] = (0.001, 0.005, 0.01, 0.02, 0.05)
    cases: tuple[str, ...] = ("case1", "case2")
    period_alpha: float = 0.75
    period_duration: float = 12.0
    disturbance_samples: int = DisturbanceStudy.samples
    mass_factors: tuple[float, ...] = MismatchStudy.mass_factors
    inertia_factors: tuple[float, ...] = MismatchStudy.inertia_factors
    mismatch_case1: float = 1.1

    name = "discretization"

    def __post_init__(self) -> None:
        object.__setattr__(self, "alphas", _require_alphas(self.alphas))
        object.__setattr__(self, "periods", _require_grid("periods", self.periods))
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
        return [case_config(case, alpha=alpha, discretization=method, prediction=prediction)
                for case in self.cases for method, prediction in LAW_VARIANTS
                for alpha in self.alphas]

    def _period_configs(self) -> list[SimulationConfig]:
        return [case_config(case, alpha=self.period_alpha, period=period,
                            duration=self.period_duration, discretization=method,
                            prediction=prediction)
                for case in self.cases for method, prediction in LAW_VARIANTS
                for period in self.periods]

    def _mismatch_case1_configs(self) -> list[SimulationConfig]:
        robot = case_config("case1").robot
        model = replace(robot, mass=robot.mass * self.mismatch_case1,
                        yaw_inertia=robot.yaw_inertia * self.mismatch_case1)
        return [case_config("case1", alpha=self.period_alpha, controller_robot=model,
                            discretization=method) for method in DISCRETIZATIONS]

    def _parts(self) -> list[tuple[str, list[SimulationConfig]]]:
        parts = [("alpha", self._alpha_configs()), ("period", self._period_configs())]
        parts += [(f"disturbance {m}", s.configs()) for m, s in self.disturbance_studies().items()]
        parts += [(f"mismatch {m}", s.configs()) for m, s in self.mismatch_studies().items()]
        return parts + [("mismatch case1", self._mismatch_case1_configs())]

    def configs(self) -> list[SimulationConfig]:
        return [config for _, configs in self._parts() for config in configs]

    def assemble(self, summaries: list[RunSummary]) -> "DiscretizationComparison":
        by_part, start = {}, 0
        for name, configs in self._parts():
            by_part[name] = summaries[start:start + len(configs)]
            start += len(configs)

        def grid(part, name, size, index=None):
            shape = (len(self.cases), len(LAW_VARIANTS), size)
            values = (getattr(s.metrics, name) for s in by_part[part])
            if index is not None:
                values = (value[index] for value in values)
            return _column(values).reshape(shape)

        def sweep(part, size):
            return {"settling_eta": grid(part, "settling_time_eta", size),
                    "settling_z2": grid(part, "settling_time_z2", size),
                    "band_eta": grid(part, "steady_band_eta", size),
                    "band_z2": grid(part, "steady_band_z2", size),
                    "tv_total": sum(grid(part, "tv_tau_bar", size, i) for i in range(3)),
                    "bound_T": grid(part, "bound_T", size)}

        return DiscretizationComparison(
            study=self, over_alpha=sweep("alpha", len(self.alphas)),
            over_period=sweep("period", len(self.periods)),
            disturbance={m: s.assemble(by_part[f"disturbance {m}"])
                         for m, s in self.disturbance_studies().items()},
            mismatch={m: s.assemble(by_part[f"mismatch {m}"])
                      for m, s in self.mismatch_studies().items()},
            mismatch_case1={m: summary for m, summary in
                            zip(DISCRETIZATIONS, by_part["mismatch case1"])})


@dataclass
class DiscretizationComparison:
    """``over_alpha`` and ``over_period``: arrays of shape (len(cases), len(LAW_VARIANTS),
    len(alphas) or len(periods)) by metric (settling times NaN where never reached;
    bands the largest |component| over the tail). ``disturbance`` and ``mismatch``: the
    robustness studies' results by discretization; ``mismatch_case1``: the run summary
    of Case 1 with the model's mass and inertia off, by discretization."""

    study: DiscretizationStudy
    over_alpha: dict
    over_period: dict
    disturbance: dict
    mismatch: dict
    mismatch_case1: dict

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

    def at(self, sweep: str, case: str, method: str, prediction: str, value: float) -> dict:
        """One run of a sweep (``alpha`` or ``period``) as a dict of floats."""
        if not self.has(sweep, case, value):
            raise ValueError(f"{case} at {value!r} is not on the study's {sweep} grid")
        arrays = self.over_alpha if sweep == "alpha" else self.over_period
        index = (self.study.cases.index(case), self.variant(method, prediction),
                 self._grid_index(sweep, value))
        return {key: float(values[index]) for key, values in arrays.items()}

    def record(self) -> dict:
        """The fields written to JSON (``outputs.json_ready`` encodes them)."""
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
