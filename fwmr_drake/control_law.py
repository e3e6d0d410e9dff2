"""The finite-time backstepping tracking law (pure numpy, no Drake).

Equations, with the paper's notation made consistent (DESIGN.md section 2):

* ``sig(x) = x ||x||^(alpha - 1)``, with ``sig(0) = 0`` exactly.
* ``e = eta - eta_d`` with the yaw component wrapped to (-pi, pi].
* ``Psi = Q (eta_d' - K_eta sig(e))`` (eq. ``virtualc``), ``z2 = nu - Psi``.
* ``e' = Q^T nu - eta_d'``.
* ``Psi' = Q' (eta_d' - K_eta sig(e)) + Q (eta_d'' - K_eta d/dt sig(e))`` (eq. ``tdpsi``).
* ``tau_bar = -Q e - f(nu) + Psi' - K_z sig(z2)`` (eq. ``actual controller``; the paper
  prints ``-Q^T e``, which does not cancel the cross term ``e^T Q^T z2``).
* Wheel torques ``tau = J^T M_q tau_bar``.

With a matched model, ``V = (e.e + z2.z2) / 2`` then satisfies
``V' = -e^T K_eta sig(e) - z2^T K_z sig(z2)`` exactly.

All functions broadcast over leading batch dimensions (arrays of shape ``(..., 3)``), so
that the Drake controller and a vectorized batch simulator share one implementation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from fwmr_drake.components import (cos, matvec, pack, power_or_zero, rotate, rotate_back,
                                   sin, sqrt, unpack)
from fwmr_drake.model import MecanumDynamics
from fwmr_drake.validation import require_alpha, require_spd

PAPER_GAIN = (2.0, 2.0, 1.0)


@dataclass(frozen=True)
class ControlGains:
    """Gains of the law: ``alpha`` in (1/2, 1], and K_eta, K_z symmetric positive definite.

    ``k_eta`` and ``k_z`` accept a 3x3 matrix or its 3 diagonal entries. The default is
    the paper's inferred tuning: alpha = 0.75, K_eta = K_z = diag(2, 2, 1) (DESIGN.md
    section 3). ``alpha = 1`` is the asymptotic (linear backstepping) controller.
    """

    alpha: float = 0.75
    k_eta: tuple = PAPER_GAIN
    k_z: tuple = PAPER_GAIN

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", require_alpha(self.alpha))
        object.__setattr__(self, "k_eta", require_spd("k_eta", self.k_eta))
        object.__setattr__(self, "k_z", require_spd("k_z", self.k_z))

    @cached_property
    def k_eta_matrix(self) -> np.ndarray:
        return np.array(self.k_eta)

    @cached_property
    def k_z_matrix(self) -> np.ndarray:
        return np.array(self.k_z)

    @property
    def is_finite_time(self) -> bool:
        return self.alpha < 1.0


class LawOutput(NamedTuple):
    """Everything the law computes at one state; each field has shape ``(..., n)``."""

    e: np.ndarray          # pose error eta - eta_d, yaw wrapped
    z2: np.ndarray         # velocity error nu - Psi
    psi: np.ndarray        # virtual control Psi
    psi_dot: np.ndarray    # its time derivative Psi'
    tau_bar: np.ndarray    # commanded body acceleration (3)
    wheel_torque: np.ndarray  # wheel torque command J^T M_q tau_bar (4)


def wrap_angle(angle):
    """Wrap angles to (-pi, pi]."""
    if not isinstance(angle, float):
        angle = np.asarray(angle, dtype=float)
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


def sig(x, alpha: float):
    """sig(x) = x ||x||^(alpha - 1) over the last axis, and exactly 0 at x = 0."""
    return pack(*_sig(alpha, *unpack(x)))


def sig_rate(x, x_dot, alpha: float):
    """d/dt sig(x) = ||x||^(alpha-1) x' + (alpha-1) ||x||^(alpha-3) (x.x') x.

    At x = 0 with alpha < 1 the derivative is unbounded; it is taken as 0 there, which
    is the value the closed loop has at its equilibrium (x' = 0).
    """
    return pack(*_sig_rate(alpha, *unpack(x), *unpack(x_dot)))


def _sig(alpha, x0, x1, x2):
    if alpha == 1.0:
        return x0, x1, x2
    scale = power_or_zero(sqrt(x0 * x0 + x1 * x1 + x2 * x2), alpha - 1.0)
    return scale * x0, scale * x1, scale * x2


def _sig_rate(alpha, x0, x1, x2, d0, d1, d2):
    if alpha == 1.0:
        return d0, d1, d2
    norm = sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    tangential = power_or_zero(norm, alpha - 1.0)
    radial = (alpha - 1.0) * power_or_zero(norm, alpha - 3.0) * (x0 * d0 + x1 * d1 + x2 * d2)
    return (tangential * d0 + radial * x0, tangential * d1 + radial * x1,
            tangential * d2 + radial * x2)


class _Terms(NamedTuple):
    """The first backstepping step, as components."""

    cos: object
    sin: object
    e: tuple
    virtual: tuple  # eta_d' - K_eta sig(e), the virtual velocity in the inertial frame
    psi: tuple
    z2: tuple


def _backstepping_terms(eta, nu, eta_d, eta_d_dot, gains: ControlGains) -> _Terms:
    x, y, theta = unpack(eta)
    u, v, omega = unpack(nu)
    x_d, y_d, theta_d = unpack(eta_d)
    x_d_dot, y_d_dot, theta_d_dot = unpack(eta_d_dot)
    e = (x - x_d, y - y_d, wrap_angle(theta - theta_d))
    k_sig_e = matvec(gains.k_eta, *_sig(gains.alpha, *e))
    virtual = (x_d_dot - k_sig_e[0], y_d_dot - k_sig_e[1], theta_d_dot - k_sig_e[2])
    cos_theta, sin_theta = cos(theta), sin(theta)
    psi = rotate(cos_theta, sin_theta, *virtual)
    return _Terms(cos_theta, sin_theta, e, virtual, psi, (u - psi[0], v - psi[1], omega - psi[2]))


def tracking_errors(eta, nu, eta_d, eta_d_dot, gains: ControlGains):
    """Return ``(e, z2, psi)``: the pose error, velocity error and virtual control."""
    terms = _backstepping_terms(eta, nu, eta_d, eta_d_dot, gains)
    return pack(*terms.e), pack(*terms.z2), pack(*terms.psi)


def control(eta, nu, eta_d, eta_d_dot, eta_d_ddot, gains: ControlGains,
            dynamics: MecanumDynamics) -> LawOutput:
    """Evaluate the law (eqs. ``virtualc``, ``tdpsi``, ``actual controller``).

    Args:
        eta, nu: the measured pose (inertial) and velocity (body), shape ``(..., 3)``.
        eta_d, eta_d_dot, eta_d_ddot: the reference and its two derivatives.
        gains: alpha, K_eta and K_z.
        dynamics: the controller's model; its drift ``f(nu)`` is cancelled.
    """
    terms = _backstepping_terms(eta, nu, eta_d, eta_d_dot, gains)
    cos_theta, sin_theta, e = terms.cos, terms.sin, terms.e
    u, v, omega = unpack(nu)
    # e' = Q^T nu - eta_d'
    e_dot = tuple(a - b for a, b in zip(rotate_back(cos_theta, sin_theta, u, v, omega),
                                        unpack(eta_d_dot)))
    # Psi' = Q' virtual + Q (eta_d'' - K_eta d/dt sig(e)), where Q' w = omega (Qw_y, -Qw_x, 0)
    k_sig_rate = matvec(gains.k_eta, *_sig_rate(gains.alpha, *e, *e_dot))
    accel = rotate(cos_theta, sin_theta,
                   *(a - b for a, b in zip(unpack(eta_d_ddot), k_sig_rate)))
    psi = terms.psi
    psi_dot = (omega * psi[1] + accel[0], -omega * psi[0] + accel[1], accel[2])
    # tau_bar = -Q e - f(nu) + Psi' - K_z sig(z2)
    k_sig_z2 = matvec(gains.k_z, *_sig(gains.alpha, *terms.z2))
    tau_bar = pack(*(-a - b + c - d for a, b, c, d in zip(
        rotate(cos_theta, sin_theta, *e), dynamics.drift_components(u, v, omega), psi_dot, k_sig_z2)))
    return LawOutput(pack(*e), pack(*terms.z2), pack(*psi), pack(*psi_dot),
                     tau_bar, dynamics.wheel_torques(tau_bar))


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

    beta = (1 + alpha)/2 and c = 2^beta min(lambda_min(K_eta), lambda_min(K_z)). The
    bound is infinite for the asymptotic law (alpha = 1) and 0 when V0 = 0.
    """
    if v0 <= 0.0:
        return 0.0
    if not gains.is_finite_time:
        return math.inf
    beta = 0.5 * (1.0 + gains.alpha)
    c = 2.0**beta * min(_min_eigenvalue(gains.k_eta_matrix),
                        _min_eigenvalue(gains.k_z_matrix))
    return v0 ** (1.0 - beta) / (c * (1.0 - beta))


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
