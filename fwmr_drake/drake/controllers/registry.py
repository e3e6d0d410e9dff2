"""The controller registry: each controller spec type and the function that builds its
Drake system, as :data:`fwmr_drake.drake.diagrams.PLANT_ADDERS` does for the plants.

A controller module registers itself at import (:func:`register`);
:mod:`fwmr_drake.drake.controllers` imports every built-in one.
"""

from __future__ import annotations

from typing import Callable

from pydrake.systems.framework import LeafSystem

from fwmr_drake.core.config import ControllerSpec, SimulationConfig
from fwmr_drake.core.model import NUM_WHEELS
from fwmr_drake.drake.controllers.base import COMMAND_PORT, REFERENCE_PORTS, STATE_SIZE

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
    """The controller system of ``config``'s controller spec, its ports checked.

    Raises:
        ValueError: for a spec type without a factory, or a system without the
            controller ports (:mod:`fwmr_drake.drake.controllers.base`) at their sizes.
    """
    spec = config.controller
    if type(spec) not in CONTROLLER_FACTORIES:
        raise ValueError(f"controller must be a registered controller spec, one of "
                         f"{', '.join(t.__name__ for t in CONTROLLER_FACTORIES)}, "
                         f"got {spec!r}")
    system = CONTROLLER_FACTORIES[type(spec)](spec, config)
    ports = [(system.HasInputPort, system.GetInputPort, name, size)
             for name, size in (("state", STATE_SIZE),
                                *((name, 3) for name in REFERENCE_PORTS))]
    ports.append((system.HasOutputPort, system.GetOutputPort, COMMAND_PORT, NUM_WHEELS))
    for has, get, name, size in ports:
        if not has(name) or get(name).size() != size:
            raise ValueError(f"controller {spec.name!r}: its system "
                             f"{type(system).__name__} needs a port {name!r} of size "
                             f"{size} (the controller ports are state (6), eta_d, "
                             f"eta_d_dot, eta_d_ddot (3 each) in and {COMMAND_PORT} (4) "
                             "out)")
    return system


def controller_spec(name: str) -> ControllerSpec:
    """The spec of the controller called ``name``, with its default options."""
    if name not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {name!r}")
    return CONTROLLERS[name]()
