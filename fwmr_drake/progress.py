"""A progress bar for one long simulation, on a terminal only."""

from __future__ import annotations

import sys

from tqdm import tqdm

PROGRESS_DELAY = 2.0   # [s] of wall time before the bar appears: short runs show none


class RunProgress:
    """A bar over the simulated seconds of one run, on ``stream`` (stderr by default).

    It appears only if ``stream`` is a terminal and the run lasts longer than ``delay``
    seconds of wall time, and it clears itself when the run ends. Pass it as the
    ``progress`` of :func:`fwmr_drake.diagrams.simulate`; :func:`run_progress` gives
    ``None`` instead where no bar would show, so that the simulator is not watched at all.

    Args:
        duration: the run's simulated time [s].
        stream: where to draw; stderr by default.
        delay: wall time before the bar appears [s].
    """

    def __init__(self, duration: float, stream=None, delay: float = PROGRESS_DELAY):
        stream = stream or sys.stderr
        self.bar = tqdm(total=duration, file=stream, delay=delay, leave=False,
                        disable=not stream.isatty(), desc="simulating",
                        bar_format="{desc} {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s "
                                   "[{elapsed}<{remaining}]")

    @property
    def shown(self) -> bool:
        """Whether the bar draws at all (its stream is a terminal)."""
        return not self.bar.disable

    def __call__(self, t: float) -> None:
        self.bar.update(t - self.bar.n)

    def close(self) -> None:
        self.bar.close()


def run_progress(duration: float, stream=None,
                 delay: float = PROGRESS_DELAY) -> RunProgress | None:
    """A :class:`RunProgress` if ``stream`` (stderr by default) is a terminal, else
    ``None``."""
    progress = RunProgress(duration, stream, delay)
    if progress.shown:
        return progress
    progress.close()
    return None
