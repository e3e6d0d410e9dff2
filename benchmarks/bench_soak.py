"""Soak: a one-hour simulated run of Case 2 on the planar plant and ten minutes on the
multibody plant, with their outputs written.

Usage: ``python benchmarks/bench_soak.py [--planar-duration S] [--multibody-duration S]``.
For each run it prints the wall time, the real-time factor, the peak resident memory
and its growth over the run, the bytes the run's logs hold, the size of each output
file and the final tracking error. The resident memory is sampled every 0.2 s during
the simulation. Exits 1 if the memory grew by more than what the logs account for
(their final size, twice over for the growth of their buffers) plus
:data:`MEMORY_SLACK`, or if over the second half of the simulated time it grew by
more than the logs' final size (twice the half they grow by then) plus
:data:`LATE_SLACK`: that is, if something besides the logs grows with time.
A duration of 0 skips that plant's run.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from fwmr_drake.app.outputs import write_run
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import plant_spec
from fwmr_drake.drake.diagrams import simulate

MEMORY_SLACK = 64 * 2**20   # [bytes] allowed beyond the logs: allocator and import noise
# [bytes] allowed beyond the logs over the second half of the simulated time, when the
# imports and the first allocations are done: what a leak would show
LATE_SLACK = 8 * 2**20
PAGE = os.sysconf("SC_PAGE_SIZE")


def resident_bytes() -> int:
    """This process's resident memory now, from /proc/self/statm."""
    return int(Path("/proc/self/statm").read_text().split()[1]) * PAGE


class SimulatedTimeMemory:
    """A ``progress`` callback for :func:`simulate`: samples :func:`resident_bytes`
    against the simulated time, every ``interval`` seconds of wall time."""

    def __init__(self, interval: float = 0.2) -> None:
        self.interval, self.samples, self._next = interval, [(0.0, resident_bytes())], 0.0

    def __call__(self, t: float) -> None:
        now = time.perf_counter()
        if now >= self._next:
            self._next = now + self.interval
            self.samples.append((t, resident_bytes()))

    def growth_after(self, t: float) -> int:
        """Resident memory at the last sample less that at the first sample from ``t``."""
        later = [rss for time_, rss in self.samples if time_ >= t]
        return later[-1] - later[0]


class MemorySampler:
    """Samples :func:`resident_bytes` on a thread until stopped; keeps the peak."""

    def __init__(self, interval: float = 0.2) -> None:
        self.interval, self.samples = interval, [resident_bytes()]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            self.samples.append(resident_bytes())

    def __enter__(self) -> "MemorySampler":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.samples.append(resident_bytes())


def log_bytes(result) -> int:
    """The bytes of the run's logged series (what must grow with simulated time)."""
    return sum(value.nbytes for value in result.to_data().values()
               if isinstance(value, np.ndarray)) + sum(
        value.nbytes for value in result.extra.values())


def soak(name: str, config) -> bool:
    """Run ``config``, write its outputs, print the figures; True if memory is bounded."""
    during = SimulatedTimeMemory()
    with MemorySampler() as memory:
        result = simulate(config, during)
    logs = log_bytes(result)
    growth = max(memory.samples) - memory.samples[0]
    late_growth = during.growth_after(config.duration / 2)
    bounded = growth <= 2 * logs + MEMORY_SLACK and late_growth <= logs + LATE_SLACK
    final_error = np.abs(result.e[-1])
    print(f"{name}: {config.duration:g} s simulated in {result.wall_time:.1f} s wall "
          f"(real-time factor {result.real_time_factor:.1f}), {len(result.t)} samples")
    print(f"  memory: peak {max(memory.samples) / 2**20:.0f} MiB, growth "
          f"{growth / 2**20:.1f} MiB against logs of {logs / 2**20:.1f} MiB; over the "
          f"second half of the simulated time {late_growth / 2**20:.1f} MiB against "
          f"{logs / 2**21:.1f} MiB of logs: "
          f"{'bounded' if bounded else 'GROWS BEYOND THE LOGS'}")
    print(f"  final |e| = ({', '.join(f'{v:.2e}' for v in final_error)}), "
          f"steady band max|e| {result.metrics.steady_band_eta:.2e}")
    with tempfile.TemporaryDirectory() as out:
        write_run(result, Path(out))
        sizes = {path.name: path.stat().st_size for path in sorted(Path(out).iterdir())}
    print("  outputs: " + ", ".join(f"{file} {size / 1e6:.2f} MB"
                                    for file, size in sizes.items()))
    return bounded


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planar-duration", type=float, default=3600.0,
                        help="simulated seconds of Case 2 on the planar plant "
                             "(default %(default)s)")
    parser.add_argument("--multibody-duration", type=float, default=600.0,
                        help="simulated seconds of Case 2 on the multibody plant "
                             "(default %(default)s)")
    args = parser.parse_args()
    bounded = True
    for name, duration in (("planar", args.planar_duration),
                           ("multibody", args.multibody_duration)):
        if duration > 0.0:
            bounded &= soak(f"case2 {name}", case_config(
                "case2", plant=plant_spec(name), duration=duration))
    return 0 if bounded else 1


if __name__ == "__main__":
    sys.exit(main())
