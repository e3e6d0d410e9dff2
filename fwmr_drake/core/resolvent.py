"""The resolvent of the law's singular feedback ``K sig`` (pure numpy, no Drake).

For x in R^3, an SPD gain K, alpha in (1/2, 1] and a step lambda > 0, the implicit-Euler
point y solves

    y + lambda K sig(y) = x,        sig(y) = y ||y||^(alpha - 1),

and the resolvent is ``s_lambda(x; K) = K sig(y) = (x - y) / lambda``. y is the unique
minimiser of the strictly convex ``1/2 y^T K^-1 y + lambda ||y||^(alpha+1) / (alpha+1)
- y^T K^-1 x``, whose stationarity condition is the equation above.

The solver works in K's eigenbasis, ``K = U diag(k) U^T`` (:class:`GainBasis`), where
the equation decouples given r = ||y||: ``y_i = x_i / (1 + lambda k_i r^(alpha-1))``.
That leaves one scalar equation for r, solved by Newton's method in log r
(:func:`_solve_radius`). The Jacobian ``Ds_lambda = (I - (I + lambda K Dsig(y))^-1) /
lambda`` is diagonal plus rank one in that basis and is applied by the Sherman-Morrison
formula (:meth:`Resolvent.rate`).

The kernel is written on the three components in K's eigenbasis: floats for one vector
(a 1-D array, as the Drake controller passes it), so that the Newton iteration runs on
Python floats, and arrays of shape ``(...)`` for a batch of shape ``(..., 3)``.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy.special import expit, log_expit

from fwmr_drake.core.components import Vector3, norm3

# The Newton iteration stops when its step in log ||y|| falls below this.
NEWTON_TOLERANCE = 1e-7
NEWTON_MAX_ITERATIONS = 60


class GainBasis(NamedTuple):
    """K = U diag(values) U^T. ``values`` are 3 floats (or arrays of shape ``(...)`` for
    a batch of gains); ``vectors`` is U as nested rows and ``transposed`` U^T, both
    ``None`` when K is diagonal (U = I)."""

    values: Vector3
    vectors: tuple | None = None
    transposed: tuple | None = None

    @classmethod
    def of(cls, k) -> "GainBasis":
        """The eigenbasis of K: a 3x3 matrix as nested rows (of floats, or of arrays of
        shape ``(...)`` for a batch of gains), or as an array of shape ``(..., 3, 3)``."""
        if not isinstance(k, tuple):
            k = np.asarray(k, dtype=float)
            k = tuple(map(tuple, k.tolist() if k.ndim == 2 else np.moveaxis(k, (-2, -1), (0, 1))))
        if isinstance(k[0][0], float):
            return _constant_gain_basis(k)
        if not np.any(np.array([k[0][1], k[0][2], k[1][2]])):
            return cls(Vector3((k[0][0], k[1][1], k[2][2])))
        values, vectors = np.linalg.eigh(np.moveaxis(np.array(k, dtype=float), (0, 1),
                                                     (-2, -1)))
        return cls(Vector3(np.moveaxis(values, -1, 0)), *_rows(vectors))

    def to_eigen(self, x: Vector3) -> Vector3:
        """U^T x, the components of x in K's eigenbasis."""
        return x if self.vectors is None else self.transposed @ x

    def from_eigen(self, x: Vector3) -> Vector3:
        """U x, back from K's eigenbasis."""
        return x if self.vectors is None else self.vectors @ x


@lru_cache(maxsize=64)
def _constant_gain_basis(k: tuple) -> GainBasis:
    if k[0][1] == k[0][2] == k[1][2] == 0.0:
        return GainBasis(Vector3((k[0][0], k[1][1], k[2][2])))
    values, vectors = np.linalg.eigh(np.array(k))
    return GainBasis(Vector3(values.tolist()), *_rows(vectors))


def _rows(vectors: np.ndarray) -> tuple:
    """U and U^T as nested rows (floats for a 3x3 U, arrays for a batch)."""
    rows = vectors.tolist() if vectors.ndim == 2 else np.moveaxis(vectors, (-2, -1), (0, 1))
    return (tuple(tuple(rows[i][j] for j in range(3)) for i in range(3)),
            tuple(tuple(rows[j][i] for j in range(3)) for i in range(3)))


def _diagonal(d: Vector3, x: Vector3) -> Vector3:
    """diag(d) x."""
    (d0, d1, d2), (x0, x1, x2) = d, x
    return Vector3((d0 * x0, d1 * x1, d2 * x2))


