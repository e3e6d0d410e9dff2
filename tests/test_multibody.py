"""The multibody robot against the planar model: kinematics, dynamics, bad input.

(a) open loop on flat ground, wheel-speed patterns give nu = J rho' within 2%;
(b) closed loop, Cases 1 and 2 track on the MultibodyPlant as on the planar plant where
    the wheels keep their grip; Case 1 with alpha = 1 slips and leaves the planar path;
(c) a run turning while translating follows the planar model with its rotating-frame
    term, and not the model without it;
(d) the explicit-roller wheel falls short of J rho' by its geometric limit, no more;
(e) the wheel-slip monitor reads zero on rolling wheels and the slip of spinning ones.
(a) to (c) run at the plant's default step.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import (CONTACT_APPROXIMATIONS, DEFAULT_CONTACT_APPROXIMATION,
                                    DEFAULT_PLANT_STEP, Hump, MultibodyRobotPlant,
                                    PlanarPlant)
from fwmr_drake.core.metrics import SLIP_SPEED_THRESHOLD, wheel_slip_speed
from fwmr_drake.core.model import (MecanumDynamics, RobotParameters, wheel_jacobian,
                                   wheel_jacobian_pinv)
from fwmr_drake.drake.diagrams import (SimulationFailed, build_closed_loop, run_closed_loop,
                                       simulate)
from fwmr_drake.drake.multibody import (add_multibody_robot, add_wheel_speed_servo,
                                        advance_with_roller_reset,
                                        available_contact_approximations)
from fwmr_drake.drake.multibody.contact import drake_version
from fwmr_drake.drake.multibody.explicit_rollers import (add_explicit_roller_robot,
                                                         sideways_speed_deficit)
from fwmr_drake.drake.multibody.roller_reset import MAX_RESET_INTERVAL, MAX_ROLLER_ANGLE
from fwmr_drake.drake.multibody.slip import add_wheel_slip

PARAMS = RobotParameters()
SERVO_GAIN = 0.05   # N m s/rad; wheel inertia / gain = 10 ms, several plant steps


def _build(torque_source, contact_approximation=DEFAULT_CONTACT_APPROXIMATION,
           servo_speeds=None, hump=None,
           initial_pose=(0.0, 0.0, 0.0), add_robot=add_multibody_robot,
           time_step=DEFAULT_PLANT_STEP):
    """Robot driven by constant torques, or by a wheel-speed servo toward ``servo_speeds``."""
    builder = DiagramBuilder()
    robot = add_robot(builder, PARAMS, hump=hump, contact_approximation=contact_approximation,
                      time_step=time_step)
    if servo_speeds is None:
        source = builder.AddSystem(ConstantVectorSource(np.asarray(torque_source)))
        builder.Connect(source.get_output_port(), robot.wheel_torque_input_port())
    else:
        add_wheel_speed_servo(builder, robot, servo_speeds, SERVO_GAIN)
    state_log = LogVectorOutput(robot.state_output_port(), builder, 0.01)
    speed_log = LogVectorOutput(robot.wheel_speed_output_port(), builder, 0.01)
    position_log = LogVectorOutput(robot.chassis_position_output_port(), builder, 0.01)
    slip_log = LogVectorOutput(add_wheel_slip(builder, robot), builder, 0.01)
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    robot.set_state(robot.plant.GetMyMutableContextFromRoot(context), initial_pose,
                    [0, 0, 0])
    simulator.Initialize()
    return simulator, robot, state_log, speed_log, position_log, slip_log


def _run(duration, **kwargs):
    """Times, planar states, wheel speeds and slip velocities of a run."""
    simulator, robot, state_log, speed_log, _, slip_log = _build(**kwargs)
    advance_with_roller_reset(simulator, robot, duration)
    context = simulator.get_context()
    return (state_log.FindLog(context).sample_times(), state_log.FindLog(context).data().T,
            speed_log.FindLog(context).data().T, slip_log.FindLog(context).data().T)


MOTIONS = {"body_x": [0.3, 0.0, 0.0], "body_y": [0.0, 0.3, 0.0], "rotation": [0.0, 0.0, 1.0]}


@pytest.mark.parametrize("contact_approximation", available_contact_approximations())
@pytest.mark.parametrize("motion", MOTIONS)
def test_open_loop_body_velocity_follows_wheel_speeds(motion, contact_approximation):
    """(a) After the servo settles, nu is J rho' within 2%, with no cross-motion."""
    nu_target = np.array(MOTIONS[motion])
    _, state, speed, slip = _run(3.0, torque_source=None, servo_speeds=wheel_jacobian_pinv(PARAMS)
                           @ nu_target, contact_approximation=contact_approximation)
    steady = slice(len(state) // 2, None)
    nu = state[steady, 3:].mean(axis=0)
    kinematic = (wheel_jacobian(PARAMS) @ speed[steady].T).T.mean(axis=0)
    main = np.argmax(np.abs(nu_target))
    assert abs(kinematic[main]) > 0.9 * abs(nu_target[main])   # the servo really drives it
    # Scale rotation by the lever arm, so that all three components are speeds [m/s].
    scale = np.array([1.0, 1.0, PARAMS.lever_arm])
    error = np.linalg.norm((nu - kinematic) * scale) / np.linalg.norm(kinematic * scale)
    assert error < 0.02
    assert np.max(wheel_slip_speed(slip[steady])) < 1e-3          # (e) the wheels roll


ROLLERS = 12


@pytest.mark.parametrize("motion", MOTIONS)
def test_explicit_roller_wheels_fall_short_by_their_geometric_limit(motion):
    """(d) 12 rollers shaped to the rolling cylinder: sideways, nu falls short of J rho' by
    1 - sinc(pi / N) (the contact roller's axis tilts as the wheel turns), within 0.2
    points; forward it does not; in rotation it falls short by less than sideways. No
    reset is needed."""
    nu_target = np.array(MOTIONS[motion])
    _, state, speed, _ = _run(2.0, torque_source=None, contact_approximation="sap",
                              add_robot=partial(add_explicit_roller_robot,
                                                rollers_per_wheel=ROLLERS),
                              servo_speeds=wheel_jacobian_pinv(PARAMS) @ nu_target)
    steady = slice(len(state) // 2, None)
    nu = state[steady, 3:].mean(axis=0)
    kinematic = (wheel_jacobian(PARAMS) @ speed[steady].T).T.mean(axis=0)
    main = np.argmax(np.abs(nu_target))
    assert abs(kinematic[main]) > 0.9 * np.max(np.abs(nu_target))
    shortfall = 1.0 - nu[main] / kinematic[main]
    limit = sideways_speed_deficit(ROLLERS)
    expected = {"body_x": (-0.002, 0.002), "body_y": (limit - 0.002, limit + 0.002),
                "rotation": (0.0, limit)}[motion]
    assert expected[0] <= shortfall <= expected[1]
    cross = np.delete(nu - kinematic, main) * np.delete([1.0, 1.0, PARAMS.lever_arm], main)
    assert np.max(np.abs(cross)) < 0.01 * np.max(np.abs(nu_target))


def test_case3_crosses_the_hump_closed_loop_on_explicit_rollers():
    """The explicit-roller wheel as the multibody plant's wheel: the controller drives
    it over the hump (one axle on the top lifts the chassis by h / 2) and along the
    straight line, without slipping across its rollers."""
    hump = CASES["case3"].plant.hump
    config = case_config("case3", duration=8.0,
                         plant=MultibodyRobotPlant(hump=hump, wheels="rollers", rollers=12))
    result = simulate(config)
    chassis = result.extra["chassis_position"]
    assert config.plant.name == "multibody-rollers12"
    assert chassis[-1, 0] > hump.x + 0.5                      # across, rear axle too
    assert np.max(chassis[:, 2] - chassis[0, 2]) == pytest.approx(0.5 * hump.height,
                                                                  abs=1e-3)
    assert np.max(np.abs(result.e[:, 1])) < 1e-3 and np.max(np.abs(result.e[:, 2])) < 1e-2
    assert np.hypot(*result.e[-1, :2]) < 0.01
    assert result.slip.max_slip_speed_across < SLIP_SPEED_THRESHOLD


def test_wheel_slip_reads_the_slip_of_wheels_that_spin():
    """(e) Torques far beyond what mu = 1.5 transmits: the wheels spin, and their contacts
    slide across the roller (where the friction acts), not along its free direction.

    On the "lagged" approximation: the convex friction of "sap" and "similar" turns
    sliding into a separating normal velocity (of the order of mu times the sliding
    speed), so wheels that spin this fast lift off and lose contact; "lagged" bounds
    the friction by the previous step's normal force and keeps them on the ground."""
    torque = MecanumDynamics(PARAMS).wheel_torques([20.0, 0.0, 0.0])
    times, state, speed, slip = _run(0.5, torque_source=torque,
                                     contact_approximation="lagged")
    late = times > 0.2
    across, free = np.abs(slip[late, 4:]), np.abs(slip[late, :4])
    assert np.min(across) > 0.1
    assert np.max(free) < 0.05 * np.min(across)
    # The wheels' rim runs ahead of the body: r |rho'| > u, by about sqrt(2) |across|.
    rim = PARAMS.wheel_radius * np.abs(speed[late])
    assert np.all(rim - state[late, 3:4] > np.sqrt(2.0) * 0.8 * across)


def _sideways_without_reset():
    nu_target = np.array(MOTIONS["body_y"])
    return _build(torque_source=None, servo_speeds=wheel_jacobian_pinv(PARAMS) @ nu_target)


def test_a_plain_advance_to_fails_loudly_on_the_wound_up_rollers():
    simulator = _sideways_without_reset()[0]
    with pytest.raises(RuntimeError, match="MultibodyToPlanarAdapter: a roller angle "
                                           "wound up"):
        simulator.AdvanceTo(3.0)
    assert simulator.get_context().get_time() < 0.2   # it stops early, not at the end


def test_roller_reset_is_what_keeps_sideways_motion_kinematic():
    """Without the reset (the adapter's wind-up check lifted) the roller angle grows, the
    axle tilts and sideways motion goes more than 10% wrong: what the check prevents."""
    simulator, robot, state_log, speed_log, _, _ = _sideways_without_reset()
    robot.adapter.roller_wind_up_limit = np.inf
    simulator.AdvanceTo(3.0)
    context = simulator.get_context()
    state = state_log.FindLog(context).data().T
    speed = speed_log.FindLog(context).data().T
    steady = slice(len(state) // 2, None)
    nu = state[steady, 3:].mean(axis=0)
    kinematic = (wheel_jacobian(PARAMS) @ speed[steady].T).T.mean(axis=0)
    assert np.linalg.norm(nu - kinematic) > 0.1 * np.linalg.norm(kinematic)


def test_the_closed_loops_monitor_resets_the_rollers_and_a_loop_without_it_fails():
    """run_closed_loop stops the simulator for each reset its monitor finds due; with
    the plant's roller reset removed the same run fails on the wound-up rollers."""
    config = case_config("case1-realisable", duration=1.0)
    loop = build_closed_loop(config)
    resets = []
    loop.plant.roller_reset = partial(_recorded_reset, loop.plant.roller_reset, resets)
    result = run_closed_loop(loop)
    assert len(resets) == 1 and len(resets[0].cleared) >= 1.0 / MAX_RESET_INTERVAL
    assert 0.0 < max(resets[0].cleared) < MAX_ROLLER_ANGLE
    assert np.max(np.abs(result.e[-1])) < np.max(np.abs(result.e[0]))
    unreset = build_closed_loop(config)
    unreset.plant.roller_reset = None
    with pytest.raises(SimulationFailed, match="a roller angle wound up"):
        run_closed_loop(unreset)


def _recorded_reset(make_reset, made, start_time):
    """The plant's RollerReset for a run, kept in ``made``."""
    made.append(make_reset(start_time))
    return made[-1]


@pytest.mark.parametrize("motion, yaw", [("body_x", 0.0), ("body_y", -np.pi / 2)])
def test_crosses_the_hump_forward_and_sideways(motion, yaw):
    """Heading along world x, driving forward, or sideways with the robot turned by
    -90 degrees: either way one pair of wheels at a time lifts the chassis by h / 2."""
    hump = Hump(height=0.025, length=0.30, x=1.0)
    nu_target = np.array(MOTIONS[motion])
    simulator, robot, state_log, _, position_log, _ = _build(
        torque_source=None, servo_speeds=wheel_jacobian_pinv(PARAMS) @ nu_target,
        hump=hump, initial_pose=(0.0, 0.0, yaw))
    advance_with_roller_reset(simulator, robot, 8.0)
    context = simulator.get_context()
    state = state_log.FindLog(context).data().T
    position = position_log.FindLog(context).data().T
    assert position[-1, 0] > hump.x + 1.0                    # across, and on
    assert abs(position[-1, 1]) < 0.01 and abs(state[-1, 2] - yaw) < 0.01
    assert np.max(position[:, 2] - position[0, 2]) == pytest.approx(0.5 * hump.height,
                                                                    abs=5e-4)


def _planar_run(dynamics, torque, times, rotating_frame_term):
    """nu(t) of the planar model from rest under constant torque (RK4 at 1 ms)."""
    gain_u, gain_v = np.asarray(dynamics.coriolis_gain, dtype=float)

    def rate(nu):
        acceleration = np.asarray(dynamics.acceleration(nu, torque), dtype=float)
        if rotating_frame_term:
            return acceleration
        u, v, omega = nu
        return acceleration - omega * np.array([gain_u * v, -gain_v * u, 0.0])

    step, nu, out, t = 1e-3, np.zeros(3), [], 0.0
    for sample in times:
        while t < sample - 1e-12:
            k1 = rate(nu)
            k2 = rate(nu + 0.5 * step * k1)
            k3 = rate(nu + 0.5 * step * k2)
            k4 = rate(nu + step * k3)
            nu = nu + step / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += step
        out.append(nu)
    return np.array(out)


def _rms(difference):
    return np.sqrt(np.mean(np.sum(difference ** 2, axis=1)))


def test_rotating_frame_term_is_confirmed_by_the_multibody_plant():
    """(c) Constant torques that accelerate forward and in yaw at once.

    With the rotating-frame term the planar model predicts a sideways velocity
    v' = -(m / m_eff) omega u; without it, none. The MultibodyPlant must side with the
    complete model.

    The comparison is made in the limit of a vanishing plant step. The SAP solver
    regularizes friction (R_t = sigma w_i), so the wheels slip by a velocity proportional to the
    step, and the run departs from the planar model by an amount proportional to the
    step too: first order, which the run at half the step shows. The linear
    extrapolation of the two runs to a zero step removes that error and leaves the
    physics.
    """
    dynamics = MecanumDynamics(PARAMS)
    torque = dynamics.wheel_torques([0.5, 0.0, 2.0])
    runs = {}
    for step in (DEFAULT_PLANT_STEP, 0.5 * DEFAULT_PLANT_STEP):
        times, state, _, _ = _run(1.2, torque_source=torque, time_step=step)
        runs[step] = state[:, 3:]
    coarse, fine = runs[DEFAULT_PLANT_STEP], runs[0.5 * DEFAULT_PLANT_STEP]
    with_term = _planar_run(dynamics, torque, times, rotating_frame_term=True)
    without_term = _planar_run(dynamics, torque, times, rotating_frame_term=False)
    assert fine[-1, 1] < -0.2                     # a large sideways velocity develops
    assert _rms(coarse - with_term) / _rms(fine - with_term) == pytest.approx(2.0, rel=0.15)
    limit = 2.0 * fine - coarse                   # first order: the step-zero limit
    assert _rms(limit - with_term) < 0.02 * _rms(limit - without_term)


@pytest.mark.slow
@pytest.mark.parametrize("case, alpha, duration", [("case1", 0.75, None),
                                                  ("case2", 0.75, None), ("case2", 1.0, 12.0)])
def test_closed_loop_cases_track_on_the_multibody_plant_as_on_the_planar_one(case, alpha,
                                                                              duration):
    """(b) The same controller and motor stage, the plant swapped: where the wheels keep
    their grip, the runs agree. Case 2 never slips; Case 1's finite-time law slips only
    in its first second (its 8.5 m/s start), too little to show."""
    config = case_config(case, alpha=alpha)
    if duration is not None:
        config = config.with_changes(duration=duration)
    planar = simulate(config)
    multibody = simulate(config.with_changes(plant=MultibodyRobotPlant()))
    np.testing.assert_allclose(multibody.t, planar.t)
    final = multibody.e[-1]
    assert np.hypot(final[0], final[1]) <= 0.01
    assert abs(final[2]) <= 0.01
    trace_gap = np.linalg.norm(multibody.e[:, :2] - planar.e[:, :2], axis=1)
    assert trace_gap.max() <= 0.05
    assert np.abs(planar.e[0]).max() > 0.5        # the runs start far from the reference
    slip = multibody.slip
    if case == "case2":
        assert slip.slip_fraction == 0.0 and slip.max_slip_speed < SLIP_SPEED_THRESHOLD
    else:
        assert slip.max_slip_speed > SLIP_SPEED_THRESHOLD and slip.last_slip_time < 1.0


def test_case1_asymptotic_slips_on_the_multibody_plant_and_leaves_the_planar_path():
    """With alpha = 1, Case 1 starts at 13 m/s and its law asks for more torque than
    mu = 1.5 transmits at static load (mu m g r / (4 sqrt(2)) per wheel): the wheels
    spin, and the run leaves the planar one by metres and radians."""
    config = case_config("case1", alpha=1.0).with_changes(duration=5.0)
    planar = simulate(config)
    multibody = simulate(config.with_changes(plant=MultibodyRobotPlant()))
    grip = 1.5 * PARAMS.mass * 9.81 * PARAMS.wheel_radius / (4.0 * np.sqrt(2.0))
    assert planar.metrics.max_abs_wheel_torque > 2.0 * grip
    assert multibody.slip.max_slip_speed > 1.0
    assert multibody.slip.slip_fraction > 0.1
    position_gap = np.linalg.norm(multibody.e[:, :2] - planar.e[:, :2], axis=1)
    assert position_gap.max() > 1.0
    assert np.max(np.abs(multibody.e[:, 2] - planar.e[:, 2])) > 1.0


@pytest.mark.parametrize("alpha", [0.75, 1.0])
def test_the_realisable_case1_runs_on_the_multibody_plant_without_slip(alpha):
    """Case 1 scaled to the robot, from rest, through the limited motor stage: no wheel
    slips, and the run follows the planar one."""
    config = case_config("case1-realisable", alpha=alpha, duration=6.0)
    multibody = simulate(config)
    planar = simulate(config.with_changes(plant=PlanarPlant()))
    assert (config.plant.name, config.motor) == ("multibody", "limited")
    assert multibody.slip.slip_fraction == 0.0
    assert multibody.slip.max_slip_speed < 0.1 * SLIP_SPEED_THRESHOLD
    assert np.max(np.abs(multibody.e - planar.e)) < 2e-3
    assert np.max(np.abs(multibody.e[0])) > 0.2
    assert np.max(np.abs(multibody.e[-1])) < 0.01


def test_model_matches_planar_parameters_and_rejects_others():
    builder = DiagramBuilder()
    robot = add_multibody_robot(builder, PARAMS)
    assert robot.plant.num_actuators() == 4
    with pytest.raises(ValueError, match="mass"):
        add_multibody_robot(DiagramBuilder(), RobotParameters(mass=5.0))


@pytest.mark.parametrize("kwargs, message", [
    ({"hump": Hump(height=0.05)}, r"hump_height must lie in \(0, 0.05\)"),
    ({"time_step": -1e-3}, "time_step must be finite and > 0"),
    ({"contact_approximation": "pgs"}, "contact_approximation must be one of .*'pgs' is "
                                        "unknown"),
])
def test_builder_rejects_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        add_multibody_robot(DiagramBuilder(), PARAMS, **kwargs)


@pytest.mark.parametrize("kwargs, message", [
    ({"height": -0.01}, "hump_height must be finite and > 0"),
    ({"length": -0.3}, "hump_length must be finite and > 0"),
    ({"height": 0.02, "length": 0.03}, "hump_length must be > 2 \\* hump_height"),
    ({"x": float("nan")}, "hump_x must be a finite number"),
])
def test_hump_rejects_bad_sizes(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Hump(**kwargs)


def test_contact_approximations_are_those_of_the_installed_drake():
    """TAMSI was removed in Drake 1.57: selectable before, a clear error after."""
    major, minor = (int(part) for part in drake_version().split(".")[:2])
    available = available_contact_approximations()
    assert available[0] == "sap"
    assert ("tamsi" in available) == ((major, minor) < (1, 57))
    for name in set(CONTACT_APPROXIMATIONS) - set(available):
        with pytest.raises(ValueError, match=f"'{name}' is not available in Drake "
                                             f"{drake_version()}"):
            add_multibody_robot(DiagramBuilder(), PARAMS, contact_approximation=name)


def _cleared_roller_angles(motion, duration):
    """The largest roller angle that each reset cleared, in a servo run."""
    simulator, robot, *_ = _build(
        torque_source=None, servo_speeds=wheel_jacobian_pinv(PARAMS) @ MOTIONS[motion])
    return np.array(advance_with_roller_reset(simulator, robot, duration).cleared)


def test_roller_reset_runs_only_as_often_as_the_roller_angle_needs():
    """Sideways the rollers turn fast, and the resets keep their angle below the limit;
    forward they hardly turn (nu = J rho' is pure spin), and the resets come at the
    longest interval."""
    sideways = _cleared_roller_angles("body_y", 1.0)
    assert 0.25 * MAX_ROLLER_ANGLE < sideways.max() < MAX_ROLLER_ANGLE
    forward = _cleared_roller_angles("body_x", 2.0)
    assert forward.max() < MAX_ROLLER_ANGLE
    assert len(forward) < 2.0 / MAX_RESET_INTERVAL + 10 < 2.0 / DEFAULT_PLANT_STEP / 4


def test_the_plant_step_must_divide_the_controller_period():
    with pytest.raises(ValueError, match="time_step must divide the controller period"):
        case_config("case3", plant=MultibodyRobotPlant(time_step=3e-3))
    assert case_config("case3", plant=MultibodyRobotPlant(time_step=2e-3), period=0.0)


def test_a_robot_the_model_does_not_carry_names_the_model_file_to_change():
    """``robot: {mass: 6.0}`` on the multibody plant: the message names the SDF file."""
    with pytest.raises(ValueError, match=r"mass must match the multibody model's .*"
                                         r"mecanum_robot\.sdf: change it there"):
        build_closed_loop(case_config("case3", robot=RobotParameters(mass=6.0)))
