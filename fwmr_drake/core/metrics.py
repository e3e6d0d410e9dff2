"""Performance metrics of a run (pure numpy): settling, total variation, bounds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwmr_drake.core.bounds import disturbance_bound, lyapunov, settling_time_bound
from fwmr_drake.core.control_law import ControlGains

SETTLING_THRESHOLD = 1e-6
NEIGHBOURHOOD_SIZE = 0.1  # default Delta_eta = Delta_z2 for the Upsilon bound
STEADY_TAIL_FRACTION = 0.1  # the end of a run that measures the residual band
SETTLING_DWELL = 1.0  # [s] a settled signal must have stayed in its band by the run's end
#: Sliding speed [m/s] above which a wheel counts as slipping (``slip_fraction``): 1 cm/s,
#: 3% of Case 3's cruising speed, and far above the creep of Drake's regularized friction
#: on wheels that roll.
SLIP_SPEED_THRESHOLD = 0.01


def settling_time(t, signal, threshold: float = SETTLING_THRESHOLD,
                  min_dwell: float = SETTLING_DWELL):
    """First time after which every sample of ``signal`` stays within ``threshold``.

    Args:
        t: sample times, shape ``(N,)``.
        signal: samples, shape ``(N,)`` or ``(N, k)``; for several components the
            settling time is that of the slowest one.
        threshold: the band's half-width.
        min_dwell: how long [s] the signal must have stayed in the band by the end of
            the run; a chattering signal that is inside only at the last samples has
            not settled.

    Returns:
        the settling time [s], or ``None`` if the signal does not stay in the band for
        ``min_dwell`` before the run ends.
    """
    t = np.asarray(t, dtype=float)
    outside = np.abs(np.asarray(signal, dtype=float)) > threshold
    if outside.ndim > 1:
        outside = outside.any(axis=tuple(range(1, outside.ndim)))
    if not outside.any():
        return float(t[0])
    last = int(np.flatnonzero(outside)[-1])
    if last == len(t) - 1 or t[-1] - t[last + 1] < min_dwell:
        return None
    return float(t[last + 1])


def component_settling_times(t, signal, threshold: float = SETTLING_THRESHOLD):
    """:func:`settling_time` of each column of ``signal`` (shape ``(N, k)``)."""
    signal = np.asarray(signal, dtype=float)
    return [settling_time(t, signal[:, i], threshold) for i in range(signal.shape[1])]


def total_variation(samples) -> np.ndarray:
    """TV = sum_k |x_k - x_(k-1)| of each column (the paper's control-effort measure)."""
    return np.sum(np.abs(np.diff(np.asarray(samples, dtype=float), axis=0)), axis=0)


def steady_tail(num_samples: int, tail_fraction: float = STEADY_TAIL_FRACTION) -> slice:
    """The slice of the last ``tail_fraction`` of ``num_samples`` samples (at least one):
    the end of a run over which its residual band is measured."""
    return slice(-max(1, int(round(tail_fraction * num_samples))), None)


def final_seconds(t, seconds: float) -> slice:
    """The slice of the samples at times ``t`` (increasing) within ``seconds`` of the
    last one (at least one sample): a tail of fixed length."""
    t = np.asarray(t, dtype=float)
    start = t[-1] - seconds - 1e-9 * max(1.0, abs(t[-1]))   # a sample at the edge is in
    return slice(min(int(np.searchsorted(t, start)), len(t) - 1), None)


def steady_band(signal, tail_fraction: float = STEADY_TAIL_FRACTION) -> float:
    """The largest |component| over the last ``tail_fraction`` of the samples: the
    residual band a sampled finite-time law chatters in at the end of a run."""
    signal = np.asarray(signal, dtype=float)
    return float(np.max(np.abs(signal[steady_tail(len(signal), tail_fraction)])))


@dataclass(frozen=True)
class TrackingMetrics:
    """The metrics of one run; ``None`` marks a settling that did not happen, and
    ``bound_T`` is inf for the asymptotic law (alpha = 1)."""

    bound_T: float
    settling_time_eta: float | None
    settling_time_z2: float | None
    settling_time_eta_components: list
    settling_time_z2_components: list
    tv_tau_bar: list
    max_abs_tau_bar: list
    max_abs_wheel_torque: float
    settled_within_bound: bool
    final_abs_eta_error: list
    steady_band_eta: float
    steady_band_z2: float
    upsilon: float
    upsilon_neighbourhood: list



def tracking_metrics(t, e, z2, tau_bar, wheel_torque, gains: ControlGains,
                     threshold: float = SETTLING_THRESHOLD,
                     neighbourhood: float = NEIGHBOURHOOD_SIZE,
                     v0: float | None = None) -> TrackingMetrics:
    """Compute every metric of a run from its sampled errors and controls.

    Args:
        t: the control sample times (N,).
        e, z2: the pose and velocity errors at those times (N, 3).
        tau_bar: the commanded body accelerations at those times (N, 3).
        wheel_torque: the applied wheel torques (N, 4).
        gains: the controller's gains (for the bounds).
        v0: V at the start for the bound T (eq. ``time``); by default that of e[0] and
            z2[0].
    """
    if v0 is None:
        v0 = float(lyapunov(e[0], z2[0]))
    bound = settling_time_bound(v0, gains)
    eta_settle = settling_time(t, e, threshold)
    z2_settle = settling_time(t, z2, threshold)
    settled = (eta_settle is not None and z2_settle is not None
               and max(eta_settle, z2_settle) <= bound)
    return TrackingMetrics(
        bound_T=bound,
        settling_time_eta=eta_settle,
        settling_time_z2=z2_settle,
        settling_time_eta_components=component_settling_times(t, e, threshold),
        settling_time_z2_components=component_settling_times(t, z2, threshold),
        tv_tau_bar=total_variation(tau_bar).tolist(),
        max_abs_tau_bar=np.max(np.abs(tau_bar), axis=0).tolist(),
        max_abs_wheel_torque=float(np.max(np.abs(wheel_torque))),
        settled_within_bound=bool(settled),
        final_abs_eta_error=np.abs(e[-1]).tolist(),
        steady_band_eta=steady_band(e),
        steady_band_z2=steady_band(z2),
        upsilon=disturbance_bound(neighbourhood, neighbourhood, gains),
        upsilon_neighbourhood=[neighbourhood, neighbourhood],
    )


@dataclass(frozen=True)
class ComputeTime:
    """What the controller's law costs per evaluation, a timing as the wall time is
    (so it stays out of :class:`TrackingMetrics`, which a run reproduces exactly).

    Attributes:
        compute_per_step_median: the median wall time of one evaluation [s], ``None``
            for a run with no timed evaluation.
        compute_per_step_p99: its 99th percentile [s], or ``None``.
    """

    compute_per_step_median: float | None
    compute_per_step_p99: float | None

    @classmethod
    def of(cls, compute_times) -> "ComputeTime":
        """The median and 99th percentile of the evaluations' wall times [s]."""
        times = np.asarray(compute_times, dtype=float)
        if times.size == 0:
            return cls(None, None)
        return cls(float(np.median(times)), float(np.percentile(times, 99)))


def wheel_slip_speed(slip_velocity) -> np.ndarray:
    """Each wheel's sliding speed [m/s], shape (..., 4), from its slip velocity along the
    contact roller's free direction and across it, (free_1..free_4, across_1..across_4)
    in shape (..., 8) (:class:`fwmr_drake.drake.multibody.slip.WheelSlip`)."""
    slip_velocity = np.asarray(slip_velocity, dtype=float)
    half = slip_velocity.shape[-1] // 2
    return np.hypot(slip_velocity[..., :half], slip_velocity[..., half:])


@dataclass(frozen=True)
class SlipMetrics:
    """How much the wheels of a multibody run slip.

    Attributes:
        max_slip_speed: the largest sliding speed of any wheel [m/s].
        max_slip_speed_across: the largest |slip| across the contact roller [m/s].
        max_slip_speed_free: the largest |slip| along the roller's free direction [m/s].
        slip_fraction: the fraction of the samples at which some wheel slides faster
            than ``slip_speed_threshold``.
        slip_speed_threshold: that threshold [m/s].
        last_slip_time: the last sample time [s] above the threshold, or ``None``.
    """

    max_slip_speed: float
    max_slip_speed_across: float
    max_slip_speed_free: float
    slip_fraction: float
    slip_speed_threshold: float
    last_slip_time: float | None


def slip_metrics(t, slip_velocity, threshold: float = SLIP_SPEED_THRESHOLD) -> SlipMetrics:
    """The :class:`SlipMetrics` of sampled slip velocities (N, 8) at times ``t`` (N,)."""
    slip_velocity = np.asarray(slip_velocity, dtype=float)
    speed = wheel_slip_speed(slip_velocity)
    slipping = np.max(speed, axis=1) > threshold
    half = slip_velocity.shape[1] // 2
    return SlipMetrics(
        max_slip_speed=float(np.max(speed)),
        max_slip_speed_across=float(np.max(np.abs(slip_velocity[:, half:]))),
        max_slip_speed_free=float(np.max(np.abs(slip_velocity[:, :half]))),
        slip_fraction=float(np.mean(slipping)),
        slip_speed_threshold=float(threshold),
        last_slip_time=float(np.asarray(t)[slipping][-1]) if slipping.any() else None)
