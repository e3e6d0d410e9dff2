"""A vectorized batch simulator of the planar closed loop, for sweeps.

It integrates many runs at once, as arrays of shape ``(B, 6)``, and calls the same
functions as the Drake systems: :func:`fwmr_drake.core.control_law.control` (the
``FiniteTimeController``), :meth:`MecanumDynamics.state_rate` (the ``MecanumPlant``),
:meth:`Trajectory.evaluate` (the ``ReferenceSource``) and
:meth:`DcMotorParameters.delivered_torque` (the ``DcMotorStage``). Its integration:

* zero-order-hold control (``period > 0``): the law is sampled at t_k = k * period and
  held; the plant takes :func:`~fwmr_drake.core.config.plant_substeps` equal fixed steps of
  Drake's ``RungeKutta3Integrator`` per period (one at 0.01 s),
  exactly as the Drake diagram (:func:`fwmr_drake.drake.diagrams.simulate`) does;
* continuous control (``period = 0``): the law is evaluated at every stage of fixed
  1 ms RK3 steps, and the run is logged every ``DEFAULT_PERIOD``. The Drake diagram
  integrates period 0 with error-controlled RK3 instead (its step floored at 0.1 ms),
  so here the two drivers agree to the integration error only.

Drake's RK3 is Kutta's third-order scheme (:func:`fwmr_drake.core.integration.rk3_step`); its
embedded error estimate plays no part in fixed steps. The law's discretization and
half-step prediction are the controller's (:class:`FiniteTimeController`), with the
hold latched at the initial state as the diagram latches it. The batch has the
finite-time law only (:class:`~fwmr_drake.core.config.FiniteTimeBackstepping`); every
other controller runs in the Drake diagram. Each sample's evaluation of the law is timed
(the batch's time over its size) into the Results' ``compute_times``. ``tests/test_batch.py``
checks the batch against the Drake diagram.

A batch shares everything that the code paths take as scalars (reference, duration,
period, alpha, motor mode, robot and controller model, the controller spec (the law's
discretization, prediction and disturbance observer) and the velocity noise); its members may differ in the
gains K_eta and K_z, the initial errors and the wheel-torque disturbance. The observer
(:class:`DisturbanceFilter`) and the noise (:func:`fwmr_drake.core.measurement.run_velocity_noise`)
enter at each sample as in the Drake diagram.
:func:`fwmr_drake.studies.runs.simulate_many` groups an arbitrary list of configurations into
such batches and runs other plants in the Drake diagram. A batch of one run uses
unbatched ``(6,)`` vectors, which take the functions' scalar path, as the Drake systems
do. This module imports no Drake.
"""

from __future__ import annotations

import time
from typing import NamedTuple, Sequence

import numpy as np

from fwmr_drake.core.config import (DEFAULT_PERIOD, FiniteTimeBackstepping, PlanarPlant,
                                    SimulationConfig, plant_substeps)
from fwmr_drake.core.control_law import control, predicted_control
from fwmr_drake.core.divergence import CHECK_INTERVAL, divergence_error, divergence_limit
from fwmr_drake.core.integration import rk3_step
from fwmr_drake.core.measurement import run_velocity_noise
from fwmr_drake.core.model import DcMotorParameters, MecanumDynamics
from fwmr_drake.core.observer import DisturbanceFilter
from fwmr_drake.core.results import Result, initial_state


# Continuous control is approximated by fixed 1 ms RK3 steps with the law evaluated at
# every stage. (The Drake diagram integrates period 0 with error control instead, since
# fixed steps eventually chatter at the non-Lipschitz origin.)
CONTINUOUS_CONTROL_STEP = 1e-3


# Below this many runs, one run after another is faster than a batch: a single run takes
# the functions' scalar path (Python floats), a batch their array path, whose cost per
# period hardly depends on the batch size (benchmarks/bench_studies.py measures both).
MIN_BATCH = 8


class _StackedGains(NamedTuple):
    """Gains of a batch, in the form :func:`control` reads: ``alpha`` a float, and
    ``k_eta``, ``k_z`` 3x3 nested tuples whose entries are arrays of shape ``(B,)``."""

    alpha: float
    k_eta: tuple
    k_z: tuple


