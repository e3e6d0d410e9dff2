"""Time the studies and the full report against their speed targets, from a cold cache.

Usage: ``python benchmarks/bench_studies.py [--workers N] [--skip-paper]``. Prints the
cost of one run on each driver, the wall time of each study at its default size, and
of ``python run.py paper --no-cache`` in a temporary folder. Exits 1 if the 15 x 15 gain
surface takes more than 20 s, the same surface with the implicit law more than twice the
explicit one, or the report more than 120 s.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fwmr_drake.app.execution import Execution
from fwmr_drake.app.report import report_studies
from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core.cases import case_config
from fwmr_drake.drake.diagrams import simulate
from fwmr_drake.studies.gains import GainStudy
from fwmr_drake.studies.robustness import RobustnessStudy
from fwmr_drake.studies.runs import run_study

GAINS_TARGET = 20.0   # s, the 15 x 15 gain surface
IMPLICIT_GAINS_RATIO = 2.0   # the implicit gain surface's wall time over the explicit's
PAPER_TARGET = 120.0  # s, python run.py paper from a cold cache


def _best(function, repeat=3) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    parser.add_argument("--skip-paper", action="store_true",
                        help="do not time python run.py paper")
    args = parser.parse_args()

    config = case_config("case1")
    print("one 25 s Case 1 run (0.01 s hold):")
    print(f"  Drake diagram          {_best(lambda: simulate(config)):.3f} s")
    print(f"  batch, one run         {_best(lambda: simulate_batch([config])):.3f} s")
    batch = [config] * 225
    print(f"  batch of 225, per run  {_best(lambda: simulate_batch(batch), 1) / 225:.4f} s")

    execution = Execution(workers=args.workers, cache_dir=None, progress=False)
    failed = False
    print("studies at their default sizes, no cache:")
    walls = {}
    studies = {}
    for name, study in report_studies().items():   # the parameter studies, batched
        if isinstance(study, RobustnessStudy):
            studies.update(study.parts())
        elif name != "cases":
            studies[name] = study
    studies["gains, implicit"] = GainStudy(discretization="implicit")
    for name, study in studies.items():
        start = time.perf_counter()
        run_study(study, execution)
        walls[name] = wall = time.perf_counter() - start
        runs = len(study.configs())
        verdict = ""
        if name == "gains":
            failed |= wall > GAINS_TARGET
            verdict = f"  {'ok' if wall <= GAINS_TARGET else 'MISSED'} (<= {GAINS_TARGET:g} s)"
        if name == "gains, implicit":
            ratio = wall / walls["gains"]
            failed |= ratio > IMPLICIT_GAINS_RATIO
            status = "ok" if ratio <= IMPLICIT_GAINS_RATIO else "MISSED"
            verdict = f"  {ratio:.2f}x explicit  {status} (<= {IMPLICIT_GAINS_RATIO:g}x)"
        print(f"  {name:<19} {runs:4d} runs  {wall:6.2f} s{verdict}")

    if not args.skip_paper:
        with tempfile.TemporaryDirectory() as out:
            command = [sys.executable, "run.py", "paper", "--no-cache", "--out", out]
            if args.workers:
                command += ["--workers", str(args.workers)]
            start = time.perf_counter()
            subprocess.run(command, check=True, cwd=Path(__file__).parent.parent,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            wall = time.perf_counter() - start
        failed |= wall > PAPER_TARGET
        print(f"python run.py paper --no-cache: {wall:.1f} s  "
              f"{'ok' if wall <= PAPER_TARGET else 'MISSED'} (<= {PAPER_TARGET:g} s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
