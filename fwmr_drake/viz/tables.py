"""Markdown tables: the one renderer behind ``summary.md``, ``report.md`` and the
notebooks, and the rows of the comparisons they share."""

from __future__ import annotations

import math

from fwmr_drake.core.bound_reasons import late_settling
from fwmr_drake.core.cases import PaperFigures
from fwmr_drake.core.metrics import (NEIGHBOURHOOD_SIZE as DELTA, SETTLING_DWELL,
                                     SETTLING_THRESHOLD, TrackingMetrics)
from fwmr_drake.core.results import RunRecord

# A band below this is no residual but the finite-time law's power underflowing to 0.
UNDERFLOW = 1e-100


def format_seconds(value, digits: int = 2) -> str:
    """A time for a table: ``"4.24 s"``, ``"inf"``, or ``"never"`` for a settling that
    did not happen (``None``, or NaN in a study's arrays)."""
    if value is None or math.isnan(value):
        return "never"
    return "inf" if math.isinf(value) else f"{value:.{digits}f} s"


def never_rule() -> str:
    """What "never" means in a settling cell: the dwell rule of
    :func:`~fwmr_drake.core.metrics.settling_time`."""
    return (f"\"never\" means not within {SETTLING_THRESHOLD:g} throughout the run's last "
            f"{SETTLING_DWELL:g} s (a signal that enters the band later, or leaves it "
            "again, has not settled)")


def format_band(value: float, spec: str = ".1e") -> str:
    """A final band: ``"1.1e-06"``, or ``"0, underflow"`` below :data:`UNDERFLOW`."""
    return "0, underflow" if value < UNDERFLOW else f"{value:{spec}}"


def settling_cell(time, band: float) -> str:
    """A settling time, or "never" with the final band it ends in."""
    text = format_seconds(time)
    return f"never (band {format_band(band)})" if text == "never" else text


def late_settling_text(record: RunRecord, name: str) -> str | None:
    """One sentence for a run ``name`` that settles after its bound T: when, and the
    reasons its data show (:func:`~fwmr_drake.core.bound_reasons.bound_reasons`);
    ``None`` for a run that does not."""
    late = late_settling(record.metrics)
    if late is None:
        return None
    signal, time = late
    reasons = "; ".join(record.late_reasons) or (
        "no saturation, slip, disturbance beyond Upsilon, noise or sampling shows in its "
        "data")
    return (f"The {name} run settles {signal} at {time:.2f} s, after its bound T = "
            f"{record.metrics.bound_T:.2f} s, which holds for the nominal model without "
            f"disturbance; here: {reasons}.")


def markdown_table(header, rows) -> list[str]:
    """The lines of a Markdown table: the header, the separator and one line per row.

    Every cell is written with ``str`` and its pipes escaped, so that norms such as
    ``max|e|`` or ``||z2||`` stay inside their cell.

    Raises:
        ValueError: if a row has another number of cells than the header.
    """
    header = list(header)

    def line(cells) -> str:
        return "| " + " | ".join(str(cell).replace("|", "\\|") for cell in cells) + " |"

    lines = [line(header), "|" + "---|" * len(header)]
    for row in rows:
        row = list(row)
        if len(row) != len(header):
            raise ValueError(f"a table row must have the header's {len(header)} cells, "
                             f"got {len(row)}: {row!r}")
        lines.append(line(row))
    return lines


PAPER_COMPARISON_HEADER = ("metric", "ours, finite time", "paper, finite time",
                           "ours, asymptotic", "paper, asymptotic")


def paper_comparison_rows(finite: TrackingMetrics, asymptotic: TrackingMetrics | None,
                          paper: PaperFigures | None) -> list[tuple[str, ...]]:
    """Ours beside the paper's Table 1 or 2, finite time and asymptotic: the rows of
    :data:`PAPER_COMPARISON_HEADER` (empty cells where a run or a figure is missing)."""
    def ours(metrics, text):
        return text(metrics) if metrics is not None else ""

    def theirs(text):
        return text(paper) if paper is not None else ""

    rows = [("guaranteed bound T", format_seconds(finite.bound_T),
             theirs(lambda p: f"{p.bound_T:.4f} s"), "inf (alpha = 1)", "")]
    for name, label in (("eta", "settling e (1e-6)"), ("z2", "settling z2 (1e-6)")):
        key = f"settling_time_{name}"

        def cell(metrics):
            return settling_cell(getattr(metrics, key), getattr(metrics, f"steady_band_{name}"))

        rows.append((label, cell(finite), theirs(lambda p: f"{getattr(p, key):.2f} s"),
                     ours(asymptotic, cell),
                     theirs(lambda p: f"{getattr(p, f'asymptotic_{key}'):.2f} s")))
    for i in range(3):
        rows.append((f"TV tau_bar({i + 1})", f"{finite.tv_tau_bar[i]:.2f}",
                     theirs(lambda p: f"{p.tv_tau_bar[i]:.2f}"),
                     ours(asymptotic, lambda m: f"{m.tv_tau_bar[i]:.2f}"),
                     theirs(lambda p: f"{p.asymptotic_tv_tau_bar[i]:.2f}")))
    for key, label in (("steady_band_eta", "final band max|e|"),
                       ("steady_band_z2", "final band max|z2|")):
        rows.append((label, format_band(getattr(finite, key)), "",
                     ours(asymptotic, lambda m: format_band(getattr(m, key))), ""))
    return rows


HUMP_COMPARISON_HEADER = ("metric", "finite time", "asymptotic")


def _numbers(values, spec: str) -> str:
    return ", ".join(f"{v:{spec}}" for v in values)


def hump_comparison_rows(finite: RunRecord, asymptotic: RunRecord | None
                         ) -> list[tuple[str, ...]]:
    """Case 3, finite time against asymptotic: the rows of
    :data:`HUMP_COMPARISON_HEADER`."""
    quantities = [
        ("peak abs e at the hump (x, y, theta)",
         lambda r: _numbers(r.hump.peak_abs_eta_error_hump, ".4f")),
        ("RMS position error [m]", lambda r: f"{r.hump.rms_position_error:.4f}"),
        ("max chassis rise [m]", lambda r: f"{r.hump.max_chassis_rise:.4f}"),
        ("peak estimated ||tau_bar_d|| from the hump on [m/s^2 and rad/s^2 in one norm]",
         lambda r: f"{r.hump.estimated_disturbance_peak:.3f}"),
        (f"Upsilon({DELTA:g}, {DELTA:g}): the ||tau_bar_d|| the corollary (eq. (29)) "
         f"tolerates for ||e|| <= {DELTA:g}, ||z2|| <= {DELTA:g}",
         lambda r: f"{r.metrics.upsilon:.3f}"),
        ("TV tau_bar", lambda r: _numbers(r.metrics.tv_tau_bar, ".2f")),
        ("max abs wheel torque [N m]", lambda r: f"{r.metrics.max_abs_wheel_torque:.3f}"),
        ("final abs e", lambda r: _numbers(r.metrics.final_abs_eta_error, ".1e")),
        ("real-time factor", lambda r: f"{r.real_time_factor:.1f}"),
    ]
    return [(label, text(finite), text(asymptotic) if asymptotic is not None else "")
            for label, text in quantities]
