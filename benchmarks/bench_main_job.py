"""Time the main job (``python run.py``) and the cold reproduction (``python run.py paper
--no-cache``) against a plain numpy loop of the law measured in the same run.

Usage: ``python benchmarks/bench_main_job.py [--skip-paper] [--floor] [--repeat N]``. It
runs each command in a fresh folder under a temporary directory, prints its wall time
and its ratio to the loop, and exits 1 if a ratio misses its target:

* the main job within :data:`MAIN_JOB_LOOPS` loops;
* ``run.py paper --no-cache`` within :data:`PAPER_LOOPS` loops.

With ``--floor`` it also measures the main job's floor, the least wall time its work
allows on this machine's cores: the CLI's imports in a fresh interpreter, then each of
its runs in this process one after another, simulated with its animation and written
(figures, CSV and metrics). With the runs spread perfectly over the processes, the job
takes at least the imports plus the runs' total over the process count; the comparison
figures and the summary come on top.

The loop is the law's own cost with nothing around it: Case 1 for its 25 s, the law
(:func:`fwmr_drake.core.control_law.control`) evaluated every 0.01 s and the planar model
(:meth:`fwmr_drake.core.model.MecanumDynamics.state_rate`) advanced by one Kutta
third-order step per sample under the held torque, in plain numpy. It is measured
before and after the commands (best of ``--repeat``), so that both see the same load;
the paper's run takes minutes, and a changing load on the machine moves its ratio.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.control_law import control
from fwmr_drake.core.integration import rk3_step
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.results import initial_state

MAIN_JOB_LOOPS = 100     # the main job's target, in numpy-loop times
PAPER_LOOPS = 1000       # run.py paper --no-cache's target
ROOT = Path(__file__).resolve().parents[1]


def numpy_loop_seconds() -> float:
    """The wall time of one plain numpy loop of the law over Case 1 (module docstring)."""
    import numpy as np
    config = case_config("case1")
    dynamics = MecanumDynamics(config.robot)
    eta, nu = initial_state(config)
    state = np.concatenate([eta, nu])
    period, trajectory, gains = config.period, config.trajectory, config.gains
    start = time.perf_counter()
    for k in range(int(round(config.duration / period))):
        t = k * period
        eta_d, eta_d_dot, eta_d_ddot = trajectory.evaluate(t)
        torque = control(state[:3], state[3:], eta_d, eta_d_dot, eta_d_ddot, gains,
                         dynamics).wheel_torque
        state = rk3_step(lambda _, x: dynamics.state_rate(x, torque), t, state, period)
    return time.perf_counter() - start


def import_seconds() -> float:
    """The wall time of importing the CLI in a fresh interpreter."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import fwmr_drake.app.cli"], check=True,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return time.perf_counter() - start


def main_job_floor(folder: Path) -> float:
    """The main job's floor [s] (module docstring), printing its parts."""
    from fwmr_drake.app.cli import main_job_runs
    from fwmr_drake.app.execution import Execution

    imports = import_seconds()
    runs = main_job_runs(out=folder)
    work = 0.0
    for run in runs:
        start = time.perf_counter()
        run.run()
        seconds = time.perf_counter() - start
        work += seconds
        print(f"  {run.directory.name}: simulated and written in {seconds:.2f} s", flush=True)
    processes = Execution(cache_dir=None).worker_count(len(runs))
    floor = imports + work / processes
    print(f"main job's floor: imports {imports:.1f} s + runs {work:.1f} s / {processes} "
          f"processes = {floor:.1f} s", flush=True)
    return floor


def best_loop(repeat: int) -> float:
    return min(numpy_loop_seconds() for _ in range(repeat))


def command_seconds(arguments: list[str], folder: Path) -> float:
    """The wall time of ``python run.py ARGUMENTS`` run in ``folder``."""
    folder.mkdir(parents=True)
    environment = dict(os.environ, PYTHONPATH=str(ROOT))
    start = time.perf_counter()
    completed = subprocess.run([sys.executable, str(ROOT / "run.py"), *arguments],
                               cwd=folder, env=environment, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if completed.returncode != 0:
        raise SystemExit(f"run.py {' '.join(arguments)} failed:\n{completed.stderr}")
    return seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5,
                        help="numpy loops before and after the commands; best counts")
    parser.add_argument("--skip-paper", action="store_true",
                        help="time the main job only (run.py paper --no-cache takes minutes)")
    parser.add_argument("--floor", action="store_true",
                        help="also measure the main job's floor, run by run")
    args = parser.parse_args()
    commands = {"main job (run.py)": ([], MAIN_JOB_LOOPS)}
    if not args.skip_paper:
        commands["run.py paper --no-cache"] = (["paper", "--no-cache"], PAPER_LOOPS)
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores",
          flush=True)
    loop = best_loop(args.repeat)
    seconds = {}
    with tempfile.TemporaryDirectory() as scratch:
        for index, (name, (arguments, _)) in enumerate(commands.items()):
            seconds[name] = command_seconds(arguments, Path(scratch) / str(index))
            print(f"{name}: {seconds[name]:.1f} s", flush=True)
        if args.floor:
            floor = main_job_floor(Path(scratch) / "floor")
    loop = min(loop, best_loop(args.repeat))
    print(f"numpy loop of the law, Case 1 for 25 s: {loop:.3f} s (best of "
          f"{2 * args.repeat}); load average after: {os.getloadavg()[0]:.1f}")
    met = True
    if args.floor:
        print(f"main job's floor: {floor / loop:.0f} numpy loops")
    for name, (_, target) in commands.items():
        ratio = seconds[name] / loop
        ok = ratio <= target
        met &= ok
        print(f"{name}: {ratio:.0f} numpy loops  {'ok' if ok else 'MISSED'} "
              f"(target <= {target})")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
