"""The sensing stage: encoders, gyro, pose, delay and the velocity estimators, against
the true state of the closed loop; the sensing spec's checks; ideal sensing as today."""

from dataclasses import replace

import numpy as np
import pytest

from fwmr_drake.app.cli import main
from fwmr_drake.app.scenario import dump_scenario, parse_scenario
from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import FiniteTimeBackstepping
from fwmr_drake.core.model import MecanumDynamics, wheel_jacobian
from fwmr_drake.core.sensors import (SENSOR_PRESETS, SensorSpec, WheelFilter,
                                     cell_innovation, encoder_counts, gyro_errors)
from fwmr_drake.drake.diagrams import build_closed_loop, simulate
from fwmr_drake.studies.runs import simulate_many

NEXUS = SENSOR_PRESETS["nexus"]
ENCODERS = SensorSpec(encoder_cpr=768)
DURATION = 6.0   # [s] Case 1 settles its pose error into 1e-2 by then


def _run(sensors: SensorSpec, **changes):
    return simulate(case_config("case1", duration=DURATION).with_changes(
        sensors=sensors, **changes))


@pytest.fixture(scope="module")
def counted():
    return _run(ENCODERS)


def test_ideal_sensing_builds_no_sensing_stage():
    config = case_config("case1")
    assert config.sensors.is_ideal and config.sensors.name == "ideal"
    loop = build_closed_loop(config)
    names = {system.get_name() for system in loop.diagram.GetSystems()}
    assert loop.sensing is None and not names & {"sensors", "velocity_estimator"}


def test_the_encoders_count_whole_quanta_of_the_true_wheel_angle(counted):
    quantum = ENCODERS.count_quantum
    counts = counted.extra["measurement"][:, 6:]
    angle = counted.extra["wheel_angle"]
    assert np.array_equal(counts, np.floor(angle / quantum))
    assert np.all(counts == np.round(counts)) and np.ptp(counts) > 100
    # The wheel angles integrate the wheel speeds rho' = J+ nu: over a sample, their
    # mean speed is the trapezoid's of the speeds at its ends to O(h^2) (the wheels'
    # acceleration changes by a few rad/s^2 over one).
    speeds = MecanumDynamics(counted.config.robot).wheel_speeds(counted.nu)
    step = np.diff(angle, axis=0) / counted.config.period
    assert np.abs(step - 0.5 * (speeds[:-1] + speeds[1:])).max() < 0.05


def test_count_differences_are_the_mean_wheel_speed_within_one_quantum(counted):
    """(c_k - c_(k-1)) q / h differs from (phi_k - phi_(k-1)) / h by less than q / h."""
    h, quantum = counted.config.period, ENCODERS.count_quantum
    angle = counted.extra["wheel_angle"]
    nu_measured = counted.extra["measurement"][1:, 3:6]
    nu_mean = (wheel_jacobian(counted.config.robot) @ (np.diff(angle, axis=0) / h).T).T
    bound = np.abs(wheel_jacobian(counted.config.robot)).sum(axis=1) * quantum / h
    assert np.all(np.abs(nu_measured - nu_mean) < bound)
    assert np.abs(nu_measured - nu_mean).max() > 0.1 * bound.min()   # it does quantise


