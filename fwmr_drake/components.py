"""Component-wise vector helpers shared by the model and the control law.

The math is written on the components of 3-vectors, so that one code path runs at
scalar speed for a single state (numpy float64 scalars, as the Drake systems call it)
and vectorized for a batch of states (arrays of shape ``(..., 3)``, as the batch
simulator calls it). For one state this is about six times faster than stacking small
arrays, which is what lets a 25 s run finish in a fraction of a second.
"""

from __future__ import annotations

import numpy as np


def unpack(vector):
    """The components of ``vector`` (shape ``(..., n)``) along its last axis."""
    vector = np.asarray(vector, dtype=float)
    return vector if vector.ndim == 1 else np.moveaxis(vector, -1, 0)


def pack(*components) -> np.ndarray:
    """The inverse of :func:`unpack`: components to an array of shape ``(..., n)``."""
    try:
        array = np.array(components, dtype=float)
    except ValueError:  # scalars mixed with arrays
        array = np.array(np.broadcast_arrays(*components), dtype=float)
    return array if array.ndim == 1 else np.moveaxis(array, 0, -1)


def matvec(matrix, x0, x1, x2):
    """The components of ``matrix @ (x0, x1, x2)`` for a constant 3x3 ``matrix``."""
    (a, b, c), (d, e, f), (g, h, i) = matrix
    return a * x0 + b * x1 + c * x2, d * x0 + e * x1 + f * x2, g * x0 + h * x1 + i * x2


def power_or_zero(base, exponent: float):
    """``base ** exponent`` where ``base > 0`` and 0 elsewhere (never 0 * inf)."""
    if np.ndim(base) == 0:
        return base**exponent if base > 0.0 else 0.0 * base
    positive = base > 0.0
    return np.where(positive, np.where(positive, base, 1.0) ** exponent, 0.0)


def rotate(cos, sin, x, y, z):
    """The components of Q(theta) (x, y, z), given cos(theta) and sin(theta)."""
    return cos * x + sin * y, cos * y - sin * x, z


def rotate_back(cos, sin, x, y, z):
    """The components of Q(theta)^T (x, y, z), given cos(theta) and sin(theta)."""
    return cos * x - sin * y, sin * x + cos * y, z
