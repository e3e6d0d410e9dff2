"""The closed loop: initial state, sample timing, the paper's cases, determinism."""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.primitives import ZeroOrderHold

from fwmr_drake.core.bounds import lyapunov, lyapunov_rate_bound
from fwmr_drake.core.cases import CASES, case_config
from fwmr_drake.core.config import FiniteTimeBackstepping, plant_substeps
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.core.control_law import control, predicted_control
from fwmr_drake.core.model import DcMotorParameters, MecanumDynamics
from fwmr_drake import FunctionController
from fwmr_drake.core.validation import NonFiniteSignal
from fwmr_drake.drake import diagrams
from fwmr_drake.drake.diagrams import build_closed_loop, plant_step, simulate


@pytest.fixture(scope="module")
def case1_runs():
    return {alpha: simulate(case_config("case1", alpha=alpha)) for alpha in (0.75, 1.0)}


def test_the_run_starts_at_the_configured_errors(case1_runs):
    result = case1_runs[0.75]
    np.testing.assert_allclose(result.e[0], CASES["case1"].initial_error, atol=1e-12)
    np.testing.assert_allclose(result.z2[0], CASES["case1"].initial_z2, atol=1e-12)


def test_logged_torques_are_the_law_held_over_each_period(case1_runs):
    """The (ideal) motor torque logged at t_k is the command the ZeroOrderHold took at
    t_(k-1), as logged then, which proves the hold's timing; at t_0 the hold already
    carries the command at the initial state."""
    result = case1_runs[0.75]
    np.testing.assert_array_equal(result.wheel_torque[1:], result.wheel_torque_command[:-1])
    np.testing.assert_array_equal(result.wheel_torque[0], result.wheel_torque_command[0])


@pytest.mark.parametrize("overrides", [
    {}, {"controller": FiniteTimeBackstepping(discretization="implicit")},
    {"controller": FiniteTimeBackstepping(prediction="half-step")}, {"period": 0.0},
    {"controller": FiniteTimeBackstepping(observer="dob"),
     "disturbance_torque": (0.05, -0.02, 0.03, 0.01)},
    {"controller": FiniteTimeBackstepping(observer="dob"), "velocity_noise": 1e-4}])
