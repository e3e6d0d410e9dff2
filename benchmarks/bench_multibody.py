"""Case 3 on the MultibodyPlant: every contact approximation at every plant step, speed
beside tracking; the default step by its rule; the cost of the roller reset.

Usage: ``python benchmarks/bench_multibody.py [--repeat N]``, on whichever Drake is
installed.

1. Case 3 (finite time) on each contact approximation the installed Drake offers, at
   each plant step in :data:`STEPS` (those that divide the controller's period): the
   best real-time factor of ``--repeat`` runs, the peak |e_x| on the hump and the RMS
   position error, and how far each figure lies from SAP's at 1 ms.
2. The rule for the default step: the longest step of :data:`STEPS` at which the default
   approximation keeps both figures within :data:`TOLERANCE` of SAP's at 1 ms. (Tests
   (a) to (c) of ``tests/test_multibody.py`` run at the default step.)
3. The roller reset at the default step and approximation: Case 3 with the reset as it
   runs (adaptive), with a reset every plant step, and without any (the adapter's
   wind-up check lifted: wrong sideways physics, but Case 3 drives forward, where the
   rollers hardly turn), in wall and CPU time.
4. The other runs on the MultibodyPlant: Case 3 with alpha = 1, Cases 1 and 2.

Exits 1 if the default approximation or "sap" runs Case 3 below
:data:`TARGET_REAL_TIME_FACTOR` at the default step, or if the default step is not the
rule's.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from dataclasses import dataclass, replace
from functools import partial

from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import (DEFAULT_CONTACT_APPROXIMATION, DEFAULT_PERIOD,
                                    DEFAULT_PLANT_STEP, MultibodyRobotPlant)
from fwmr_drake.core.hump_metrics import analyse_hump_run
from fwmr_drake.drake.diagrams import build_closed_loop, run_closed_loop, simulate
from fwmr_drake.drake.multibody.contact import (available_contact_approximations,
                                                drake_version)

TARGET_REAL_TIME_FACTOR = 10.0   # Case 3 at the default step
STEPS = (1e-3, 2e-3, 2.5e-3, 5e-3)   # [s] plant steps that divide DEFAULT_PERIOD
TOLERANCE = 0.05   # the default step's hump figures, relative to SAP's at 1 ms
REFERENCE = ("sap", 1e-3)


@dataclass(frozen=True)
class Case3Run:
    """Case 3 on one contact approximation at one plant step."""

    contact: str
    step: float
    real_time_factor: float
    peak_error_x: float
    rms_error: float


def case3_config(contact: str, step: float, alpha: float = 0.75):
    plant = replace(CASES["case3"].plant, contact_approximation=contact, time_step=step)
    return case_config("case3", alpha=alpha, plant=plant)


def run_case3(contact: str, step: float, repeat: int) -> Case3Run:
    config = case3_config(contact, step)
    results = [simulate(config) for _ in range(repeat)]
    metrics = analyse_hump_run(results[-1]).metrics
    return Case3Run(contact, step, config.duration / min(r.wall_time for r in results),
                    metrics.peak_abs_eta_error_hump[0], metrics.rms_position_error)


def relative(value: float, reference: float) -> float:
    return value / reference - 1.0


def rule_step(runs: dict) -> float:
    """The longest step at which the default approximation keeps both hump figures
    within TOLERANCE of SAP's at 1 ms."""
    reference = runs[REFERENCE]
    within = [step for step in STEPS if all(
        abs(relative(getattr(runs[DEFAULT_CONTACT_APPROXIMATION, step], figure),
                     getattr(reference, figure))) <= TOLERANCE
        for figure in ("peak_error_x", "rms_error"))]
    return max(within)


