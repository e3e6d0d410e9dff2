"""Fixed-step integration shared by the batch simulator and the law's prediction."""

from __future__ import annotations


def rk3_step(rate, t: float, x, h: float):
    """One step of Kutta's third-order method, as Drake's ``RungeKutta3Integrator`` takes
    it at a fixed step (Butcher tableau c = (0, 1/2, 1); a21 = 1/2, a31 = -1, a32 = 2;
    b = (1/6, 2/3, 1/6)).

    Args:
        rate: ``f(t, x)``, the derivative.
        t: the time at the start of the step.
        x: the state, an array of any shape ``f`` accepts.
        h: the step.
    """
    k1 = rate(t, x)
    k2 = rate(t + h / 2, x + h / 2 * k1)
    k3 = rate(t + h, x + -h * k1 + 2 * h * k2)
    h6 = h / 6.0
    return x + h6 * k1 + 4 * h6 * k2 + h6 * k3
