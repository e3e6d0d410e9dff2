"""Input checks shared by the math, the systems and the CLI.

Every check raises ``ValueError`` with a message that names the parameter and the
allowed range; the CLI turns that message into a one-line error and exit code 2.
"""

from __future__ import annotations

import math
import os
import re
import stat

import numpy as np

#: [bytes] The largest input file (a scenario, a waypoint CSV) read: a scenario spelled
#: out in full is a few kB and 10 000 waypoints are under 300 kB, while reading and
#: parsing cost grows with the size (and a device such as /dev/zero never ends).
MAX_INPUT_BYTES = 1 << 20
#: [characters] How much of a bad value an error message quotes.
QUOTED_CHARACTERS = 80
#: [characters] The longest error line (a message that quotes several values).
MESSAGE_CHARACTERS = 400


def quoted(value) -> str:
    """``repr(value)``, cut to :data:`QUOTED_CHARACTERS` (an error line stays short
    whatever the input held)."""
    text = repr(value)
    if len(text) <= QUOTED_CHARACTERS:
        return text
    return f"{text[:QUOTED_CHARACTERS - 3]}... ({len(text)} characters)"


def message_line(text: str) -> str:
    """The first line of an error message, cut to :data:`MESSAGE_CHARACTERS`."""
    line = (text.splitlines() or [""])[0]
    return line if len(line) <= MESSAGE_CHARACTERS else line[:MESSAGE_CHARACTERS - 3] + "..."


def read_input_file(path) -> str:
    """The UTF-8 text (a byte-order mark dropped) of the regular file ``path``, of at
    most :data:`MAX_INPUT_BYTES`.

    It is opened without blocking (a FIFO would wait for a writer forever) and checked
    to be a regular file before it is read.

    Raises:
        ValueError: ``cannot read PATH: why``, in one line: it cannot be opened, is not
            a regular file, is too large, or is not UTF-8 text.
    """
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as error:
        raise ValueError(f"cannot read {path}: {error.strerror}") from None
    with os.fdopen(descriptor, "rb") as handle:
        if not stat.S_ISREG(os.fstat(descriptor).st_mode):
            raise ValueError(f"cannot read {path}: not a regular file")
        data = handle.read(MAX_INPUT_BYTES + 1)
    if len(data) > MAX_INPUT_BYTES:
        raise ValueError(f"cannot read {path}: larger than {MAX_INPUT_BYTES} bytes, the "
                         "limit of an input file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise ValueError(f"cannot read {path}: not UTF-8 text (byte {error.start})") from None


def require_finite(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite."""
    return _as_float(name, value)


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and > 0."""
    value = _as_float(name, value)
    if not value > 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {quoted(value)}")
    return value


def require_non_negative(name: str, value: float) -> float:
    """Return ``value`` as a float if it is finite and >= 0."""
    value = _as_float(name, value)
    if not value >= 0.0:
        raise ValueError(f"{name} must be finite and >= 0, got {quoted(value)}")
    return value


def require_alpha(alpha: float, name: str = "alpha") -> float:
    """The finite-time exponent must lie in (1/2, 1]; 1 is the asymptotic law."""
    value = _as_float(name, alpha)
    if not 0.5 < value <= 1.0:
        raise ValueError(f"{name} must lie in (0.5, 1], got {quoted(value)}")
    return value


def require_choice(name: str, value, choices) -> str:
    """Return ``value`` if it is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}, got {quoted(value)}")
    return value


PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}")


def require_plain_name(name: str, value: str) -> str:
    """Return ``value`` if it is a plain name, fit for a file or folder: up to 64
    letters, digits, ``_ . + -``, not starting with a dot or a dash (no ``/``, ``..``
    or empty name)."""
    if not (isinstance(value, str) and PLAIN_NAME.fullmatch(value)):
        raise ValueError(f"{name} must be a plain name (up to 64 letters, digits, "
                         f"'_', '.', '+', '-', starting with a letter or digit), "
                         f"got {quoted(value)}")
    return value


def require_vector(name: str, value, length: int) -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``length`` finite floats."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {length} finite numbers, got {quoted(value)}") from None
    if array.shape != (length,):
        raise ValueError(
            f"{name} must be {length} finite numbers, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be {length} finite numbers, got {quoted(value)}")
    return tuple(float(x) for x in array)


def require_spd(name: str, value) -> tuple[tuple[float, ...], ...]:
    """Return a symmetric positive definite 3x3 gain as nested tuples.

    A length-3 vector is read as the diagonal of the matrix.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a symmetric positive definite 3x3 matrix "
                         f"or 3 positive diagonal entries, got {quoted(value)}") from None
    if array.shape == (3,):
        array = np.diag(array)
    if array.shape != (3, 3) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a symmetric positive definite 3x3 matrix "
                         f"or 3 positive diagonal entries, got {quoted(value)}")
    if not np.allclose(array, array.T, rtol=0.0, atol=1e-12):
        raise ValueError(f"{name} must be symmetric, got {array.tolist()}")
    smallest = float(np.linalg.eigvalsh(array)[0])
    if not smallest > 0.0:
        raise ValueError(f"{name} must be positive definite (eigenvalues > 0); "
                         f"its smallest eigenvalue is {smallest:g}")
    return tuple(tuple(float(x) for x in row) for row in array)