def batch_key(config: SimulationConfig) -> tuple:
    """What the members of one batch must share (see the module docstring)."""
    return (config.trajectory, config.duration, config.period, config.gains.alpha,
            config.motor, config.plant, config.robot, config.model_robot, config.controller,
            config.velocity_noise, config.noise_seed)


def simulate_batch(configs: Sequence[SimulationConfig]) -> list[Result]:
    """Simulate a batch of planar closed loops and return one :class:`Result` each.

    Args:
        configs: configurations that share :func:`batch_key` and use the planar plant.

    Returns:
        the results in the order of ``configs``; each ``wall_time`` is the batch's wall
        time divided by its size.
    """
    configs = list(configs)
    if not configs:
        raise ValueError("simulate_batch needs at least one configuration")
    first = configs[0]
    if not isinstance(first.plant, PlanarPlant):
        raise ValueError(f"the batch simulator integrates the planar plant only, "
                         f"got plant {first.plant.name!r}")
    if not isinstance(first.controller, FiniteTimeBackstepping):
        raise ValueError(f"the batch simulator has the finite-time law only, got "
                         f"controller {first.controller.name!r}; simulate_many runs it in "
                         "the Drake diagram")
    if any(batch_key(config) != batch_key(first) for config in configs):
        raise ValueError("a batch must share reference, duration, period, alpha, motor, "
                         "plant, robot models, discretization and prediction; use "
                         "simulate_many for mixed lists")
    start = time.perf_counter()
    plant = MecanumDynamics(first.robot)
    model = MecanumDynamics(first.model_robot)
    gains = _stack_gains(configs)
    motor = DcMotorParameters() if first.motor == "limited" else None
    disturbance = np.array([config.disturbance_torque for config in configs])
    x = np.array([np.concatenate(initial_state(config)) for config in configs])
    single = len(configs) == 1
    if single:  # one run: unbatched (6,) vectors take the functions' fast scalar path
        disturbance, x = disturbance[0], x[0]
    trajectory = first.trajectory
    discretization = first.error_discretization
    predicting = first.controller.prediction == "half-step"

    def law(t, state, d_hat=None):
        return control(state[..., :3], state[..., 3:], *trajectory.evaluate(t), gains,
                       model, discretization, d_hat)

    def predicted_law(t, state, held_torque):
        """The controller's half-step prediction (FiniteTimeController)."""
        return predicted_control(state, held_torque, trajectory.evaluate(t + period / 2),
                                 gains, model, discretization, period / 2)

    def applied(command, state):
        """The wheel torque the motor stage delivers at ``state``."""
        if motor is None:
            return command
        return motor.delivered_torque(command, plant.wheel_speeds(state[..., 3:]))

    def plant_rate(state, command):
        return plant.state_rate(state, applied(command, state) + disturbance)

    if first.period > 0.0:
        period, steps_per_sample = first.period, plant_substeps(first.period)
        step = period / steps_per_sample
    else:
        step = CONTINUOUS_CONTROL_STEP
        steps_per_sample = int(round(DEFAULT_PERIOD / step))
        period = step * steps_per_sample
    samples = int(np.floor(first.duration / period + 1e-9))

    observer = (DisturbanceFilter(model, first.period, first.controller.observer_options)
                if first.has_observer else None)
    noise = run_velocity_noise(first) if first.velocity_noise > 0.0 else None
    d_hat = np.zeros_like(x[..., 3:]) if observer is not None else None
    times, states, laws, commands, torques, measurements, estimates, compute_times = (
        [] for _ in range(8))
    held = nu_held = None   # the command (tau_bar, wheel torque) held since t_(k-1)
    if predicting:   # the hold latches the law at the initial state, as the diagram's
        latched = predicted_law(0.0, x, np.zeros_like(x[..., :4]))
        held = (latched.tau_bar, latched.wheel_torque)   # (no observer with a prediction)
    limits = np.array([divergence_limit(config) for config in configs])
    check_every = max(1, int(round(CHECK_INTERVAL / period)))
    # Overflow and NaN are caught by _check_members, in one line, not as warnings.
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(samples + 1):
            t_k = k * period
            if k % check_every == 0:
                _check_members(configs, limits, t_k, x, trajectory.evaluate(t_k)[0])
            measured = x if noise is None else x + np.concatenate([np.zeros(3), noise[k]])
            if observer is not None:
                if held is not None:
                    d_hat = observer.update(d_hat, nu_held, measured[..., 3:], held[0])
                estimates.append(d_hat)
            law_start = time.perf_counter()
            sampled = (predicted_law(t_k, measured, held[1]) if predicting
                       else law(t_k, measured, d_hat))
            compute_times.append((time.perf_counter() - law_start) / len(configs))
            command = (sampled.tau_bar, sampled.wheel_torque)
            times.append(t_k)
            states.append(x)
            laws.append(sampled if noise is None and not predicting else law(t_k, x))
            commands.append(command)
            measurements.append(measured)
            # Drake publishes (logs) after integrating to t_k and before the discrete update
            # at t_k, so the logged motor output uses the command held over the last period.
            torques.append(applied((held or command)[1], x))
            if k == samples:
                break
            if first.period > 0.0:
                held, nu_held = command, measured[..., 3:]
            for j in range(steps_per_sample):
                if first.period > 0.0:
                    x = rk3_step(lambda t, s: plant_rate(s, command[1]),
                                 t_k + j * step, x, step)
                else:
                    x = rk3_step(lambda t, s: plant_rate(s, law(t, s).wheel_torque),
                                 t_k + j * step, x, step)

    wall_time = (time.perf_counter() - start) / len(configs)
    t = np.array(times)

    def series(samples_list):
        """(B, N, n) from N samples of shape (B, n), or of shape (n) for one run."""
        stacked = np.stack(samples_list, axis=-2)
        return stacked[None] if single else stacked

    state = series(states)
    eta_d = trajectory.evaluate(t)[0]
    errors = {name: series([getattr(out, name) for out in laws]) for name in ("e", "z2")}
    tau_bar = series([command[0] for command in commands])
    wheel_torque_command = series([command[1] for command in commands])
    applied_torque = series(torques)
    extra = {}
    if noise is not None:
        extra["measured_state"] = series(measurements)
    if observer is not None:
        extra["d_hat"] = series(estimates)
    return [Result(config=config, t=t, eta=state[i, :, :3], nu=state[i, :, 3:],
                   eta_d=eta_d, e=errors["e"][i], z2=errors["z2"][i], tau_bar=tau_bar[i],
                   wheel_torque_command=wheel_torque_command[i],
                   wheel_torque=applied_torque[i], wall_time=wall_time,
                   extra={name: values[i] for name, values in extra.items()},
                   compute_times=np.array(compute_times))
            for i, config in enumerate(configs)]


