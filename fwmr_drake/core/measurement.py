"""Velocity-measurement noise (pure numpy, no Drake).

The controller and the disturbance observer measure ``nu_k + n_k`` at each sample t_k,
with ``n_k`` Gaussian of standard deviation ``std`` [m/s, m/s, rad/s], independent per
component and per sample. The whole sequence is drawn once, from a seeded generator, so
that a run is deterministic and the Drake diagram and the batch simulator see the same
noise at the same samples. The pose is measured exactly.
"""

from __future__ import annotations

import math

import numpy as np

from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.validation import require_non_negative


def velocity_noise(std: float, seed: int, samples: int) -> np.ndarray:
    """The noise n_k of samples k = 0 .. samples - 1, shape ``(samples, 3)``.

    Args:
        std: the standard deviation [m/s, m/s, rad/s], >= 0; 0 gives zeros.
        seed: the generator's seed (``numpy.random.default_rng``).
        samples: how many samples, >= 1.
    """
    std = require_non_negative("velocity_noise", std)
    return np.random.default_rng(seed).normal(0.0, 1.0, size=(int(samples), 3)) * std



def run_velocity_noise(config: SimulationConfig) -> np.ndarray:
    """The noise of every sample t_k = k period of the run ``config`` (period > 0), with a
    spare draw past its end, shape ``(samples, 3)``."""
    return velocity_noise(config.velocity_noise, config.noise_seed,
                          math.ceil(config.duration / config.period) + 2)
