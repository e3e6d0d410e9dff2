"""The package's layers are its folders: imports point down only, and the core runs
without Drake.

core/     pure numpy, no pydrake: the math, the configuration, the metrics, Result
drake/    the Drake LeafSystems, the MultibodyPlant robot and the wiring (diagrams)
batch/    the numpy batch simulator
viz/      figures, tables and Meshcat drawing
studies/  one module per study, and their registry
app/      the command line, the report, outputs, scenario files, cache and execution
"""

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core.cases import case_config

PACKAGE = Path(__file__).resolve().parents[1] / "fwmr_drake"
LAYERS = ("core", "drake", "batch", "viz", "studies", "app")
TOP_LEVEL = {"__main__": "app"}   # besides the lazy facade, __init__.py
# What each layer may import from the package: its own layer and those below it. The
# two drivers (the Drake diagram and the batch) do not import each other.
MAY_IMPORT = {
    "core": {"core"},
    "drake": {"core", "drake"},
    "batch": {"core", "batch"},
    "viz": {"core", "drake", "viz"},
    "studies": {"core", "drake", "batch", "viz", "studies"},
    "app": set(LAYERS),
}
CORE_EXTERNAL = {"numpy", "scipy"}   # the core's only imports beyond the standard library


def _layer_of(unit: str) -> str:
    """The layer of a folder or top-level module of the package."""
    if unit in LAYERS:
        return unit
    if unit in TOP_LEVEL:
        return TOP_LEVEL[unit]
    raise AssertionError(f"fwmr_drake.{unit} is in no layer: put it in one of the "
                         f"layer folders {', '.join(LAYERS)}")


def _imports(path: Path):
    """Every module ``path`` imports, anywhere in it (also inside functions and
    TYPE_CHECKING blocks)."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import"
            if node.module == "fwmr_drake":
                yield from (f"fwmr_drake.{alias.name}" for alias in node.names)
            else:
                yield node.module


def _edges():
    """(importing file, its layer, imported module) for every module of the package
    but the lazy facade ``fwmr_drake/__init__.py``."""
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE)
        if relative == Path("__init__.py"):
            continue
        layer = _layer_of(relative.parts[0].removesuffix(".py"))
        for module in _imports(path):
            yield relative, layer, module


def _violations(edges):
    found = []
    for relative, layer, module in edges:
        parts = module.split(".")
        if parts[0] == "fwmr_drake":
            target = _layer_of(parts[1]) if len(parts) > 1 else "app"
            if target not in MAY_IMPORT[layer]:
                found.append(f"{relative} ({layer}) imports {module} ({target})")
        elif layer == "core" and parts[0] not in sys.stdlib_module_names | CORE_EXTERNAL:
            found.append(f"{relative} (core) imports {module}")
    return found


def test_imports_point_down_only_and_the_core_imports_no_drake():
    edges = list(_edges())
    assert len(edges) > 100
    assert _violations(edges) == []


def test_the_check_catches_an_upward_a_sideways_and_a_drake_edge():
    bad = [(Path("core/model.py"), "core", "fwmr_drake.drake.diagrams"),
           (Path("batch/simulator.py"), "batch", "fwmr_drake.drake.diagrams"),
           (Path("drake/systems/plant.py"), "drake", "fwmr_drake.studies.base"),
           (Path("viz/plots.py"), "viz", "fwmr_drake.app.files"),
           (Path("core/config.py"), "core", "pydrake.systems.framework")]
    assert len(_violations(bad)) == len(bad)


def test_the_facade_imports_nothing_eagerly():
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    imported = {alias.name for node in tree.body if isinstance(node, ast.Import)
                for alias in node.names}
    imported |= {node.module for node in tree.body if isinstance(node, ast.ImportFrom)}
    assert imported <= {"importlib", "__future__"}


# Every name ``from fwmr_drake import X`` gave before the package was split into layer
# folders; each must still resolve, whichever folder now defines it.
NAMES_BEFORE_THE_LAYERS = (
    "CASES", "case_config", "GazeboPlant", "Hump", "MultibodyRobotPlant", "PlanarPlant",
    "SimulationConfig", "ControlGains", "DcMotorParameters", "MecanumDynamics",
    "RobotParameters", "reference_demand", "Result", "CircleReference",
    "FigureEightReference", "LissajousReference", "PointReference", "SCurveReference",
    "StraightLineReference", "WaypointReference", "simulate_batch", "build_closed_loop",
    "simulate", "FiniteTimeController", "DcMotorStage", "MecanumPlant", "ReferenceSource",
    "dump_scenario", "load_scenario")


def test_every_name_the_facade_exported_before_the_layers_still_imports():
    import fwmr_drake
    assert set(NAMES_BEFORE_THE_LAYERS) <= set(fwmr_drake.__all__)
    for name in NAMES_BEFORE_THE_LAYERS:
        assert getattr(fwmr_drake, name) is not None, name   # resolves, else AttributeError


BLOCK_DRAKE = """
import sys
class BlockDrake:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "pydrake":
            raise ImportError("pydrake is blocked for this test")
sys.meta_path.insert(0, BlockDrake())
"""

WITHOUT_DRAKE = BLOCK_DRAKE + """
import json
import fwmr_drake
from fwmr_drake.batch import simulator
from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core import (cases, components, config, control_law, hump_metrics, metrics,
                             model, results, trajectories, validation)
result, = simulate_batch([fwmr_drake.case_config("case1").with_changes(duration=2.0)])
try:
    fwmr_drake.MecanumPlant
    drake_name = "resolved"
except ImportError:
    drake_name = "ImportError"
print(json.dumps({"e": result.e[-1].tolist(), "bound_T": result.metrics.bound_T,
                  "pydrake": sorted(m for m in sys.modules if m.startswith("pydrake")),
                  "drake_name": drake_name}))
"""


def _run(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=PACKAGE.parent)
    return json.loads(out.stdout.splitlines()[-1])


def test_the_core_and_the_batch_simulator_run_with_pydrake_unimportable():
    report = _run(WITHOUT_DRAKE)
    (expected,) = simulate_batch([case_config("case1").with_changes(duration=2.0)])
    assert report["pydrake"] == [] and report["drake_name"] == "ImportError"
    assert report["bound_T"] == expected.metrics.bound_T
    np.testing.assert_array_equal(report["e"], expected.e[-1])


def test_import_fwmr_drake_loads_no_drake_until_a_drake_name_is_used():
    report = _run("""
import json, sys
import fwmr_drake
before = any(m.startswith("pydrake") for m in sys.modules)
fwmr_drake.MecanumPlant
print(json.dumps({"before": before,
                  "after": any(m.startswith("pydrake") for m in sys.modules)}))
""")
    assert report == {"before": False, "after": True}
