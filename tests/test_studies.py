"""The studies on small grids, and the execution layer: pool, Dask, errors (the cache
has tests/test_cache.py)."""

import dataclasses
import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from fwmr_drake.app.cache import cache_key, key_digest
from fwmr_drake.app.execution import Execution
from fwmr_drake.app.outputs import json_ready
from fwmr_drake.core.bounds import settling_time_bound
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import MultibodyRobotPlant
from fwmr_drake.core.control_law import ControlGains
from fwmr_drake.core.model import MecanumDynamics
from fwmr_drake.studies.base import (REAL_WHEEL_LAWS, AlphaStudy, DetentTask,
                                     DiscretizationStudy, DisturbanceStudy, GainStudy,
                                     MismatchStudy, ObserverNoiseStudy, RealWheelStudy,
                                     RollerRun, RollerStudy, RunSummary, SamplingStudy,
                                     chunk_configs, run_study, simulate_many)
from fwmr_drake.studies.findings import added_tv, estimate_noise

LOCAL = Execution(workers=1, cache_dir=None, progress=False)


def test_gain_surface_reproduces_the_paper_tuning_and_its_trade_off():
    surface = run_study(GainStudy(lambdas_eta=(1.0, 2.0), lambdas_z=(1.0, 2.0)), LOCAL)
    assert surface.bound_T.shape == (2, 2)
    # lambda_1 = lambda_2 = 2 is the paper's tuning: T = 6.4031 s, e settles at 4.04 s.
    assert surface.bound_T[1, 1] == pytest.approx(6.4031, abs=5e-5)
    assert surface.settling_eta[1, 1] == pytest.approx(4.04, abs=0.02)
    # T only depends on the smaller gain; a larger one shortens T and costs TV.
    assert surface.bound_T[0, 1] == surface.bound_T[1, 0] == surface.bound_T[0, 0]
    assert surface.bound_T[1, 1] < surface.bound_T[0, 0]
    assert surface.tv_total[1, 1] > surface.tv_total[0, 0]


def test_alpha_sweep_bounds_and_normalised_upsilon():
    sweep = run_study(AlphaStudy(alphas=(0.75, 1.0)), LOCAL)
    case = case_config("case1")
    v0 = 0.5 * (np.dot(case.initial_error, case.initial_error)
                + np.dot(case.initial_z2, case.initial_z2))
    assert sweep.bound_T[0] == pytest.approx(settling_time_bound(v0, ControlGains(0.75)))
    assert math.isinf(sweep.bound_T[1])
    assert sweep.settling_eta.tolist() == pytest.approx([4.04, 13.0], abs=0.02)
    # Upsilon(D, D) = (1 + 1) D^alpha with lambda_min = 1, so the ratio is D^(alpha - 1).
    assert sweep.upsilon_normalised.tolist() == pytest.approx([0.1 ** -0.25, 1.0])
    assert sweep.tv.shape == (2, 3)
    assert json_ready(sweep.record())["bound_T"][1] is None


def test_disturbances_are_seeded_and_inside_the_bound():
    study = DisturbanceStudy(samples=6, seed=3)
    tau_bar_d = study.disturbances()
    np.testing.assert_array_equal(tau_bar_d, DisturbanceStudy(samples=6, seed=3).disturbances())
    assert not np.array_equal(tau_bar_d, DisturbanceStudy(samples=6, seed=4).disturbances())
    norms = np.linalg.norm(tau_bar_d, axis=-1)
    assert np.all(norms <= np.array([study.upsilon(a) for a in study.alphas])[:, None])
    # The wheel torque of each run maps back to its tau_bar_d through B.
    torque_map = MecanumDynamics().torque_map
    configs = study.configs()
    np.testing.assert_allclose(torque_map @ np.array(configs[7].disturbance_torque),
                               tau_bar_d[1, 1], atol=1e-12)


