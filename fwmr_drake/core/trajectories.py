"""Reference trajectories eta_d(t) with two derivatives (pure numpy, no Drake).

Each reference is a frozen dataclass (it pickles and hashes, so sweeps and caches can
carry it) with ``evaluate(t) -> (eta_d, eta_d', eta_d'')``, each of shape ``(..., 3)``
for ``t`` of shape ``(...)``. Assumption 1 of the paper asks for eta_d in C^2 with
bounded derivatives; every reference here satisfies it.

The references:

* :class:`PointReference`: a constant pose (Case 1).
* Planar paths p(t) = (x_d, y_d) with a heading mode (:class:`PlanarPath`):
  :class:`SCurveReference` (Case 2), :class:`StraightLineReference` (Case 3),
  :class:`CircleReference`, :class:`FigureEightReference`, :class:`LissajousReference`,
  each with analytic derivatives up to p''', and :class:`WaypointReference`, a quintic
  spline through the waypoints of a CSV file.
"""

from __future__ import annotations

import csv
import io
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
from scipy.interpolate import PPoly, make_interp_spline

from fwmr_drake.core.components import arctan2, cos, pack, sin
from fwmr_drake.core.validation import (quoted, read_input_file, require_finite,
                                        require_positive, require_vector, set_checked)

Reference = tuple[np.ndarray, np.ndarray, np.ndarray]

HEADINGS = ("tangent", "fixed", "file")   # the heading modes of PlanarPath
#: The most waypoints a WaypointReference takes: its spline costs time and memory in
#: proportion to them (about 1 kB each), and a path sampled at 1 ms for 20 s has this many.
MAX_WAYPOINTS = 20_000
MIN_TANGENT_SPEED = 1e-6   # [m/s]: below it the tangent heading atan2(y', x') is undefined


class Trajectory(ABC):
    """A C^2 pose reference eta_d(t) = (x_d, y_d, theta_d)."""

    @abstractmethod
    def evaluate(self, t) -> Reference:
        """Return ``(eta_d, eta_d_dot, eta_d_ddot)`` at time(s) ``t``."""

    @property
    def nominal_duration(self) -> float | None:
        """The time the reference takes once through (a lap, or to its last waypoint)
        [s], or ``None`` if it has no such end."""
        return None


@dataclass(frozen=True)
class PointReference(Trajectory):
    """A constant pose: point stabilization (Case 1)."""

    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", require_vector("pose", self.pose, 3))

    def evaluate(self, t) -> Reference:
        if isinstance(t, float):   # one time, as the Drake source asks for
            return np.array(self.pose), np.zeros(3), np.zeros(3)
        zero = np.zeros(np.shape(t) + (3,))
        return zero + self.pose, zero, zero.copy()


