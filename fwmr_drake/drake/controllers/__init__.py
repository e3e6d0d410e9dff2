"""The controllers: the base of their systems (:mod:`.base`), the registry
(:mod:`.registry`) and one module per controller, each holding its spec, its system and
its registry entry. Importing this package registers every built-in controller."""

from fwmr_drake.drake.controllers import (  # noqa: F401  (register)
    finite_time, mpc, own, pid, super_twisting, tvlqr)
from fwmr_drake.drake.controllers.registry import (CONTROLLER_FACTORIES, CONTROLLERS,
                                                   controller_spec, make_controller,
                                                   register)

__all__ = ["CONTROLLERS", "CONTROLLER_FACTORIES", "controller_spec", "make_controller",
           "register"]