def test_corollary_fails_for_finite_time_along_the_weakest_axis():
    # A yaw disturbance at the bound: at alpha = 1 the equilibrium sits on the boundary
    # of N (e = z2 = 0.1); at alpha = 0.75 the larger Upsilon pushes z2 out to ~0.168.
    study = DisturbanceStudy(samples=1)
    result = run_study(study, LOCAL)
    assert result.inside.shape == (2, 1)
    yaw = [case_config("case1", alpha=a, disturbance_torque=tuple(
        MecanumDynamics().wheel_torques((0.0, 0.0, study.upsilon(a))))) for a in study.alphas]
    finite, asymptotic = (run_study(_Fixed(tuple([c])), LOCAL)[0] for c in yaw)
    assert finite.final_norm_z2 == pytest.approx(0.1683, abs=1e-3)
    assert asymptotic.final_norm_z2 == pytest.approx(0.1, abs=1e-4)


@dataclass(frozen=True)
class _Fixed:
    """A study of given runs, returning their summaries."""

    runs: tuple
    name = "fixed"

    def configs(self):
        return list(self.runs)

    def assemble(self, summaries):
        return summaries


def test_the_observer_brings_the_disturbances_of_the_corollary_inside_n():
    plain, observed = (run_study(DisturbanceStudy(samples=6, observer=observer), LOCAL)
                       for observer in ("none", "dob"))
    assert plain.fraction_inside[0] < 1.0       # some yaw-heavy disturbances leave N
    assert np.all(observed.inside)
    assert np.max(observed.final_norm_e) < 1e-5


def test_mismatch_degrades_tracking():
    mismatch = run_study(MismatchStudy(mass_factors=(1.0, 1.2), inertia_factors=(1.0, 0.8),
                                       alphas=(0.75,)), LOCAL)
    error = mismatch.tail_max_norm_e[0]
    assert mismatch.matched() == (0, 0)
    assert error[0, 0] < 1e-5
    assert error[1, 0] > 3 * error[0, 0] and error[0, 1] > 3 * error[0, 0]


def test_sampling_widens_the_chattering_band():
    effects = run_study(SamplingStudy(periods=(0.0, 0.02), alphas=(0.75,), duration=8.0),
                        LOCAL)
    assert effects.band_z2[1, 0] > 1e3 * effects.band_z2[0, 0]
    assert effects.settling_eta.shape == (2, 1, 3)
    assert effects.settling_eta[0, 0, 0] == pytest.approx(4.0, abs=0.1)


def test_discretization_study_compares_the_laws_and_renders_its_findings(tmp_path):
    """On a small grid: implicit settles Case 1 within T where explicit cycles, the
    period sweep's explicit band grows with h, and the report section's findings and
    figures come from the result."""
    from fwmr_drake.app.report import _discretization_lines, _study_figures
    study = DiscretizationStudy(alphas=(0.75, 1.0), periods=(0.01, 0.02), cases=("case1",),
                                period_duration=6.0, disturbance_samples=1,
                                mass_factors=(1.2,), inertia_factors=(1.0,))
    comparison = run_study(study, LOCAL)
    implicit = comparison.at("alpha", "case1", "implicit", "none", 0.75)
    explicit = comparison.at("alpha", "case1", "explicit", "none", 0.75)
    assert max(implicit["settling_eta"], implicit["settling_z2"]) <= implicit["bound_T"]
    assert implicit["band_z2"] < 1e-14 < 1e-6 < explicit["band_z2"]
    bands = comparison.over_period["band_z2"][0, comparison.variant("explicit")]
    assert bands[1] > 4.0 * bands[0]     # ~ h^3
    assert comparison.mismatch_case1["implicit"].metrics.steady_band_z2 < 1e-14
    assert set(comparison.record()) >= {"over_alpha", "over_period", "disturbance"}
    figures = _study_figures("discretization", comparison)
    lines = "\n".join(_discretization_lines(comparison, {k: k for k in figures}))
    assert "case1: e and z2 to 1e-6 within T" in lines
    assert "is reachable: **holds**" in lines
    assert f"{implicit['settling_z2']:.2f} s" in lines


