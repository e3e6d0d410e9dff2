"""Closed-loop properties of the law under continuous control.

Hypothesis (derandomized) draws 1000 runs with alpha in [0.55, 1) and 200 with
alpha = 1, in examples of RUNS_PER_EXAMPLE runs that share alpha; diagonal gains K_eta
and K_z in [0.5, 5], e(0) within (5 m, 5 m, pi) and z2(0) within (5 m/s, 5 m/s,
pi rad/s), componentwise. Each run is
the matched planar closed loop of Case 2's reference under continuous control,
integrated by the error-controlled oracle of ``tests/continuous_loop.py``. Properties:

* no NaN or inf, and the integration never stalls;
* V = (e.e + z2.z2)/2 never increases over a step by more than the integration
  tolerance allows (the tolerance bounds each component of the step's error in
  (e, z2) by ``TOLERANCE ||(e, z2)||``, so V by ``2 sqrt(6) TOLERANCE V``);
* alpha < 1: every component of e and z2 reaches 1e-6 no later than the bound T
  (eq. ``time``); alpha = 1 (no finite-time bound) runs for ASYMPTOTIC_HORIZON.

The worst margin T - t_settle is printed in the session's summary.

Why an oracle and not the drivers: the law's torque contains K_eta d/dt sig(e), which
grows like ||e||^(alpha - 1) as e passes near 0 while e' = Q^T z2 - K_eta sig(e) is not
small. The closed loop in (e, z2), e' = Q^T z2 - K_eta sig(e) and
z2' = -Q e - K_z sig(z2), has a continuous right-hand side and V still decreases, but
the torque is unbounded there, and a fixed step (the batch's 1 ms, or the diagram's 0.1 ms floor)
cannot follow it. Hypothesis found e(0) = 1e-38 m with |z2(0)| = 4: the first tests pin
that case (both drivers diverge, the law's torque grows as predicted, the oracle
follows it), and another checks that the oracle integrates the same closed loop as the
batch where the batch can.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from continuous_loop import initial_states, integrate
from fwmr_drake.batch.simulator import simulate_batch
from fwmr_drake.core.bounds import lyapunov, settling_time_bound
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.control_law import ControlGains, control
from fwmr_drake.core.divergence import DivergenceError
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.drake.diagrams import simulate

FINITE_TIME_RUNS = 1000
ASYMPTOTIC_RUNS = 200   # alpha = 1: no bound T, so only the first two properties
RUNS_PER_EXAMPLE = 50
TOLERANCE = 1e-3
V_ALLOWANCE = 2.0 * math.sqrt(6.0) * TOLERANCE   # V's relative increase per step
SETTLED = 1e-6
ASYMPTOTIC_HORIZON = 3.0   # [s]

# hypothesis' counterexample for the fixed steps: alpha = 0.55, gains 0.5
SINGULAR = (np.full(3, 0.5), np.full(3, 0.5), np.array([1e-38, 0.0, 0.0]),
            np.array([0.0, 4.0, 0.0]))


def _bounds(members, alpha):
    """The bound T of each member (inf for alpha = 1)."""
    return np.array([settling_time_bound(lyapunov(e0, z0), ControlGains(alpha, k_eta, k_z))
                     for k_eta, k_z, e0, z0 in members])


def test_fixed_steps_diverge_where_e_starts_at_zero_with_z2_large():
    configs, _ = initial_states([SINGULAR], 0.55)
    config = configs[0].with_changes(duration=1.0)
    with pytest.raises(DivergenceError):
        simulate_batch([config])
    with pytest.raises(DivergenceError):
        simulate(config)


def test_the_torque_grows_like_e_to_alpha_minus_one_as_e_passes_zero():
    """Not a numerical artefact: at e = s (1, 0, 0) with z2 = (0, 4, 0), the law's torque
    is dominated by K_eta d/dt sig(e) ~ s^(alpha - 1), unbounded as s -> 0."""
    alpha = 0.55
    configs, states = initial_states(
        [(SINGULAR[0], SINGULAR[1], SINGULAR[2] * scale, SINGULAR[3])
         for scale in (1e20, 1e10, 1.0)], alpha)
    dynamics = MecanumDynamics(configs[0].robot)
    torques = [np.linalg.norm(control(state[:3], state[3:], *config.trajectory.evaluate(0.0),
                                      config.gains, dynamics).wheel_torque)
               for config, state in zip(configs, states)]
    np.testing.assert_allclose(np.array(torques[1:]) / torques[:-1],
                               1e10 ** (1.0 - alpha), rtol=1e-6)
    assert torques[-1] > 1e16


def test_error_control_follows_the_singular_case_and_it_settles_within_the_bound():
    bound = _bounds([SINGULAR], 0.55)
    runs = integrate([SINGULAR], 0.55, bound, TOLERANCE)
    assert runs.finite.all()
    assert runs.max_increase[0] <= V_ALLOWANCE
    assert runs.t_settle[0] < bound[0]


def test_the_oracle_integrates_the_batchs_closed_loop():
    """Where the batch's fixed step can follow the law (Case 2's own start), the two
    integrations of the same closed loop agree over 2 s."""
    config = case_config("case2", period=0.0, duration=2.0)
    gains = config.gains
    member = (np.diag(gains.k_eta_matrix), np.diag(gains.k_z_matrix),
              np.array(config.initial_error), np.array(config.initial_z2))
    runs = integrate([member], gains.alpha, 2.0, tolerance=1e-8, settled=0.0)
    batch = simulate_batch([config])[0]
    assert runs.t_end[0] == pytest.approx(2.0, abs=1e-12) and batch.t[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(runs.state[0], np.concatenate([batch.eta[-1], batch.nu[-1]]),
                               rtol=0, atol=1e-6)


gain = st.floats(0.5, 5.0)
gains3 = st.tuples(gain, gain, gain)
errors = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(-math.pi, math.pi))
member = st.tuples(gains3, gains3, errors, errors)


# no shrinking: a failing list of 50 runs takes minutes to shrink; it is printed whole
properties = settings(deadline=None, derandomize=True, database=None,
                      phases=[Phase.explicit, Phase.generate],
                      suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                             HealthCheck.large_base_example])
runs_of_one_alpha = st.lists(member, min_size=RUNS_PER_EXAMPLE, max_size=RUNS_PER_EXAMPLE)


def _integrate_and_check(alpha, members):
    """Integrate ``members`` until they settle, or until T (or ASYMPTOTIC_HORIZON for
    alpha = 1); assert that they stay finite and V never rises beyond the tolerance."""
    bound = _bounds(members, alpha)
    runs = integrate(members, alpha, np.where(np.isfinite(bound), bound, ASYMPTOTIC_HORIZON),
                     TOLERANCE, SETTLED)
    assert runs.finite.all(), f"not finite or stalled: {np.nonzero(~runs.finite)[0]}"
    assert runs.max_increase.max() <= V_ALLOWANCE, \
        f"V rose by {runs.max_increase.max():.3g} of itself in one step"
    return bound, runs


@pytest.mark.slow
def test_finite_time_runs_settle_within_the_bound(summary):
    found = []   # (margin, t_settle / T, T, t_settle, alpha) of each run that moved

    @settings(properties, max_examples=FINITE_TIME_RUNS // RUNS_PER_EXAMPLE)
    @given(alpha=st.floats(0.55, 1.0, exclude_max=True), members=runs_of_one_alpha)
    def check(alpha, members):
        bound, runs = _integrate_and_check(alpha, members)
        late = runs.t_settle > bound
        assert not late.any(), f"settled at {runs.t_settle[late]} s after T = {bound[late]} s"
        moving = runs.t_settle > 0.0   # not settled at t = 0 already
        found.extend(zip(bound[moving] - runs.t_settle[moving],
                         runs.t_settle[moving] / bound[moving], bound[moving],
                         runs.t_settle[moving], np.full(moving.sum(), alpha)))

    check()
    assert len(found) > FINITE_TIME_RUNS // 2
    summary.append(f"closed-loop properties: {FINITE_TIME_RUNS} runs with alpha < 1 stayed "
                   f"finite, V never rose beyond the tolerance, and all settled to "
                   f"{SETTLED:g} within T ({len(found)} started outside it)")
    for label, worst in (("worst margin T - t_settle", min(found)),
                         ("largest t_settle / T", max(found, key=lambda run: run[1]))):
        summary.append(f"  {label}: {worst[0]:.4g} s, t_settle / T = {worst[1]:.4g} "
                       f"(T = {worst[2]:.4g} s, t_settle = {worst[3]:.4g} s, "
                       f"alpha = {worst[4]:.4f})")


@settings(properties, max_examples=ASYMPTOTIC_RUNS // RUNS_PER_EXAMPLE)
@given(members=runs_of_one_alpha)
@pytest.mark.slow
def test_asymptotic_runs_stay_finite_and_v_never_rises(members):
    _integrate_and_check(1.0, members)
