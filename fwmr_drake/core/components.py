"""3-vectors as their components, so that the law and the model are written as vector
equations and run at scalar speed for one state and vectorized for a batch.

A :class:`Vector3` is the tuple of its three components with the vector operations
(``+``, ``-``, scalar ``*`` and ``/``, :meth:`~Vector3.dot`, :meth:`~Vector3.norm`), and
a 3x3 matrix given as its rows (nested tuples) applies to it with ``@``. The components
are

* Python floats for one state (a 1-D array, as the Drake systems pass it), so that the
  arithmetic never touches a small numpy array: numpy's fixed cost per operation on a
  3-element array is several times that of the float arithmetic itself
  (``benchmarks/bench_cases.py`` times the runs);
* arrays of shape ``(...)`` for a batch of shape ``(..., 3)`` (as the batch simulator
  passes it), so that the same expressions are numpy's vectorized ones (a matrix may
  then hold one entry per member: a batch of gains);
* Drake's AutoDiffXd or symbolic scalars, for the scalar-converted plant.

:meth:`Vector3.of` and :meth:`Vector3.array` (or :func:`arrays` for several) convert from
and to arrays of shape ``(..., 3)``; :func:`unpack` and :func:`pack` do so for any
length. :func:`cos`, :func:`sin`, :func:`sqrt`, :func:`exp`, :func:`log` and
:func:`arctan2` use the ``math`` module on floats and numpy otherwise.
"""

from __future__ import annotations

import math
from itertools import chain

import numpy as np


def unpack(vector):
    """The components of ``vector`` (shape ``(..., n)``) along its last axis: floats for
    a single vector, arrays of shape ``(...)`` for a batch. Vectors of Drake's
    AutoDiffXd or symbolic scalars (object arrays) keep their scalar type."""
    if type(vector) is not np.ndarray:
        vector = np.asarray(vector)
    if vector.dtype.char not in "dO":   # float64 and Drake's scalars pass as they are
        vector = vector.astype(float)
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


def arrays(*vectors) -> tuple[np.ndarray, ...]:
    """Several :class:`Vector3` as arrays of shape ``(..., 3)``, converted in one step (as
    views of one array)."""
    stacked = pack(*chain.from_iterable(vectors))
    if stacked.ndim == 1:
        return tuple(stacked.reshape(-1, 3))
    return tuple(np.moveaxis(stacked.reshape(stacked.shape[:-1] + (-1, 3)), -2, 0))


class Vector3(tuple):
    """A 3-vector ``(x0, x1, x2)`` as its components (see the module docstring), with
    the vector operations. A scalar factor is a float, or an array of shape ``(...)``
    for a batch (one factor per member)."""

    __slots__ = ()
    # An ndarray (a batch of scalars) times a Vector3 defers to Vector3.__rmul__.
    __array_ufunc__ = None

    @classmethod
    def of(cls, vector) -> "Vector3":
        """The components of an array-like of shape ``(..., 3)`` (a Vector3 is returned
        as it is)."""
        if isinstance(vector, Vector3):
            return vector
        return cls(unpack(vector))

    def array(self) -> np.ndarray:
        """The vector as an array of shape ``(..., 3)``."""
        return pack(*self)

    def __add__(self, other):
        a0, a1, a2 = self
        b0, b1, b2 = other
        return Vector3((a0 + b0, a1 + b1, a2 + b2))

    def __sub__(self, other):
        a0, a1, a2 = self
        b0, b1, b2 = other
        return Vector3((a0 - b0, a1 - b1, a2 - b2))

    def __neg__(self):
        a0, a1, a2 = self
        return Vector3((-a0, -a1, -a2))

    def __mul__(self, scale):
        a0, a1, a2 = self
        return Vector3((a0 * scale, a1 * scale, a2 * scale))

    __rmul__ = __mul__

    def __truediv__(self, scale):
        a0, a1, a2 = self
        return Vector3((a0 / scale, a1 / scale, a2 / scale))

    def __rmatmul__(self, matrix):
        """M x for a 3x3 matrix M given as its rows (nested tuples: floats, or arrays of
        shape ``(...)`` for a batch of matrices), or as an array."""
        (a, b, c), (d, e, f), (g, h, i) = matrix
        x0, x1, x2 = self
        return Vector3((a * x0 + b * x1 + c * x2, d * x0 + e * x1 + f * x2,
                        g * x0 + h * x1 + i * x2))

    def dot(self, other):
        """The inner product self^T other: a scalar (an array of shape ``(...)`` for a
        batch)."""
        a0, a1, a2 = self
        b0, b1, b2 = other
        return a0 * b0 + a1 * b1 + a2 * b2

    def norm(self):
        """||self||, without underflow or overflow of the squares (:func:`norm3`)."""
        return norm3(*self)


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


def arctan2(y, x):
    return math.atan2(y, x) if isinstance(y, float) and isinstance(x, float) \
        else np.arctan2(y, x)


def norm3(x0, x1, x2):
    """The Euclidean norm of (x0, x1, x2), without underflow or overflow of the squares
    (``hypot``): exact to rounding from 1e-300 to 1e300."""
    if isinstance(x0, float) and isinstance(x1, float) and isinstance(x2, float):
        return math.hypot(x0, x1, x2)
    return np.hypot(np.hypot(x0, x1), x2)


def power_or_zero(base, exponent: float):
    """``base ** exponent`` where ``base > 0`` and 0 elsewhere (never 0 * inf)."""
    if isinstance(base, float):
        return base**exponent if base > 0.0 else 0.0
    positive = base > 0.0
    return np.where(positive, np.where(positive, base, 1.0) ** exponent, 0.0)


def one_where_zero(x):
    """x, with 1 where x = 0: a divisor that leaves 0 / x at 0."""
    if isinstance(x, float):
        return x if x != 0.0 else 1.0
    return np.where(x != 0.0, x, 1.0)