@dataclass(frozen=True)
class PlanarPath(Trajectory):
    """A planar path p(t) = (x_d, y_d) with a heading theta_d(t).

    The heading modes (``heading``):

    * ``tangent``: theta_d = atan2(y', x') + heading_angle. Then
      theta_d' = (x' y'' - y' x'') / |p'|^2, and theta_d'' is its derivative, which
      takes the third derivative p'''. The speed |p'| must not vanish.
    * ``fixed``: theta_d = heading_angle, constant (the mecanum robot is holonomic).
    * ``file``: the waypoints' own heading column plus heading_angle
      (:class:`WaypointReference` only).

    Subclasses give p and three derivatives through :meth:`path`.

    Attributes:
        heading: the heading mode, ``tangent``, ``fixed`` or ``file``.
        heading_angle: the constant heading [rad] (``fixed``), or an offset added to the
            tangent's or the file's heading (``pi/2`` along the tangent drives sideways).
    """

    headings: ClassVar[tuple[str, ...]] = ("tangent", "fixed")

    heading: str = field(default="tangent", kw_only=True)
    heading_angle: float = field(default=0.0, kw_only=True)

    def __post_init__(self) -> None:
        if not isinstance(self.heading, str) or self.heading not in self.headings:
            raise ValueError(f"heading must be one of {', '.join(self.headings)} for "
                             f"{type(self).__name__}, got {self.heading!r}")
        object.__setattr__(self, "heading_angle",
                           require_finite("heading_angle", self.heading_angle))

    @abstractmethod
    def path(self, t) -> tuple:
        """Return the components of p, p', p'' and p''' at ``t``, in that order:
        ``(x, y, dx, dy, ddx, ddy, dddx, dddy)``."""

    def file_heading(self, t) -> tuple:
        """The file's heading and its two derivatives at ``t`` (heading ``file``)."""
        raise NotImplementedError(f"{type(self).__name__} has no heading of its own")

    def evaluate(self, t) -> Reference:
        if not isinstance(t, float):   # one time stays a float: scalar arithmetic
            t = np.asarray(t, dtype=float)
        x, y, dx, dy, ddx, ddy, dddx, dddy = self.path(t)
        if self.heading == "tangent":
            speed_sq = dx * dx + dy * dy
            cross = dx * ddy - dy * ddx
            theta = arctan2(dy, dx) + self.heading_angle
            theta_dot = cross / speed_sq
            theta_ddot = ((dx * dddy - dy * dddx) * speed_sq
                          - cross * 2.0 * (dx * ddx + dy * ddy)) / speed_sq**2
        elif self.heading == "fixed":
            theta_dot = theta_ddot = 0.0 * t
            theta = self.heading_angle + theta_dot
        else:
            theta, theta_dot, theta_ddot = self.file_heading(t)
            theta = theta + self.heading_angle
        return pack(x, y, theta), pack(dx, dy, theta_dot), pack(ddx, ddy, theta_ddot)

    def _require_tangent_defined(self, times: np.ndarray) -> None:
        """Refuse the tangent heading if the path's speed vanishes at one of ``times``."""
        if self.heading != "tangent":
            return
        _, _, dx, dy, *_ = self.path(times)
        speed = np.hypot(dx, dy)
        slowest = int(np.argmin(speed))
        if not speed[slowest] >= MIN_TANGENT_SPEED:
            raise ValueError(
                f"heading 'tangent' needs a moving path, but {type(self).__name__}'s "
                f"speed falls to {speed[slowest]:.3g} m/s at t = {times[slowest]:.6g} s; "
                "use heading 'fixed'")


@dataclass(frozen=True)
class SCurveReference(PlanarPath):
    """The S-curve of Case 2: p(t) = (v t, A sin(2 pi t / T))."""

    speed: float = 0.3
    amplitude: float = 1.0
    period: float = 20.0

    def __post_init__(self) -> None:
        super().__post_init__()
        set_checked(self, require_positive, "speed", "period")
        set_checked(self, require_finite, "amplitude")

    def path(self, t):
        w = 2.0 * math.pi / self.period
        a, v = self.amplitude, self.speed
        sine, cosine = sin(w * t), cos(w * t)
        zero = 0.0 * t
        return (v * t, a * sine, v + zero, a * w * cosine,
                zero, -a * w**2 * sine, zero, -a * w**3 * cosine)


@dataclass(frozen=True)
class StraightLineReference(PlanarPath):
    """A straight line at constant velocity from ``start`` (Case 3: 0.3 m/s along x)."""

    velocity: tuple[float, float] = (0.3, 0.0)
    start: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "velocity", require_vector("velocity", self.velocity, 2))
        object.__setattr__(self, "start", require_vector("start", self.start, 2))
        require_positive("speed |velocity|", math.hypot(*self.velocity))

    def path(self, t):
        (vx, vy), (x0, y0) = self.velocity, self.start
        zero = 0.0 * t
        return (x0 + vx * t, y0 + vy * t, vx + zero, vy + zero, zero, zero, zero, zero)


@dataclass(frozen=True)
class CircleReference(PlanarPath):
    """A circle at constant speed, counterclockwise, starting at the origin along +x:
    p(t) = R (sin(w t), 1 - cos(w t)) with w = v / R, so its centre is (0, R).

    Attributes:
        radius: R [m], > 0.
        speed: v [m/s] along the path, > 0.
    """

    radius: float = 1.0
    speed: float = 0.3

    def __post_init__(self) -> None:
        super().__post_init__()
        set_checked(self, require_positive, "radius", "speed")

    @property
    def nominal_duration(self) -> float:
        """One lap, 2 pi R / v [s]."""
        return 2.0 * math.pi * self.radius / self.speed

    def path(self, t):
        r, w = self.radius, self.speed / self.radius
        sine, cosine = sin(w * t), cos(w * t)
        v, a, j = r * w, r * w**2, r * w**3
        return (r * sine, r - r * cosine, v * cosine, v * sine,
                -a * sine, a * cosine, -j * cosine, -j * sine)


