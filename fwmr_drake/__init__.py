"""fwmr-drake: finite-time trajectory tracking of a four-wheeled mecanum robot, on Drake.

The public API for people who write their own diagrams::

    from fwmr_drake import (DcMotorStage, FiniteTimeController, MecanumPlant,
                            ReferenceSource, build_closed_loop, simulate)

The folders are the layers (core/, drake/, batch/, viz/, studies/, app/); each folder's
docstring says what it holds, and ``tests/test_layers.py`` checks that imports point down
only.

The names below resolve lazily, so ``import fwmr_drake`` loads no Drake until a Drake
name is used.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "CASES": "fwmr_drake.core.cases",
    "case_config": "fwmr_drake.core.cases",
    "ControllerSpec": "fwmr_drake.core.config",
    "FiniteTimeBackstepping": "fwmr_drake.core.config",
    "GazeboPlant": "fwmr_drake.core.config",
    "Hump": "fwmr_drake.core.config",
    "MultibodyRobotPlant": "fwmr_drake.core.config",
    "PlanarPlant": "fwmr_drake.core.config",
    "SimulationConfig": "fwmr_drake.core.config",
    "ControlGains": "fwmr_drake.core.control_law",
    "DcMotorParameters": "fwmr_drake.core.model",
    "MecanumDynamics": "fwmr_drake.core.model",
    "RobotParameters": "fwmr_drake.core.model",
    "reference_demand": "fwmr_drake.core.feasibility",
    "Result": "fwmr_drake.core.results",
    "CircleReference": "fwmr_drake.core.trajectories",
    "FigureEightReference": "fwmr_drake.core.trajectories",
    "LissajousReference": "fwmr_drake.core.trajectories",
    "PointReference": "fwmr_drake.core.trajectories",
    "SCurveReference": "fwmr_drake.core.trajectories",
    "StraightLineReference": "fwmr_drake.core.trajectories",
    "WaypointReference": "fwmr_drake.core.trajectories",
    "simulate_batch": "fwmr_drake.batch.simulator",
    "build_closed_loop": "fwmr_drake.drake.diagrams",
    "simulate": "fwmr_drake.drake.diagrams",
    "ControllerSystem": "fwmr_drake.drake.controllers.base",
    "FiniteTimeController": "fwmr_drake.drake.controllers.finite_time",
    "FunctionController": "fwmr_drake.drake.controllers.own",
    "SystemController": "fwmr_drake.drake.controllers.own",
    "DcMotorStage": "fwmr_drake.drake.systems.motor",
    "MecanumPlant": "fwmr_drake.drake.systems.plant",
    "ReferenceSource": "fwmr_drake.drake.systems.reference",
    "dump_scenario": "fwmr_drake.app.scenario",
    "load_scenario": "fwmr_drake.app.scenario",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    """Import the module that defines ``name`` on first use (PEP 562)."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'fwmr_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