def test_the_logged_command_is_the_law_at_what_the_controller_read(overrides):
    """tau_bar and the wheel torques are logged as the controller sent them; they are the
    law evaluated afresh at what it read at each sample (the measured state, the
    reference, the estimate, the held command), to rounding."""
    config = case_config("case1", duration=2.0, **overrides)
    result = simulate(config)
    measured = result.extra.get("measured_state", np.hstack([result.eta, result.nu]))
    model = MecanumDynamics(config.model_robot)
    # the ideal motors apply the held command
    if config.controller.prediction == "half-step":
        law = predicted_control(
            measured, result.wheel_torque,
            config.trajectory.evaluate(result.t + config.period / 2), config.gains, model,
            config.error_discretization, config.period / 2)
    else:
        law = control(measured[:, :3], measured[:, 3:],
                      *config.trajectory.evaluate(result.t), config.gains, model,
                      config.error_discretization, result.extra.get("d_hat"))
    # the logged tau_bar is B tau: the law's own tau_bar, to rounding
    np.testing.assert_allclose(result.tau_bar, law.tau_bar, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(result.wheel_torque_command, law.wheel_torque, rtol=1e-12,
                               atol=1e-12)


def test_case1_finite_time_settles_near_4_s_within_the_bound(case1_runs):
    metrics = case1_runs[0.75].metrics
    assert metrics.bound_T == pytest.approx(6.4031, abs=5e-5)
    assert 3.8 <= metrics.settling_time_eta <= 4.3
    assert metrics.settling_time_eta < metrics.bound_T
    assert max(metrics.final_abs_eta_error) < 1e-6


def test_case1_z2_ends_in_a_limit_cycle_under_the_hold(case1_runs):
    """Near the origin the sampled finite-time law chatters: its slope grows like
    |z2|^(alpha - 1), and a hold of fixed period cannot follow it to the origin."""
    metrics = case1_runs[0.75].metrics
    assert metrics.settling_time_z2 is None
    assert 1e-6 < metrics.steady_band_z2 < 1e-4
    assert not metrics.settled_within_bound


def test_case1_asymptotic_settles_near_13_s(case1_runs):
    metrics = case1_runs[1.0].metrics
    assert metrics.bound_T == float("inf")
    assert 12.5 <= metrics.settling_time_eta <= 13.5
    assert metrics.settling_time_z2 is not None
    assert metrics.steady_band_z2 < 1e-9


def test_continuous_control_follows_the_lyapunov_identity():
    """With period 0 the measured V(t) decreases at the rate the identity predicts."""
    result = simulate(case_config("case1", period=0.0, duration=3.0))
    v = lyapunov(result.e, result.z2)
    assert np.all(np.diff(v) < 0.0)
    rate = np.gradient(v, result.t)
    predicted = lyapunov_rate_bound(result.e, result.z2, result.config.gains)
    np.testing.assert_allclose(rate[5:-5], predicted[5:-5], rtol=2e-3)


def test_continuous_control_settles_both_errors_within_the_bound():
    result = simulate(case_config("case1", period=0.0, duration=6.0))
    metrics = result.metrics
    assert metrics.settling_time_eta is not None and metrics.settling_time_z2 is not None
    assert metrics.settled_within_bound
    assert max(metrics.settling_time_eta, metrics.settling_time_z2) < 4.5


def test_case2_tracks_the_s_curve():
    result = simulate(case_config("case2", duration=12.0))
    assert result.metrics.bound_T == pytest.approx(5.4350, abs=5e-5)
    assert np.abs(result.e[result.t > 6.0]).max() < 1e-5
    assert np.ptp(result.eta_d[:, 1]) > 1.5  # the reference really swings


def test_runs_are_deterministic():
    config = case_config("case2", alpha=0.7, duration=3.0)
    first, second = simulate(config), simulate(config)
    np.testing.assert_array_equal(first.eta, second.eta)
    np.testing.assert_array_equal(first.tau_bar, second.tau_bar)


def test_disturbance_port_reaches_the_plant():
    quiet = simulate(case_config("case1", duration=2.0))
    pushed = simulate(case_config("case1", duration=2.0,
                                  disturbance_torque=(0.2, 0.2, 0.2, 0.2)))
    assert np.abs(pushed.e - quiet.e).max() > 1e-3


def test_limited_motors_saturate_and_slow_case1_but_still_stabilize(case1_runs):
    """The voltage limit binds in Case 1's large transient: the applied torque stays in
    the band k (+-V_s - N k_t rho') / R the supply allows, the command leaves it, settling
    takes longer, and the law still brings e to the origin."""
    result = simulate(case_config("case1", motor="limited"))
    motor = DcMotorParameters()
    back_emf = motor.back_emf_per_wheel_speed * (
        result.nu @ MecanumDynamics(result.config.robot).wheel_speed_map.T)
    scale = motor.wheel_torque_per_amp / motor.armature_resistance
    lowest, highest = scale * (-motor.supply_voltage - back_emf), \
        scale * (motor.supply_voltage - back_emf)
    assert np.all((result.wheel_torque >= lowest - 1e-9)
                  & (result.wheel_torque <= highest + 1e-9))
    command = result.wheel_torque_command
    assert np.any((command > highest + 0.1) | (command < lowest - 0.1))
    assert result.metrics.settling_time_eta > case1_runs[0.75].metrics.settling_time_eta + 2
    assert max(result.metrics.final_abs_eta_error) < 1e-6


def test_the_diagram_has_no_algebraic_loop_and_names_its_blocks():
    loop = build_closed_loop(case_config("case1"))
    names = {loop.diagram.GetSubsystemByName(n).get_name()
             for n in ("plant", "controller", "motors", "reference")}
    assert names == {"plant", "controller", "motors", "reference"}
    assert "controller" in loop.diagram.GetGraphvizString()


def test_the_observer_keeps_its_memory_in_its_own_discrete_state():
    """With the observer the loop gains two systems, the observer and the gain B that
    gives it the held tau_bar; the observer's memory is its own state, sampled with the
    controller's period."""
    plain = build_closed_loop(case_config("case1"))
    observed = build_closed_loop(case_config(
        "case1", controller=FiniteTimeBackstepping(observer="dob")))

    def names(loop):
        return {system.get_name() for system in loop.diagram.GetSystems()}

    assert names(observed) - names(plain) == {"observer", "held_tau_bar", "log_d_hat"}
    observer = observed.diagram.GetSubsystemByName("observer")
    assert observer.num_input_ports() == 2
    context = observer.CreateDefaultContext()
    assert context.num_discrete_state_groups() == 1
    assert context.get_discrete_state_vector().size() == 7
    sampling = observer.GetUniquePeriodicDiscreteUpdateAttribute()
    assert (sampling.period_sec(), sampling.offset_sec()) == (0.01, 0.0)


def test_the_wiring_holds_the_sampled_law_in_a_drake_zero_order_hold():
    loop = build_closed_loop(case_config("case1", period=0.02))
    assert isinstance(loop.hold, ZeroOrderHold) and loop.hold.period() == 0.02
    assert loop.diagram.HasSubsystemNamed("hold")
    continuous = build_closed_loop(case_config("case1", period=0.0))
    assert continuous.hold is None and not continuous.diagram.HasSubsystemNamed("hold")


@pytest.mark.parametrize("overrides, match", [
    ({"duration": 0.0}, "duration must be finite and > 0"),
    ({"period": -1.0}, "period must be finite and >= 0"),
    ({"initial_error": (1.0, float("nan"), 0.0)}, "initial_error must be 3 finite numbers"),
    ({"initial_z2": (1.0, 2.0)}, "initial_z2 must be 3 finite numbers"),
    ({"alpha": 0.4}, r"alpha must lie in \(0.5, 1\]"),
    ({"plant": "planar"}, "plant must be a plant spec, one of PlanarPlant"),
    ({"period": 1.0}, r"period must be 0 \(continuous control\) or lie in \[0.0001, 0.5\]"),
    ({"period": 1e-9}, r"period must be 0 \(continuous control\) or lie in \[0.0001, 0.5\]"),
    ({"duration": 1e5}, r"makes 1e\+07 samples; at most 1000000 are allowed"),
])
def test_bad_configurations_are_rejected_with_the_range(overrides, match):
    with pytest.raises(ValueError, match=match):
        simulate(case_config("case1", **overrides))


def test_unknown_case_is_rejected():
    with pytest.raises(ValueError, match="case must be one of case1, case2"):
        case_config("case9")


def _fine_step_run(config, step):
    """``config`` with the plant integrated at a fixed ``step`` that divides the period."""
    loop = build_closed_loop(config)
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta3",
                                         max_step_size=step, use_error_control=False),
                         simulator)
    loop.set_initial_state(simulator.get_mutable_context())
    simulator.Initialize()
    simulator.AdvanceTo(config.duration)
    return loop.loggers["state"].FindLog(simulator.get_context()).data().T