def reset_cost(repeat: int) -> dict:
    """Case 3 at the default step and approximation: (wall, CPU) seconds of the best run
    for each way of advancing."""
    config = case3_config(DEFAULT_CONTACT_APPROXIMATION, DEFAULT_PLANT_STEP)
    ways = {"reset as needed": None, "reset every step": 0.0, "no reset": "none"}
    best = {}
    for _ in range(repeat):
        for way, interval in ways.items():
            loop = build_closed_loop(config)
            if interval == "none":
                loop.plant.roller_reset = None
                loop.diagram.GetSubsystemByName(
                    "multibody_to_planar").roller_wind_up_limit = float("inf")
            elif interval is not None:
                loop.plant.roller_reset = partial(loop.plant.roller_reset,
                                                  max_interval=interval)
            cpu = time.process_time()
            result = run_closed_loop(loop)
            cpu = time.process_time() - cpu
            wall, old_cpu = best.get(way, (float("inf"), float("inf")))
            best[way] = (min(wall, result.wall_time), min(old_cpu, cpu))
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per case; best counts")
    args = parser.parse_args()
    contacts = available_contact_approximations()
    print(f"Drake {drake_version()}, Python {platform.python_version()}; controller period "
          f"{DEFAULT_PERIOD * 1e3:g} ms; real-time factor: best of {args.repeat} runs")

    print("1. Case 3, alpha = 0.75: real-time factor, peak |e_x| on the hump, RMS position "
          "error (against SAP at 1 ms)")
    runs = {(contact, step): run_case3(contact, step, args.repeat)
            for contact in contacts for step in STEPS}
    reference = runs[REFERENCE]
    for run in runs.values():
        peak = relative(run.peak_error_x, reference.peak_error_x)
        rms = relative(run.rms_error, reference.rms_error)
        print(f"  {run.contact:8s} {run.step * 1e3:4g} ms  real-time factor "
              f"{run.real_time_factor:5.1f}  peak |e_x| {run.peak_error_x:.4f} m "
              f"({100 * peak:+5.1f}%)  RMS {run.rms_error:.5f} m ({100 * rms:+5.1f}%)")

    chosen = rule_step(runs)
    print(f"2. the longest step at which {DEFAULT_CONTACT_APPROXIMATION} stays within "
          f"{100 * TOLERANCE:g}% of SAP's 1 ms figures: {chosen * 1e3:g} ms; the default: "
          f"{DEFAULT_PLANT_STEP * 1e3:g} ms "
          f"({'the same' if chosen == DEFAULT_PLANT_STEP else 'DIFFERENT'})")
    fast_enough = True
    for contact in dict.fromkeys((DEFAULT_CONTACT_APPROXIMATION, "sap")):
        factor = runs[contact, DEFAULT_PLANT_STEP].real_time_factor
        fast_enough &= factor >= TARGET_REAL_TIME_FACTOR
        print(f"   {contact} at {DEFAULT_PLANT_STEP * 1e3:g} ms: {factor:.1f} x real time "
              f"({'ok' if factor >= TARGET_REAL_TIME_FACTOR else 'MISSED'}, target >= "
              f"{TARGET_REAL_TIME_FACTOR:g})")

    print(f"3. the roller reset, Case 3 on {DEFAULT_CONTACT_APPROXIMATION} at "
          f"{DEFAULT_PLANT_STEP * 1e3:g} ms (best wall and CPU time):")
    cost = reset_cost(args.repeat)
    floor_wall, floor_cpu = cost["no reset"]
    for way, (wall, cpu) in cost.items():
        print(f"  {way:17s} wall {wall:.2f} s, CPU {cpu:.2f} s; above no reset: wall "
              f"{100 * (1 - floor_wall / wall):4.1f}%, CPU {100 * (1 - floor_cpu / cpu):4.1f}%")

    print(f"4. other runs on the MultibodyPlant ({DEFAULT_CONTACT_APPROXIMATION}, "
          f"{DEFAULT_PLANT_STEP * 1e3:g} ms):")
    for case, alpha in (("case3", 1.0), ("case1", 0.75), ("case2", 0.75)):
        plant = CASES[case].plant
        config = case_config(case, alpha=alpha, plant=plant if isinstance(
            plant, MultibodyRobotPlant) else MultibodyRobotPlant())
        wall = min(simulate(config).wall_time for _ in range(args.repeat))
        print(f"  {case} alpha={alpha:<4g} {config.duration:4.0f} s simulated, wall "
              f"{wall:.2f} s, real-time factor {config.duration / wall:5.1f}")
    return 0 if fast_enough and chosen == DEFAULT_PLANT_STEP else 1


if __name__ == "__main__":
    sys.exit(main())
