"""An independent solver for the resolvent, written with plain matrices, to hold the
law's kernel (:mod:`fwmr_drake.core.resolvent`) to.

y minimises the strictly convex

    phi(y) = 1/2 y^T K^-1 y + lambda ||y||^(alpha+1) / (alpha+1) - y^T K^-1 x,

whose stationarity condition K^-1 (y - x) + lambda sig(y) = 0 is y + lambda K sig(y) = x;
the resolvent is s_lambda(x; K) = K sig(y), and its Jacobian
Ds_lambda = (I - (I + lambda K Dsig(y))^-1) / lambda. Unlike the kernel (a 1-D Newton
iteration in K's eigenbasis), this solver runs a damped Newton method on phi in R^3.
"""

import numpy as np

NEWTON_TOLERANCE = 1e-15
NEWTON_MAX_ITERATIONS = 200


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
    for _ in range(NEWTON_MAX_ITERATIONS):
        gradient = k_inv @ (y - x) + step * reference_sig(y, alpha)
        if np.linalg.norm(k @ gradient) <= NEWTON_TOLERANCE * np.linalg.norm(x):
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
