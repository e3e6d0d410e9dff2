"""A speed-gated disturbance observer for the z2 layer of the law (pure numpy, no Drake).

The paper's law cancels the model's drift ``f(nu)`` exactly and has no integral action,
so whatever the model leaves out (a constant wheel-torque disturbance, a mismatched
mass, the detent of a roller wheel) leaves the loop in a neighbourhood of the origin
(eq. ``normbound``) instead of at it. The z2 layer sees the plant as

    nu' = f(nu) + tau_bar + d,

where ``tau_bar`` is the held command (eq. ``actual controller``) and ``d`` lumps together
the rest, as a body acceleration [m/s^2, m/s^2, rad/s^2]. The observer estimates ``d``
once per sample and the law cancels it (the ``d_hat`` argument of
:func:`fwmr_drake.core.control_law.control`): ``tau_bar = tau_bar_nominal - d_hat``, then
``tau = J^T M_q tau_bar`` as before. The paper has no such block; this one is in the style of Chen, Yang, Guo and Li (IEEE TIE 2016):

* the one-step estimate, exact for a constant ``d`` under the zero-order hold (the
  drift is integrated by the trapezoid rule, which leaves an O(h^2) error)::

      d_raw = (nu_k - nu_{k-1}) / h - (f(nu_k) + f(nu_{k-1})) / 2 - tau_bar_{k-1};

* a first-order filter with a speed gate and a clip::

      gamma_k = (h / T_f) / (1 + (s_k / s_c)^2),   s_k = r max_i |(J+ nu_k)_i|,
      d_hat_k = clip(d_hat_{k-1} + gamma_k (d_raw - d_hat_{k-1}), -d_max, d_max).

  ``s_k`` is the largest wheel rim speed. Above the gate speed ``s_c`` the roller
  ripple that the sampling aliases would pass into the estimate; the gate stops the
  filter from following it.

With a matched model and no disturbance, ``d_raw`` is only the trapezoid's error, so the
nominal behaviour returns ("recovery of nominal performance").

Every function broadcasts over leading batch dimensions (arrays of shape ``(..., 3)``),
like :mod:`fwmr_drake.core.control_law`, and takes the components' scalar path for one state.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from fwmr_drake.core.components import pack, unpack
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.core.validation import require_positive, require_vector

OBSERVERS = ("none", "dob")
DEFAULT_TIME_CONSTANT_SAMPLES = 5.0   # T_f = 5 h
DEFAULT_GATE_SPEED = 1.0              # s_c [m/s]
DEFAULT_LIMIT = (0.5, 0.5, 2.0)       # d_max [m/s^2, m/s^2, rad/s^2]


@dataclass(frozen=True)
class ObserverOptions:
    """The observer's tuning.

    Attributes:
        time_constant: the filter's time constant T_f [s], at least one sampling period
            (so that the filter gain h / T_f is at most 1 and the filter averages
            rather than overshoots); ``None`` means 5 sampling periods. At 2 periods
            the loop hunts, and above 10 the settling time breaks away.
        gate_speed: s_c, the rim speed at which the gate halves the filter gain [m/s],
            > 0. About 0.5 to 1 times pi r f_s / N, the rim speed at which the frequency
            of N rollers per wheel reaches the Nyquist rate of a loop sampled at f_s.
        limit: d_max, the bound of |d_hat| per component [m/s^2, m/s^2, rad/s^2], > 0.
    """

    time_constant: float | None = None
    gate_speed: float = DEFAULT_GATE_SPEED
    limit: tuple[float, float, float] = DEFAULT_LIMIT

    def __post_init__(self) -> None:
        if self.time_constant is not None:
            object.__setattr__(self, "time_constant",
                               require_positive("observer_time", self.time_constant))
        object.__setattr__(self, "gate_speed",
                           require_positive("observer_gate", self.gate_speed))
        limit = require_vector("observer_limit", self.limit, 3)
        if not all(x > 0.0 for x in limit):
            raise ValueError(f"observer_limit must be 3 numbers > 0, got {limit!r}")
        object.__setattr__(self, "limit", limit)

    def filter_time(self, period: float) -> float:
        """T_f for a controller sampled every ``period`` seconds (> 0).

        Raises:
            ValueError: if the period is not > 0, or T_f is shorter than the period.
        """
        period = require_positive("period (the observer needs a sampled controller)",
                                  period)
        if self.time_constant is None:
            return DEFAULT_TIME_CONSTANT_SAMPLES * period
        if not self.time_constant >= period:
            raise ValueError(f"observer_time must be >= the sampling period {period:g} s "
                             f"(filter gain h / T_f <= 1), got {self.time_constant!r}")
        return self.time_constant


@dataclass(frozen=True)
class DisturbanceFilter:
    """The observer for one controller: its model, its sampling period and its tuning.

    Args:
        dynamics: the controller's model, whose drift ``f`` the estimate removes.
        period: the controller's sampling period h [s], > 0.
        options: T_f, s_c and d_max.
    """

    dynamics: MecanumDynamics
    period: float
    options: ObserverOptions = ObserverOptions()

    def __post_init__(self) -> None:
        object.__setattr__(self, "period", require_positive("period", self.period))
        self.options.filter_time(self.period)  # raises now if T_f < h

    @cached_property
    def time_constant(self) -> float:
        """T_f [s]."""
        return self.options.filter_time(self.period)

    def raw(self, nu_prev, nu, tau_bar_held, h: float | None = None):
        """The one-step estimate d_raw over a step of ``h`` (default: the period).

        d_raw = (nu_k - nu_{k-1}) / h - (f(nu_k) + f(nu_{k-1})) / 2 - tau_bar_{k-1}.
        """
        h = self.period if h is None else h
        return pack(*self._raw_components(unpack(nu_prev), unpack(nu),
                                          unpack(tau_bar_held), h))

    def gain(self, nu, h: float | None = None):
        """gamma = (h / T_f) / (1 + (s / s_c)^2) with s = r max_i |(J+ nu)_i|; shape ``(...)``."""
        h = self.period if h is None else h
        return self._gain(*unpack(nu), h)

    def update(self, d_hat_prev, nu_prev, nu, tau_bar_held, h: float | None = None):
        """One step of the observer: d_hat_k from d_hat_{k-1}, nu_{k-1}, nu_k and the
        command tau_bar_{k-1} held over the step of ``h`` seconds (default: the period).

        A step of ``h = 0`` carries no information and returns ``d_hat_prev``.
        """
        return pack(*self.update_components(
            unpack(d_hat_prev), unpack(nu_prev), unpack(nu), unpack(tau_bar_held),
            self.period if h is None else h))

    def update_components(self, d_hat_prev, nu_prev, nu, tau_bar_held, h: float):
        """:meth:`update` on the vectors' components (sequences of three floats, or of
        three arrays for a batch); returns the components of d_hat_k."""
        if h == 0.0:
            return tuple(d_hat_prev)
        gamma = self._gain(*nu, h)
        return tuple(_clip(d + gamma * (r - d), bound) for d, r, bound in zip(
            d_hat_prev, self._raw_components(nu_prev, nu, tau_bar_held, h),
            self.options.limit))

    def _raw_components(self, nu_prev, nu, tau_bar_held, h):
        """The components of d_raw, as an iterator."""
        drift = self.dynamics.drift_components
        return ((b - a) / h - 0.5 * (fa + fb) - t for a, b, fa, fb, t in
                zip(nu_prev, nu, drift(*nu_prev), drift(*nu), tau_bar_held))

    def _gain(self, u, v, omega, h):
        # r J+ nu = (-u + v + L w, u + v - L w, -u + v - L w, u + v + L w): all four sign
        # combinations of u and L w added to v, so max_i |(r J+ nu)_i| = |u| + |v| + L|w|.
        ratio = (abs(u) + abs(v) + self._lever_arm * abs(omega)) / self.options.gate_speed
        return (h / self.time_constant) / (1.0 + ratio * ratio)

    @cached_property
    def _lever_arm(self) -> float:
        return self.dynamics.params.lever_arm


def _clip(value, bound: float):
    if isinstance(value, float):
        return min(max(value, -bound), bound)
    return np.clip(value, -bound, bound)
