"""Running independent tasks: here, on a local process pool or on a Dask cluster, with a
result cache.

A task is any picklable object with a ``run()`` method whose result pickles (the studies
use frozen dataclasses of :class:`fwmr_drake.cases.SimulationConfig`). Python systems
and diagrams do not pickle, so every worker builds its own from the task's parameters.
Pickles only travel between this process and its own workers; nothing read from disk
is ever unpickled. Cached tasks also provide ``encode_result`` and ``decode_result``
(see :class:`fwmr_drake.analysis.cache.ResultCache`), so a rerun reuses finished tasks
and an edit of the model, the law, the model files or an upgrade of Drake invalidates
them.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from tqdm import tqdm

from fwmr_drake.analysis.cache import ResultCache, default_cache_dir

SCHEDULER_TIMEOUT = 5.0  # [s] to reach a Dask scheduler; the error comes well within 10 s


def _run_task(task):
    return task.run()


@dataclass(frozen=True)
class Execution:
    """Where and how tasks run.

    Attributes:
        workers: local worker processes; ``None`` uses every core and 1 runs the tasks
            in this process.
        scheduler: the address of a Dask distributed scheduler (``tcp://host:8786``);
            when given, tasks run there instead of locally.
        cache_dir: where results are cached (by default the user's cache folder,
            :func:`~fwmr_drake.analysis.cache.default_cache_dir`); ``None`` bypasses
            the cache. It is created, and checked to be private, on construction.
        progress: show a progress bar on stderr.
    """

    workers: int | None = None
    scheduler: str | None = None
    cache_dir: Path | None = field(default_factory=default_cache_dir)
    progress: bool = True
    _cache: ResultCache | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers!r}")
        object.__setattr__(self, "_cache",
                           None if self.cache_dir is None else ResultCache(self.cache_dir))

    def map(self, tasks: Sequence, description: str = "tasks") -> list:
        """Run every task (or load it from the cache); results in the order of ``tasks``."""
        tasks = list(tasks)
        cache = self._cache
        results: list[Any] = [_MISSING if cache is None else cache.load(task, _MISSING)
                              for task in tasks]
        pending = [i for i, result in enumerate(results) if result is _MISSING]
        with tqdm(total=len(tasks), initial=len(tasks) - len(pending), desc=description,
                  unit="task", disable=not self.progress, leave=False) as bar:
            for index, result in self._run([tasks[i] for i in pending], pending):
                results[index] = result
                if cache is not None:
                    cache.store(tasks[index], result)
                bar.update()
        return results

    def _run(self, tasks: list, indices: list[int]):
        """Yield ``(index, result)`` as tasks finish."""
        if not tasks:
            return
        if self.scheduler is not None:
            yield from _run_on_dask(self.scheduler, tasks, indices)
            return
        workers = min(self.workers or os.cpu_count() or 1, len(tasks))
        if workers == 1:
            for index, task in zip(indices, tasks):
                yield index, task.run()
            return
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_run_task, task): index
                       for index, task in zip(indices, tasks)}
            for future in as_completed(futures):
                yield futures[future], future.result()


_MISSING = object()


def _run_on_dask(address: str, tasks: list, indices: list[int]):
    try:
        from distributed import Client
    except ImportError:
        raise ValueError("--scheduler needs Dask: pip install 'fwmr-drake[cluster]'") from None
    try:
        client = Client(address, timeout=SCHEDULER_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        raise ValueError(f"cannot reach the Dask scheduler at {address!r} within "
                         f"{SCHEDULER_TIMEOUT:g} s ({error})") from None
    try:
        futures = client.map(_run_task, tasks, pure=False)
        for index, future in zip(indices, futures):   # in order; all run meanwhile
            yield index, future.result()
    finally:
        client.close()
