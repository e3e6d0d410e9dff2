"""The explicit-roller wheel against its geometric limits, for N = 8, 12, 16 and 24.

Usage: ``python benchmarks/bench_rollers.py [--rollers N ...]``. For each roller count N
it prints:

- the open-loop kinematic error |nu - J rho'| / |J rho'| forward, sideways and in
  rotation (a wheel-speed servo, ``bench_multibody.OPEN_LOOP_DURATION`` on flat ground,
  SAP), and the real-time factor; beside the sideways figure, the geometric limit
  1 - sin(pi / N) / (pi / N) (``explicit_rollers.sideways_speed_deficit``);
- the detent: the ripple of the rolling radius over a roller pitch, and the smallest
  commanded body acceleration that breaks the resting robot away, sideways and in yaw,
  predicted quasi-statically and measured on the MultibodyPlant (a slow ramp).

Exits 1 if a sideways error is more than 0.2 points from its geometric limit.
"""

from __future__ import annotations

import argparse
import sys
from functools import partial

from bench_multibody import open_loop

from fwmr_drake.model import RobotParameters
from fwmr_drake.multibody.explicit_rollers import (DEFAULT_ROLLER_RADIUS,
                                                   add_explicit_roller_robot,
                                                   breakaway_acceleration,
                                                   measure_breakaway_acceleration,
                                                   rolling_radius_ripple,
                                                   sideways_speed_deficit)

TOLERANCE = 0.002   # the sideways error's distance from the geometric limit


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollers", type=int, nargs="+", default=[8, 12, 16, 24])
    args = parser.parse_args()
    params, b = RobotParameters(), DEFAULT_ROLLER_RADIUS
    missed = False
    print(f"explicit rollers, b = {1e3 * b:g} mm, SAP, 1 ms step")
    for count in args.rollers:
        robot = partial(add_explicit_roller_robot, rollers_per_wheel=count)
        limit = sideways_speed_deficit(count)
        for motion, nu_target in (("body x", (0.3, 0, 0)), ("body y", (0, 0.3, 0)),
                                  ("rotation", (0, 0, 1.0))):
            factor, error = open_loop(robot, "sap", nu_target)
            verdict = ""
            if motion == "body y":
                ok = abs(error - limit) <= TOLERANCE
                missed |= not ok
                verdict = (f"  limit {100 * limit:.2f}%  {'ok' if ok else 'MISSED'} "
                           f"(within {100 * TOLERANCE:g} points)")
            print(f"  N={count:2d} {motion:9s} real-time factor {factor:5.2f}, "
                  f"|nu - J rho'| / |J rho'| = {100 * error:.3f}%{verdict}", flush=True)
        predicted = breakaway_acceleration(params, count, b)
        measured = [measure_breakaway_acceleration(axis, params, count, b) for axis in (1, 2)]
        print(f"  N={count:2d} detent: rolling-radius ripple "
              f"{1e6 * rolling_radius_ripple(params, count, b):.1f} um; breakaway sideways "
              f"{predicted[1]:.3f} m/s^2 predicted, {measured[0]:.3f} measured; yaw "
              f"{predicted[2]:.3f} rad/s^2 predicted, {measured[1]:.3f} measured", flush=True)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
