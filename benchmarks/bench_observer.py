"""Time what the disturbance observer adds to a planar run (issue 14's speed target).

Usage: ``python benchmarks/bench_observer.py [--repeat N]``. Runs Cases 1 and 2 on the
planar plant in the Drake diagram and in the batch simulator, without and with the
observer (``observer="dob"``), alternating the two so that a changing load on the
machine hits both alike, and prints the best wall time of each and their ratio. Exits 1
if the observer adds more than 20% to any run. Timings taken while other processes load
the machine are inflated; the ratio less so.
"""

from __future__ import annotations

import argparse
import sys

from fwmr_drake.batch import simulate_batch
from fwmr_drake.cases import case_config
from fwmr_drake.diagrams import simulate

MAX_OVERHEAD = 0.20   # the observer may add at most 20% to a run's wall time
OBSERVERS = ("none", "dob")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="runs per case; best counts")
    args = parser.parse_args()
    drivers = {"diagram": simulate, "batch": lambda config: simulate_batch([config])[0]}
    missed = False
    for case in ("case1", "case2"):
        for driver, run in drivers.items():
            configs = {name: case_config(case, observer=name) for name in OBSERVERS}
            best = dict.fromkeys(OBSERVERS, float("inf"))
            for _ in range(args.repeat):
                for name, config in configs.items():
                    best[name] = min(best[name], run(config).wall_time)
            overhead = best["dob"] / best["none"] - 1.0
            ok = overhead <= MAX_OVERHEAD
            missed |= not ok
            print(f"{case} {driver:<8} plain {best['none']:.3f} s  observer "
                  f"{best['dob']:.3f} s  adds {overhead:+6.1%}  {'ok' if ok else 'MISSED'} "
                  f"(target <= {MAX_OVERHEAD:.0%})")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
