"""Time the planar Cases 1 and 2: both controllers and both discretizations against their
speed targets, and what the disturbance observer adds to a run.

Usage: ``python benchmarks/bench_cases.py [--repeat N]``. Prints the best wall time of
each run and exits 1 if any misses its target:

* per 25 s case in the Drake diagram, 0.25 s for the explicit law (a real-time factor of
  100) and 0.35 s for the implicit one;
* the observer (``observer="dob"``) may add at most 20% to a run, in the Drake diagram
  and in the batch simulator. The runs with and without it alternate, so that a changing
  load on the machine hits both alike.

Timings taken while other processes load the machine are inflated; the observer's ratio
less so.
"""

from __future__ import annotations

import argparse
import sys

from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import FiniteTimeBackstepping
from fwmr_drake.drake.diagrams import simulate

TARGET_WALL_TIME = {"explicit": 0.25, "implicit": 0.35}  # seconds per 25 s case
MAX_OBSERVER_OVERHEAD = 0.20   # the observer may add at most 20% to a run's wall time
OBSERVERS = ("none", "dob")


def _verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def time_laws(repeat: int) -> bool:
    """Print each law's best wall time; return whether all met their targets."""
    met = True
    runs = [(case, alpha, "explicit") for case in ("case1", "case2") for alpha in (0.75, 1.0)]
    runs += [(case, 0.75, "implicit") for case in ("case1", "case2")]
    for case, alpha, discretization in runs:
        config = case_config(case, alpha=alpha,
                             controller=FiniteTimeBackstepping(
                                 discretization=discretization))
        wall = min(simulate(config).wall_time for _ in range(repeat))
        target = TARGET_WALL_TIME[discretization]
        ok = wall <= target * config.duration / 25.0
        met &= ok
        print(f"{case} alpha={alpha:<4g} {discretization:<8} wall {wall:.3f} s  real-time "
              f"factor {config.duration / wall:6.1f}  {_verdict(ok)} (target <= {target} s)")
    return met


def _batch_run(config):
    return simulate_batch([config])[0]


def time_observer(repeat: int) -> bool:
    """Print what the observer adds to Cases 1 and 2 in both drivers; return whether it
    stayed within its target everywhere."""
    met = True
    for case in ("case1", "case2"):
        for driver, run in (("diagram", simulate), ("batch", _batch_run)):
            configs = {name: case_config(case, controller=FiniteTimeBackstepping(observer=name))
                       for name in OBSERVERS}
            best = dict.fromkeys(OBSERVERS, float("inf"))
            for _ in range(repeat):
                for name, config in configs.items():
                    best[name] = min(best[name], run(config).wall_time)
            overhead = best["dob"] / best["none"] - 1.0
            ok = overhead <= MAX_OBSERVER_OVERHEAD
            met &= ok
            print(f"{case} {driver:<8} plain {best['none']:.3f} s  observer "
                  f"{best['dob']:.3f} s  adds {overhead:+6.1%}  {_verdict(ok)} "
                  f"(target <= {MAX_OBSERVER_OVERHEAD:.0%})")
    return met


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per case; best counts")
    args = parser.parse_args()
    laws_met = time_laws(args.repeat)
    observer_met = time_observer(args.repeat)
    return 0 if laws_met and observer_met else 1


if __name__ == "__main__":
    sys.exit(main())