class Resolvent(NamedTuple):
    """The resolvent at one x (or a batch of x), solved once and read twice: its value
    s_lambda(x; K) and its Jacobian's action :meth:`rate`.

    In K's eigenbasis, with m = ||y||^(1-alpha), ``s = G x`` and ``y = (m / lambda) G x``,
    where ``G = diag(k_i / (m + lambda k_i))`` (``gain``); ``direction`` is the unit
    vector y / ||y|| (arbitrary at x = 0, where m = 0 for alpha < 1).
    """

    basis: GainBasis
    alpha: float
    step: float
    x: Vector3           # x in K's eigenbasis
    gain: Vector3
    direction: Vector3
    m: object
    value: Vector3       # s_lambda(x; K)

    @classmethod
    def solve(cls, x: Vector3, k, alpha: float, step: float) -> "Resolvent":
        """Solve y + lambda K sig(y) = x; K as :meth:`GainBasis.of` takes it."""
        basis = GainBasis.of(k)
        x = basis.to_eigen(x)
        direction, m = _solve_radius(alpha, step, basis.values, *x)
        k0, k1, k2 = basis.values
        gain = Vector3((k0 / (m + step * k0), k1 / (m + step * k1), k2 / (m + step * k2)))
        return cls(basis, alpha, step, x, gain, direction, m,
                   basis.from_eigen(_diagonal(gain, x)))

    @property
    def y(self) -> Vector3:
        """The implicit-Euler point y = x - lambda s_lambda(x), formed without the
        cancellation of that difference: y_i = x_i m / (m + lambda k_i)."""
        m, step = self.m, self.step
        k0, k1, k2 = self.basis.values
        return self.basis.from_eigen(_diagonal(
            Vector3((m / (m + step * k0), m / (m + step * k1), m / (m + step * k2))), self.x))

    def rate(self, x_dot: Vector3) -> Vector3:
        """d/dt s_lambda(x; K) = Ds_lambda(x) x'.

        With P = I + (alpha-1) yhat yhat^T, Dsig(y) = ||y||^(alpha-1) P and
        Ds_lambda = (m I + lambda K P)^-1 K P. In K's eigenbasis m I + lambda K P is
        diagonal plus rank one, and the Sherman-Morrison formula inverts it: with
        q = P x',

            Ds_lambda x' = G q - G yhat lambda (alpha-1) (yhat^T G q)
                                 / (1 + lambda (alpha-1) yhat^T G yhat),

        whose denominator is >= alpha. At x = 0 (alpha < 1) this is x' / lambda.
        """
        yhat, bend, step = self.direction, self.alpha - 1.0, self.step
        v = self.basis.to_eigen(x_dot)
        q = v + bend * yhat.dot(v) * yhat
        g_q, g_yhat = _diagonal(self.gain, q), _diagonal(self.gain, yhat)
        coupling = step * bend * yhat.dot(g_q) / (1.0 + step * bend * yhat.dot(g_yhat))
        return self.basis.from_eigen(g_q - coupling * g_yhat)


def resolvent(x, k, alpha: float, step: float):
    """``(y, s)``: the implicit-Euler point y of ``y + lambda K sig(y) = x`` and the
    resolvent ``s = s_lambda(x; K) = K sig(y) = (x - y) / lambda``.

    Args:
        x: shape ``(..., 3)``.
        k: K, a symmetric positive definite 3x3 matrix (nested rows, as
            ``ControlGains.k_eta``; of arrays of shape ``(...)`` for a batch of gains).
        alpha: the exponent in (1/2, 1].
        step: lambda > 0.

    Returns:
        y and s, both of the shape of ``x``.

    s_lambda(0) = 0, and s_lambda tends to K sig as lambda -> 0. It is Lipschitz with
    constant 1/lambda in the norm ``sqrt(v^T K^-1 v)`` for every SPD K (the resolvent
    of a monotone operator is firmly nonexpansive), and in the Euclidean norm when the
    condition number of K is at most (3 + 2 sqrt 2)^2 ~ 34, which covers any alpha; a
    worse-conditioned K can exceed 1/lambda there. With alpha = 1 it is the linear
    gain ``K (I + lambda K)^-1``.
    """
    solved = Resolvent.solve(Vector3.of(x), k, alpha, step)
    return solved.y.array(), solved.value.array()