@pytest.mark.parametrize("make, message", [
    (lambda: DiscretizationStudy(disturbance_samples=0), "samples"),
    (lambda: DiscretizationStudy(periods=(0.0,)), "periods"),
    (lambda: DiscretizationStudy(cases=("case9",)), "case"),
    (lambda: GainStudy(lambdas_eta=()), "must not be empty"),
    (lambda: GainStudy(lambdas_z=(1.0, -1.0)), "> 0"),
    (lambda: AlphaStudy(alphas=(0.5,)), "alpha"),
    (lambda: AlphaStudy(alphas=(1.01,)), "alpha"),
    (lambda: DisturbanceStudy(samples=0), "samples"),
    (lambda: SamplingStudy(periods=(-0.01,)), "period"),
    (lambda: Execution(workers=0), "workers"),
])
def test_bad_study_input_is_a_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_chunks_are_deterministic_and_share_a_batch_key():
    configs = GainStudy(lambdas_eta=(1.0, 2.0, 3.0)).configs() + AlphaStudy().configs()
    chunks = chunk_configs(configs, size=16)
    assert chunks == chunk_configs(configs, size=16)
    assert sum(len(chunk.configs) for chunk in chunks) == len(configs)
    assert max(len(chunk.configs) for chunk in chunks) == 16
    assert cache_key(chunks[0]) == cache_key(chunk_configs(configs, size=16)[0])
    assert len({key_digest(cache_key(chunk)) for chunk in chunks}) == len(chunks)


SMALL = GainStudy(lambdas_eta=(1.0, 3.0), lambdas_z=(2.0,))


