"""The configuration as data: plant specs, their options and the checks on a run."""

import pytest

from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import (PLANTS, GazeboPlant, Hump, MultibodyRobotPlant,
                                    PlanarPlant, plant_spec)
from fwmr_drake.core.model import RobotParameters


def test_the_command_line_names_map_onto_specs_and_back():
    assert PLANTS == {"planar": PlanarPlant(), "multibody": MultibodyRobotPlant(),
                      "gazebo": GazeboPlant(), "gazebo-clipped": GazeboPlant(clipped=True),
                      "gazebo-rebased": GazeboPlant(rebased=True)}
    assert all(spec.name == name for name, spec in PLANTS.items())
    assert GazeboPlant(clipped=True, rebased=True).name == "gazebo-clipped-rebased"
    with pytest.raises(ValueError, match="plant must be one of planar, multibody"):
        plant_spec("lego")


def test_the_multibody_spec_holds_its_options_with_todays_defaults():
    spec = MultibodyRobotPlant()
    assert (spec.hump, spec.contact_approximation, spec.time_step) == (None, "lagged", 2.5e-3)
    assert (spec.wheels, spec.name) == ("carrier", "multibody")
    assert MultibodyRobotPlant(wheels="rollers", rollers=24).name == "multibody-rollers24"
    assert CASES["case3"].plant == MultibodyRobotPlant(hump=Hump(0.025, 0.30, 1.5))


@pytest.mark.parametrize("kwargs, message", [
    ({"time_step": 0.0}, "time_step must be finite and > 0"),
    ({"time_step": float("nan")}, "time_step must be a finite number"),
    ({"contact_approximation": "pgs"},
     "contact_approximation must be one of sap, similar, lagged, tamsi"),
    ({"wheels": "omni"}, "wheels must be one of carrier, rollers"),
    ({"wheels": "rollers", "rollers": 2}, r"rollers must be an integer in \[3, 30\]"),
    ({"wheels": "rollers", "rollers": 12.5}, r"rollers must be an integer in \[3, 30\]"),
])
def test_the_multibody_spec_rejects_bad_options(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MultibodyRobotPlant(**kwargs)


def test_a_run_checks_its_plant_against_the_rest_of_the_config():
    with pytest.raises(ValueError, match=r"hump_height must lie in \(0, 0.02\)"):
        case_config("case3", robot=RobotParameters(wheel_radius=0.02))
    with pytest.raises(ValueError, match="needs a sampled controller"):
        case_config("case1", plant=GazeboPlant(), period=0.0)
    with pytest.raises(ValueError, match="has no wheel-torque disturbance input"):
        case_config("case1", plant=GazeboPlant(), disturbance_torque=(0.1, 0.0, 0.0, 0.0))
    for spec in (PlanarPlant(), MultibodyRobotPlant()):   # both take tau_d at the wheels
        assert case_config("case1", plant=spec,
                           disturbance_torque=(0.1, 0, 0, 0)).plant == spec


def test_a_plant_is_a_spec_not_a_name():
    with pytest.raises(ValueError, match="plant must be a plant spec"):
        case_config("case1", plant="gazebo")
