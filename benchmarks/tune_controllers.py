"""Tune the super-twisting and MPC baselines on a small grid, by the score the
finite-time law is judged by: Case 1's settling time of the pose error to 1e-3, at no
more control effort than the finite-time law spends.

Usage: ``python benchmarks/tune_controllers.py [super-twisting|mpc ...]``. It first runs
the finite-time law (the default controller) on Case 1 (planar, the default period) for
its settling time and its effort, the total variation (TV) of its wheel torques, the
paper's effort measure. For each controller it then simulates Case 1 at every point of
its grid and prints each point's settling time and wheel-torque TV. The winner is the
shortest settling time among the points whose TV is at most the finite-time law's (with
unbounded torques, the settling time alone keeps improving with ever larger gains), ties
(within one period) broken by the smaller TV. A run that diverges or does not settle
scores nothing. The winners are the specs' defaults
(:class:`fwmr_drake.drake.controllers.super_twisting.SuperTwisting`,
:class:`fwmr_drake.drake.controllers.mpc.Mpc`); the finite-time law's own settling time is
printed beside them.

The grids:

* super-twisting (implicit): the surface's gain Lambda = (g, g, g) and the disturbance
  rate bound L = (b, b, b) that sets Levant's gains;
* mpc: the pose weight q_p = q_theta and the velocity weight q_v = q_omega, with the
  torque weight r = 1 (only their ratios matter) and the bounds at the motors' limits.
"""

from __future__ import annotations

import argparse
import itertools
from dataclasses import dataclass

import numpy as np

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import ControllerSpec, FiniteTimeBackstepping
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.core.metrics import settling_time, total_variation
from fwmr_drake.drake.controllers.mpc import Mpc
from fwmr_drake.drake.controllers.super_twisting import SuperTwisting
from fwmr_drake.drake.diagrams import simulate

CASE = "case1"
THRESHOLD = 1e-3
#: Case 1's duration for the MPC's grid, which settles well within it (each of its steps
#: solves a QP); the other runs take the case's own.
MPC_DURATION = 15.0

GRIDS = {
    "super-twisting": [
        SuperTwisting((gain,) * 3, (bound,) * 3, "implicit")
        for gain, bound in itertools.product((0.5, 1.0, 2.0, 4.0, 8.0, 16.0),
                                              (1.0, 4.0, 16.0, 64.0, 256.0))],
    "mpc": [
        Mpc(position_weight=pose, heading_weight=pose, velocity_weight=velocity,
            yaw_rate_weight=velocity)
        for pose, velocity in itertools.product((10.0, 100.0, 1000.0), (0.1, 1.0, 10.0))],
}
#: The fields each grid varies, which the table prints.
GRID_FIELDS = {"super-twisting": ("sliding_gain", "lipschitz_bound"),
               "mpc": ("position_weight", "velocity_weight")}


@dataclass(frozen=True)
class GridPoint:
    """One run of a grid: its spec, its settling time [s] (``None``: not settled or
    diverged) and the total variation of its wheel torques [N m]."""

    spec: ControllerSpec
    settling_time: float | None
    torque_variation: float

    def key(self, effort: float) -> tuple:
        """The ranking under the effort budget ``effort`` (a TV [N m]): within it, by the
        settling time in whole periods, then by the TV; beyond it or unsettled, last."""
        if self.settling_time is None or self.torque_variation > effort:
            return (np.inf, self.torque_variation)
        return (round(self.settling_time / case_config(CASE).period), self.torque_variation)


def score(spec: ControllerSpec, duration: float | None = None) -> GridPoint:
    """Case 1 under ``spec``: its settling time to :data:`THRESHOLD` and torque TV."""
    overrides = {} if duration is None else {"duration": duration}
    try:
        result = simulate(case_config(CASE, controller=spec, **overrides))
    except DivergenceError:
        return GridPoint(spec, None, np.inf)
    return GridPoint(spec, settling_time(result.t, result.e, THRESHOLD),
                     float(total_variation(result.wheel_torque_command).sum()))


def tune(name: str, effort: float) -> list[GridPoint]:
    """Every point of ``name``'s grid, best first under the effort budget ``effort``."""
    duration = MPC_DURATION if name == "mpc" else None
    return sorted((score(spec, duration) for spec in GRIDS[name]),
                  key=lambda point: point.key(effort))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("controllers", nargs="*", choices=tuple(GRIDS), default=list(GRIDS))
    args = parser.parse_args()
    reference = score(FiniteTimeBackstepping())
    print(f"finite-time law: {CASE} settles to {THRESHOLD:g} at "
          f"{reference.settling_time:.3g} s (torque TV {reference.torque_variation:.4g} N m)")
    for name in args.controllers:
        points = tune(name, reference.torque_variation)
        print(f"\n{name}: {len(points)} points, best first")
        for point in points:
            grid = "  ".join(f"{field}={getattr(point.spec, field)}"
                             for field in GRID_FIELDS[name])
            settling = ("not settled" if point.settling_time is None
                        else f"{point.settling_time:.3g} s")
            print(f"  {grid}  settling {settling}  "
                  f"TV {point.torque_variation:.4g} N m")
        best = points[0]
        if best.key(reference.torque_variation)[0] == np.inf:
            print(f"{name}: no point settles within the finite-time law's effort")
        else:
            print(f"{name}: best {best.spec}")


if __name__ == "__main__":
    main()
