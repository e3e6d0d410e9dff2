"""The spread of a run's figures under perturbations at the rounding level.

Once the sampled finite-time law enters its limit cycle, some figures of a run (the
total variation of tau_bar, the band of z2, the bands of a robot in the roller detent)
depend on the last bits of its arithmetic: another CPU, or a relative change of 1e-12
in e(0), moves them. The report gives such a figure as its spread over a few runs with
e(0) scaled by 1 + k 1e-12 (k = 1, 2, ...): a cell prints ``nominal [low, high]`` when
one of them would print otherwise than the nominal run.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.validation import require_whole

PERTURBATION = 1e-12   # the relative change of e(0) between two perturbed runs
MAX_SPREAD_RUNS = 20


def require_spread_runs(value) -> int:
    return require_whole("spread_runs", value, 0, MAX_SPREAD_RUNS)


def add_spread_argument(parser, default: int, runs: str) -> None:
    """The ``--spread-runs`` option of a study whose ``runs`` move with the rounding."""
    parser.add_argument("--spread-runs", type=int, default=default, metavar="N",
                        help=f"runs with e(0) scaled by 1 + k {PERTURBATION:g}, k = 1 .. N, "
                             f"of {runs}, that give the spread of the figures the rounding "
                             f"moves, in [0, {MAX_SPREAD_RUNS}] (default %(default)s)")


def spread_note(count: int, why: str) -> str:
    """The sentence of a report section on the spread its figures show (none without
    perturbed runs)."""
    if not count:
        return ""
    return (f" A figure \"x [low, high]\": the nominal run's and its spread over {count} "
            f"runs with e(0) scaled by 1 + k {PERTURBATION:g} (k = 1 .. {count}), where one "
            f"of them prints otherwise: {why}.")


def perturbed(config: SimulationConfig, count: int) -> list[SimulationConfig]:
    """``config`` with e(0) scaled by 1 + k :data:`PERTURBATION`, k = 1 .. ``count``."""
    return [config.with_changes(initial_error=tuple(
        e * (1.0 + k * PERTURBATION) for e in config.initial_error))
        for k in range(1, count + 1)]


def _order(value) -> float:
    """Where a value sorts: ``None`` (never settled, or failed) and NaN after every
    number."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return math.inf
    return float(value)


def spread_text(values: Sequence, text: Callable[[object], str]) -> str:
    """``values[0]`` (the nominal run's) through ``text``, followed by the lowest and
    the highest of ``values`` (the perturbed runs' beside it) when one of them prints
    otherwise."""
    printed = {text(value) for value in values}
    if len(printed) == 1:
        return text(values[0])
    ordered = sorted(values, key=_order)
    return f"{text(values[0])} [{text(ordered[0])}, {text(ordered[-1])}]"


def paired(function: Callable, *series: Sequence) -> list:
    """``function`` of the k-th value of each series (a series of one value, a run
    without perturbed runs, stands for every k)."""
    length = max(len(values) for values in series)
    if any(len(values) not in (1, length) for values in series):
        raise ValueError("paired series must hold one value or as many as the others")
    return [function(*(values[k] if len(values) > 1 else values[0] for values in series))
            for k in range(length)]
