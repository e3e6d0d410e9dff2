"""Your own controller through the paper's Case 2: a computed-torque PD law as a plain
Python function, run, measured and written as every built-in controller is.

    python examples/own_controller.py [--duration SECONDS] [--out FOLDER]

The law returns the commanded body acceleration tau_bar; FunctionController turns it
into wheel torques with the controller's model (tau = J^T M_q tau_bar).
"""

import argparse

import numpy as np

from fwmr_drake import FunctionController, MecanumDynamics, RobotParameters, case_config
from fwmr_drake import simulate
from fwmr_drake.app.outputs import write_run

KP, KD = 4.0, 4.0                      # [1/s^2], [1/s]: critically damped, poles at -2
MODEL = MecanumDynamics(RobotParameters())


def computed_torque_pd(t, state, eta_d, eta_d_dot, eta_d_ddot):
    """tau_bar = Q (eta_d'' - KD e' - KP e) - Q' eta' - f(nu), so that e'' = -KD e' - KP e
    on the model (e = eta - eta_d, eta' = Q^T nu, yaw error wrapped)."""
    theta, nu = state[2], state[3:]
    c, s = np.cos(theta), np.sin(theta)
    q = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    q_dot = nu[2] * np.array([[-s, c, 0.0], [-c, -s, 0.0], [0.0, 0.0, 0.0]])
    e = state[:3] - eta_d
    e[2] = (e[2] + np.pi) % (2.0 * np.pi) - np.pi
    eta_dot = q.T @ nu
    e_dot = eta_dot - eta_d_dot
    return q @ (eta_d_ddot - KD * e_dot - KP * e) + q_dot @ eta_dot - MODEL.drift(nu)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=25.0, help="[s]")
    parser.add_argument("--out", default="results/own_controller", help="run folder")
    args = parser.parse_args(argv)
    config = case_config("case2", duration=args.duration).with_changes(
        controller=FunctionController(computed_torque_pd))
    result = simulate(config)
    record = write_run(result, args.out)
    print(f"{config.case} with {record.config.controller.name}: final |e| "
          f"{np.abs(result.e[-1]).max():.2e}, peak wheel torque "
          f"{result.metrics.max_abs_wheel_torque:.2f} N m, compute per step "
          f"{record.compute.compute_per_step_median * 1e6:.0f} us -> {args.out}")
    return result


if __name__ == "__main__":
    main()
