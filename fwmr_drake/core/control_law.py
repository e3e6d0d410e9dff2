"""The finite-time backstepping tracking law (pure numpy, no Drake).

The law, in the paper's notation made consistent (eqs. ``virtualc``, ``tdpsi`` and
``actual controller``)::

    sig(x)  = x ||x||^(alpha - 1),   sig(0) = 0
    e       = eta - eta_d                          (yaw wrapped to (-pi, pi])
    Psi     = Q (eta_d' - K_eta sig(e))
    z2      = nu - Psi
    e'      = Q^T nu - eta_d'
    Psi'    = Q' (eta_d' - K_eta sig(e)) + Q (eta_d'' - K_eta d/dt sig(e))
    tau_bar = -Q e - f(nu) + Psi' - K_z sig(z2)    (- d_hat with the disturbance observer)
    tau     = J^T M_q tau_bar

The paper prints ``-Q^T e`` in tau_bar, which does not cancel the cross term
``e^T Q^T z2`` of V'; ``-Q e`` does. With a matched model, ``V = (e.e + z2.z2) / 2`` then
satisfies ``V' = -e^T K_eta sig(e) - z2^T K_z sig(z2)`` exactly
(:mod:`fwmr_drake.core.bounds`).

Implicit (consistent) discretization, for a sampled hold of period h (Acary and
Brogliato 2010, Polyakov, Efimov and Brogliato 2019): each singular feedback
``K sig(x)`` is replaced by its implicit-Euler (resolvent) form at a step lambda
(default 2 h), ``s_lambda(x; K) = K sig(y)`` where ``y + lambda K sig(y) = x``
(:mod:`fwmr_drake.core.resolvent`), and ``K d/dt sig(x)`` by ``Ds_lambda(x) x'``; the
rest of the law is unchanged. s_lambda is Lipschitz with constant 1/lambda, so the
law's gain stays bounded at the origin, where s_lambda(x) -> x / lambda, and it tends to
``K sig`` as lambda -> 0. With alpha = 1 it is the linear law with gains
``K (I + lambda K)^-1``. :class:`Discretization` selects it; the explicit law is the
default.

The code is these equations: the vectors are :class:`~fwmr_drake.core.components.Vector3`
(``+``, ``-``, ``*`` and ``@`` as written above), which run on Python floats for one
state (1-D arrays, as the Drake controller passes them) and on numpy arrays for a batch
(arrays of shape ``(..., 3)``, as the batch simulator passes them). A batch may also
carry one gain per member: ``k_eta`` and ``k_z`` as nested rows of arrays of shape
``(B,)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from fwmr_drake.core.components import Vector3, arrays, one_where_zero, power_or_zero
from fwmr_drake.core.integration import rk3_step
from fwmr_drake.core.model import MecanumDynamics, YawMatrix
from fwmr_drake.core.resolvent import Resolvent, resolvent, resolvent_rate
from fwmr_drake.core.validation import (require_alpha, require_choice, require_positive,
                                        require_spd)

# The public names, the resolvent's among them (it is the law's implicit feedback).
__all__ = ["ControlGains", "DEFAULT_IMPLICIT_STEP_PERIODS", "DISCRETIZATIONS",
           "Discretization", "EXPLICIT", "ExplicitFeedback", "LawOutput", "PAPER_GAIN",
           "PREDICTIONS", "PREDICTION_PASSES", "control", "feedback", "predicted_control",
           "resolvent", "resolvent_rate", "sig", "sig_rate", "tracking_errors", "wrap_angle"]

PAPER_GAIN = (2.0, 2.0, 1.0)

DISCRETIZATIONS = ("explicit", "implicit")
PREDICTIONS = ("none", "half-step")

# The half-step prediction solves u = law(state predicted under u, t + h/2) by this many
# fixed-point passes from the previous command (a predictor and one corrector).
PREDICTION_PASSES = 2

# The implicit step lambda defaults to this multiple of the sampling period: at lambda = h
# the hold of the linearised double integrator has an eigenvalue at -1, at 2 h its
# eigenvalues are 0.70 and 0.18.
DEFAULT_IMPLICIT_STEP_PERIODS = 2.0


@dataclass(frozen=True)
class ControlGains:
    """Gains of the law: ``alpha`` in (1/2, 1], and K_eta, K_z symmetric positive definite.

    ``k_eta`` and ``k_z`` accept a 3x3 matrix or its 3 diagonal entries. The default is
    the tuning the paper's figures imply: alpha = 0.75, K_eta = K_z = diag(2, 2, 1).
    ``alpha = 1`` is the asymptotic (linear backstepping) controller.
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
    """sig(x) = x ||x||^(alpha - 1), and exactly 0 at x = 0.

    ``x`` is a :class:`~fwmr_drake.core.components.Vector3`, or an array of shape
    ``(..., 3)`` (then so is the result).
    """
    if not isinstance(x, Vector3):
        return sig(Vector3.of(x), alpha).array()
    return x * power_or_zero(x.norm(), alpha - 1.0)