def resolvent_rate(x, x_dot, k, alpha: float, step: float):
    """d/dt s_lambda(x; K) = Ds_lambda(x) x', with the Jacobian
    ``Ds_lambda = (I - (I + lambda K Dsig(y))^-1) / lambda`` and
    ``Dsig(y) = ||y||^(alpha-1) (I + (alpha-1) yhat yhat^T)``; it is bounded by 1/lambda
    and equals I / lambda at x = 0 (alpha < 1). Arguments as for :func:`resolvent`."""
    return Resolvent.solve(Vector3.of(x), k, alpha, step).rate(Vector3.of(x_dot)).array()


def _solve_radius(alpha, step, k, x0, x1, x2):
    """``(direction, m)``: yhat = y / ||y|| and m = ||y||^(1-alpha), for
    y + lambda diag(k) sig(y) = x, by a 1-D Newton iteration in log ||y||.

    In components y_i = x_i / (1 + c_i r^(alpha-1)) with c_i = lambda k_i and r = ||y||.
    Writing r = ||x|| t, t in (0, 1], and a_i = c_i ||x||^(alpha-1), r solves
    ``sum_i xhat_i^2 / (t + a_i t^alpha)^2 = 1``. Newton's method on
    ``Psi(sigma) = -1/2 log(sum ...)``, sigma = log t, converges from any start: Psi is
    increasing with slope in [alpha, 1], so each step shrinks the error by at least the
    factor 1/alpha - 1 < 1, and quadratically near the root. The start is the scalar
    root of t + a t^alpha = 1, a the xhat^2-weighted mean of a_i (exact for K = k I up
    to rounding). Everything is written on bounded quantities: with
    ``w = t^(1-alpha) / (t^(1-alpha) + abar)``, ``(t + a_i t^alpha)`` is
    ``t^alpha (t^(1-alpha) + abar) / hhat_i``, ``hhat_i = 1 / (w + (1 - w) a_i / abar)``,
    so neither t (which underflows for tiny x) nor its powers are formed.
    """
    if alpha == 1.0:
        return Vector3((1.0, 0.0, 0.0)), 1.0
    k0, k1, k2 = k
    norm = norm3(x0, x1, x2)
    scalar = isinstance(norm, float)
    if scalar and norm == 0.0:
        return Vector3((1.0, 0.0, 0.0)), 0.0
    xp = math if scalar else np   # math on floats (one state), numpy on a batch
    if not scalar:
        zero = norm == 0.0
        norm = np.where(zero, 1.0, norm)
        x0 = np.where(zero, 1.0, x0)  # a placeholder direction; s = gain * x = 0 there
    u0, u1, u2 = x0 / norm, x1 / norm, x2 / norm
    p0, p1, p2 = u0 * u0, u1 * u1, u2 * u2
    k_mean = p0 * k0 + p1 * k1 + p2 * k2
    r0, r1, r2 = k0 / k_mean, k1 / k_mean, k2 / k_mean
    log_norm = xp.log(norm)
    log_a = xp.log(step * k_mean) + (alpha - 1.0) * log_norm
    sigma = -_softplus_and_logistic(log_a / alpha)[0]
    for _ in range(NEWTON_MAX_ITERATIONS):
        z = log_a - (1.0 - alpha) * sigma
        softplus, w = _softplus_and_logistic(z)
        v = 1.0 - w
        h0, h1, h2 = 1.0 / (w + v * r0), 1.0 / (w + v * r1), 1.0 / (w + v * r2)
        q0, q1, q2 = p0 * h0 * h0, p1 * h1 * h1, p2 * h2 * h2
        sum2 = q0 + q1 + q2
        newton_step = (sigma + softplus - 0.5 * xp.log(sum2)) \
            / (alpha + (1.0 - alpha) * w * (q0 * h0 + q1 * h1 + q2 * h2) / sum2)
        sigma = sigma - newton_step
        if (abs(newton_step) < NEWTON_TOLERANCE if scalar
                else np.all(np.abs(newton_step) < NEWTON_TOLERANCE)):
            break
    m = xp.exp((1.0 - alpha) * (log_norm + sigma))
    scale = 1.0 / xp.sqrt(sum2)
    if not scalar:
        m = np.where(zero, 0.0, m)
    return Vector3((u0 * h0 * scale, u1 * h1 * scale, u2 * h2 * scale)), m


def _softplus_and_logistic(z):
    """``(log(1 + e^z), 1 / (1 + e^z))`` = ``(-log expit(-z), expit(-z))``, scipy's,
    which overflow for no finite z (floats for a float z)."""
    softplus, logistic = -log_expit(-z), expit(-z)
    if isinstance(z, float):
        return float(softplus), float(logistic)
    return softplus, logistic
