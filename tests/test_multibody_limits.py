"""The multibody plant within its ground, and its wheel-torque disturbance."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.math import RigidTransform

from fwmr_drake.app.cli import main
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import MultibodyRobotPlant
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.drake.diagrams import build_closed_loop, simulate

DISTURBANCE = (0.08, -0.05, 0.08, -0.05)   # [N m] at the four wheels


def test_a_run_whose_reference_leaves_the_ground_is_refused_up_front():
    """case3 --duration 100 once fell off a 40 m ground to z = -5142 m; the
    ground is larger now, and a run longer than it covers is refused before it runs."""
    config = case_config("case2", plant=MultibodyRobotPlant(), duration=1000.0)
    with pytest.raises(ValueError, match=r"duration 1000 s takes the robot off the "
                       r"multibody ground \(\|x - 0\| <= 250 m.*at most 8\d\d\.\d s"):
        build_closed_loop(config)


def test_the_cli_refuses_it_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["case3", "--duration", "1000", "--out", str(tmp_path / "o")])
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and error[0].startswith("run.py: error: --duration 1000 s")


def test_a_chassis_below_the_ground_stops_the_run():
    loop = build_closed_loop(case_config("case1", plant=MultibodyRobotPlant(),
                                         duration=1.0))
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    loop.set_initial_state(context)
    loop.plant.check(context)                      # on the ground: passes
    plant = loop.diagram.GetSubsystemByName("plant")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    chassis = plant.GetBodyByName("chassis")
    plant.SetFreeBodyPose(plant_context, chassis, RigidTransform([300.0, 0.0, -2.0]))
    with pytest.raises(DivergenceError, match=r"fell off the multibody ground at t = 0 s"):
        loop.plant.check(context)


def test_the_disturbance_torque_acts_at_the_wheels_as_on_the_planar_plant():
    """The same wheel torques tau_d push both plants off the reference the same way:
    the multibody robot's deviation from its undisturbed run is the planar one's within
    25% (before the integral-free law's steady offsets settle)."""
    deviations = {}
    for name, plant in (("planar", None), ("multibody", MultibodyRobotPlant())):
        extra = {} if plant is None else {"plant": plant}
        quiet = simulate(case_config("case1", duration=2.0, **extra))
        pushed = simulate(case_config("case1", duration=2.0,
                                      disturbance_torque=DISTURBANCE, **extra))
        deviations[name] = pushed.e[-1] - quiet.e[-1]
    planar, multibody = deviations["planar"], deviations["multibody"]
    assert np.linalg.norm(planar[:2]) > 1e-3
    assert np.linalg.norm(multibody[:2] - planar[:2]) < 0.25 * np.linalg.norm(planar[:2])
