"""What the studies' figures share (Matplotlib, no pyplot state)."""

from __future__ import annotations

from fwmr_drake.core.metrics import SETTLING_THRESHOLD

# Bands below this are rounding (the implicit law reaches 1e-300); the plots floor them.
BAND_FLOOR = 1e-16


def settling_line(axes, **label) -> None:
    """The paper's settling band 1e-6 as a dashed line across ``axes``."""
    axes.axhline(SETTLING_THRESHOLD, color="k", linestyle="--", linewidth=0.8, **label)
