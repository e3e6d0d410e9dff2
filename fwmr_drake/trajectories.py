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
        t = np.asarray(t, dtype=float)
        eta_d = np.broadcast_to(np.array(self.pose), t.shape + (3,)).copy()
        zero = np.zeros(t.shape + (3,))
        return eta_d, zero, zero.copy()


class TangentPath(Trajectory):
    """A planar path p(t) traversed with the heading along its tangent.

    theta_d = atan2(y', x'), so theta_d' = (x' y'' - y' x'') / |p'|^2 and theta_d'' is
    its derivative. Subclasses give p and three derivatives; the speed |p'| must not
    vanish.
    """

    @abstractmethod
    def path(self, t) -> tuple[np.ndarray, ...]:
        """Return ``(p, p', p'', p''')``, each of shape ``(..., 2)``."""

    def evaluate(self, t) -> Reference:
        t = np.asarray(t, dtype=float)
        p, dp, ddp, dddp = self.path(t)
        speed_sq = np.sum(dp * dp, axis=-1)
        cross = dp[..., 0] * ddp[..., 1] - dp[..., 1] * ddp[..., 0]
        cross_dot = dp[..., 0] * dddp[..., 1] - dp[..., 1] * dddp[..., 0]
        speed_sq_dot = 2.0 * np.sum(dp * ddp, axis=-1)
        theta = np.arctan2(dp[..., 1], dp[..., 0])
        theta_dot = cross / speed_sq
        theta_ddot = (cross_dot * speed_sq - cross * speed_sq_dot) / speed_sq**2
        return (np.concatenate([p, theta[..., None]], -1),
                np.concatenate([dp, theta_dot[..., None]], -1),
                np.concatenate([ddp, theta_ddot[..., None]], -1))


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
        zero = np.zeros_like(t)
        sin, cos = np.sin(w * t), np.cos(w * t)
        return (np.stack([v * t, a * sin], -1),
                np.stack([np.full_like(t, v), a * w * cos], -1),
                np.stack([zero, -a * w**2 * sin], -1),
                np.stack([zero, -a * w**3 * cos], -1))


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
        ones = np.ones(np.shape(t) + (1,))
        velocity = np.array(self.velocity) * ones
        zero = np.zeros_like(velocity)
        return (np.array(self.start) + velocity * np.asarray(t)[..., None],
                velocity, zero, zero.copy())
