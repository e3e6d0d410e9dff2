"""Time the MultibodyPlant runs: Case 3 (issue 3's speed target), Cases 1 and 2, and the
contact approximations.

Usage: ``python benchmarks/bench_multibody.py [--repeat N]``. Prints the best wall time
and real-time factor of each closed-loop run on the MultibodyPlant (Case 3 with both
controllers, Cases 1 and 2), then the real-time factor of each discrete contact
approximation driving the robot open loop (a wheel-speed servo, 5 s, flat ground) and
how far its body velocity is from J rho', and the same for the explicit-roller wheel
model, and what the per-step roller reset costs against a plain ``AdvanceTo`` (forward
motion, which needs no reset; the reset guard's limit lifted). Exits 1 if Case 3 runs
below 10 times real time.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from fwmr_drake.cases import CASES, case_config
from fwmr_drake.config import CONTACT_APPROXIMATIONS, DEFAULT_ROLLERS, MultibodyRobotPlant
from fwmr_drake.diagrams import simulate
from fwmr_drake.model import RobotParameters, wheel_jacobian, wheel_jacobian_pinv
from fwmr_drake.multibody import (add_multibody_robot, add_wheel_speed_servo,
                                  advance_with_roller_reset)
from fwmr_drake.multibody.explicit_rollers import add_explicit_roller_robot

TARGET_REAL_TIME_FACTOR = 10.0   # Case 3
OPEN_LOOP_DURATION = 5.0
SERVO_GAIN = 0.05


def open_loop(add_robot, contact_approximation: str, nu_target,
              reset: bool = True) -> tuple[float, float]:
    """Real-time factor and relative |nu - J rho'| of a wheel-speed servo run, with the
    per-step roller reset or (``reset`` False) a plain ``AdvanceTo``."""
    params = RobotParameters()
    builder = DiagramBuilder()
    robot = add_robot(builder, params, contact_approximation=contact_approximation)
    add_wheel_speed_servo(builder, robot, wheel_jacobian_pinv(params) @ np.asarray(nu_target),
                          SERVO_GAIN)
    state_log = LogVectorOutput(robot.state_output_port(), builder, 0.01)
    speed_log = LogVectorOutput(robot.wheel_speed_output_port(), builder, 0.01)
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    robot.set_state(robot.plant.GetMyMutableContextFromRoot(context), [0, 0, 0], [0, 0, 0])
    simulator.Initialize()
    start = time.perf_counter()
    if reset:
        advance_with_roller_reset(simulator, robot, OPEN_LOOP_DURATION)
    else:
        simulator.get_system().GetSubsystemByName("roller_reset_guard").limit = np.inf
        simulator.AdvanceTo(OPEN_LOOP_DURATION)
    wall = time.perf_counter() - start
    state = state_log.FindLog(context).data().T
    speed = speed_log.FindLog(context).data().T
    steady = slice(len(state) // 2, None)
    scale = np.array([1.0, 1.0, params.lever_arm])
    nu = state[steady, 3:].mean(axis=0) * scale
    kinematic = (wheel_jacobian(params) @ speed[steady].T).T.mean(axis=0) * scale
    return OPEN_LOOP_DURATION / wall, float(np.linalg.norm(nu - kinematic)
                                            / np.linalg.norm(kinematic))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per case; best counts")
    args = parser.parse_args()
    missed = False
    print("closed loop on the MultibodyPlant (TAMSI, 1 ms step, controller at 100 Hz):")
    runs = [("case3", 0.75), ("case3", 1.0), ("case1", 0.75), ("case2", 0.75)]
    for case, alpha in runs:
        plant = CASES[case].plant
        if not isinstance(plant, MultibodyRobotPlant):
            plant = MultibodyRobotPlant()
        config = case_config(case, alpha=alpha, plant=plant)
        wall = min(simulate(config).wall_time for _ in range(args.repeat))
        factor = config.duration / wall
        verdict = ""
        if case == "case3":
            ok = factor >= TARGET_REAL_TIME_FACTOR
            missed |= not ok
            verdict = f"  {'ok' if ok else 'MISSED'} (target >= {TARGET_REAL_TIME_FACTOR:g})"
        print(f"  {case} alpha={alpha:<4g} {config.duration:4.0f} s simulated, wall "
              f"{wall:.2f} s, real-time factor {factor:5.1f}{verdict}")
    print(f"open loop, wheel-speed servo, {OPEN_LOOP_DURATION:g} s on flat ground:")
    models = [(f"carrier, {approximation}", add_multibody_robot, approximation)
              for approximation in CONTACT_APPROXIMATIONS]
    models.append((f"{DEFAULT_ROLLERS} explicit rollers, tamsi", add_explicit_roller_robot,
                   "tamsi"))
    for label, add_robot, approximation in models:
        for motion, nu_target in (("body x", (0.3, 0, 0)), ("body y", (0, 0.3, 0)),
                                  ("rotation", (0, 0, 1.0))):
            factor, error = max(open_loop(add_robot, approximation, nu_target)
                                for _ in range(args.repeat))
            print(f"  {label:26s} {motion:9s} real-time factor {factor:5.1f}, "
                  f"|nu - J rho'| / |J rho'| = {100 * error:.2f}%")
    for approximation in CONTACT_APPROXIMATIONS:
        with_reset, plain = (max(open_loop(add_multibody_robot, approximation, (0.3, 0, 0),
                                           reset)[0] for _ in range(args.repeat))
                             for reset in (True, False))
        print(f"  roller reset, {approximation:8s} body x: real-time factor {with_reset:5.1f} "
              f"against {plain:5.1f} without it: it costs "
              f"{100 * (1 - with_reset / plain):.0f}% of the wall time")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
