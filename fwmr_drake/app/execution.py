"""Running independent tasks: here, on a local process pool or on a Dask cluster, with a
result cache.

A task is any picklable object with a ``run()`` method whose result pickles (the studies
use frozen dataclasses of :class:`fwmr_drake.core.config.SimulationConfig`). Python systems
and diagrams do not pickle, so every worker builds its own from the task's parameters.
Pickles only travel between this process and its own workers; nothing read from disk
is ever unpickled. Cached tasks also provide ``encode_result`` and ``decode_result``
(see :class:`fwmr_drake.app.cache.ResultCache`), so a rerun reuses finished tasks
and an edit of the model, the law, the model files or an upgrade of Drake invalidates
them.
"""

from __future__ import annotations

import os
import signal
import socket
import struct
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence
from urllib.parse import urlsplit

from tqdm import tqdm

from fwmr_drake.app.cache import ResultCache, default_cache_dir
from fwmr_drake.core.validation import require_positive

SCHEDULER_TIMEOUT = 3.0     # [s] to connect to a Dask scheduler and read its handshake
HANDSHAKE_LIMIT = 1 << 16   # [bytes] a Dask handshake is under 100
TASK_TIMEOUT = 600.0        # [s] to wait for each result from a Dask cluster
WORKER_STOP_TIMEOUT = 5.0   # [s] for a stopped local worker to clean up before a SIGKILL


def _run_task(task):
    return task.run()


def _ignore_interrupts() -> None:
    """A local worker's start: Ctrl-C, which the terminal sends to every process of the
    group, is the main process's to handle; the SIGTERM by which it stops the workers
    ends the task as an exception would, so that the task cleans up after itself (its
    run folder's staging files, say)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_term)


def _exit_on_term(signum, frame):
    raise SystemExit(128 + signum)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Stop the pool's workers now instead of after their tasks: SIGTERM, then SIGKILL
    to any still running after WORKER_STOP_TIMEOUT. (Python 3.14's terminate_workers
    does this; before it, the pool's processes are its ``_processes``.)"""
    processes = list((pool._processes or {}).values())
    for process in processes:
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + WORKER_STOP_TIMEOUT
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


@dataclass(frozen=True)
class Execution:
    """Where and how tasks run.

    Attributes:
        workers: local worker processes; ``None`` uses every core and 1 runs the tasks
            in this process.
        scheduler: the address of a Dask distributed scheduler (``tcp://host:8786``);
            when given, tasks run there instead of locally. It is checked
            (:func:`check_scheduler`) on construction.
        cache_dir: where results are cached (by default the user's cache folder,
            :func:`~fwmr_drake.app.cache.default_cache_dir`); ``None`` bypasses
            the cache. It is created, and checked to be private, on construction.
        progress: show a progress bar on stderr when it is a terminal (a log file
            gets none).
        task_timeout: how long to wait for each result from a Dask cluster [s].
    """

    workers: int | None = None
    scheduler: str | None = None
    cache_dir: Path | None = field(default_factory=default_cache_dir)
    progress: bool = True
    task_timeout: float = TASK_TIMEOUT
    _cache: ResultCache | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers!r}")
        require_positive("task_timeout", self.task_timeout)
        if self.scheduler is not None:
            check_scheduler(self.scheduler)   # a bad peer fails before any work
        object.__setattr__(self, "_cache",
                           None if self.cache_dir is None else ResultCache(self.cache_dir))

    def worker_count(self, tasks: int) -> int:
        """How many local processes run ``tasks`` tasks (1: in this process)."""
        return max(1, min(self.workers or os.cpu_count() or 1, tasks))

    def map(self, tasks: Sequence, description: str = "tasks") -> list:
        """Run every task (or load it from the cache); results in the order of ``tasks``."""
        tasks = list(tasks)
        cache = self._cache
        results: list[Any] = [_MISSING if cache is None else cache.load(task, _MISSING)
                              for task in tasks]
        pending = [i for i, result in enumerate(results) if result is _MISSING]
        with tqdm(total=len(tasks), initial=len(tasks) - len(pending), desc=description,
                  unit="task", leave=False,
                  disable=not (self.progress and sys.stderr.isatty())) as bar:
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
            yield from _run_on_dask(self.scheduler, tasks, indices, self.task_timeout)
            return
        if self.worker_count(len(tasks)) == 1:
            for index, task in zip(indices, tasks):
                yield index, task.run()
            return
        pool = ProcessPoolExecutor(max_workers=self.worker_count(len(tasks)),
                                   initializer=_ignore_interrupts)
        try:
            futures = {pool.submit(_run_task, task): index
                       for index, task in zip(indices, tasks)}
            for future in as_completed(futures):
                yield futures[future], future.result()
        except BaseException:   # an error, an interrupt, or the caller stopped early:
            _stop_workers(pool)  # the pool's own shutdown would wait for the tasks
            raise
        pool.shutdown(wait=True)


