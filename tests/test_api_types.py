"""API types: every parameter dataclass coerces numbers to float, and refuses anything
else with a ValueError that names the field."""

import dataclasses

import numpy as np
import pytest

from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import FiniteTimeBackstepping, GazeboPlant, Hump, MultibodyRobotPlant
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.core.model import DcMotorParameters, MecanumDynamics, RobotParameters
from fwmr_drake.core.observer import ObserverOptions
from fwmr_drake.core.trajectories import (CircleReference, FigureEightReference,
                                          LissajousReference, SCurveReference)
from fwmr_drake.drake.systems.gazebo import GazeboParameters

# Each class with the name its error messages give each float field.
FLOAT_FIELDS = {
    RobotParameters: {f.name: f.name for f in dataclasses.fields(RobotParameters)},
    GazeboParameters: {name: name for name in (
        "velocity_gain_xy", "velocity_gain_yaw", "physics_step", "odometry_period",
        "max_velocity_xy", "max_yaw_rate")},
    DcMotorParameters: {f.name: f.name for f in dataclasses.fields(DcMotorParameters)},
    Hump: {"height": "hump_height", "length": "hump_length", "width": "hump_width",
           "x": "hump_x"},
    SCurveReference: {"speed": "speed", "amplitude": "amplitude", "period": "period",
                      "heading_angle": "heading_angle"},
    CircleReference: {"radius": "radius", "speed": "speed"},
    FigureEightReference: {"size": "size", "period": "period"},
    LissajousReference: {"phase": "phase", "period": "period"},
    ObserverOptions: {"gate_speed": "observer_gate"},
    MultibodyRobotPlant: {"time_step": "time_step"},
    ControlGains: {"alpha": "alpha"},
}
CASES = [(kind, field, label) for kind, fields in FLOAT_FIELDS.items()
         for field, label in fields.items()]


@pytest.mark.parametrize("kind, field, label", CASES,
                         ids=[f"{k.__name__}.{f}" for k, f, _ in CASES])
def test_float_fields_coerce_numbers(kind, field, label):
    default = getattr(kind(), field)
    for number in (np.float32(default), np.float64(default)):
        value = getattr(kind(**{field: number}), field)
        assert type(value) is float and value == pytest.approx(float(default), rel=1e-6)
    if float(default) == int(default):
        assert type(getattr(kind(**{field: int(default)}), field)) is float


@pytest.mark.parametrize("kind, field, label", CASES,
                         ids=[f"{k.__name__}.{f}" for k, f, _ in CASES])
@pytest.mark.parametrize("bad", ["4", b"4", None, [1.0], True, float("nan"), object()])
def test_float_fields_refuse_anything_else_naming_the_field(kind, field, label, bad):
    with pytest.raises(ValueError, match=label):
        kind(**{field: bad})


def test_robot_parameters_mass_string_is_refused():
    """The issue's example: RobotParameters(mass='4') kept the string."""
    with pytest.raises(ValueError, match="mass must be a finite number, got '4'"):
        RobotParameters(mass="4")


@pytest.mark.parametrize("field, bad", [
    ("case", 1), ("plant", None), ("motor", 3), ("trajectory", "scurve"),
    ("gains", "fast"), ("robot", {"mass": 4.0}), ("controller_robot", 4.0),
    ("initial_error", "abc"), ("duration", "10"), ("period", True),
    ("controller", "pid"), ("velocity_noise", "0.1"),
])
def test_simulation_config_refuses_wrong_types_naming_the_field(field, bad):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(case_config("case1"), **{field: bad})


@pytest.mark.parametrize("field, bad", [
    ("discretization", 1), ("implicit_step", "0.02"), ("prediction", None),
    ("observer", "kalman"), ("observer_options", {"gate_speed": 1.0}),
])
def test_the_finite_time_spec_refuses_wrong_types_naming_the_field(field, bad):
    with pytest.raises(ValueError, match=field):
        FiniteTimeBackstepping(**{field: bad})


def test_the_multibody_spec_refuses_a_hump_of_the_wrong_type():
    with pytest.raises(ValueError, match="hump must be a Hump or None"):
        MultibodyRobotPlant(hump=0.02)


@pytest.mark.parametrize("kind, field", [(GazeboParameters, "integrate_command"),
                                         (GazeboParameters, "clip_commands"),
                                         (GazeboPlant, "clipped"), (GazeboPlant, "rebased")])
def test_flags_must_be_booleans(kind, field):
    assert getattr(kind(**{field: np.bool_(True)}), field) is True
    with pytest.raises(ValueError, match=field):
        kind(**{field: "yes"})


def test_dynamics_needs_robot_parameters():
    with pytest.raises(ValueError, match="params must be a RobotParameters"):
        MecanumDynamics("nexus")