def _check_members(configs, limits, t: float, x: np.ndarray, eta_d) -> None:
    """Raise :class:`DivergenceError` for the first member whose state is not finite or
    beyond its :func:`divergence_limit` (with NaN the comparison fails: diverged)."""
    state = np.atleast_2d(x)
    norms = np.linalg.norm(np.concatenate([state[:, :3] - eta_d, state[:, 3:]], axis=1),
                           axis=1)
    for config, limit, norm in zip(configs, limits, norms):
        if not norm <= limit:
            gains = config.gains
            raise divergence_error(config, t, float(norm), member=(
                f" with alpha = {gains.alpha:g}, K_eta diagonal "
                f"{np.diag(gains.k_eta_matrix).tolist()}, K_z diagonal "
                f"{np.diag(gains.k_z_matrix).tolist()}" if len(configs) > 1 else ""))


def _stack_gains(configs: Sequence[SimulationConfig]):
    """The batch's gains: the shared :class:`ControlGains` if all are equal, else
    :class:`_StackedGains` with one entry per member."""
    first = configs[0].gains
    if all(config.gains == first for config in configs):
        return first

    def stacked(name):
        matrices = np.array([getattr(config.gains, name) for config in configs])
        return tuple(tuple(matrices[:, i, j] for j in range(3)) for i in range(3))

    return _StackedGains(first.alpha, stacked("k_eta"), stacked("k_z"))
