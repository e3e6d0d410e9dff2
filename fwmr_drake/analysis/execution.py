"""Running independent tasks: here, on a local process pool or on a Dask cluster, with a
result cache.

A task is any picklable object with a ``run()`` method whose result pickles (the studies
use frozen dataclasses of :class:`fwmr_drake.cases.SimulationConfig`). Python systems
and diagrams do not pickle, so every worker builds its own from the task's parameters.

Results are cached under ``results/cache`` by a hash of the task's ``repr`` (which, for
frozen dataclasses of numbers, strings and tuples, spells out every parameter with
round-trip float precision) and of the source code that computes them, so a rerun
reuses finished tasks and an edit of the model or the law invalidates them.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

from tqdm import tqdm

import fwmr_drake

DEFAULT_CACHE = Path("results") / "cache"
SCHEDULER_TIMEOUT = 5.0  # [s] to reach a Dask scheduler; the error comes well within 10 s
# Modules that only present results; editing them keeps the cache valid.
PRESENTATION_ONLY = ("cli.py", "outputs.py", "animation.py", "viz", "analysis/report.py")


@lru_cache(maxsize=1)
def code_version() -> str:
    """A hash of the package sources that compute results."""
    root = Path(fwmr_drake.__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        relative = path.relative_to(root).as_posix()
        if any(relative == skip or relative.startswith(skip + "/")
               for skip in PRESENTATION_ONLY):
            continue
        digest.update(relative.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def task_key(task) -> str:
    """The cache key of ``task``: its type, its parameters and the code version."""
    kind = f"{type(task).__module__}.{type(task).__qualname__}"
    return hashlib.sha256(f"{code_version()}\n{kind}\n{task!r}".encode()).hexdigest()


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
        cache_dir: where results are cached; ``None`` bypasses the cache.
        progress: show a progress bar on stderr.
    """

    workers: int | None = None
    scheduler: str | None = None
    cache_dir: Path | None = DEFAULT_CACHE
    progress: bool = True

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers!r}")

    def map(self, tasks: Sequence, description: str = "tasks") -> list:
        """Run every task (or load it from the cache); results in the order of ``tasks``."""
        tasks = list(tasks)
        keys = [task_key(task) for task in tasks]
        results: list[Any] = [self._load(key) for key in keys]
        pending = [i for i, result in enumerate(results) if result is _MISSING]
        with tqdm(total=len(tasks), initial=len(tasks) - len(pending), desc=description,
                  unit="task", disable=not self.progress, leave=False) as bar:
            for index, result in self._run([tasks[i] for i in pending], pending):
                results[index] = result
                self._store(keys[index], result)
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

    def _path(self, key: str) -> Path:
        return self.cache_dir / key[:2] / f"{key}.pkl"

    def _load(self, key: str):
        if self.cache_dir is None:
            return _MISSING
        try:
            return pickle.loads(self._path(key).read_bytes())
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
            return _MISSING

    def _store(self, key: str, result) -> None:
        if self.cache_dir is None:
            return
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, delete=False) as handle:
            pickle.dump(result, handle, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(handle.name, path)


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
