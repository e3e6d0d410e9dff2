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

Implicit (consistent) discretization, for a sampled hold of period h (issue 8; Acary and
Brogliato 2010, Polyakov, Efimov and Brogliato 2019): each singular feedback ``K sig(x)``
is replaced by its implicit-Euler (resolvent) form at a step lambda (default 2 h),

* ``s_lambda(x; K) = K sig(y) = (x - y) / lambda`` where ``y + lambda K sig(y) = x``,

so that ``Psi = Q (eta_d' - s_lambda(e; K_eta))``, ``d/dt K_eta sig(e)`` becomes
``Ds_lambda(e) e'`` in Psi', and ``K_z sig(z2)`` becomes ``s_lambda(z2; K_z)``; the rest of
the law is unchanged. s_lambda is Lipschitz with constant 1/lambda (see :func:`resolvent`),
so the law's gain stays bounded at the origin, where s_lambda(x) -> x / lambda, and it
tends to ``K sig`` as lambda -> 0. With alpha = 1 it is the linear law with gains
``K (I + lambda K)^-1``. :class:`Discretization` selects it; the explicit law is the
default and its arithmetic is unchanged.

All functions broadcast over leading batch dimensions (arrays of shape ``(..., 3)``), so
that the Drake controller and a vectorized batch simulator share one implementation.
:mod:`fwmr_drake.core.law_reference` writes the same laws with plain matrices, as the paper
does; the tests hold this component form to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import NamedTuple

import numpy as np

from fwmr_drake.core.components import (cos, exp, log, matvec, norm3, pack, power_or_zero,
                                        rotate, rotate_back, sin, sqrt, unpack)
from fwmr_drake.core.integration import rk3_step
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.validation import (require_alpha, require_choice, require_positive,
                                        require_spd)

PAPER_GAIN = (2.0, 2.0, 1.0)

DISCRETIZATIONS = ("explicit", "implicit")
PREDICTIONS = ("none", "half-step")

# The half-step prediction solves u = law(state predicted under u, t + h/2) by this many
# fixed-point passes from the previous command (a predictor and one corrector).
PREDICTION_PASSES = 2

# The implicit step lambda defaults to this multiple of the sampling period: at lambda = h
# the hold of the linearised double integrator has an eigenvalue at -1, at 2 h its
# eigenvalues are 0.70 and 0.18 (issue 8).
DEFAULT_IMPLICIT_STEP_PERIODS = 2.0

# The resolvent's 1-D Newton iteration stops when its step in log ||y|| falls below this.
_NEWTON_TOLERANCE = 1e-7
_NEWTON_MAX_ITERATIONS = 60

# Below this ||x||, sig_rate evaluates its radial term in the unit-vector form, where
# ||x||^(alpha - 3) would overflow; above it the product form is kept unchanged, so that
# the explicit law's runs stay bit-identical to the previous releases.
_UNIT_FORM_BELOW = 1e-100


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


@dataclass(frozen=True)
class Discretization:
    """How the law discretizes its singular feedbacks ``K sig(x)`` for a sampled hold.

    Attributes:
        method: ``"explicit"``, the paper's law evaluated as it stands (the default), or
            ``"implicit"``, its resolvent form ``s_lambda`` (see the module docstring).
        step: the implicit step lambda [s], finite and > 0; ``None`` for explicit.
    """

    method: str = "explicit"
    step: float | None = None

    def __post_init__(self) -> None:
        require_choice("discretization", self.method, DISCRETIZATIONS)
        if self.method == "implicit":
            object.__setattr__(self, "step", require_positive("implicit_step", self.step))
        elif self.step is not None:
            raise ValueError("implicit_step applies to the implicit discretization only, "
                             f"got {self.step!r} with discretization 'explicit'")

    @classmethod
    def for_period(cls, method: str, period: float,
                   step: float | None = None) -> "Discretization":
        """The discretization ``method`` for sampling period ``period`` > 0; the implicit
        step defaults to ``DEFAULT_IMPLICIT_STEP_PERIODS`` periods."""
        if method == "implicit" and step is None:
            step = DEFAULT_IMPLICIT_STEP_PERIODS * require_positive("period", period)
        return cls(method, step)

    @property
    def is_implicit(self) -> bool:
        return self.method == "implicit"


EXPLICIT = Discretization()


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
    # The radial term is (alpha-1) ||x||^(alpha-3) (x.x') x. Where ||x||^(alpha-3) would
    # overflow (and ||x||^2 underflow), the unit-vector form takes over.
    if isinstance(norm, float):
        if norm < _UNIT_FORM_BELOW and (x0 or x1 or x2):
            return _unit_form_sig_rate(alpha, x0, x1, x2, d0, d1, d2)
        tangential = power_or_zero(norm, alpha - 1.0)
        radial = (alpha - 1.0) * power_or_zero(norm, alpha - 3.0) * (x0 * d0 + x1 * d1 + x2 * d2)
        return (tangential * d0 + radial * x0, tangential * d1 + radial * x1,
                tangential * d2 + radial * x2)
    tiny = (norm < _UNIT_FORM_BELOW) & ((x0 != 0.0) | (x1 != 0.0) | (x2 != 0.0))
    tangential = power_or_zero(norm, alpha - 1.0)
    radial = (alpha - 1.0) * power_or_zero(np.where(tiny, 1.0, norm), alpha - 3.0) \
        * (x0 * d0 + x1 * d1 + x2 * d2)
    unit_form = _unit_form_sig_rate(alpha, x0, x1, x2, d0, d1, d2)
    return tuple(np.where(tiny, unit, tangential * d + radial * x)
                 for x, d, unit in zip((x0, x1, x2), (d0, d1, d2), unit_form))


def _unit_form_sig_rate(alpha, x0, x1, x2, d0, d1, d2):
    """d/dt sig(x) = ||x||^(alpha-1) (x' + (alpha-1) (xhat.x') xhat) on the unit vector
    xhat = x / ||x||: finite and exact to rounding for ||x|| down to the smallest
    subnormal. (xhat is a quotient: 1 / ||x|| overflows for a subnormal ||x||.)"""
    norm = norm3(x0, x1, x2)
    tangential = power_or_zero(norm, alpha - 1.0)
    divisor = norm if isinstance(norm, float) else np.where(norm > 0.0, norm, 1.0)
    h0, h1, h2 = x0 / divisor, x1 / divisor, x2 / divisor
    radial = (alpha - 1.0) * (h0 * d0 + h1 * d1 + h2 * d2)
    return (tangential * (d0 + radial * h0), tangential * (d1 + radial * h1),
            tangential * (d2 + radial * h2))


def resolvent(x, k, alpha: float, step: float):
    """The implicit-Euler (resolvent) form of ``K sig``: ``s_lambda(x; K) = K sig(y)``,
    where ``y`` solves ``y + lambda K sig(y) = x``.

    Args:
        x: shape ``(..., 3)``.
        k: K, a symmetric positive definite 3x3 matrix as nested rows (as
            :attr:`ControlGains.k_eta`).
        alpha: the exponent in (1/2, 1].
        step: lambda > 0.

    Returns:
        ``(y, s)``, both of the shape of ``x``: the implicit-Euler point y and
        ``s_lambda(x) = (x - y) / lambda``.

    s_lambda(0) = 0, and s_lambda tends to K sig as lambda -> 0. It is Lipschitz with
    constant 1/lambda in the norm ``sqrt(v^T K^-1 v)`` for every SPD K (the resolvent
    of a monotone operator is firmly nonexpansive), and in the Euclidean norm when the
    condition number of K is at most (3 + 2 sqrt 2)^2 ~ 34, which covers any alpha;
    a worse-conditioned K can exceed 1/lambda there. Its solver is :func:`_resolve`.
    """
    feedback = _feedback(k, alpha, Discretization("implicit", step), unpack(x))
    m, c = feedback.resolved.m, tuple(step * ki for ki in feedback.basis.values)
    y = tuple(xi * m / (m + ci) for xi, ci in zip(_to_eigen(feedback.basis, *unpack(x)), c))
    return pack(*_from_eigen(feedback.basis, *y)), pack(*feedback.value)


def resolvent_rate(x, x_dot, k, alpha: float, step: float):
    """d/dt s_lambda(x; K) = Ds_lambda(x) x', with the Jacobian
    ``Ds_lambda = (I - (I + lambda K Dsig(y))^-1) / lambda`` and
    ``Dsig(y) = ||y||^(alpha-1) (I + (alpha-1) yhat yhat^T)``, bounded by 1/lambda;
    at x = 0 it is I / lambda (alpha < 1)."""
    discretization = Discretization("implicit", step)
    x = unpack(x)
    feedback = _feedback(k, alpha, discretization, x)
    return pack(*_feedback_rate(k, alpha, discretization, feedback, x, unpack(x_dot)))


class _Feedback(NamedTuple):
    """One layer's feedback at x: ``K sig(x)`` (explicit) or ``s_lambda(x; K)``
    (implicit, with the resolvent that its rate reuses), as components."""

    value: tuple
    basis: "_GainBasis | None" = None
    resolved: "_Resolved | None" = None


def _feedback(k, alpha: float, discretization: Discretization, x) -> _Feedback:
    if not discretization.is_implicit:
        return _Feedback(matvec(k, *_sig(alpha, *x)))
    basis = _gain_basis(k)
    x0, x1, x2 = x if basis.rows is None else _to_eigen(basis, *x)
    resolved = _resolve(alpha, discretization.step, basis.values, x0, x1, x2)
    g0, g1, g2 = resolved.gain
    value = (g0 * x0, g1 * x1, g2 * x2)
    if basis.rows is not None:
        value = matvec(basis.rows, *value)
    return _Feedback(value, basis, resolved)


def _feedback_rate(k, alpha: float, discretization: Discretization, feedback: _Feedback,
                   x, x_dot):
    """d/dt of the feedback along x': ``K d/dt sig(x)`` or ``Ds_lambda(x) x'``."""
    if feedback.resolved is None:
        return matvec(k, *_sig_rate(alpha, *x, *x_dot))
    rate = _resolvent_rate(alpha, discretization.step, feedback.resolved,
                           *_to_eigen(feedback.basis, *x_dot))
    return _from_eigen(feedback.basis, *rate)


class _GainBasis(NamedTuple):
    """K = U diag(values) U^T; ``rows`` is U as nested rows, ``None`` when K is diagonal
    (then U = I). Entries are floats, or arrays of shape ``(B,)`` for a batch."""

    values: tuple
    rows: tuple | None


class _Resolved(NamedTuple):
    """The resolvent at one x, in K's eigenbasis: ``s_i = gain_i x_i`` with
    ``gain_i = k_i / (m + lambda k_i)``, ``m = ||y||^(1-alpha)`` and ``direction`` the
    unit vector yhat. (At x = 0, m = 0 for alpha < 1 and the direction is arbitrary.)"""

    gain: tuple
    direction: tuple
    m: object


def _gain_basis(k) -> _GainBasis:
    if isinstance(k[0][0], float):
        return _float_gain_basis(k)
    off_diagonal = np.array([k[0][1], k[0][2], k[1][2]])
    if not np.any(off_diagonal):
        return _GainBasis((k[0][0], k[1][1], k[2][2]), None)
    values, vectors = np.linalg.eigh(np.moveaxis(np.array(k, dtype=float), -1, 0))
    return _GainBasis(tuple(values[:, i] for i in range(3)),
                      tuple(tuple(vectors[:, i, j] for j in range(3)) for i in range(3)))


@lru_cache(maxsize=64)
def _float_gain_basis(k: tuple) -> _GainBasis:
    if k[0][1] == k[0][2] == k[1][2] == 0.0:
        return _GainBasis((k[0][0], k[1][1], k[2][2]), None)
    values, vectors = np.linalg.eigh(np.array(k))
    return _GainBasis(tuple(float(v) for v in values),
                      tuple(tuple(float(x) for x in row) for row in vectors))


def _to_eigen(basis: _GainBasis, x0, x1, x2):
    """U^T x, the components of x in K's eigenbasis."""
    if basis.rows is None:
        return x0, x1, x2
    (a, b, c), (d, e, f), (g, h, i) = basis.rows
    return a * x0 + d * x1 + g * x2, b * x0 + e * x1 + h * x2, c * x0 + f * x1 + i * x2


def _from_eigen(basis: _GainBasis, x0, x1, x2):
    """U x, back from K's eigenbasis."""
    return (x0, x1, x2) if basis.rows is None else matvec(basis.rows, x0, x1, x2)


def _resolve(alpha, step, k, x0, x1, x2) -> _Resolved:
    """Solve y + lambda diag(k) sig(y) = x by a 1-D Newton iteration in log ||y||.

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
    k0, k1, k2 = k
    if alpha == 1.0:
        return _Resolved((k0 / (1.0 + step * k0), k1 / (1.0 + step * k1),
                          k2 / (1.0 + step * k2)), (1.0, 0.0, 0.0), 1.0)
    norm = norm3(x0, x1, x2)
    scalar = isinstance(norm, float)
    if scalar and norm == 0.0:
        return _Resolved((1.0 / step,) * 3, (1.0, 0.0, 0.0), 0.0)
    if not scalar:
        zero = norm == 0.0
        norm = np.where(zero, 1.0, norm)
        x0 = np.where(zero, 1.0, x0)  # a placeholder direction; s = gain * x = 0 there
    u0, u1, u2 = x0 / norm, x1 / norm, x2 / norm
    p0, p1, p2 = u0 * u0, u1 * u1, u2 * u2
    k_mean = p0 * k0 + p1 * k1 + p2 * k2
    r0, r1, r2 = k0 / k_mean, k1 / k_mean, k2 / k_mean
    log_norm = log(norm)
    log_a = log(step * k_mean) + (alpha - 1.0) * log_norm
    sigma = -_softplus_and_logistic(log_a / alpha)[0]
    for _ in range(_NEWTON_MAX_ITERATIONS):
        softplus_z, w = _softplus_and_logistic(log_a - (1.0 - alpha) * sigma)
        v = 1.0 - w
        h0, h1, h2 = 1.0 / (w + v * r0), 1.0 / (w + v * r1), 1.0 / (w + v * r2)
        q0, q1, q2 = p0 * h0 * h0, p1 * h1 * h1, p2 * h2 * h2
        sum2 = q0 + q1 + q2
        newton_step = (sigma + softplus_z - 0.5 * log(sum2)) \
            / (alpha + (1.0 - alpha) * w * (q0 * h0 + q1 * h1 + q2 * h2) / sum2)
        sigma = sigma - newton_step
        if _converged(newton_step):
            break
    m = exp((1.0 - alpha) * (log_norm + sigma))
    scale = 1.0 / sqrt(sum2)
    if not scalar:
        m = np.where(zero, 0.0, m)
    c0, c1, c2 = step * k0, step * k1, step * k2
    return _Resolved((k0 / (m + c0), k1 / (m + c1), k2 / (m + c2)),
                     (u0 * h0 * scale, u1 * h1 * scale, u2 * h2 * scale), m)


def _resolvent_rate(alpha, step, solution: _Resolved, v0, v1, v2):
    """Ds_lambda(x) v in K's eigenbasis. With m = ||y||^(1-alpha) and
    P = I + (alpha-1) yhat yhat^T, Ds = (m I + lambda K P)^-1 K P; m I + lambda K P is
    diagonal plus rank one, so Sherman-Morrison inverts it (its denominator is >= alpha).
    """
    gain, (y0, y1, y2) = solution.gain, solution.direction
    bend = alpha - 1.0
    radial = bend * (y0 * v0 + y1 * v1 + y2 * v2)
    q = (v0 + radial * y0, v1 + radial * y1, v2 + radial * y2)
    gq = tuple(gi * qi for gi, qi in zip(gain, q))
    gy = (gain[0] * y0, gain[1] * y1, gain[2] * y2)
    coupling = step * bend * (gy[0] * q[0] + gy[1] * q[1] + gy[2] * q[2]) \
        / (1.0 + step * bend * (gy[0] * y0 + gy[1] * y1 + gy[2] * y2))
    return tuple(a - coupling * b for a, b in zip(gq, gy))


def _softplus_and_logistic(z):
    """``(log(1 + e^z), 1 / (1 + e^z))``, without overflow for any finite z."""
    if isinstance(z, float):
        small = math.exp(-abs(z))
        logistic = 1.0 / (1.0 + small) if z < 0.0 else small / (1.0 + small)
        return max(z, 0.0) + math.log1p(small), logistic
    small = np.exp(-np.abs(z))
    return (np.maximum(z, 0.0) + np.log1p(small),
            np.where(z < 0.0, 1.0, small) / (1.0 + small))


def _converged(newton_step) -> bool:
    if isinstance(newton_step, float):
        return abs(newton_step) < _NEWTON_TOLERANCE
    return bool(np.all(np.abs(newton_step) < _NEWTON_TOLERANCE))


class _Terms(NamedTuple):
    """The first backstepping step, as components."""

    cos: object
    sin: object
    e: tuple
    feedback: _Feedback  # K_eta sig(e), or s_lambda(e; K_eta)
    psi: tuple
    z2: tuple


def _backstepping_terms(eta, nu, eta_d, eta_d_dot, gains: ControlGains,
                        discretization: Discretization) -> _Terms:
    x, y, theta = unpack(eta)
    u, v, omega = unpack(nu)
    x_d, y_d, theta_d = unpack(eta_d)
    x_d_dot, y_d_dot, theta_d_dot = unpack(eta_d_dot)
    e = (x - x_d, y - y_d, wrap_angle(theta - theta_d))
    feedback = _feedback(gains.k_eta, gains.alpha, discretization, e)
    k_sig_e = feedback.value
    virtual = (x_d_dot - k_sig_e[0], y_d_dot - k_sig_e[1], theta_d_dot - k_sig_e[2])
    cos_theta, sin_theta = cos(theta), sin(theta)
    psi = rotate(cos_theta, sin_theta, *virtual)
    return _Terms(cos_theta, sin_theta, e, feedback, psi,
                  (u - psi[0], v - psi[1], omega - psi[2]))


def tracking_errors(eta, nu, eta_d, eta_d_dot, gains: ControlGains,
                    discretization: Discretization = EXPLICIT):
    """Return ``(e, z2, psi)``: the pose error, velocity error and virtual control."""
    terms = _backstepping_terms(eta, nu, eta_d, eta_d_dot, gains, discretization)
    return pack(*terms.e), pack(*terms.z2), pack(*terms.psi)


def control(eta, nu, eta_d, eta_d_dot, eta_d_ddot, gains: ControlGains,
            dynamics: MecanumDynamics, discretization: Discretization = EXPLICIT,
            d_hat=None) -> LawOutput:
    """Evaluate the law (eqs. ``virtualc``, ``tdpsi``, ``actual controller``).

    Args:
        eta, nu: the measured pose (inertial) and velocity (body), shape ``(..., 3)``.
        eta_d, eta_d_dot, eta_d_ddot: the reference and its two derivatives.
        gains: alpha, K_eta and K_z.
        dynamics: the controller's model; its drift ``f(nu)`` is cancelled.
        discretization: the paper's explicit law (default), or its implicit form, which
            replaces ``K sig`` by ``s_lambda`` in both layers (module docstring).
        d_hat: an estimate of the disturbance the model leaves out, as a body
            acceleration (:mod:`fwmr_drake.core.observer`), cancelled too:
            tau_bar = tau_bar_nominal - d_hat. ``None`` (default) is the paper's law.
    """
    terms = _backstepping_terms(eta, nu, eta_d, eta_d_dot, gains, discretization)
    cos_theta, sin_theta, e = terms.cos, terms.sin, terms.e
    u, v, omega = unpack(nu)
    # e' = Q^T nu - eta_d'
    e_dot = tuple(a - b for a, b in zip(rotate_back(cos_theta, sin_theta, u, v, omega),
                                        unpack(eta_d_dot)))
    # Psi' = Q' virtual + Q (eta_d'' - K_eta d/dt sig(e)), where Q' w = omega (Qw_y, -Qw_x, 0)
    k_sig_rate = _feedback_rate(gains.k_eta, gains.alpha, discretization, terms.feedback,
                                e, e_dot)
    accel = rotate(cos_theta, sin_theta,
                   *(a - b for a, b in zip(unpack(eta_d_ddot), k_sig_rate)))
    psi = terms.psi
    psi_dot = (omega * psi[1] + accel[0], -omega * psi[0] + accel[1], accel[2])
    # tau_bar = -Q e - f(nu) + Psi' - K_z sig(z2) - d_hat
    k_sig_z2 = _feedback(gains.k_z, gains.alpha, discretization, terms.z2).value
    tau_bar = (-a - b + c - d for a, b, c, d in zip(
        rotate(cos_theta, sin_theta, *e), dynamics.drift_components(u, v, omega), psi_dot, k_sig_z2))
    if d_hat is not None:
        tau_bar = (a - b for a, b in zip(tau_bar, unpack(d_hat)))
    tau_bar = pack(*tau_bar)
    return LawOutput(pack(*e), pack(*terms.z2), pack(*psi), pack(*psi_dot),
                     tau_bar, dynamics.wheel_torques(tau_bar))


def predicted_control(state, held_command, reference_ahead, gains: ControlGains,
                      dynamics: MecanumDynamics, discretization: Discretization,
                      horizon: float) -> LawOutput:
    """The law at the state the controller's model predicts ``horizon`` ahead (the
    ``half-step`` prediction, with horizon h/2 and the reference at t + h/2).

    A held command u is best chosen for the middle of its hold, so u should satisfy
    ``u = law(x(t + h/2 | u), eta_d(t + h/2))``, where x(. | u) integrates the model
    nu' = f(nu) + B u, eta' = Q^T nu (one RK3 step). The first of
    :data:`PREDICTION_PASSES` passes predicts under the previous command, each next one
    under the command just computed: a prediction under the previous command alone is
    off in velocity by (h/2) (u_k - u_(k-1)), which the law's gain (about 1/lambda)
    would amplify back to first order in h.

    Args:
        state: the measured ``(eta, nu)``, shape ``(..., 6)``.
        held_command: the wheel torques held over the last period (4).
        reference_ahead: ``(eta_d, eta_d', eta_d'')`` at t + horizon.
        gains, dynamics, discretization: as for :func:`control`.
        horizon: the prediction horizon [s], h/2.
    """
    command = np.asarray(held_command, dtype=float)
    for _ in range(PREDICTION_PASSES):
        predicted = rk3_step(lambda t, x: dynamics.state_rate(x, command), 0.0,
                             np.asarray(state, dtype=float), horizon)
        law = control(predicted[..., :3], predicted[..., 3:], *reference_ahead, gains,
                      dynamics, discretization)
        command = law.wheel_torque
    return law
