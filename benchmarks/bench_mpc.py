"""Time the LTV-MPC's steps: the wall time of each law evaluation (the update of the QP
and its solve) over the planar Cases 1 and 2, for each available solver.

Usage: ``python benchmarks/bench_mpc.py [--cases case1 case2] [--solvers osqp clarabel]
[--duration SECONDS] [--core N]``. The process runs on one core (``--core``, the first
allowed one by default). For each case and solver it prints the median and the 99th
percentile of the compute time per step, the steps the solver did not solve, and whether
the median meets its target (at most 5 ms); it exits 1 if the default solver misses it
on any case. The NMPC (``--solvers ipopt``) takes about a hundred times longer a step:
give it a short ``--duration``.

Timings taken while other processes load the machine are inflated.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from fwmr_drake.core.cases import case_config
from fwmr_drake.drake.controllers.mpc import SOLVERS, Mpc
from fwmr_drake.drake.diagrams import build_closed_loop, run_closed_loop

TARGET_MEDIAN = 5e-3   # [s] per step


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["case1", "case2"])
    parser.add_argument("--solvers", nargs="+", choices=tuple(SOLVERS),
                        default=["osqp", "clarabel"])
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated time of each run [s]; the case's by default")
    parser.add_argument("--core", type=int, default=min(os.sched_getaffinity(0)))
    args = parser.parse_args()
    os.sched_setaffinity(0, {args.core})
    met = True
    for case in args.cases:
        for solver in (name for name in args.solvers if SOLVERS[name]().available()):
            spec = Mpc(solver=solver)
            overrides = {} if args.duration is None else {"duration": args.duration}
            loop = build_closed_loop(case_config(case, controller=spec, **overrides))
            result = run_closed_loop(loop)
            times = np.asarray(result.compute_times)
            median, p99 = np.median(times), np.percentile(times, 99)
            ok = median <= TARGET_MEDIAN
            if solver == Mpc().solver:
                met &= ok
            failed = loop.controller.failed_steps
            print(f"{case} {solver:<8} steps {len(times)}  median {1e3 * median:.2f} ms  "
                  f"p99 {1e3 * p99:.2f} ms  failed {len(failed)}"
                  f"{' (first at t = %.2f s)' % failed[0].time if failed else ''}  "
                  f"{'ok' if ok else 'MISSED'} (target median <= {1e3 * TARGET_MEDIAN:g} ms)")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