def require_whole(name: str, value, low: int, high: int) -> int:
    """Return ``value`` as an int if it is a whole number in [low, high]."""
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ValueError(f"{name} must be a whole number in [{low}, {high}], got {quoted(value)}")
    try:
        whole = int(value)
        exact = whole == value
    except (TypeError, ValueError, OverflowError):
        exact = False
    if not exact or not low <= whole <= high:
        raise ValueError(f"{name} must be a whole number in [{low}, {high}], got {quoted(value)}")
    return whole


def require_instance(name: str, value, kind: type, allow_none: bool = False):
    """Return ``value`` if it is a ``kind`` (or ``None`` when ``allow_none``)."""
    if (value is None and allow_none) or isinstance(value, kind):
        return value
    raise ValueError(f"{name} must be a {kind.__name__}"
                     f"{' or None' if allow_none else ''}, got {quoted(value)}")


def set_checked(instance, check, *names: str) -> None:
    """Replace each named field of the frozen dataclass ``instance`` by
    ``check(name, value)``, which coerces it (to a float, say) or raises ValueError
    naming the field."""
    for name in names:
        object.__setattr__(instance, name, check(name, getattr(instance, name)))


def require_flag(name: str, value) -> bool:
    """Return ``value`` as a bool if it is one (numpy's included)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {quoted(value)}")
    return bool(value)


def _as_float(name: str, value) -> float:
    if isinstance(value, (str, bytes, bool, np.bool_)):   # float() would take "4", True
        raise ValueError(f"{name} must be a finite number, got {quoted(value)}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {quoted(value)}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {quoted(value)}")
    return value


class NonFiniteSignal(RuntimeError):
    """A non-finite value reached a system's input (or a law's output)."""


def require_finite_signal(system: str, port: str, value, time: float) -> None:
    """Raise :class:`NonFiniteSignal` (a ``RuntimeError``) if a signal entering
    ``system`` at ``port`` is not finite, so that no NaN or inf propagates out of a
    system. (A sum of the values is finite exactly when they all are, barring overflow,
    and is the cheapest test.)"""
    if not math.isfinite(sum(np.asarray(value, dtype=float).tolist())):
        raise NonFiniteSignal(f"{system}: non-finite {port} at t = {time}: "
                              f"{np.asarray(value).tolist()}")


def require_plain_numbers(name: str, value) -> None:
    """Raise ``ValueError`` unless ``value`` is a number, a bool, None, or a list of
    those (nested): what a JSON summary of metrics holds."""
    if isinstance(value, list):
        for item in value:
            require_plain_numbers(name, item)
    elif not (value is None or isinstance(value, (bool, int, float))):
        raise ValueError(f"{name} holds a {type(value).__name__}, not a number")
