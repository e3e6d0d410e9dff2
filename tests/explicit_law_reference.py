"""Stored reference samples of the paper's (explicit) law, and the comparison that holds
today's law to them on any CPU.

The samples are e, z2 and tau_bar of Cases 1 and 2 (6 s, the paper's gains, 0.01 s
sampling) every 0.1 s, from the Drake diagram and from the batch simulator. They stop
where the sampled law's limit cycle begins: there, near the origin, a difference in the
last bit of one ``sin`` grows by orders of magnitude within a second, so no stored value
can stand for every CPU. Before it the closed loop contracts, and a last-bit difference
stays at the rounding level.

``python tests/explicit_law_reference.py`` writes the samples anew (only after a change
to the law that is meant to change its results).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).with_name("data") / "explicit_law_reference.json"
SIGNALS = ("e", "z2", "tau_bar")
DURATION = 6.0
SAMPLE_EVERY = 0.1   # [s]
# [s] the last sample of each case: Case 1's limit cycle sets in at about 4 s.
UNTIL = {"case1": 3.5, "case2": 6.0}
# |ours - stored| <= TOLERANCE * max(1, |stored|). Rounding differences between CPUs
# reach about 1e-14 here, and an initial error changed by 1e-12 moves the samples by
# about 1e-11; a change of 1e-7 to one gain of the law moves them by more than 1e-8.
TOLERANCE = 1e-9


def reference_config(case: str):
    from fwmr_drake.core.cases import case_config
    return case_config(case).with_changes(duration=DURATION)


def simulate_with(driver: str, config):
    """The run of ``config`` in ``driver``: ``diagram`` or ``batch``."""
    if driver == "diagram":
        from fwmr_drake.drake.diagrams import simulate
        return simulate(config)
    from fwmr_drake.batch.simulator import simulate_batch
    return simulate_batch([config])[0]


def samples(result, until: float) -> dict:
    """The signals of ``result`` at every ``SAMPLE_EVERY`` seconds up to ``until``."""
    every = int(round(SAMPLE_EVERY / (result.t[1] - result.t[0])))
    rows = slice(0, int(round(until / (result.t[1] - result.t[0]))) + 1, every)
    return {"t": result.t[rows].tolist(),
            **{name: getattr(result, name)[rows].tolist() for name in SIGNALS}}


def load() -> dict:
    return json.loads(DATA.read_text())


def worst_deviation(result, stored: dict) -> float:
    """max |ours - stored| / max(1, |stored|) over the stored samples (inf if the sample
    times differ)."""
    ours = samples(result, stored["t"][-1])
    if not np.allclose(ours["t"], stored["t"], rtol=0.0, atol=1e-12):
        return float("inf")
    return max(float(np.max(np.abs(np.subtract(ours[name], stored[name]))
                            / np.maximum(1.0, np.abs(stored[name]))))
               for name in SIGNALS)


def main() -> int:
    data = {f"{case}/{driver}": samples(simulate_with(driver, reference_config(case)), until)
            for case, until in UNTIL.items() for driver in ("diagram", "batch")}
    lines = [f"  {json.dumps(run)}: {{" + ", ".join(
        f"{json.dumps(name)}: {json.dumps(values)}" for name, values in signals.items()) + "}"
        for run, signals in data.items()]
    DATA.write_text("{\n" + ",\n".join(lines) + "\n}\n")
    print(f"wrote {DATA}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
