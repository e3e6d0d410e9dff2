"""The Lyapunov function of the law and the paper's two bounds (pure numpy, no Drake).

* ``V = (e.e + z2.z2) / 2``, whose rate along the matched closed loop is
  ``V' = -e^T K_eta sig(e) - z2^T K_z sig(z2)``;
* the guaranteed settling time ``T <= V0^(1-beta) / (c (1-beta))`` (the paper's
  eq. ``time``);
* the disturbance bound Upsilon of the neighbourhood N (eq. ``normbound``).
"""

from __future__ import annotations

import math

import numpy as np

from fwmr_drake.core.control_law import ControlGains, sig


def lyapunov(e, z2):
    """V = (e.e + z2.z2) / 2 over the last axis."""
    e, z2 = np.asarray(e, dtype=float), np.asarray(z2, dtype=float)
    return 0.5 * (np.sum(e * e, axis=-1) + np.sum(z2 * z2, axis=-1))


def lyapunov_rate_bound(e, z2, gains: ControlGains):
    """-e^T K_eta sig(e) - z2^T K_z sig(z2): V' along the matched closed loop."""
    return -(np.sum(e * (sig(e, gains.alpha) @ gains.k_eta_matrix.T), axis=-1)
             + np.sum(z2 * (sig(z2, gains.alpha) @ gains.k_z_matrix.T), axis=-1))


def settling_time_bound(v0: float, gains: ControlGains) -> float:
    """Guaranteed settling time T <= V0^(1-beta) / (c (1-beta)) (eq. ``time``).

    beta = (1 + alpha)/2 and c = 2^beta min(lambda_min(K_eta), lambda_min(K_z)): since
    x^T K sig(x) >= lambda_min(K) ||x||^(1+alpha), V' <= -c V^beta, whose solution
    reaches V = 0 by that time. The bound is infinite for the asymptotic law
    (alpha = 1) and 0 when V0 = 0.
    """
    if v0 <= 0.0:
        return 0.0
    if not gains.is_finite_time:
        return math.inf
    beta = 0.5 * (1.0 + gains.alpha)
    one_minus_beta = 0.5 * (1.0 - gains.alpha)   # exact where 1 - beta would round to 0
    c = 2.0**beta * min(_min_eigenvalue(gains.k_eta_matrix),
                        _min_eigenvalue(gains.k_z_matrix))
    return v0**one_minus_beta / (c * one_minus_beta)


def disturbance_bound(delta_eta: float, delta_z: float, gains: ControlGains) -> float:
    """Upsilon, the tolerated ||tau_bar_d|| for the neighbourhood N (eq. ``normbound``).

    Upsilon = (lambda_min(K_eta) D_eta^(1+alpha) + lambda_min(K_z) D_z^(1+alpha)) / D_z.
    """
    if not (delta_eta > 0.0 and delta_z > 0.0):
        raise ValueError("delta_eta and delta_z must be > 0, "
                         f"got {delta_eta!r} and {delta_z!r}")
    exponent = 1.0 + gains.alpha
    return (_min_eigenvalue(gains.k_eta_matrix) * delta_eta**exponent
            + _min_eigenvalue(gains.k_z_matrix) * delta_z**exponent) / delta_z


def _min_eigenvalue(matrix: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(matrix)[0])
