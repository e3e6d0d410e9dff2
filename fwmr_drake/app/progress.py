"""The progress of one long simulation: an up-front estimate of its wall time, and a
progress bar on a terminal."""

from __future__ import annotations

import sys
import time
from typing import Callable

from tqdm import tqdm

PROGRESS_DELAY = 2.0       # [s] of wall time before the bar appears: short runs show none
ESTIMATE_THRESHOLD = 30.0  # [s] of estimated wall time from which a run says so up front
CALIBRATION = 1.0          # [s] of wall time the estimate measures before it extrapolates


class WallTimeEstimate:
    """Says once, in one line on ``stream``, how long a run will take, if that is more
    than ``threshold``.

    From ``calibration`` seconds after the run's first step on, at every step, it
    extrapolates the wall time per simulated second measured so far to the whole
    ``duration`` and adds the set-up before that step; the first time the total is
    more than ``threshold``, it prints it. A run that slows down after its first
    seconds (a stiff stretch, contact) is caught when it does, not missed by an early
    estimate; nothing is printed for a run that stays short. It prints whether or not
    ``stream`` is a terminal, so that a log shows it too.

    Args:
        duration: the run's simulated time [s].
        label: what the line names (the case).
        stream: where to print; stderr by default.
        threshold: the estimated wall time from which to print [s]; by default
            :data:`ESTIMATE_THRESHOLD`.
        calibration: the wall time to measure before estimating [s]; by default
            :data:`CALIBRATION`.
        clock: the wall clock (``time.perf_counter``); the tests pass their own.
    """

    def __init__(self, duration: float, label: str = "run", stream=None,
                 threshold: float | None = None, calibration: float | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.duration, self.label, self.stream = duration, label, stream or sys.stderr
        self.threshold = ESTIMATE_THRESHOLD if threshold is None else threshold
        self.calibration = CALIBRATION if calibration is None else calibration
        self.clock = clock
        self.start = clock()
        self.first: tuple[float, float] | None = None   # (wall, simulated) at the first call
        self.estimate: float | None = None   # [s], the latest once measured
        self.said = False

    def __call__(self, t: float) -> None:
        if self.said:
            return
        now = self.clock()
        if self.first is None:
            self.first = (now, t)
            return
        (wall_0, t_0), elapsed = self.first, now - self.first[0]
        if elapsed < self.calibration or t <= t_0:
            return
        # the set-up before the first step, then the measured rate over the rest
        self.estimate = wall_0 - self.start + elapsed / (t - t_0) * (self.duration - t_0)
        if self.estimate > self.threshold:
            self.said = True
            print(f"{self.label}: {self.duration:g} s to simulate, which will take about "
                  f"{_duration_text(self.estimate)} (measured over the first {t:.3g} s)",
                  file=self.stream, flush=True)


def _duration_text(seconds: float) -> str:
    """``"45 s"``, ``"12 min"`` or ``"3.1 h"``."""
    if seconds < 90.0:
        return f"{seconds:.0f} s"
    if seconds < 5400.0:
        return f"{seconds / 60.0:.0f} min"
    return f"{seconds / 3600.0:.1f} h"


class RunProgress:
    """The progress of one run on ``stream`` (stderr by default): a
    :class:`WallTimeEstimate`, and a bar over the simulated seconds.

    The bar appears only if ``stream`` is a terminal and the run lasts longer than
    ``delay`` seconds of wall time, and it clears itself when the run ends. Pass it as
    the ``progress`` of :func:`fwmr_drake.drake.diagrams.simulate`.

    Args:
        duration: the run's simulated time [s].
        stream: where to draw; stderr by default.
        delay: wall time before the bar appears [s].
        estimate: the up-front estimate; by default one of ``duration`` on ``stream``.
    """

    def __init__(self, duration: float, stream=None, delay: float = PROGRESS_DELAY,
                 estimate: WallTimeEstimate | None = None):
        stream = stream or sys.stderr
        self.estimate = estimate or WallTimeEstimate(duration, stream=stream)
        self.bar = tqdm(total=duration, file=stream, delay=delay, leave=False,
                        disable=not stream.isatty(), desc="simulating",
                        bar_format="{desc} {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s "
                                   "[{elapsed}<{remaining}]")

    @property
    def shown(self) -> bool:
        """Whether the bar draws at all (its stream is a terminal)."""
        return not self.bar.disable

    def __call__(self, t: float) -> None:
        self.estimate(t)
        if self.shown:
            self.bar.update(t - self.bar.n)

    def close(self) -> None:
        self.bar.close()


def run_progress(duration: float, stream=None, delay: float = PROGRESS_DELAY,
                 label: str = "run") -> RunProgress:
    """The :class:`RunProgress` of a run of ``duration`` named ``label``."""
    return RunProgress(duration, stream, delay, WallTimeEstimate(duration, label, stream))
