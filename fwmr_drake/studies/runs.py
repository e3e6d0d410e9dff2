"""How a study runs: its closed-loop runs in chunks, batched where they share a batch
key, summarised, and handed to the study's ``assemble``.

:func:`run_study` takes any object with ``map(tasks, description)`` that returns the
tasks' results in order (the application's ``Execution``: here, on a process pool or
on a Dask cluster, with a result cache), so the studies do not depend on where they
run.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, fields
from typing import Sequence

import numpy as np

from fwmr_drake.batch.simulator import MIN_BATCH, batch_key, simulate_batch
from fwmr_drake.core.config import PlanarPlant, SimulationConfig
from fwmr_drake.core.metrics import TrackingMetrics, settling_time, steady_tail
from fwmr_drake.core.results import Result
from fwmr_drake.core.validation import require_alpha, require_plain_numbers, require_positive
from fwmr_drake.drake.diagrams import simulate

THRESHOLDS = (1e-6, 1e-4, 1e-2)   # the settling bands the summaries report
CHUNK_SIZE = 64                   # runs per task: one batch, and one cache entry
MAX_GRID = 100                    # values along one axis of a study's grid
MAX_SAMPLES = 10_000              # disturbances per alpha
MAX_SEED = 2**32 - 1              # numpy's default_rng takes any seed in [0, MAX_SEED]
MAX_RUNS = 100_000                # runs in one study
LONG_STUDY = 1_000                # runs from which a study says up front how many


def simulate_many(configs: Sequence[SimulationConfig],
                  min_batch: int = MIN_BATCH) -> list[Result]:
    """Simulate any list of configurations with the faster driver for each; the results
    come back in the order of ``configs``.

    Planar configurations that share :func:`~fwmr_drake.batch.simulator.batch_key` run
    together in :func:`~fwmr_drake.batch.simulator.simulate_batch`, or one by one there
    if fewer than ``min_batch`` share it; other plants, and controllers without a batch
    form (:attr:`~fwmr_drake.core.config.ControllerSpec.has_batch_form`), run in the
    Drake diagram (:func:`fwmr_drake.drake.diagrams.simulate`).
    """
    configs = list(configs)
    groups: dict[tuple, list[int]] = {}
    for index, config in enumerate(configs):
        groups.setdefault(batch_key(config), []).append(index)
    results: list[Result | None] = [None] * len(configs)
    for indices in groups.values():
        members = [configs[i] for i in indices]
        if not (isinstance(members[0].plant, PlanarPlant)
                and members[0].controller.has_batch_form):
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
        compute_per_step_median, compute_per_step_p99: the controller's compute time
            per evaluation of its law [s] (:class:`~fwmr_drake.core.metrics.ComputeTime`),
            a timing as ``wall_time`` is.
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
    compute_per_step_median: float | None = None
    compute_per_step_p99: float | None = None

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
                            if "d_hat" in result.extra else None),
            **asdict(result.compute))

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
                   "tail_rms_norm_e", "wall_time", "tail_std_d_hat",
                   "compute_per_step_median", "compute_per_step_p99")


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


def in_config_order(configs: Sequence[SimulationConfig], chunks: Sequence[SimulationChunk],
                    results: Sequence[list[RunSummary]]) -> list[RunSummary]:
    """The summaries of ``chunks`` (their ``results``) in the order of ``configs``."""
    summaries: dict[SimulationConfig, RunSummary] = {}
    for chunk, chunk_results in zip(chunks, results):
        summaries.update(zip(chunk.configs, chunk_results))
    return [summaries[config] for config in configs]


def part_tasks(parts: Sequence[Sequence[SimulationConfig]]) -> list[SimulationChunk]:
    """The tasks of a study made of parts: each part's runs chunked on their own (so
    that each part batches as it does when it runs as a study of its own)."""
    return [chunk for configs in parts for chunk in chunk_configs(configs)]


def part_summaries(parts: Sequence[Sequence[SimulationConfig]],
                   results: Sequence[list[RunSummary]]) -> list[list[RunSummary]]:
    """The results of :func:`part_tasks` as each part's summaries, in its order."""
    summaries, start = [], 0
    for configs in parts:
        chunks = chunk_configs(configs)
        summaries.append(in_config_order(configs, chunks, results[start:start + len(chunks)]))
        start += len(chunks)
    return summaries


def run_configs(configs: Sequence[SimulationConfig], execution,
                description: str = "runs") -> list[RunSummary]:
    """The :class:`RunSummary` of every run, in the order of ``configs``."""
    configs = list(configs)
    chunks = chunk_configs(configs)
    return in_config_order(configs, chunks, execution.map(chunks, description))


def run_study(study, execution):
    """Run every configuration of ``study`` (or, for a study with ``tasks()`` of its
    own, those tasks) through ``execution`` and return its assembled result.

    Raises:
        ValueError: if the study has more than :data:`MAX_RUNS` runs.
    """
    if hasattr(study, "tasks"):
        return study.assemble(execution.map(study.tasks(), study.name))
    configs = study.configs()
    if len(configs) > MAX_RUNS:
        raise ValueError(f"study {study.name} has {len(configs)} runs; at most {MAX_RUNS} "
                         "are allowed")
    if len(configs) >= LONG_STUDY and getattr(execution, "progress", False):
        print(f"study {study.name}: {len(configs)} runs in {len(chunk_configs(configs))} "
              "tasks; the progress bar estimates the time", file=sys.stderr, flush=True)
    return study.assemble(run_configs(configs, execution, study.name))


def require_grid(name: str, values, check=require_positive) -> tuple[float, ...]:
    """``values`` as a non-empty tuple of floats, each passed through
    ``check(name, value)`` (by default: finite and > 0)."""
    values = tuple(values)
    if not 1 <= len(values) <= MAX_GRID:
        raise ValueError(f"{name} must not be empty" if not values else
                         f"{name} must hold 1 to {MAX_GRID} values, got {len(values)}")
    return tuple(check(name, value) for value in values)


def require_alphas(values) -> tuple[float, ...]:
    return require_grid("alphas", values, lambda name, alpha: require_alpha(alpha, name))


def column(values, none=np.nan) -> np.ndarray:
    """``values`` as a float array, None becoming ``none`` (NaN for a settling that never
    happened)."""
    return np.array([none if v is None else v for v in values], dtype=float)


def listed(values) -> str:
    """Numbers as a help text lists them: ``0.75 1``."""
    return " ".join(f"{value:g}" for value in values)
