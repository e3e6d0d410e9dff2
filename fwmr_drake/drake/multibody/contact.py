"""What differs between the Drake versions the project runs on, in one place.

The project supports Drake 1.51 (the last release for Python 3.10 and 3.11) and the
releases after it (Python 3.12 and newer, nanobind bindings from 1.58 on). Where the
code meets a difference, it asks this module:

- the discrete contact approximations: TAMSI was deprecated in 1.51 and removed in
  1.57, so which of the names in :data:`fwmr_drake.core.config.CONTACT_APPROXIMATIONS` a
  ``MultibodyPlantConfig`` accepts depends on the installed Drake
  (:func:`available_contact_approximations`, :func:`require_contact_approximation`);
- the installed version itself (:func:`drake_version`), since ``pydrake`` has no
  ``__version__``.

The default, the SAP solver's "lagged" approximation
(:data:`fwmr_drake.core.config.DEFAULT_CONTACT_APPROXIMATION`), runs on every version
without a deprecation warning.
"""

from __future__ import annotations

from functools import cache
from importlib import metadata

from pydrake.multibody.plant import DiscreteContactApproximation

from fwmr_drake.core.config import CONTACT_APPROXIMATIONS


@cache
def drake_version() -> str:
    """The installed Drake's version, for example ``"1.58.0"`` (from the ``drake``
    distribution's metadata; ``"unknown"`` for a Drake that pip did not install)."""
    try:
        return metadata.version("drake")
    except metadata.PackageNotFoundError:
        return "unknown"


@cache
def available_contact_approximations() -> tuple[str, ...]:
    """The names of ``CONTACT_APPROXIMATIONS`` that the installed Drake accepts.

    Read from the members of ``DiscreteContactApproximation`` (``kSap`` is ``"sap"``),
    which lists exactly the approximations the installed Drake implements.
    """
    members = {name[1:].lower() for name in dir(DiscreteContactApproximation)
               if name.startswith("k")}
    return tuple(name for name in CONTACT_APPROXIMATIONS if name in members)


def require_contact_approximation(name: str,
                                  parameter: str = "contact_approximation") -> str:
    """Return ``name`` if the installed Drake offers that contact approximation.

    Args:
        name: the approximation's name.
        parameter: the name of the parameter that holds it, for the message.

    Raises:
        ValueError: naming the parameter and the choices available here, for an
            unknown name and for one that this Drake no longer has.
    """
    available = available_contact_approximations()
    if name in available:
        return name
    reason = (f"not available in Drake {drake_version()}" if name in CONTACT_APPROXIMATIONS
              else "unknown")
    raise ValueError(f"{parameter} must be one of {', '.join(available)}; "
                     f"{name!r} is {reason}")
