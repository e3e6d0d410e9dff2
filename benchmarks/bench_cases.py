"""Time the planar Cases 1 and 2 with both controllers (issue 2's speed target).

Usage: ``python benchmarks/bench_cases.py [--repeat N]``. Prints the best wall time and
the real-time factor of each run and exits 1 if any misses the target of 0.25 s of wall
time per 25 s case (a real-time factor of 100).
"""

from __future__ import annotations

import argparse
import sys

from fwmr_drake.cases import case_config
from fwmr_drake.diagrams import simulate

TARGET_WALL_TIME = 0.25  # seconds per 25 s case


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per case; best counts")
    args = parser.parse_args()
    missed = False
    for case in ("case1", "case2"):
        for alpha in (0.75, 1.0):
            config = case_config(case, alpha=alpha)
            wall = min(simulate(config).wall_time for _ in range(args.repeat))
            ok = wall <= TARGET_WALL_TIME * config.duration / 25.0
            missed |= not ok
            print(f"{case} alpha={alpha:<4g} wall {wall:.3f} s  real-time factor "
                  f"{config.duration / wall:6.1f}  {'ok' if ok else 'MISSED'} "
                  f"(target <= {TARGET_WALL_TIME} s)")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