def _same(a, b):
    for name in ("bound_T", "settling_eta", "tv_total"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def _timeless(summaries):
    return [dataclasses.replace(s, wall_time=0.0) for s in summaries]


def test_process_pool_gives_the_local_results():
    study = _Fixed(tuple(AlphaStudy(alphas=(0.75, 1.0)).configs()))   # two tasks
    serial = run_study(study, LOCAL)
    pooled = run_study(study, Execution(workers=2, cache_dir=None, progress=False))
    assert _timeless(pooled) == _timeless(serial)


def test_dask_cluster_gives_the_local_results():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = run_study(SMALL, Execution(scheduler=cluster.scheduler_address,
                                            cache_dir=None, progress=False))
    _same(remote, run_study(SMALL, LOCAL))


def test_the_roller_study_lists_carrier_and_roller_runs_and_checks_its_options():
    study = RollerStudy(cases=("case1-realisable",), alphas=(0.75,), roller_counts=(12, 24))
    plants = [config.plant.name for config in study.configs()]
    assert plants == ["multibody", "multibody-rollers12", "multibody-rollers24"]
    assert all(config.motor == "limited" for config in study.configs())
    assert [type(task).__name__ for task in study.tasks()] == ["RollerRun"] * 3 + [
        "DetentTask"] * 2
    with pytest.raises(ValueError, match="case must be one of"):
        RollerStudy(cases=("case9",))
    with pytest.raises(ValueError, match=r"rollers must be an integer in \[3, 30\]"):
        RollerStudy(roller_counts=(2,))


def test_a_roller_run_that_failed_keeps_only_its_failure_time():
    task = RollerRun(case_config("case2"))
    assert task.decode_result({"failed_at": 1.98}) == {"failed_at": 1.98}
    with pytest.raises(ValueError, match="wrong keys"):
        task.decode_result({"failed_at": None})



def test_the_roller_studies_run_on_the_multibody_plant_s_default_contact():
    """TAMSI left Drake in 1.57: the roller studies, their runs and their detent
    measurement take the multibody spec's default approximation (SAP's lagged)."""
    default = MultibodyRobotPlant().contact_approximation
    for study in (RollerStudy(cases=("case2",), alphas=(0.75,)), RealWheelStudy()):
        assert study.contact_approximation == default
        assert {config.plant.contact_approximation for config in study.configs()} == {default}
        detents = [task for task in study.tasks() if isinstance(task, DetentTask)]
        assert [task.rollers for task in detents] == [12, 24]
        assert {task.contact_approximation for task in detents} == {default}


def test_the_real_wheel_study_runs_each_law_on_each_wheel_and_checks_its_options():
    study = RealWheelStudy()
    configs = study.configs()
    assert len(configs) == 2 * 3 * len(REAL_WHEEL_LAWS)
    assert [c.plant.name for c in configs[:6:3]] == ["multibody", "multibody-rollers12"]
    assert [(c.discretization, c.observer) for c in configs[:3]] == list(REAL_WHEEL_LAWS)
    assert {(c.case, c.gains.alpha, c.duration, c.period, c.motor) for c in configs} == {
        ("case1", 0.75, 15.0, 0.01, "ideal"), ("case2", 0.75, 15.0, 0.01, "ideal")}
    runs = [task for task in study.tasks() if isinstance(task, RollerRun)]
    assert {(task.tail_seconds, task.thresholds) for task in runs} == {(2.5, (1e-3, 1e-4, 1e-6))}
    for options, message in (({"cases": ("case3",)}, "case must be one of case1, case2"),
                             ({"roller_counts": (40,)}, r"rollers must be an integer in \[3, 30\]"),
                             ({"duration": 2.0}, "duration must be longer than the tail"),
                             ({"laws": (("explicit", "pid"),)}, "observer must be one of"),
                             ({"laws": ()}, "laws must not be empty"),
                             ({"contact_approximation": "bullet"}, "contact_approximation")):
        with pytest.raises(ValueError, match=message):
            RealWheelStudy(**options)


def test_a_roller_run_summarises_the_tail_it_is_given():
    """A 2 s run on 12 rollers: the band over the last 0.5 s, the thresholds asked for,
    the effort and the observer's estimate; the summary passes its own schema check."""
    config = case_config("case1", duration=2.0, discretization="implicit", observer="dob",
                         plant=MultibodyRobotPlant(wheels="rollers", rollers=12))
    task = RollerRun(config, thresholds=(1e-1, 1e-3), tail_seconds=0.5)
    summary = task.run()
    assert task.decode_result(summary) is summary
    assert len(summary["settling_eta_bands"]) == 2 and len(summary["tail_mean_d_hat"]) == 3
    (result,) = simulate_many([config])
    tail = result.t >= result.t[-1] - 0.5
    np.testing.assert_allclose(summary["band_e"], np.max(np.abs(result.e[tail]), axis=0))
    assert summary["tv_tau_bar"] == pytest.approx(result.metrics.tv_tau_bar)
    np.testing.assert_allclose(summary["tail_mean_d_hat"],
                               np.mean(result.extra["d_hat"][tail], axis=0))
    with pytest.raises(ValueError, match="wrong keys"):
        task.decode_result({k: v for k, v in summary.items() if k != "tail_mean_d_hat"})


def test_the_observer_noise_study_trades_effort_against_t_f():
    """Case 1 under a constant disturbance and 1e-3 m/s of velocity noise: the observer
    brings e back near the noise floor at every T_f, and a longer T_f costs less TV, as
    the estimate's noise predicts."""
    study = ObserverNoiseStudy(noise_levels=(1e-3,), time_constants=(2.0, 20.0),
                               discretizations=("explicit",))
    trade = run_study(study, LOCAL)
    assert trade.band_e.shape == (1, 1, 4) and trade.estimate_noise.shape == (1, 1, 2, 3)
    assert np.all(trade.band_ratio[0, 0, 2:] < 1.5) and trade.band_ratio[0, 0, 1] > 100.0
    tv = trade.tv_total[0, 0]
    assert tv[2] > tv[3] > tv[0]             # T_f = 2 h costs more than 20 h
    predicted = estimate_noise(np.array([[0.5], [0.05]]), 1e-3, 0.01)   # gamma = h / T_f
    np.testing.assert_allclose(trade.estimate_noise[0, 0], np.broadcast_to(predicted, (2, 3)),
                               rtol=0.15)
    assert tv[3] - tv[0] == pytest.approx(added_tv(2500, 1e-3, 0.2), rel=0.2)
    assert trade.recommended_time_constant(allowance=0.25) == [[20.0]]
    assert trade.recommended_time_constant(allowance=0.01) == [[None]]
    record = json_ready(trade.record())
    assert record["recommended_time_constant_periods"] == [[20.0]]
    with pytest.raises(ValueError, match="time_constants must be >= 1 sampling period"):
        ObserverNoiseStudy(time_constants=(0.5,))


def test_a_run_summary_keeps_the_estimate_s_noise_through_the_cache_format():
    configs = [case_config("case1", duration=2.0, observer=observer) for observer in
               ("none", "dob")]
    plain, observed = (RunSummary.of(r) for r in simulate_many(configs))
    assert plain.tail_std_d_hat is None and len(observed.tail_std_d_hat) == 3
    for summary in (plain, observed):
        assert RunSummary.from_data(json.loads(json.dumps(summary.to_data()))) == summary
