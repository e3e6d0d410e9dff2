"""Time what the sensing stage and its Kalman filter add to a planar run.

Usage: ``python benchmarks/bench_sensing.py [--repeat N]``. For Case 1 (25 s, both laws)
it prints the best wall time of the run with ideal sensors, with the nexus sensors read
by count differences and with the nexus sensors read by the wheels' Kalman filter, and
exits 1 if the filter adds more than 30% to the wall time of the run without it (the
nexus sensors by count differences). The runs alternate, so that a changing load on the
machine hits them alike.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import FiniteTimeBackstepping
from fwmr_drake.core.sensors import SENSOR_PRESETS
from fwmr_drake.drake.diagrams import simulate

MAX_ESTIMATOR_OVERHEAD = 0.30   # the filter may add at most 30% to a run's wall time
NEXUS = SENSOR_PRESETS["nexus"]
SENSING = {"ideal": SENSOR_PRESETS["ideal"], "nexus": NEXUS,
           "nexus, kalman": replace(NEXUS, estimator="kalman")}


def time_sensing(repeat: int) -> bool:
    """Print the best wall times; return whether the filter met its target for each law."""
    met = True
    for law in ("explicit", "implicit"):
        controller = FiniteTimeBackstepping(discretization=law)
        configs = {name: case_config("case1", controller=controller, sensors=spec)
                   for name, spec in SENSING.items()}
        best = {name: float("inf") for name in configs}
        for _ in range(repeat):
            for name, config in configs.items():
                best[name] = min(best[name], simulate(config).wall_time)
        overhead = best["nexus, kalman"] / best["nexus"] - 1.0
        ok = overhead <= MAX_ESTIMATOR_OVERHEAD
        met &= ok
        print(f"case1 {law:<8} " + "  ".join(f"{name} {wall:.3f} s"
                                           for name, wall in best.items())
              + f"  filter adds {overhead:+.0%} {'ok' if ok else 'MISSED'} "
              f"(target <= {MAX_ESTIMATOR_OVERHEAD:.0%})")
    return met


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each (best of)")
    args = parser.parse_args()
    return 0 if time_sensing(args.repeat) else 1


if __name__ == "__main__":
    sys.exit(main())
