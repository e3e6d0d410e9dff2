"""Reference trajectories eta_d(t) with two derivatives (pure numpy, no Drake).

Each reference is a frozen dataclass (it pickles and hashes, so sweeps and caches can
carry it) with ``evaluate(t) -> (eta_d, eta_d', eta_d'')``, each of shape ``(..., 3)``
for ``t`` of shape ``(...)``. Assumption 1 of the paper asks for eta_d in C^2 with
bounded derivatives; all three references satisfy it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from fwmr_drake.components import arctan2, cos, pack, sin
from fwmr_drake.validation import require_positive, require_vector

Reference = tuple[np.ndarray, np.ndarray, np.ndarray]


class Trajectory(ABC):
    """A C^2 pose reference eta_d(t) = (x_d, y_d, theta_d)."""

    @abstractmethod
    def evaluate(self, t) -> Reference:
        """Return ``(eta_d, eta_d_dot, eta_d_ddot)`` at time(s) ``t``."""


@dataclass(frozen=True)
class PointReference(Trajectory):
    """A constant pose: point stabilization (Case 1)."""

    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", require_vector("pose", self.pose, 3))

    def evaluate(self, t) -> Reference:
        zero = 0.0 * np.asarray(t, dtype=float)
        x, y, theta = self.pose
        return pack(x + zero, y + zero, theta + zero), pack(zero, zero, zero), \
            pack(zero, zero, zero)


class TangentPath(Trajectory):
    """A planar path p(t) traversed with the heading along its tangent.

    theta_d = atan2(y', x'), so theta_d' = (x' y'' - y' x'') / |p'|^2 and theta_d'' is
    its derivative. Subclasses give p and three derivatives; the speed |p'| must not
    vanish.
    """

    @abstractmethod
    def path(self, t) -> tuple:
        """Return the components of p, p', p'' and p''' at ``t``, in that order:
        ``(x, y, dx, dy, ddx, ddy, dddx, dddy)``."""

    def evaluate(self, t) -> Reference:
        t = np.asarray(t, dtype=float)
        x, y, dx, dy, ddx, ddy, dddx, dddy = self.path(t)
        speed_sq = dx * dx + dy * dy
        cross = dx * ddy - dy * ddx
        theta_dot = cross / speed_sq
        theta_ddot = ((dx * dddy - dy * dddx) * speed_sq
                      - cross * 2.0 * (dx * ddx + dy * ddy)) / speed_sq**2
        return (pack(x, y, arctan2(dy, dx)), pack(dx, dy, theta_dot),
                pack(ddx, ddy, theta_ddot))


@dataclass(frozen=True)
class SCurveReference(TangentPath):
    """The S-curve of Case 2: p(t) = (v t, A sin(2 pi t / T))."""

    speed: float = 0.3
    amplitude: float = 1.0
    period: float = 20.0

    def __post_init__(self) -> None:
        require_positive("speed", self.speed)
        require_positive("period", self.period)
        if not math.isfinite(self.amplitude):
            raise ValueError(f"amplitude must be finite, got {self.amplitude!r}")

    def path(self, t):
        w = 2.0 * math.pi / self.period
        a, v = self.amplitude, self.speed
        sine, cosine = sin(w * t), cos(w * t)
        zero = 0.0 * t
        return (v * t, a * sine, v + zero, a * w * cosine,
                zero, -a * w**2 * sine, zero, -a * w**3 * cosine)


@dataclass(frozen=True)
class StraightLineReference(TangentPath):
    """A straight line at constant velocity from ``start`` (Case 3: 0.3 m/s along x)."""

    velocity: tuple[float, float] = (0.3, 0.0)
    start: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", require_vector("velocity", self.velocity, 2))
        object.__setattr__(self, "start", require_vector("start", self.start, 2))
        require_positive("speed |velocity|", math.hypot(*self.velocity))

    def path(self, t):
        (vx, vy), (x0, y0) = self.velocity, self.start
        zero = 0.0 * t
        return (x0 + vx * t, y0 + vy * t, vx + zero, vy + zero, zero, zero, zero, zero)