def test_the_kalman_filter_is_far_inside_the_count_quantum():
    """The filter's speed error stays below its steady-state standard deviation for a
    quantisation taken as white noise (the cell's innovation uses more than that), and
    far below the count difference's quantum q / h."""
    kalman = _run(replace(ENCODERS, estimator="kalman"))
    h, quantum = kalman.config.period, ENCODERS.count_quantum
    speeds = MecanumDynamics(kalman.config.robot).wheel_speeds(kalman.nu)
    estimated = MecanumDynamics(kalman.config.robot).wheel_speeds(
        kalman.extra["measured_state"][:, 3:])
    sigma = np.sqrt(WheelFilter(h, quantum).covariance[1, 1])
    error = np.abs(estimated - speeds)
    settled = error[len(error) // 2:]   # after the wheels' large accelerations
    assert sigma < 0.2 * quantum / h
    assert np.sqrt(np.mean(error[int(1.0 / h):] ** 2)) < sigma
    assert settled.max() < 3 * sigma


def test_the_disturbance_filter_estimates_a_constant_disturbance():
    dynamics = MecanumDynamics()
    disturbance = np.array([0.1, -0.05, 0.2])   # a body acceleration [m/s^2, rad/s^2]
    run = _run(replace(ENCODERS, estimator="kalman-disturbance"),
               disturbance_torque=tuple(dynamics.wheel_torques(disturbance)))
    tail = slice(int(0.5 * len(run.t)), None)
    assert np.allclose(run.extra["d_hat"][tail].mean(axis=0), disturbance, atol=0.02)
    plain = _run(ENCODERS, disturbance_torque=tuple(dynamics.wheel_torques(disturbance)))
    assert np.abs(run.e[tail]).max() < 0.5 * np.abs(plain.e[tail]).max()


@pytest.mark.parametrize("samples", [1, 3])
def test_the_delay_gives_the_measurement_of_k_samples_before(samples):
    run = _run(replace(ENCODERS, delay_samples=samples))
    measured, read = run.extra["measurement"][:, :6], run.extra["measured_state"]
    assert np.array_equal(read[samples:], measured[:-samples])
    assert np.array_equal(read[:samples], np.tile(measured[0], (samples, 1)))


def test_the_gyro_adds_its_seeded_errors_to_the_yaw_rate():
    gyro = SensorSpec(gyro_noise=1e-3, gyro_bias=0.01, gyro_bias_walk=1e-3)
    run = _run(gyro, noise_seed=3)
    h = run.config.period
    # The gyro reads the heading's mean rate over the last sample, plus its errors.
    errors = run.extra["measurement"][1:, 5] - np.diff(run.eta[:, 2]) / h
    assert np.allclose(errors, gyro_errors(gyro, h, len(run.t), 3)[1:], atol=1e-9)
    assert np.array_equal(run.extra["measurement"][:, 3:5], run.nu[:, :2])
    white = gyro_errors(replace(gyro, gyro_bias_walk=0.0), h, 100_000, 0) - 0.01
    assert abs(np.std(white) / (1e-3 / np.sqrt(h)) - 1.0) < 0.02


def test_odometry_dead_reckons_from_the_true_start_and_drifts_with_the_gyro_bias():
    run = _run(replace(NEXUS, pose="odometry", delay_samples=0))
    pose = run.extra["measurement"][:, :3]
    assert np.array_equal(pose[0], run.eta[0])
    heading_drift = pose[-1, 2] - run.eta[-1, 2]
    # The gyro's bias integrates into the heading; its white noise and the loop's
    # heading error add at most a few percent over the run.
    assert heading_drift == pytest.approx(NEXUS.gyro_bias * run.t[-1], rel=0.1)


def test_a_cell_innovation_is_zero_inside_the_cell_and_the_distance_outside():
    quantum = 0.1
    assert np.allclose(cell_innovation([0.25, 0.31, 0.19], [2, 2, 2], quantum),
                       [0.0, -0.01, 0.01])
    assert np.array_equal(encoder_counts([0.0, 0.0999, 0.1, -0.0001], quantum),
                          [0.0, 0.0, 1.0, -1.0])


def test_non_ideal_sensing_runs_in_the_diagram_and_the_batch_refuses_it():
    config = case_config("case1", duration=0.5).with_changes(sensors=NEXUS)
    with pytest.raises(ValueError, match="ideal sensors only, got sensors 'nexus'"):
        simulate_batch([config])
    results = simulate_many([config] * 2 + [case_config("case1", duration=0.5)] * 8)
    assert all("measurement" in result.extra for result in results[:2])
    assert all("measurement" not in result.extra for result in results[2:])


def test_a_scenario_with_sensors_loads_back():
    config = case_config("case1").with_changes(
        sensors=replace(NEXUS, estimator="kalman", pose="odometry"), noise_seed=4)
    assert parse_scenario(dump_scenario(config)) == config


@pytest.mark.parametrize("make, message", [
    (lambda: SensorSpec(encoder_cpr=0), "encoder_cpr must be a whole number in [1, "),
    (lambda: SensorSpec(encoder_cpr=-5), "encoder_cpr must be"),
    (lambda: SensorSpec(encoder_cpr=768, encoder_decoding=3), "encoder_decoding must"),
    (lambda: SensorSpec(gyro_noise=-1.0), "gyro_noise must be finite and >= 0"),
    (lambda: SensorSpec(gyro_bias=float("nan")), "gyro_bias must be a finite number"),
    (lambda: SensorSpec(delay_samples=101), "delay_samples must be a whole number in "
                                            "[0, 100]"),
    (lambda: SensorSpec(estimator="kalman"), "estimator 'kalman' needs encoders"),
    (lambda: SensorSpec(pose="odometry"), "pose 'odometry' needs encoders"),
    (lambda: case_config("case1", period=0.0).with_changes(sensors=NEXUS),
     "need a sampled controller"),
    (lambda: case_config("case1").with_changes(sensors=NEXUS, velocity_noise=1e-3),
     "velocity_noise applies to ideal sensors only"),
    (lambda: case_config("case1").with_changes(
        sensors=replace(NEXUS, estimator="kalman-disturbance"),
        controller=FiniteTimeBackstepping(observer="dob")),
     "replaces observer 'dob'"),
])
def test_bad_sensing_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("(", r"\(")):
        make()


@pytest.mark.parametrize("arguments, fragment", [
    (["--encoder-cpr", "0"], "--encoder-cpr must be a whole number in [1, 1000000]"),
    (["--gyro-noise", "-1"], "--gyro-noise must be finite and >= 0"),
    (["--delay-samples", "101"], "--delay-samples must be a whole number in [0, 100]"),
    (["--estimator", "kalman"], "--estimator 'kalman' needs encoders"),
    (["--sensors", "nexus", "--plant", "multibody", "--period", "0.011"],
     "--plant-step must divide the controller period 0.011 s"),
])
def test_bad_sensing_options_are_one_line_and_exit_code_2(arguments, fragment, capsys):
    try:
        code = main(["case1", *arguments])
    except SystemExit as exit_:
        code = exit_.code
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and fragment in lines[0], lines



@pytest.mark.slow
def test_a_run_with_sensors_writes_their_columns_and_its_scenario_reproduces_it(tmp_path):
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["case1", "--sensors", "nexus", "--estimator", "kalman", "--pose",
                 "odometry", "--delay-samples", "2", "--duration", "1", "--no-animation",
                 "--out", str(first)]) == 0
    header = (first / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert {"e_1", "z2_3", "tau_bar_1", "measured_state_6", "measurement_10",
            "wheel_angle_4"} <= set(header)
    config = parse_scenario((first / "scenario.yaml").read_text())
    assert config.sensors == replace(NEXUS, estimator="kalman", pose="odometry",
                                     delay_samples=2)
    assert main(["run", str(first / "scenario.yaml"), "--no-animation",
                 "--out", str(again)]) == 0
    assert (again / "timeseries.csv").read_text() == (first / "timeseries.csv").read_text()
