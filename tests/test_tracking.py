"""Your own paths in closed loop: a circle, a figure-eight and a CSV path track on the
planar and multibody plants, from the API, the command line and a scenario file; and
the warning for a reference the motors cannot follow."""

import json
from pathlib import Path

import numpy as np
import pytest

from fwmr_drake.app.cli import main
from fwmr_drake.app.scenario import SCENARIO_FILE, load_scenario
from fwmr_drake.core.config import MultibodyRobotPlant, PlanarPlant, SimulationConfig
from fwmr_drake.core.feasibility import reference_demand
from fwmr_drake.core.model import DcMotorParameters, RobotParameters
from fwmr_drake.core.results import initial_state
from fwmr_drake.core.trajectories import (CircleReference, FigureEightReference,
                                          WaypointReference)
from fwmr_drake.drake.diagrams import simulate

ROOT = Path(__file__).resolve().parents[1]
WAYPOINTS = ROOT / "examples" / "waypoints.csv"
SHORT = 6.0    # [s] of simulated time per run
BAND = 1e-4    # max |e| over the last second that counts as tracking


def _tail_error(result, seconds: float = 1.0) -> float:
    return float(np.abs(result.e[result.t > result.t[-1] - seconds]).max())


@pytest.mark.parametrize("plant", [PlanarPlant(), MultibodyRobotPlant()],
                         ids=["planar", "multibody"])
@pytest.mark.parametrize("trajectory", [CircleReference(radius=1.0, speed=0.3),
                                        FigureEightReference(size=2.0, period=20.0)],
                         ids=["circle", "figure8"])
def test_a_path_tracks_into_its_band_from_an_offset_start(trajectory, plant):
    config = SimulationConfig(case="track", trajectory=trajectory, plant=plant,
                              initial_error=(0.1, -0.1, 0.1), initial_z2=(0.0, 0.0, 0.0),
                              duration=SHORT)
    result = simulate(config)
    assert np.abs(result.e[0]).max() == pytest.approx(0.1)
    assert _tail_error(result) < BAND


def test_the_cli_tracks_a_circle_and_leaves_its_scenario(tmp_path, capsys):
    out = tmp_path / "circle"
    assert main(["track", "--path", "circle", "--radius", "1.5", "--speed", "0.4",
                 "--duration", "5", "--initial-error", "0", "0.1", "0",
                 "--no-animation", "--out", str(out)]) == 0
    assert "warning" not in capsys.readouterr().err
    config = load_scenario(out / SCENARIO_FILE)
    assert config.trajectory == CircleReference(radius=1.5, speed=0.4)
    assert config.case == "track_circle" and config.duration == 5.0
    assert json.loads((out / "metrics.json").read_text())["final_abs_eta_error"][1] < BAND


def test_the_cli_tracks_a_csv_path_on_the_multibody_plant_from_rest(tmp_path):
    out = tmp_path / "csv"
    assert main(["track", "--path", str(WAYPOINTS), "--plant", "multibody", "--duration",
                 "4", "--no-animation", "--out", str(out)]) == 0
    config = load_scenario(out / SCENARIO_FILE)
    assert config.trajectory == WaypointReference.from_csv(WAYPOINTS)
    assert config.case == "track_waypoints" and config.plant == MultibodyRobotPlant()
    # By default the robot starts on the path and at rest.
    eta, nu = initial_state(config)
    np.testing.assert_allclose(nu, 0.0, atol=1e-15)
    np.testing.assert_allclose(eta, config.trajectory.evaluate(0.0)[0], atol=0.0)
    columns = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    assert np.abs(columns["e_1"][-50:]).max() < 1e-3   # still joining the path after 4 s


def test_a_scenario_file_tracks_the_csv_path_on_the_multibody_plant():
    config = load_scenario(ROOT / "examples" / "your_path.yaml").with_changes(
        plant=MultibodyRobotPlant(), duration=SHORT)
    assert _tail_error(simulate(config)) < 1e-3


@pytest.mark.parametrize("args, message", [
    (["--path", "figure8", "--radius", "2"], "--radius applies to --path circle, not figure8"),
    (["--path", "circle", "--lap-time", "9"], "--lap-time applies to --path figure8 or "
                                              "lissajous, not circle"),
    (["--path", str(WAYPOINTS), "--speed", "1"],
     f"--speed applies to --path circle, not the waypoints of {WAYPOINTS}"),
    (["--path", "figure8", "--lap-time", "-1"], "--lap-time must be finite and > 0"),
    (["--path", "lissajous", "--frequencies", "0", "2"], "--frequencies must be 2 whole"),
    (["--path", "circle", "--duration", "0"], "--duration must be finite and > 0"),
    (["--path", "circle", "--heading-angle", "inf"], "--heading-angle must be a finite"),
    (["--path", "spiral"], "waypoints: cannot read spiral"),
    (["--path", "circle", "--radius", "-1"], "--radius must be finite and > 0"),
    (["--path", "circle", "--heading", "file"], "heading must be one of tangent, fixed"),
    (["--path", "lissajous", "--frequencies", "2", "2", "--phase", "0"],
     "heading 'tangent' needs a moving path"),
])
def test_track_refuses_options_that_do_not_fit_the_path(args, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exited:
        main(["track", *args, "--out", str(tmp_path)])
    assert exited.value.code == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1


def test_a_circle_too_fast_for_the_motors_is_warned_with_its_peaks(tmp_path, capsys):
    assert main(["track", "--path", "circle", "--radius", "0.3", "--speed", "0.8",
                 "--duration", "0.5", "--no-animation", "--out", str(tmp_path)]) == 0
    warning = capsys.readouterr().err
    assert warning.startswith("warning: the reference asks more than the motors give")
    # At 0.8 m/s on a 0.3 m circle, the outer wheels turn at (v + L v / R) / r.
    assert "peak wheel speed 32.0 rad/s against a no-load speed of 14.0 rad/s" in warning


def test_the_demand_of_a_circle_is_its_kinematics_and_the_motor_equation():
    robot, motor = RobotParameters(), DcMotorParameters()
    circle = CircleReference(radius=0.5, speed=0.4)
    demand = reference_demand(circle, 3.0, robot, motor)
    lever = robot.half_wheelbase + robot.half_track
    expected_speed = (0.4 + lever * 0.4 / 0.5) / robot.wheel_radius
    assert demand.peak_wheel_speed == pytest.approx(expected_speed, rel=1e-12)
    np.testing.assert_allclose(
        demand.voltage, motor.armature_resistance * demand.wheel_torque
        / motor.wheel_torque_per_amp + motor.back_emf_per_wheel_speed * demand.wheel_speed)
    assert demand.warning() is None and demand.peak_voltage_ratio < 1.0
    weak = DcMotorParameters(supply_voltage=0.9 * demand.peak_voltage_ratio * 12.0)
    assert reference_demand(circle, 3.0, robot, weak).first_saturation_time == 0.0


def test_a_path_with_a_sudden_swerve_is_warned_from_the_swerve_on():
    # Straight at 0.2 m/s, but 0.6 m sideways and back within 2 s around t = 4 s.
    times = np.arange(9.0)
    swerve = WaypointReference(times=tuple(times), x=tuple(0.2 * times),
                               y=(0, 0, 0, 0, 0.6, 0, 0, 0, 0), heading="fixed")
    demand = reference_demand(swerve, 8.0)
    assert demand.warning() is not None
    assert 2.0 < demand.first_saturation_time < 4.0
    calm = reference_demand(swerve, 2.0)   # the first two seconds, before the swerve
    assert calm.warning() is None

