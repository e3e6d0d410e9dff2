"""The control law written with plain numpy matrices, as the paper writes it.

This is the readable version of :mod:`fwmr_drake.core.control_law`: one state at a time,
every quantity a vector or a matrix, every line an equation (DESIGN.md section 2, issue
8). The component form in ``control_law`` is what runs; the tests hold it to this module.

Explicit law (eqs. ``virtualc``, ``tdpsi``, ``actual controller``)::

    e       = eta - eta_d                      (yaw wrapped to (-pi, pi])
    Psi     = Q (eta_d' - K_eta sig(e))
    z2      = nu - Psi
    e'      = Q^T nu - eta_d'
    Psi'    = Q' (eta_d' - K_eta sig(e)) + Q (eta_d'' - K_eta Dsig(e) e')
    tau_bar = -Q e - f(nu) + Psi' - K_z sig(z2)
    tau     = J^T M_q tau_bar

Implicit law: ``K_eta sig(e)`` -> ``s_lambda(e; K_eta)``, ``K_eta Dsig(e)`` ->
``Ds_lambda(e)``, ``K_z sig(z2)`` -> ``s_lambda(z2; K_z)``, where
``s_lambda(x; K) = K sig(y)`` and y minimises the strictly convex

    phi(y) = 1/2 y^T K^-1 y + lambda ||y||^(alpha+1) / (alpha+1) - y^T K^-1 x,

whose stationarity condition K^-1 (y - x) + lambda sig(y) = 0 is y + lambda K sig(y) = x.
Its Jacobian is ``Ds_lambda = (I - (I + lambda K Dsig(y))^-1) / lambda``.
"""

from __future__ import annotations

import numpy as np

from fwmr_drake.core.control_law import ControlGains, Discretization, LawOutput, wrap_angle
from fwmr_drake.core.model import (RobotParameters, body_inertia, rotation, rotation_rate,
                                   wheel_jacobian, wheel_jacobian_pinv)

_NEWTON_TOLERANCE = 1e-15
_NEWTON_MAX_ITERATIONS = 200


def reference_sig(x: np.ndarray, alpha: float) -> np.ndarray:
    """sig(x) = x ||x||^(alpha - 1), for x != 0."""
    return x * np.linalg.norm(x) ** (alpha - 1.0)


def reference_dsig(x: np.ndarray, alpha: float) -> np.ndarray:
    """Dsig(x) = ||x||^(alpha-1) (I + (alpha-1) xhat xhat^T), for x != 0."""
    norm = np.linalg.norm(x)
    xhat = x / norm
    return norm ** (alpha - 1.0) * (np.eye(3) + (alpha - 1.0) * np.outer(xhat, xhat))


def reference_resolvent(x: np.ndarray, k: np.ndarray, alpha: float, step: float):
    """``(y, s)``: y minimises phi (module docstring) and ``s = K sig(y)``, for x != 0.

    Newton's method with a backtracking (Armijo) line search on phi, from y = x; once
    the predicted decrease of phi is at its rounding level, full steps.
    """
    k_inv = np.linalg.inv(k)

    def phi(y):
        return (0.5 * y @ k_inv @ y + step * np.linalg.norm(y) ** (alpha + 1.0) / (alpha + 1.0)
                - y @ k_inv @ x)

    y = np.array(x, dtype=float)
    for _ in range(_NEWTON_MAX_ITERATIONS):
        gradient = k_inv @ (y - x) + step * reference_sig(y, alpha)
        if np.linalg.norm(k @ gradient) <= _NEWTON_TOLERANCE * np.linalg.norm(x):
            break
        hessian = k_inv + step * reference_dsig(y, alpha)
        direction = -np.linalg.solve(hessian, gradient)
        length, decrease = 1.0, gradient @ direction
        if -decrease > 1e-14 * abs(phi(y)):
            while (phi(y + length * direction) > phi(y) + 1e-4 * length * decrease
                   and length > 1e-12):
                length *= 0.5
        y = y + length * direction
    return y, k @ reference_sig(y, alpha)


def reference_resolvent_jacobian(x: np.ndarray, k: np.ndarray, alpha: float,
                                 step: float) -> np.ndarray:
    """Ds_lambda(x) = (I - (I + lambda K Dsig(y))^-1) / lambda, for x != 0."""
    y, _ = reference_resolvent(x, k, alpha, step)
    return (np.eye(3) - np.linalg.inv(np.eye(3) + step * k @ reference_dsig(y, alpha))) / step


def reference_drift(nu: np.ndarray, params: RobotParameters) -> np.ndarray:
    """f(nu) = M_q^-1 (-J+^T D J+ nu + m omega (v, -u, 0)): viscous wheel friction and
    the chassis mass's rotating-frame term (DESIGN.md section 2)."""
    j_plus = wheel_jacobian_pinv(params)
    u, v, omega = nu
    rotating_frame = params.mass * omega * np.array([v, -u, 0.0])
    return np.linalg.solve(body_inertia(params),
                           -params.wheel_viscous_friction * j_plus.T @ j_plus @ nu
                           + rotating_frame)


def reference_control(eta, nu, eta_d, eta_d_dot, eta_d_ddot, gains: ControlGains,
                      params: RobotParameters,
                      discretization: Discretization = Discretization()) -> LawOutput:
    """The law at one state (shape ``(3,)`` inputs), in vector form; e and z2 != 0."""
    eta, nu, eta_d, eta_d_dot, eta_d_ddot = (
        np.asarray(v, dtype=float) for v in (eta, nu, eta_d, eta_d_dot, eta_d_ddot))
    k_eta, k_z = gains.k_eta_matrix, gains.k_z_matrix
    alpha = gains.alpha

    if discretization.is_implicit:
        def feedback(x, k):
            return reference_resolvent(x, k, alpha, discretization.step)[1]

        def feedback_jacobian(x, k):
            return reference_resolvent_jacobian(x, k, alpha, discretization.step)
    else:
        def feedback(x, k):
            return k @ reference_sig(x, alpha)

        def feedback_jacobian(x, k):
            return k @ reference_dsig(x, alpha)

    q, q_dot = rotation(eta[2]), rotation_rate(eta[2], nu[2])
    e = eta - eta_d
    e[2] = wrap_angle(e[2])
    psi = q @ (eta_d_dot - feedback(e, k_eta))
    z2 = nu - psi
    e_dot = q.T @ nu - eta_d_dot
    psi_dot = (q_dot @ (eta_d_dot - feedback(e, k_eta))
               + q @ (eta_d_ddot - feedback_jacobian(e, k_eta) @ e_dot))
    tau_bar = -q @ e - reference_drift(nu, params) + psi_dot - feedback(z2, k_z)
    wheel_torque = wheel_jacobian(params).T @ body_inertia(params) @ tau_bar
    return LawOutput(e, z2, psi, psi_dot, tau_bar, wheel_torque)