def sig_rate(x, x_dot, alpha: float):
    """d/dt sig(x) = Dsig(x) x' = ||x||^(alpha-1) (x' + (alpha-1) (xhat.x') xhat).

    The unit vector xhat = x / ||x|| keeps every factor finite and exact to rounding
    for ||x|| down to the smallest subnormal, where the expanded form's
    ||x||^(alpha-3) would overflow. At x = 0 with alpha < 1 the derivative is
    unbounded; it is taken as 0 there, which is the value the closed loop has at its
    equilibrium (x' = 0). Vectors as for :func:`sig`.
    """
    if not isinstance(x, Vector3):
        return sig_rate(Vector3.of(x), Vector3.of(x_dot), alpha).array()
    if alpha == 1.0:
        return x_dot
    size = x.norm()
    xhat = x / one_where_zero(size)
    return power_or_zero(size, alpha - 1.0) * (x_dot + (alpha - 1.0) * xhat.dot(x_dot) * xhat)


class ExplicitFeedback(NamedTuple):
    """The explicit law's feedback at x: its value K sig(x) and its rate."""

    k: tuple
    alpha: float
    x: Vector3
    value: Vector3

    def rate(self, x_dot: Vector3) -> Vector3:
        """K d/dt sig(x) along x'."""
        return self.k @ sig_rate(self.x, x_dot, self.alpha)


def feedback(x: Vector3, k, alpha: float, discretization: Discretization):
    """The feedback of one layer at x: ``K sig(x)`` (explicit) or its resolvent
    ``s_lambda(x; K)`` (implicit), with its ``value`` and its ``rate(x')``, ``K Dsig(x) x'``
    or ``Ds_lambda(x) x'``. K is given as nested rows (``ControlGains.k_eta``)."""
    if discretization.is_implicit:
        return Resolvent.solve(x, k, alpha, discretization.step)
    return ExplicitFeedback(k, alpha, x, k @ sig(x, alpha))


def tracking_errors(eta, nu, eta_d, eta_d_dot, gains: ControlGains,
                    discretization: Discretization = EXPLICIT):
    """Return ``(e, z2, psi)``: the pose error, velocity error and virtual control,
    each of shape ``(..., 3)``."""
    _, e, _, psi = _virtual_control(eta, eta_d, Vector3.of(eta_d_dot), gains,
                                    discretization)
    return e.array(), (Vector3.of(nu) - psi).array(), psi.array()


def control(eta, nu, eta_d, eta_d_dot, eta_d_ddot, gains: ControlGains,
            dynamics: MecanumDynamics, discretization: Discretization = EXPLICIT,
            d_hat=None) -> LawOutput:
    """Evaluate the law (module docstring; eqs. ``virtualc``, ``tdpsi``,
    ``actual controller``).

    Args:
        eta, nu: the measured pose (inertial) and velocity (body), shape ``(..., 3)``.
        eta_d, eta_d_dot, eta_d_ddot: the reference and its two derivatives.
        gains: alpha, K_eta and K_z.
        dynamics: the controller's model; its drift ``f(nu)`` is cancelled.
        discretization: the paper's explicit law (default), or its implicit form, which
            replaces ``K sig`` by ``s_lambda`` in both layers.
        d_hat: an estimate of the disturbance the model leaves out, as a body
            acceleration (:mod:`fwmr_drake.core.observer`), cancelled too:
            tau_bar = tau_bar_nominal - d_hat. ``None`` (default) is the paper's law.
    """
    nu, eta_d_dot, eta_d_ddot = map(Vector3.of, (nu, eta_d_dot, eta_d_ddot))
    Q, e, k_eta_sig_e, psi = _virtual_control(eta, eta_d, eta_d_dot, gains, discretization)
    z2 = nu - psi
    e_dot = Q.T @ nu - eta_d_dot
    psi_dot = (Q.rate(nu[2]) @ (eta_d_dot - k_eta_sig_e.value)
               + Q @ (eta_d_ddot - k_eta_sig_e.rate(e_dot)))
    k_z_sig_z2 = feedback(z2, gains.k_z, gains.alpha, discretization)
    tau_bar = -(Q @ e) - dynamics.drift(nu) + psi_dot - k_z_sig_z2.value
    if d_hat is not None:
        tau_bar = tau_bar - Vector3.of(d_hat)
    e, z2, psi, psi_dot, tau_bar = arrays(e, z2, psi, psi_dot, tau_bar)
    return LawOutput(e, z2, psi, psi_dot, tau_bar, dynamics.wheel_torques(tau_bar))


def _virtual_control(eta, eta_d, eta_d_dot: Vector3, gains: ControlGains,
                     discretization: Discretization):
    """The first backstepping step, ``(Q, e, K_eta sig(e), Psi)`` (the feedback as
    :func:`feedback` returns it)::

        e   = eta - eta_d  (yaw wrapped)
        Psi = Q (eta_d' - K_eta sig(e))
    """
    (x, y, theta), (x_d, y_d, theta_d) = Vector3.of(eta), Vector3.of(eta_d)
    Q = YawMatrix.rotation(theta)
    e = Vector3((x - x_d, y - y_d, wrap_angle(theta - theta_d)))
    k_eta_sig_e = feedback(e, gains.k_eta, gains.alpha, discretization)
    return Q, e, k_eta_sig_e, Q @ (eta_d_dot - k_eta_sig_e.value)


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
