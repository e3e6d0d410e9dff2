"""No NaN or inf leaves any system: every vector input port of every LeafSystem, fed NaN,
inf or -inf in one entry, makes the system raise NonFiniteSignal wherever it uses the
port (its outputs, derivatives, discrete updates and publish events); where it does not
use the port, what it computes stays finite."""

import importlib
import math
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from fwmr_drake.core.model import RobotParameters
from fwmr_drake.core.trajectories import SCurveReference
from fwmr_drake.core.validation import NonFiniteSignal
from fwmr_drake.drake.multibody.adapter import MultibodyToPlanarAdapter
from fwmr_drake.drake.multibody.robot import add_multibody_robot
from fwmr_drake.drake.multibody.slip import WheelSlip
from fwmr_drake.drake.controllers.finite_time import FiniteTimeController
from fwmr_drake.drake.systems.gazebo import ForceBasedMoveBody, VelocityCommandConverter
from fwmr_drake.drake.systems.motor import DcMotorStage
from fwmr_drake.drake.systems.observer import DisturbanceObserver
from fwmr_drake.drake.systems.plant import MecanumPlant
from fwmr_drake.drake.systems.reference import ReferenceSource

PACKAGE = Path(__file__).resolve().parents[1] / "fwmr_drake"
BAD = (math.nan, math.inf, -math.inf)
MULTIBODY_STATE: list = []   # the multibody robot's default [q; v]


def _multibody_systems():
    """The multibody robot's own systems, made for a built robot, whose default state is
    their valid input."""
    builder = DiagramBuilder()
    robot = add_multibody_robot(builder, RobotParameters())
    MULTIBODY_STATE[:] = robot.plant.GetPositionsAndVelocities(
        robot.plant.CreateDefaultContext())
    return {"MultibodyToPlanarAdapter": MultibodyToPlanarAdapter(robot.plant,
                                                                 robot.model_instance)}


def _systems():
    systems = {
        "FiniteTimeController": FiniteTimeController(),
        "DcMotorStage ideal": DcMotorStage("ideal"),
        "DcMotorStage limited": DcMotorStage("limited"),
        "MecanumPlant": MecanumPlant(),
        "VelocityCommandConverter": VelocityCommandConverter(RobotParameters(), 0.01),
        "ForceBasedMoveBody": ForceBasedMoveBody(),
        "DisturbanceObserver": DisturbanceObserver(),
        "ReferenceSource": ReferenceSource(SCurveReference()),
    }
    systems.update(_multibody_systems())
    return systems


SYSTEMS = _systems()
PORTS = [(name, system.get_input_port(i).get_name())
         for name, system in SYSTEMS.items() for i in range(system.num_input_ports())]


def _valid_value(system, port):
    """A finite input that every system takes: zeros, or the robot's default state."""
    if isinstance(system, MultibodyToPlanarAdapter):
        return np.array(MULTIBODY_STATE)
    return np.zeros(port.size())


def _computations(system, context):
    """Everything the system computes from its inputs, each as a callable that returns
    the values it produced."""
    def output(i):
        return lambda: np.asarray(system.get_output_port(i).Eval(context), dtype=float)

    steps = [output(i) for i in range(system.num_output_ports())]
    if context.num_continuous_states():
        def derivatives():
            result = system.AllocateTimeDerivatives()
            system.CalcTimeDerivatives(context, result)
            return result.CopyToVector()
        steps.append(derivatives)
    def simulate():
        """Initialization, periodic and per-step events: a short simulation."""
        simulator = Simulator(system, context.Clone())
        simulator.AdvanceTo(0.02)
        final = simulator.get_context()
        return np.concatenate([
            final.get_continuous_state_vector().CopyToVector(),
            *(final.get_discrete_state(i).value()
              for i in range(final.num_discrete_state_groups()))])
    steps.append(simulate)
    return steps


@pytest.mark.parametrize("name, port_name", PORTS, ids=[f"{n}.{p}" for n, p in PORTS])
@pytest.mark.parametrize("bad", BAD, ids=["nan", "inf", "-inf"])
def test_a_non_finite_input_never_leaves_the_system(name, port_name, bad):
    system = SYSTEMS[name]
    context = system.CreateDefaultContext()
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        port.FixValue(context, _valid_value(system, port))
    for computation in _computations(system, context):    # all finite with valid inputs
        assert np.all(np.isfinite(computation()))
    port = system.GetInputPort(port_name)
    value = _valid_value(system, port)
    value[-1] = bad
    port.FixValue(context, value)
    refused = 0
    for computation in _computations(system, context):
        try:
            produced = computation()
        except NonFiniteSignal as error:
            assert name.split()[0] in str(error)
            refused += 1
        else:
            assert np.all(np.isfinite(produced)), f"{name} let {bad} through {port_name}"
    unused = name == "DcMotorStage ideal" and port_name == "wheel_speed"
    assert refused > 0 or unused, f"{name} ignored a non-finite {port_name}"


def test_the_sweep_covers_every_leaf_system_of_the_package():
    """Every LeafSystem class of fwmr_drake is in the sweep (WheelSlip takes abstract
    contact results, which hold no vector to make non-finite; its output is checked)."""
    from pydrake.systems.framework import LeafSystem

    modules = [importlib.import_module(f"fwmr_drake.drake.{folder}.{path.stem}")
               for folder in ("systems", "multibody")
               for path in sorted((PACKAGE / "drake" / folder).glob("*.py"))
               if path.stem != "__init__"]
    classes = {value for module in modules
               for value in vars(module).values()
               if isinstance(value, type) and issubclass(value, LeafSystem)
               and value.__module__ == module.__name__}
    swept = {type(system) for system in SYSTEMS.values()} | {WheelSlip}
    assert classes <= swept, classes - swept


@pytest.mark.parametrize("eta, nu", [((0.0, math.nan, 0.0), (0.0, 0.0, 0.0)),
                                     ((0.0, 0.0, 0.0), (math.inf, 0.0, 0.0))])
def test_set_state_refuses_non_finite_states(eta, nu):
    plant = MecanumPlant()
    with pytest.raises(ValueError, match="must be 3 finite numbers"):
        plant.set_state(plant.CreateDefaultContext(), eta, nu)
    body = ForceBasedMoveBody()
    with pytest.raises(ValueError, match="must be 3 finite numbers"):
        body.set_state(body.CreateDefaultContext(), eta, nu)
    builder = DiagramBuilder()
    robot = add_multibody_robot(builder, RobotParameters())
    with pytest.raises(ValueError, match="must be 3 finite numbers"):
        robot.set_state(robot.plant.CreateDefaultContext(), eta, nu)


def test_a_reference_that_goes_non_finite_is_refused():
    class Broken(SCurveReference):
        def evaluate(self, t):
            eta_d, eta_d_dot, eta_d_ddot = super().evaluate(t)
            return eta_d, eta_d_dot + math.inf, eta_d_ddot

    source = ReferenceSource(Broken())
    context = source.CreateDefaultContext()
    with pytest.raises(NonFiniteSignal, match="ReferenceSource"):
        source.GetOutputPort("eta_d").Eval(context)

