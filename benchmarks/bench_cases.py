"""Time the planar Cases 1 and 2 with both controllers and both discretizations
(issues 2 and 8's speed targets).

Usage: ``python benchmarks/bench_cases.py [--repeat N]``. Prints the best wall time and
the real-time factor of each run in the Drake diagram and exits 1 if any misses its
target per 25 s case: 0.25 s for the explicit law (a real-time factor of 100), 0.35 s for
the implicit one.
"""

from __future__ import annotations

import argparse
import sys

from fwmr_drake.cases import case_config
from fwmr_drake.diagrams import simulate

TARGET_WALL_TIME = {"explicit": 0.25, "implicit": 0.35}  # seconds per 25 s case


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per case; best counts")
    args = parser.parse_args()
    missed = False
    runs = [(case, alpha, "explicit") for case in ("case1", "case2") for alpha in (0.75, 1.0)]
    runs += [(case, 0.75, "implicit") for case in ("case1", "case2")]
    for case, alpha, discretization in runs:
        config = case_config(case, alpha=alpha, discretization=discretization)
        wall = min(simulate(config).wall_time for _ in range(args.repeat))
        target = TARGET_WALL_TIME[discretization]
        ok = wall <= target * config.duration / 25.0
        missed |= not ok
        print(f"{case} alpha={alpha:<4g} {discretization:<8} wall {wall:.3f} s  real-time "
              f"factor {config.duration / wall:6.1f}  {'ok' if ok else 'MISSED'} "
              f"(target <= {target} s)")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
