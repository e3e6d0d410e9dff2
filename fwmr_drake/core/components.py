"""Component-wise vector helpers shared by the model, the law and the references.

The math is written on the components of vectors, so that one code path runs at
scalar speed for a single state and vectorized for a batch of states:

* for one state (a 1-D array, as the Drake systems pass it) :func:`unpack` yields
  Python floats, and :func:`cos`, :func:`sin`, :func:`sqrt` and :func:`arctan2` use the
  ``math`` module, so the arithmetic never touches a small numpy array;
* for a batch (arrays of shape ``(..., n)``, as the batch simulator passes them) the
  components are arrays and the same functions use numpy;
* for Drake's AutoDiffXd and symbolic scalars (object arrays, as the scalar-converted
  plant passes them) the components are those scalars, which numpy's functions accept.

For one state this is much faster than numpy on 3-vectors, which is what lets a 25 s
run finish in a fraction of a second (``benchmarks/bench_cases.py`` times it).
"""

from __future__ import annotations

import math

import numpy as np


def unpack(vector):
    """The components of ``vector`` (shape ``(..., n)``) along its last axis: floats for
    a single vector, arrays of shape ``(...)`` for a batch. Vectors of Drake's
    AutoDiffXd or symbolic scalars (object arrays) keep their scalar type."""
    vector = np.asarray(vector)
    if vector.dtype != object:
        vector = vector.astype(float, copy=False)
    return vector.tolist() if vector.ndim == 1 else np.moveaxis(vector, -1, 0)


def pack(*components) -> np.ndarray:
    """The inverse of :func:`unpack`: components to an array of shape ``(..., n)``."""
    try:
        array = np.array(components, dtype=float)
    except ValueError:  # scalars mixed with arrays
        array = np.array(np.broadcast_arrays(*components), dtype=float)
    except TypeError:  # AutoDiffXd or symbolic scalars
        array = np.array(components, dtype=object)
    return array if array.ndim == 1 else np.moveaxis(array, 0, -1)


def cos(x):
    return math.cos(x) if isinstance(x, float) else np.cos(x)


def sin(x):
    return math.sin(x) if isinstance(x, float) else np.sin(x)


def sqrt(x):
    return math.sqrt(x) if isinstance(x, float) else np.sqrt(x)


def exp(x):
    return math.exp(x) if isinstance(x, float) else np.exp(x)


def log(x):
    return math.log(x) if isinstance(x, float) else np.log(x)


def norm3(x0, x1, x2):
    """The Euclidean norm of (x0, x1, x2), without underflow or overflow of the squares
    (``hypot``): exact to rounding from 1e-300 to 1e300."""
    if isinstance(x0, float) and isinstance(x1, float) and isinstance(x2, float):
        return math.hypot(x0, x1, x2)
    return np.hypot(np.hypot(x0, x1), x2)


def arctan2(y, x):
    return math.atan2(y, x) if isinstance(y, float) and isinstance(x, float) \
        else np.arctan2(y, x)


def matvec(matrix, x0, x1, x2):
    """The components of ``matrix @ (x0, x1, x2)`` for a constant 3x3 ``matrix``."""
    (a, b, c), (d, e, f), (g, h, i) = matrix
    return a * x0 + b * x1 + c * x2, d * x0 + e * x1 + f * x2, g * x0 + h * x1 + i * x2


def power_or_zero(base, exponent: float):
    """``base ** exponent`` where ``base > 0`` and 0 elsewhere (never 0 * inf)."""
    if isinstance(base, float):
        return base**exponent if base > 0.0 else 0.0
    positive = base > 0.0
    return np.where(positive, np.where(positive, base, 1.0) ** exponent, 0.0)


def rotate(cos_theta, sin_theta, x, y, z):
    """The components of Q(theta) (x, y, z), given cos(theta) and sin(theta)."""
    return cos_theta * x + sin_theta * y, cos_theta * y - sin_theta * x, z


def rotate_back(cos_theta, sin_theta, x, y, z):
    """The components of Q(theta)^T (x, y, z), given cos(theta) and sin(theta)."""
    return cos_theta * x - sin_theta * y, sin_theta * x + cos_theta * y, z