@pytest.mark.slow
def test_a_long_period_integrates_the_plant_in_substeps_of_at_most_10_ms():
    """At the longest period, 0.5 s, the plant takes 50 steps of 10 ms per period; its
    path stays within 5 cm of one integrated at 0.25 ms (one 0.5 s step lost 0.7 m)."""
    assert plant_substeps(0.01) == 1 and plant_step(0.01) == 0.01
    assert plant_substeps(0.5) == 50 and plant_substeps(0.011) == 2
    config = case_config("case2", period=0.5)
    run = simulate(config)
    reference = _fine_step_run(config, 2.5e-4)
    assert np.abs(run.eta - reference[:, :3]).max() < 0.05
    one_step = _fine_step_run(config, 0.5)
    assert np.abs(one_step[:, :3] - reference[:, :3]).max() > 0.5


@pytest.mark.slow
def test_a_state_that_its_own_port_refuses_still_ends_as_a_divergence(monkeypatch):
    """When the state itself is no longer finite (the multibody adapter refuses its
    input), the run still stops with one DivergenceError, of norm inf, instead of the
    NonFiniteSignal that reading the state again would raise."""
    config = case_config("case1", duration=2.0).with_changes(controller=FunctionController(
        lambda t, *inputs: np.full(3, np.nan) if t > 1.0 else np.zeros(3)))
    read_state = diagrams._Watch.state

    def refusing(watch, root_context):
        if root_context.get_time() > 1.0:
            raise NonFiniteSignal("the state port refuses a non-finite state")
        return read_state(watch, root_context)
    monkeypatch.setattr(diagrams._Watch, "state", refusing)
    with pytest.raises(DivergenceError, match=r"t = 1.0.*\|\|\(e, nu\)\|\| = inf"):
        simulate(config)
