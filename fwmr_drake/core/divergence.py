"""A run that diverges stops with an error that says when, how far, and why (pure numpy).

Both drivers check the state every :data:`CHECK_INTERVAL` of simulated time (the
diagram through a simulator monitor, the batch at its samples) with
:func:`check_state`, and turn a non-finite signal inside a system
(:class:`~fwmr_drake.core.validation.NonFiniteSignal`) into the same
:class:`DivergenceError`.
"""

from __future__ import annotations

import math

import numpy as np

from fwmr_drake.core.config import SimulationConfig
from fwmr_drake.core.results import initial_state

CHECK_INTERVAL = 0.1     # [s] of simulated time between checks of the state
DIVERGENCE_FACTOR = 1e6  # the state norm limit, over the initial one (at least 1)


class DivergenceError(RuntimeError):
    """A run whose state grew without bound or stopped being finite.

    Attributes:
        time: the simulated time [s] at which it was found.
    """

    def __init__(self, message: str, time: float):
        super().__init__(message)
        self.time = float(time)

    def __reduce__(self):   # a worker process sends it to the parent whole
        return type(self), (str(self), self.time)


def state_norm(eta, nu, eta_d) -> float:
    """||(eta - eta_d, nu)||, the size of the tracking error and the velocity (the yaw
    error is not wrapped: a robot spinning without end diverges too)."""
    with np.errstate(over="ignore", invalid="ignore"):   # inf and NaN are answers here
        return float(np.linalg.norm(np.concatenate([np.subtract(eta, eta_d), nu])))


def divergence_limit(config: SimulationConfig) -> float:
    """The state norm beyond which a run counts as diverged."""
    eta, nu = initial_state(config)
    eta_d = config.trajectory.evaluate(0.0)[0]
    return DIVERGENCE_FACTOR * max(1.0, state_norm(eta, nu, eta_d))


def likely_cause(config: SimulationConfig) -> str:
    """The most likely reason ``config`` diverges, from its numbers alone."""
    gains = config.gains
    largest = max(float(np.linalg.eigvalsh(gains.k_eta_matrix)[-1]),
                  float(np.linalg.eigvalsh(gains.k_z_matrix)[-1]))
    if not math.isfinite(largest * largest) or largest > 1e100:
        return (f"gains of {largest:.3g} overflow the arithmetic of the law; use gains "
                "of order 1 to 10")
    if config.period > 0.0 and largest * config.period >= 1.0:
        return (f"the gains are too large for the control period: lambda_max(K) * period "
                f"= {largest * config.period:.3g} >= 1, so the sampled loop is unstable; "
                "lower k_eta and k_z or shorten the period")
    if config.period > 0.1:
        return (f"the control period of {config.period:g} s is too long for the loop to "
                "stay stable; shorten it")
    return ("the initial errors or the gains drive the state out of the model's range; "
            "reduce them")


def divergence_error(config: SimulationConfig, time: float, norm: float,
                     member: str = "") -> DivergenceError:
    """The error for ``config`` diverged at ``time`` with state norm ``norm``."""
    return DivergenceError(f"the run{member} diverged at t = {time:.4g} s: state norm "
                           f"||(e, nu)|| = {norm:.3g}; likely cause: {likely_cause(config)}",
                           time)


def check_state(config: SimulationConfig, limit: float, time: float, eta, nu, eta_d
                ) -> None:
    """Raise :class:`DivergenceError` if the state is not finite or its norm exceeds
    ``limit`` (:func:`divergence_limit`)."""
    norm = state_norm(eta, nu, eta_d)
    if not norm <= limit:
        raise divergence_error(config, time, norm)
