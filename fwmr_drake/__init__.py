"""fwmr-drake: finite-time trajectory tracking of a four-wheeled mecanum robot, on Drake.

The public API for people who write their own diagrams::

    from fwmr_drake import (MecanumPlant, DcMotorStage, FiniteTimeController,
                            ReferenceSource, build_closed_loop, simulate)

The package has three layers, with imports pointing down only (``tests/test_layers.py``
checks it):

* core, pure numpy and no Drake: ``components``, ``validation``, ``model``,
  ``control_law``, ``law_reference``, ``trajectories``, ``observer``, ``feasibility``,
  ``config`` (plant specs, the hump, ``SimulationConfig``), ``cases``, ``metrics``,
  ``hump_metrics`` and ``results``;
* drivers: the Drake diagram (``systems/``, ``multibody/`` and the wiring,
  ``diagrams``) and the numpy batch simulator (``batch``), which both return a
  ``results.Result``;
* application: ``execution``, ``cache``, ``files``, ``studies``, ``outputs``,
  ``report``, ``scenario``, ``progress``, ``viz/``, ``animation`` and ``cli``.

The names below resolve lazily, so ``import fwmr_drake`` loads no Drake until a Drake
name is used.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "CASES": "fwmr_drake.cases",
    "case_config": "fwmr_drake.cases",
    "GazeboPlant": "fwmr_drake.config",
    "Hump": "fwmr_drake.config",
    "MultibodyRobotPlant": "fwmr_drake.config",
    "PlanarPlant": "fwmr_drake.config",
    "SimulationConfig": "fwmr_drake.config",
    "ControlGains": "fwmr_drake.control_law",
    "DcMotorParameters": "fwmr_drake.model",
    "MecanumDynamics": "fwmr_drake.model",
    "RobotParameters": "fwmr_drake.model",
    "reference_demand": "fwmr_drake.feasibility",
    "Result": "fwmr_drake.results",
    "CircleReference": "fwmr_drake.trajectories",
    "FigureEightReference": "fwmr_drake.trajectories",
    "LissajousReference": "fwmr_drake.trajectories",
    "PointReference": "fwmr_drake.trajectories",
    "SCurveReference": "fwmr_drake.trajectories",
    "StraightLineReference": "fwmr_drake.trajectories",
    "WaypointReference": "fwmr_drake.trajectories",
    "simulate_batch": "fwmr_drake.batch",
    "build_closed_loop": "fwmr_drake.diagrams",
    "simulate": "fwmr_drake.diagrams",
    "FiniteTimeController": "fwmr_drake.systems.controller",
    "DcMotorStage": "fwmr_drake.systems.motor",
    "MecanumPlant": "fwmr_drake.systems.plant",
    "ReferenceSource": "fwmr_drake.systems.reference",
    "dump_scenario": "fwmr_drake.scenario",
    "load_scenario": "fwmr_drake.scenario",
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