@dataclass(frozen=True)
class FigureEightReference(PlanarPath):
    """A figure-eight through the origin, traversed once per period:
    p(t) = (S/2 sin(w t), S/4 sin(2 w t)) with w = 2 pi / T.

    Its speed never vanishes (x' and y' are never both zero), so the tangent heading is
    defined everywhere.

    Attributes:
        size: S, the figure's length along x [m], > 0; its width along y is S/2.
        period: T, the time of one lap [s], > 0.
    """

    size: float = 3.0
    period: float = 40.0

    def __post_init__(self) -> None:
        super().__post_init__()
        set_checked(self, require_positive, "size", "period")

    @property
    def nominal_duration(self) -> float:
        """One lap, the period [s]."""
        return self.period

    def path(self, t):
        w, a = 2.0 * math.pi / self.period, 0.5 * self.size
        s1, c1, s2, c2 = sin(w * t), cos(w * t), sin(2.0 * w * t), cos(2.0 * w * t)
        b = 0.5 * a   # y = b sin(2 w t)
        return (a * s1, b * s2, a * w * c1, 2.0 * b * w * c2,
                -a * w**2 * s1, -4.0 * b * w**2 * s2, -a * w**3 * c1, -8.0 * b * w**3 * c2)


@dataclass(frozen=True)
class LissajousReference(PlanarPath):
    """A Lissajous curve: p(t) = (A_x sin(a w t + phi), A_y sin(b w t)), w = 2 pi / T.

    With whole frequencies a and b the curve closes after one period T. Some choices
    stop the path (a = b with phi = 0 is a line traversed back and forth); the tangent
    heading refuses those, the fixed heading takes them.

    Attributes:
        amplitude: (A_x, A_y) [m], finite.
        frequencies: (a, b), positive whole numbers.
        phase: phi [rad], finite.
        period: T [s], > 0.
    """

    amplitude: tuple[float, float] = (1.0, 1.0)
    frequencies: tuple[int, int] = (3, 2)
    phase: float = 0.5 * math.pi
    period: float = 60.0

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "amplitude", require_vector("amplitude", self.amplitude, 2))
        frequencies = require_vector("frequencies", self.frequencies, 2)
        if not all(f >= 1 and f == int(f) for f in frequencies):
            raise ValueError("frequencies must be 2 whole numbers >= 1, "
                             f"got {self.frequencies!r}")
        object.__setattr__(self, "frequencies", tuple(int(f) for f in frequencies))
        set_checked(self, require_finite, "phase")
        set_checked(self, require_positive, "period")
        self._require_tangent_defined(self._stationary_candidates())

    def _stationary_candidates(self) -> np.ndarray:
        """The times of one period at which y' = 0 (or x' = 0, if A_y = 0): the path
        stops only at one of them."""
        (_, ay), (a, b) = self.amplitude, self.frequencies
        w = 2.0 * math.pi / self.period
        if ay != 0.0:
            return (0.5 * math.pi + math.pi * np.arange(2 * b)) / (b * w)
        return (0.5 * math.pi + math.pi * np.arange(2 * a) - self.phase) / (a * w)

    @property
    def nominal_duration(self) -> float:
        """One lap, the period [s]."""
        return self.period

    def path(self, t):
        (ax, ay), (a, b) = self.amplitude, self.frequencies
        w = 2.0 * math.pi / self.period
        wx, wy = a * w, b * w
        sx, cx = sin(wx * t + self.phase), cos(wx * t + self.phase)
        sy, cy = sin(wy * t), cos(wy * t)
        return (ax * sx, ay * sy, ax * wx * cx, ay * wy * cy, -ax * wx**2 * sx,
                -ay * wy**2 * sy, -ax * wx**3 * cx, -ay * wy**3 * cy)


