"""The planar closed loop under continuous control, integrated with error control row by
row: the test oracle of the closed-loop property tests.

Each member (row) has its own gains, initial errors, time and step. The rate is the
one the drivers integrate: the law (:func:`fwmr_drake.core.control_law.control`, the
``FiniteTimeController``) drives the matched plant (:meth:`MecanumDynamics.state_rate`,
the ``MecanumPlant``) with ideal motors, along the member's reference. A step is Kutta's
third-order method (:func:`fwmr_drake.core.integration.rk3_step`, Drake's
``RungeKutta3Integrator``), and its error is estimated against the embedded
second-order (midpoint) solution in the tracking errors (e, z2), relative to their
size: a step is accepted when every component of that difference is at most
``tolerance * ||(e, z2)||``. A step also spans at most ``RESOLVE`` of the law's time
scale ``||e|| / ||e'||`` (or ``MIN_STEP``): where e passes near 0 the torque changes
on that scale, and a longer step can straddle the cusp while its error estimate, which
samples the torque at three points, stays small.

Why not the drivers' integrators: the batch takes fixed 1 ms steps and the Drake
diagram floors its error-controlled step at 0.1 ms. The law's torque contains
``K_eta d/dt sig(e)``, which grows like ``||e||^(alpha - 1)`` as e passes near 0 with
e' != 0; that singularity is integrable (the state stays continuous), but only a step
that shrinks with it can follow it (``tests/test_closed_loop_properties.py`` pins a case
where both drivers diverge; without its floor, the diagram's error-controlled RK3 does
not diverge there but lets V rise by orders of magnitude). Hence the step limit below.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwmr_drake.core.bounds import lyapunov
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.control_law import ControlGains, control, tracking_errors
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.results import initial_state

MAX_STEP = 0.05          # [s]
RESOLVE = 0.2            # a step spans at most this fraction of ||e|| / ||e'||,
MIN_STEP = 1e-12         # [s] unless that is below this (at e = 0 it is 0)
MAX_ITERATIONS = 200_000  # a guard against a stall: a run that needs more fails


@dataclass
class Runs:
    """What :func:`integrate` found for each member, arrays of shape ``(B,)``.

    Attributes:
        t_settle: the first accepted step's end at which every component of e and z2 is
            within ``settled`` (inf if none by the member's end).
        t_end: where the member stopped: at ``t_settle``, or at its ``until``.
        v0: V at t = 0.
        max_increase: the largest increase of V over one accepted step, relative to
            V at its start (negative if V always decreased).
        finite: every accepted state and rate was finite.
        steps: accepted steps.
        state: the plant state (eta, nu) at ``t_end``, shape ``(B, 6)``.
    """

    t_settle: np.ndarray
    t_end: np.ndarray
    v0: np.ndarray
    max_increase: np.ndarray
    finite: np.ndarray
    steps: np.ndarray
    state: np.ndarray


class _RowGains:
    """Gains for the rows ``rows`` in the nested-tuple form :func:`control` reads."""

    def __init__(self, alpha, k_eta, k_z):
        self.alpha, self.k_eta, self.k_z = alpha, _diagonal(k_eta), _diagonal(k_z)


def _diagonal(diag):
    zero = np.zeros(len(diag))
    return tuple(tuple(diag[:, i] if i == j else zero for j in range(3)) for i in range(3))


def initial_states(members, alpha: float, reference: str = "case2"):
    """The configurations and initial plant states of ``members``, each
    ``(k_eta, k_z, e0, z2_0)`` with 3 entries apiece."""
    configs = [case_config(reference, gains=ControlGains(alpha, k_eta, k_z),
                           initial_error=e0, initial_z2=z0, period=0.0)
               for k_eta, k_z, e0, z0 in members]
    return configs, np.array([np.concatenate(initial_state(c)) for c in configs])


def integrate(members, alpha: float, until, tolerance: float = 1e-6,
              settled: float = 1e-6) -> Runs:
    """Integrate each member from t = 0 until it settles or reaches ``until``.

    Args:
        members: sequence of ``(k_eta, k_z, e0, z2_0)``, diagonal gains and initial
            errors, 3 entries each.
        alpha: the shared exponent.
        until: the end time of each member, shape ``(B,)`` or a float [s].
        tolerance: the relative error allowed per step (see the module docstring).
        settled: the level of |e_i| and |z2_i| that counts as settled.
    """
    configs, x = initial_states(members, alpha)
    size = len(configs)
    plant = MecanumDynamics(configs[0].robot)
    trajectory = configs[0].trajectory
    k_eta = np.array([np.diag(c.gains.k_eta_matrix) for c in configs])
    k_z = np.array([np.diag(c.gains.k_z_matrix) for c in configs])
    until = np.broadcast_to(np.asarray(until, dtype=float), (size,)).copy()
    t, h = np.zeros(size), np.full(size, 1e-3)
    e, z_start = ez = _errors(trajectory, 0.0, x, _RowGains(alpha, k_eta, k_z))
    v = lyapunov(e, z_start)
    runs = Runs(np.full(size, np.inf), until.copy(), v.copy(), np.full(size, -np.inf),
                np.ones(size, dtype=bool), np.zeros(size, dtype=int), x)
    calm = np.max(np.abs(np.hstack(ez)), axis=1) <= settled
    runs.t_settle[calm], runs.t_end[calm] = 0.0, 0.0
    active = ~calm
    for _ in range(MAX_ITERATIONS):
        rows = np.nonzero(active)[0]
        if rows.size == 0:
            return runs
        gains = _RowGains(alpha, k_eta[rows], k_z[rows])
        tr, xr = t[rows], x[rows]

        def rate(time, state):
            law = control(state[:, :3], state[:, 3:], *trajectory.evaluate(time), gains, plant)
            return plant.state_rate(state, law.wheel_torque)

        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            k1 = rate(tr, xr)
            # e' = Q^T nu - eta_d': resolve the law's time scale ||e|| / ||e'||
            e_rate = np.linalg.norm(k1[:, :3] - trajectory.evaluate(tr)[1], axis=1)
            scale = RESOLVE * np.linalg.norm(e[rows], axis=1) / e_rate
            step = np.minimum(np.minimum(h[rows], until[rows] - tr),
                              np.where(scale > MIN_STEP, scale, MIN_STEP))[:, None]
            k2 = rate(tr + step[:, 0] / 2, xr + step / 2 * k1)
            k3 = rate(tr + step[:, 0], xr - step * k1 + 2 * step * k2)
            third = xr + step / 6 * (k1 + 4 * k2 + k3)
            e3, z3 = _errors(trajectory, tr + step[:, 0], third, gains)
            e2, z2 = _errors(trajectory, tr + step[:, 0], xr + step * k2, gains)
            size_now = np.sqrt(2.0 * v[rows])
            error = np.max(np.abs(np.hstack([e3 - e2, z3 - z2])), axis=1) \
                / (tolerance * size_now)
        finite = np.isfinite(error) & np.all(np.isfinite(third), axis=1)
        accept = finite & (error <= 1.0)
        # the standard controller: grow or shrink by the third root of the ratio
        measured = finite & (error > 0.0)
        factor = np.where(measured, np.clip(
            0.9 * np.where(measured, error, 1.0) ** (-1 / 3), 0.2, 5.0),
            np.where(finite, 5.0, 0.2))
        h[rows] = np.minimum(step[:, 0] * factor, MAX_STEP)
        done = rows[accept]
        if done.size:
            v_new = lyapunov(e3[accept], z3[accept])
            increase = (v_new - v[done]) / np.where(v[done] > 0.0, v[done], 1.0)
            runs.max_increase[done] = np.maximum(runs.max_increase[done], increase)
            runs.steps[done] += 1
            t[done] += step[accept, 0]
            x[done], v[done], e[done] = third[accept], v_new, e3[accept]
            calm = np.max(np.abs(np.hstack([e3[accept], z3[accept]])), axis=1) <= settled
            runs.t_settle[done[calm]] = t[done[calm]]
            stop = calm | (t[done] >= until[done])
            runs.t_end[done[stop]] = t[done[stop]]
            active[done[stop]] = False
        stalled = rows[~accept & (step[:, 0] < 1e-300)]
        runs.finite[stalled], active[stalled] = False, False
    raise RuntimeError(f"integrate: {MAX_ITERATIONS} iterations without finishing")


def _errors(trajectory, t, state, gains):
    eta_d, eta_d_dot, _ = trajectory.evaluate(t)
    e, z2, _ = tracking_errors(state[:, :3], state[:, 3:], eta_d, eta_d_dot, gains)
    return e, z2
