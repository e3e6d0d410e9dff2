"""The explicit-roller wheel against its geometric limits, for N = 8, 12, 16 and 24.

Usage: ``python benchmarks/bench_rollers.py [--rollers N ...] [--contact NAME]``. For each
roller count N it prints:

- the open-loop kinematic error |nu - J rho'| / |J rho'| forward, sideways and in
  rotation (a wheel-speed servo, ``OPEN_LOOP_DURATION`` on flat ground), and the
  real-time factor; beside the sideways figure, the geometric limit
  1 - sin(pi / N) / (pi / N) (``explicit_rollers.sideways_speed_deficit``);
- the detent: the ripple of the rolling radius over a roller pitch, and the smallest
  commanded body acceleration that breaks the resting robot away, sideways and in yaw,
  predicted quasi-statically and measured on the MultibodyPlant (a slow ramp);
- how often a wheel rolls on two rollers at once: over the last ``CONTACT_TAIL`` s of
  Case 2 (the paper's law, ``CONTACT_DURATION`` s), the mean number of rollers of a wheel
  in contact with the ground and the fraction of samples with two or more, beside the
  mean penetration depth of the contacts. Where the ripple is shallower than that depth,
  two rollers, whose free directions differ, share the load.

Every run uses the contact approximation ``--contact`` (default: the multibody plant's).
Exits 1 if a sideways error is more than 0.2 points from its geometric limit.
"""

from __future__ import annotations

import argparse
import sys
import time
from functools import partial

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import (CONTACT_APPROXIMATIONS, DEFAULT_CONTACT_APPROXIMATION,
                                    MultibodyRobotPlant)
from fwmr_drake.core.model import RobotParameters, wheel_jacobian, wheel_jacobian_pinv
from fwmr_drake.drake.diagrams import build_closed_loop
from fwmr_drake.drake.multibody import add_wheel_speed_servo
from fwmr_drake.drake.multibody.explicit_rollers import (DEFAULT_ROLLER_RADIUS,
                                                         add_explicit_roller_robot,
                                                         breakaway_acceleration,
                                                         measure_breakaway_acceleration,
                                                         rolling_radius_ripple,
                                                         sideways_speed_deficit)

TOLERANCE = 0.002   # the sideways error's distance from the geometric limit
OPEN_LOOP_DURATION = 5.0   # s
SERVO_GAIN = 0.05          # N m s/rad
CONTACT_DURATION = 15.0    # s of Case 2
CONTACT_TAIL = 2.5         # s at its end, sampled every control period


def open_loop(add_robot, contact_approximation: str, nu_target) -> tuple[float, float]:
    """Real-time factor and relative |nu - J rho'| of a wheel-speed servo run."""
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


def rollers_in_contact(rollers: int, contact_approximation: str) -> tuple[float, float, float]:
    """Over the tail of Case 2 on N rollers: the mean number of a wheel's rollers in
    contact, the fraction of (sample, wheel) pairs with two or more, and the mean
    penetration depth [m] of the roller contacts."""
    config = case_config("case2", duration=CONTACT_DURATION, plant=MultibodyRobotPlant(
        wheels="rollers", rollers=rollers, contact_approximation=contact_approximation))
    loop = build_closed_loop(config)
    plant = next(s for s in loop.diagram.GetSystems() if isinstance(s, MultibodyPlant))
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    loop.set_initial_state(context)
    simulator.Initialize()
    plant_context = plant.GetMyContextFromRoot(context)
    counts, depths = [], []
    for t in np.arange(config.duration - CONTACT_TAIL, config.duration + 1e-9, config.period):
        simulator.AdvanceTo(t)
        results = plant.get_contact_results_output_port().Eval(plant_context)
        per_wheel = {}
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            for body in (info.bodyA_index(), info.bodyB_index()):
                name = plant.get_body(body).name()
                if "_roller_" in name:
                    wheel = name.split("_roller_")[0]
                    per_wheel[wheel] = per_wheel.get(wheel, 0) + 1
                    depths.append(info.point_pair().depth)
        counts.append(list(per_wheel.values()) + [0] * (4 - len(per_wheel)))
    counts = np.array(counts)
    return float(counts.mean()), float(np.mean(counts >= 2)), float(np.mean(depths))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollers", type=int, nargs="+", default=[8, 12, 16, 24])
    parser.add_argument("--contact", choices=CONTACT_APPROXIMATIONS,
                        default=DEFAULT_CONTACT_APPROXIMATION)
    args = parser.parse_args()
    params, b = RobotParameters(), DEFAULT_ROLLER_RADIUS
    missed = False
    print(f"explicit rollers, b = {1e3 * b:g} mm, contact {args.contact}")
    for count in args.rollers:
        robot = partial(add_explicit_roller_robot, rollers_per_wheel=count)
        limit = sideways_speed_deficit(count)
        for motion, nu_target in (("body x", (0.3, 0, 0)), ("body y", (0, 0.3, 0)),
                                  ("rotation", (0, 0, 1.0))):
            factor, error = open_loop(robot, args.contact, nu_target)
            verdict = ""
            if motion == "body y":
                ok = abs(error - limit) <= TOLERANCE
                missed |= not ok
                verdict = (f"  limit {100 * limit:.2f}%  {'ok' if ok else 'MISSED'} "
                           f"(within {100 * TOLERANCE:g} points)")
            print(f"  N={count:2d} {motion:9s} real-time factor {factor:5.2f}, "
                  f"|nu - J rho'| / |J rho'| = {100 * error:.3f}%{verdict}", flush=True)
        predicted = breakaway_acceleration(params, count, b)
        measured = [measure_breakaway_acceleration(axis, params, count, b, args.contact)
                    for axis in (1, 2)]
        print(f"  N={count:2d} detent: rolling-radius ripple "
              f"{1e6 * rolling_radius_ripple(params, count, b):.1f} um; breakaway sideways "
              f"{predicted[1]:.3f} m/s^2 predicted, {measured[0]:.3f} measured; yaw "
              f"{predicted[2]:.3f} rad/s^2 predicted, {measured[1]:.3f} measured", flush=True)
        mean, double, depth = rollers_in_contact(count, args.contact)
        print(f"  N={count:2d} Case 2, last {CONTACT_TAIL:g} s: {mean:.2f} rollers of a wheel "
              f"in contact on average, two or more {100 * double:.0f}% of the time; mean "
              f"penetration {1e6 * depth:.1f} um", flush=True)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