class QuinticSpline:
    """A C^4 piecewise-quintic interpolating spline, continued linearly at its ends.

    It is scipy's ``make_interp_spline(knots, values, k=5)`` with p'' = p''' = 0 at the
    first and last knot: the quintic B-spline with its knots at the interpolation knots,
    so its pieces join with continuous derivatives up to the fourth (a banded solve:
    time and memory grow linearly with N). Beyond the knots the spline continues as the
    straight line of its end value and slope, so it is C^3 everywhere (and C^4 between
    the first and last knot). A cubic spline would not do: the tangent heading of a path
    needs a continuous p'''.

    Args:
        knots: N >= 2 strictly increasing, finite times.
        values: the values at the knots, shape ``(N, d)``.

    Attributes:
        knots: the knots, shape ``(N,)``.
        pieces: the spline between the first and last knot as scipy's ``PPoly``: one
            quintic per interval, in powers of the time since its left knot.
    """

    def __init__(self, knots, values):
        self.knots = np.asarray(knots, dtype=float)
        ends = [(2, 0.0), (3, 0.0)]   # p'' = p''' = 0
        spline = make_interp_spline(self.knots, np.asarray(values, dtype=float), k=5,
                                    bc_type=(ends, ends))
        # The Taylor coefficients p^(j)(t_i) / j! of each piece at its left knot t_i
        # (a B-spline is continuous from the right at its knots), highest power first.
        left = self.knots[:-1]
        self.pieces = PPoly(np.stack([spline(left, nu=order) / math.factorial(order)
                                      for order in range(5, -1, -1)]), self.knots)
        # p, p', p'' and p''' side by side, so that one evaluation gives all four.
        self._derivatives = PPoly(np.concatenate(
            [_padded(self.pieces.derivative(order).c, 6) for order in range(4)], axis=-1),
            self.knots)

    def slowest_times(self) -> np.ndarray:
        """The knots and the times between them where |p'|^2 is stationary (the real
        roots of p'.p'', by scipy's ``PPoly.roots``): the speed of the curve is smallest
        at one of them."""
        velocity, acceleration = (self.pieces.derivative(order).c for order in (1, 2))
        product = np.zeros((len(velocity) + len(acceleration) - 1, len(self.knots) - 1))
        for i, v in enumerate(velocity):            # p'.p'', highest power first
            for j, a in enumerate(acceleration):
                product[i + j] += np.sum(v * a, axis=-1)
        stationary = PPoly(product, self.knots).roots(extrapolate=False)
        # (a piece where p'.p'' vanishes identically, of constant speed, is reported as
        # its left knot and a NaN)
        return np.sort(np.concatenate([self.knots, stationary[np.isfinite(stationary)]]))

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The spline and its first three derivatives at ``t``, each of shape
        ``t.shape + (d,)``."""
        if isinstance(t, float):   # one time, as the Drake source asks for
            inside = min(max(t, self.knots[0]), self.knots[-1])
            value, slope, second, third = self._derivatives(inside).reshape(4, -1)
            if t == inside:
                return value, slope, second, third
            return value + slope * (t - inside), slope, 0.0 * second, 0.0 * third
        t = np.asarray(t, dtype=float)
        inside = np.clip(t, self.knots[0], self.knots[-1])
        value, slope, second, third = np.moveaxis(
            self._derivatives(inside).reshape(t.shape + (4, -1)), -2, 0)
        beyond = (t != inside)[..., None]
        value = value + slope * (t - inside)[..., None]
        return value, slope, np.where(beyond, 0.0, second), np.where(beyond, 0.0, third)


def _padded(coefficients: np.ndarray, rows: int) -> np.ndarray:
    """PPoly coefficients (highest power first) padded with zero rows to ``rows``."""
    padding = np.zeros((rows - len(coefficients),) + coefficients.shape[1:])
    return np.concatenate([padding, coefficients])


@dataclass(frozen=True)
class WaypointReference(PlanarPath):
    """A path through timed waypoints, interpolated by a C^4 quintic spline.

    The interpolant is :class:`QuinticSpline` (scipy's; Drake's PiecewisePolynomial is
    not used, so the core stays free of Drake). The path starts and ends with
    p'' = p''' = 0 and continues beyond the last waypoint (and before the first) along
    the straight line of its end velocity, so p is C^3 at every time: the tangent
    heading's theta_d'' (which takes p''') and the law's Psi' (which takes eta_d'') are
    continuous. The heading ``file`` splines the unwrapped ``theta`` column the same
    way.

    Attributes:
        times: N >= 2 strictly increasing times [s].
        x, y: the waypoints' positions [m], N each.
        theta: the waypoints' headings [rad], N or none; needed by heading ``file``.
    """

    headings: ClassVar[tuple[str, ...]] = HEADINGS

    times: tuple[float, ...]
    x: tuple[float, ...]
    y: tuple[float, ...]
    theta: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        times = np.atleast_1d(np.asarray(self.times, dtype=float))
        count = len(times)
        if count < 2:
            raise ValueError(f"times must hold at least 2 waypoints, got {count}")
        if count > MAX_WAYPOINTS:
            raise ValueError(f"times must hold at most {MAX_WAYPOINTS} waypoints, got {count}")
        object.__setattr__(self, "times", require_vector("times", times, count))
        if not np.all(np.diff(times) > 0.0):
            raise ValueError("times must be strictly increasing, got "
                             f"{list(self.times)}")
        for name in ("x", "y"):
            object.__setattr__(self, name, require_vector(name, getattr(self, name), count))
        if self.heading == "file" and not len(self.theta):
            raise ValueError("heading 'file' needs the waypoints' theta column")
        if len(self.theta):
            object.__setattr__(self, "theta", require_vector("theta", self.theta, count))
        object.__setattr__(self, "_path", QuinticSpline(times, np.column_stack([self.x,
                                                                                 self.y])))
        if self.theta:
            object.__setattr__(self, "_heading", QuinticSpline(
                times, np.unwrap(np.asarray(self.theta))[:, None]))
        self._require_tangent_defined(self._path.slowest_times())

    @classmethod
    def from_csv(cls, path, heading: str | None = None,
                 heading_angle: float = 0.0) -> "WaypointReference":
        """Read waypoints from a CSV file of ``t, x, y`` and optionally ``theta``.

        Blank lines and lines that start with ``#`` are skipped; a first row that is
        not numeric is a header and must name the columns ``t, x, y[, theta]``.

        Args:
            path: the CSV file.
            heading: the heading mode; ``None`` takes ``file`` if the file has a
                ``theta`` column and ``tangent`` otherwise.
            heading_angle: see :class:`PlanarPath`.

        Raises:
            ValueError: naming the file and line of a malformed row.
        """
        path = Path(path)
        rows, lines = [], []
        try:
            text = read_input_file(path)
        except ValueError as error:
            raise ValueError(f"waypoints: {error}") from None
        reader = csv.reader(io.StringIO(text, newline=""))
        try:
            for number, row in enumerate(reader, 1):
                if row and "".join(row).strip() and not row[0].lstrip().startswith("#"):
                    lines.append((number, row))
        except csv.Error as error:
            raise ValueError(f"{path} line {reader.line_num}: {error}") from None
        if lines and not _is_numeric(lines[0][1]):
            number, header = lines.pop(0)
            names = [name.strip().lower() for name in header]
            if names not in (["t", "x", "y"], ["t", "x", "y", "theta"]):
                raise ValueError(f"{path} line {number}: the header must be 't, x, y' or "
                                 f"'t, x, y, theta', got {quoted(', '.join(header))}")
        for number, row in lines:
            if len(row) not in (3, 4) or not _is_numeric(row):
                raise ValueError(f"{path} line {number}: expected 3 or 4 numbers "
                                 f"(t, x, y[, theta]), got {quoted(','.join(row))}")
            rows.append([float(cell) for cell in row])
        if len({len(row) for row in rows}) > 1:
            raise ValueError(f"{path}: every row needs the same columns, t, x, y[, theta]")
        columns = np.array(rows).T.tolist() if rows else [[], [], []]
        theta = columns[3] if len(columns) == 4 else ()
        try:
            return cls(times=columns[0], x=columns[1], y=columns[2], theta=theta,
                       heading=heading or ("file" if theta else "tangent"),
                       heading_angle=heading_angle)
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None

    @property
    def nominal_duration(self) -> float:
        """The time of the last waypoint [s]."""
        return self.times[-1]

    def path(self, t):
        value, slope, second, third = self._path(t)
        return (value[..., 0], value[..., 1], slope[..., 0], slope[..., 1],
                second[..., 0], second[..., 1], third[..., 0], third[..., 1])

    def file_heading(self, t) -> tuple:
        value, slope, second, _ = self._heading(t)
        return value[..., 0], slope[..., 0], second[..., 0]


def _is_numeric(row) -> bool:
    try:
        return all(math.isfinite(float(cell)) for cell in row)
    except ValueError:
        return False
