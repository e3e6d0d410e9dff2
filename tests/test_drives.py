"""The drives' realism: a torque limit that scales the four wheel torques together, and a
battery whose internal resistance sags the motors' bus voltage, in the Drake diagram and
in the batch simulator alike."""

import numpy as np
import pytest

from fwmr_drake.app.cli import main
from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.model import DcMotorParameters, limit_wheel_torques
from fwmr_drake.drake.diagrams import simulate


def test_a_torque_limit_scales_the_four_wheels_together_in_both_drivers():
    limit = 0.2   # [N m], below Case 1's peak command
    config = case_config("case1", duration=2.0).with_changes(wheel_torque_limit=limit)
    drake, batch = simulate(config), simulate_batch([config])[0]
    for run in (drake, batch):
        applied, command = run.wheel_torque, run.wheel_torque_command
        assert np.abs(applied).max() <= limit * (1 + 1e-12)
        assert np.abs(command).max() > 1.5 * limit   # the limit acted
    # At a sample the held command is the one just computed: the applied torques are
    # it scaled by one factor (the direction of motion kept).
    scale = np.abs(drake.wheel_torque[1:]).max(axis=1) / np.abs(
        drake.wheel_torque_command[:-1]).max(axis=1)
    assert np.allclose(drake.wheel_torque[1:], scale[:, None] * drake.wheel_torque_command[:-1])
    assert np.allclose(drake.eta, batch.eta, atol=1e-9)
    with pytest.raises(ValueError, match="wheel_torque_limit must be finite and > 0"):
        config.with_changes(wheel_torque_limit=0.0)



def test_limit_wheel_torques_scales_only_what_exceeds_the_limit():
    torque = np.array([[0.1, -0.2, 0.05, 0.0], [1.0, -2.0, 0.5, 0.0]])
    limited = limit_wheel_torques(torque, 0.5)
    assert np.array_equal(limited[0], torque[0])
    assert np.allclose(limited[1], torque[1] / 4) and np.abs(limited[1]).max() == 0.5
    assert np.array_equal(limit_wheel_torques(np.zeros(4), 0.5), np.zeros(4))


def test_a_bad_torque_limit_is_one_line_and_exit_code_2(capsys):
    try:
        code = main(["case1", "--torque-limit", "-1"])
    except SystemExit as exit_:
        code = exit_.code
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "--torque-limit must be finite and > 0" in lines[0]


def test_a_battery_sags_the_bus_to_its_closed_form_at_stall():
    """Four drives saturated at stall draw 4 V_b^2 / R, so V_b = V_s / (1 + 4 R_b / R)."""
    motor = DcMotorParameters(battery_resistance=0.5)
    bus = motor.supply_voltage / (1 + 4 * 0.5 / motor.armature_resistance)
    torque = motor.delivered_torque(np.full(4, 5.0), np.zeros(4))
    assert np.allclose(torque, motor.wheel_torque_per_amp * bus / motor.armature_resistance,
                       rtol=1e-12)
    # The power balance holds wherever the drives saturate or not.
    command, speed = np.array([0.3, -2.0, 0.1, 5.0]), np.array([3.0, -5.0, 1.0, 10.0])
    back_emf = motor.back_emf_per_wheel_speed * speed
    bus = motor.bus_voltage(motor.required_voltage(command, speed), back_emf)[0]
    voltage = np.clip(motor.required_voltage(command, speed), -bus, bus)
    power = np.sum(voltage * (voltage - back_emf)) / motor.armature_resistance
    assert bus == pytest.approx(motor.supply_voltage - 0.5 * power / bus, rel=1e-12)
    stiff = DcMotorParameters()
    assert np.array_equal(DcMotorParameters(battery_resistance=0.0).delivered_torque(
        command, speed), stiff.delivered_torque(command, speed))
    assert np.all(np.abs(motor.delivered_torque(command, speed))
                  <= np.abs(stiff.delivered_torque(command, speed)))


def test_a_battery_slows_the_limited_robot_in_both_drivers():
    config = case_config("case1", duration=1.0, motor="limited")
    sagging = config.with_changes(battery_resistance=1.0)
    drake, batch = simulate(sagging), simulate_batch([sagging])[0]
    assert np.allclose(drake.eta, batch.eta, atol=1e-9)
    stiff = simulate(config)
    assert np.abs(drake.wheel_torque).max() < np.abs(stiff.wheel_torque).max()
    with pytest.raises(ValueError, match="battery_resistance needs motor 'limited'"):
        case_config("case1").with_changes(battery_resistance=1.0)
    with pytest.raises(ValueError, match=r"battery_resistance must lie in \[0, 7.1\] ohm"):
        config.with_changes(battery_resistance=10.0)
