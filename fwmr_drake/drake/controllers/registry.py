"""The controller registry: each controller spec type and the function that builds its
Drake system, as :data:`fwmr_drake.drake.diagrams.PLANT_ADDERS` does for the plants.

A controller module registers itself at import (:func:`register`);
:mod:`fwmr_drake.drake.controllers` imports every built-in one.
"""

from __future__ import annotations

from typing import Callable

from pydrake.systems.framework import LeafSystem

from fwmr_drake.core.config import ControllerSpec, SimulationConfig

#: make(spec, config) -> the controller's LeafSystem, by spec type.
ControllerFactory = Callable[[ControllerSpec, SimulationConfig], LeafSystem]

#: The controllers a scenario file and ``--controller`` can name: spec class by name.
CONTROLLERS: dict[str, type[ControllerSpec]] = {}
#: Every controller spec type's factory (the named ones and the user's own wrappers).
CONTROLLER_FACTORIES: dict[type, ControllerFactory] = {}


def register(spec_type: type[ControllerSpec], make: ControllerFactory,
             named: bool = True) -> None:
    """Register ``spec_type`` and its factory; ``named`` puts it under its
    :attr:`~ControllerSpec.name` in :data:`CONTROLLERS` (a spec whose fields are plain
    data, so that scenario files and the command line can give it)."""
    if named:
        if spec_type.name in CONTROLLERS:
            raise ValueError(f"controller {spec_type.name!r} is registered twice")
        CONTROLLERS[spec_type.name] = spec_type
    CONTROLLER_FACTORIES[spec_type] = make


def make_controller(config: SimulationConfig) -> LeafSystem:
    """The controller system of ``config``'s controller spec."""
    spec = config.controller
    if type(spec) not in CONTROLLER_FACTORIES:
        raise ValueError(f"controller must be a registered controller spec, one of "
                         f"{', '.join(t.__name__ for t in CONTROLLER_FACTORIES)}, "
                         f"got {spec!r}")
    return CONTROLLER_FACTORIES[type(spec)](spec, config)


def controller_spec(name: str) -> ControllerSpec:
    """The spec of the controller called ``name``, with its default options."""
    if name not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {name!r}")
    return CONTROLLERS[name]()
