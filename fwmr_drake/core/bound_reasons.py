"""Why a run settles after its bound T (pure numpy).

The bound T of eq. (27) holds for the nominal model driven by the law's torque, with no
disturbance. A run departs from that in ways its data show: motors that deliver less
than the law commands (saturation), wheels that slide (contact), a disturbance beyond
the corollary's Upsilon (eq. (29)), a measurement with noise, a torque held between
samples. Each departure found is a reason, computed from the run's logs and config.
"""

from __future__ import annotations

import numpy as np

# The applied torque differs from the held command by more than this fraction of the
# largest command: the motors saturated.
SATURATION_TOLERANCE = 1e-9


def late_settling(metrics) -> tuple[str, float] | None:
    """The signal (``"e"`` or ``"z2"``) that settles latest after the bound T of
    :class:`~fwmr_drake.core.metrics.TrackingMetrics` ``metrics``, and its settling time,
    or ``None`` if each settles within T or never does."""
    late = [(time, name) for name, time in (("e", metrics.settling_time_eta),
                                            ("z2", metrics.settling_time_z2))
            if time is not None and time > metrics.bound_T]
    if not late:
        return None
    time, name = max(late)
    return name, time


def saturated_fraction(wheel_torque_command, wheel_torque) -> float:
    """The fraction of the control samples at which the torque the motors applied (held
    from the previous sample's command) differs from that command: the motors saturated."""
    command, applied = (np.asarray(x, dtype=float) for x in (wheel_torque_command,
                                                             wheel_torque))
    if len(command) < 2:
        return 0.0
    scale = SATURATION_TOLERANCE * max(float(np.max(np.abs(command))), 1e-300)
    gap = np.max(np.abs(applied[1:] - command[:-1]), axis=1)
    return float(np.mean(gap > scale))


def bound_reasons(result, hump=None) -> tuple[str, ...]:
    """Why ``result`` (a :class:`~fwmr_drake.core.results.Result`) settles after its
    bound T: each departure from the bound's assumptions that its data show; empty if
    it settles within T (or never does), or if none shows.

    Args:
        result: the run.
        hump: its :class:`~fwmr_drake.core.hump_metrics.HumpMetrics` for a run over a
            hump, else ``None``.
    """
    if late_settling(result.metrics) is None:
        return ()
    config, reasons = result.config, []
    saturated = saturated_fraction(result.wheel_torque_command, result.wheel_torque)
    if saturated > 0.0:
        reasons.append(f"saturation: the {config.motor} motors delivered less than the "
                       f"law commanded at {saturated:.0%} of the samples")
    if result.slip is not None and result.slip.slip_fraction > 0.0:
        reasons.append(f"contact: the wheels slid for {result.slip.slip_fraction:.1%} of "
                       f"the run (up to {result.slip.max_slip_speed:.2g} m/s)")
    upsilon = result.metrics.upsilon
    if hump is not None and hump.estimated_disturbance_peak > upsilon:
        reasons.append(f"disturbance: the hump's peak ||tau_bar_d|| "
                       f"{hump.estimated_disturbance_peak:.3g} exceeds Upsilon = "
                       f"{upsilon:.3g}")
    if config.velocity_noise > 0.0:
        reasons.append(f"measurement: velocity noise of {config.velocity_noise:g} m/s")
    if config.period > 0.0:
        reasons.append(f"sampling: the law's torque is held for {config.period:g} s, where "
                       "T bounds the continuous-time law")
    return tuple(reasons)