_MISSING = object()


def _run_on_dask(address: str, tasks: list, indices: list[int], task_timeout: float):
    try:
        from distributed import Client
    except ImportError:
        raise ValueError("--scheduler needs Dask: pip install 'fwmr-drake[cluster]'") from None
    # The client exists before it connects, so that a failed start (a peer that shakes
    # hands and then sends junk) is closed here, not by a traceback from its __del__.
    client = Client.__new__(Client)
    try:
        client.__init__(address, timeout=SCHEDULER_TIMEOUT, set_as_default=False)
    except Exception as error:   # whatever Dask raises: one line at the CLI
        _close(client)
        raise ValueError(f"--scheduler {address!r}: cannot connect ({_one_line(error)})"
                         ) from None
    try:
        futures = client.map(_run_task, tasks, pure=False)
        for index, future in zip(indices, futures):   # in order; all run meanwhile
            try:
                result = future.result(timeout=task_timeout)
            except TimeoutError:
                raise ValueError(f"--scheduler {address!r}: no result within "
                                 f"{task_timeout:g} s (task_timeout)") from None
            yield index, result
    finally:
        _close(client)


def _close(client) -> None:
    """Close a Dask client; a scheduler gone by now changes nothing (the results, or
    the error, stand)."""
    try:
        client.close(timeout=SCHEDULER_TIMEOUT)
    except Exception:
        pass


def check_scheduler(address: str, timeout: float = SCHEDULER_TIMEOUT) -> None:
    """Check, within ``timeout`` seconds in all, that a Dask scheduler answers at
    ``address``: connect to it and read the handshake a scheduler sends first.

    Dask's own ``Client`` waits for that handshake without a timeout (a peer that
    accepts and stays silent hangs it forever), and sizes its read buffer from the
    peer's first 8 bytes (a peer that sends anything else makes it try to allocate
    exabytes). This check reads at most :data:`HANDSHAKE_LIMIT` bytes and decodes the
    handshake as msgpack, never as a pickle. In-process (``inproc://``) addresses need
    no network and pass.

    Raises:
        ValueError: naming ``--scheduler`` and what went wrong, in one line.
    """
    if address.startswith("inproc://"):
        return
    host, port = _host_port(address)
    deadline = time.monotonic() + timeout

    def remaining() -> float:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        return left

    try:
        with socket.create_connection((host, port), timeout=remaining()) as peer:
            size, = struct.unpack("<Q", _receive(peer, 8, remaining))
            if not 0 < size <= HANDSHAKE_LIMIT:
                raise ValueError("it is not a Dask scheduler (its handshake announces "
                                 f"{size} bytes)")
            header = _decode_handshake(_receive(peer, size, remaining))
    except TimeoutError:
        raise ValueError(f"--scheduler {address!r}: no Dask handshake within "
                         f"{timeout:g} s") from None
    except OSError as error:
        raise ValueError(f"--scheduler {address!r}: cannot connect "
                         f"({_one_line(error)})") from None
    except ValueError as error:
        raise ValueError(f"--scheduler {address!r}: {error}") from None
    if not isinstance(header, dict) or "pickle-protocol" not in header:
        raise ValueError(f"--scheduler {address!r}: it is not a Dask scheduler (its "
                         "handshake has no pickle-protocol)")


def _host_port(address: str) -> tuple[str, int]:
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme != "tcp" or not parts.hostname or port is None or parts.path:
        raise ValueError(f"--scheduler must be tcp://HOST:PORT, got {address!r}")
    return parts.hostname, port


def _receive(peer: socket.socket, size: int, remaining) -> bytes:
    data = b""
    while len(data) < size:
        peer.settimeout(remaining())
        chunk = peer.recv(size - len(data))
        if not chunk:
            raise ValueError("it closed the connection during the handshake")
        data += chunk
    return data


def _decode_handshake(payload: bytes):
    """The first message frame of a Dask handshake, decoded as msgpack."""
    import msgpack
    from distributed.protocol.utils import unpack_frames
    try:
        return msgpack.unpackb(unpack_frames(payload)[0], raw=False)
    except Exception:   # any malformed frame or msgpack data: not a Dask peer
        raise ValueError("it is not a Dask scheduler (its handshake does not "
                         "decode)") from None


def _one_line(error: BaseException) -> str:
    return " ".join((str(error) or type(error).__name__).split())
