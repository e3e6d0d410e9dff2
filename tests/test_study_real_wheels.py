"""The real-wheel study: its runs and options, and its findings on made-up summaries."""

import dataclasses

import numpy as np
import pytest

from fwmr_drake.studies.real_wheels import (PROTOTYPE, REAL_WHEEL_LAWS, RealWheelEffects,
                                            RealWheelStudy, detent_limits_the_time_constant,
                                            longest_time_constant,
                                            observer_cancels_the_detent,
                                            observer_effort_on_rollers,
                                            observer_keeps_the_peak_torque,
                                            observer_leaves_the_ideal_wheel_alone,
                                            paper_law_stalls_in_the_detent)
from fwmr_drake.studies.roller_runs import Detent, RollerRun, RollerRunSummary, grid

DETENT = Detent(ripple=8e-5, sideways_deficit=0.01, breakaway_predicted=(0.2, 0.2, 1.4),
                breakaway_measured=(0.2, 1.4))


def test_the_real_wheel_study_runs_each_law_on_each_wheel_and_checks_its_options():
    study = RealWheelStudy()
    configs = study.configs()
    assert len(configs) == 2 * 3 * len(REAL_WHEEL_LAWS)
    assert [c.plant.name for c in configs[:6:3]] == ["multibody", "multibody-rollers12"]
    assert [(c.controller.discretization, c.controller.observer) for c in configs[:3]] == list(REAL_WHEEL_LAWS)
    assert {(c.case, c.gains.alpha, c.duration, c.period, c.motor) for c in configs} == {
        ("case1", 0.75, 15.0, 0.01, "ideal"), ("case2", 0.75, 15.0, 0.01, "ideal")}
    runs = [task for task in study.tasks() if isinstance(task, RollerRun)]
    assert {(task.tail_seconds, task.thresholds) for task in runs} == {(2.5, (1e-3, 1e-4, 1e-6))}
    # the T_f sweep in seconds, the observer's default of 5 periods among them
    sweep = study.sweep_configs()
    assert [c.controller.observer_options.time_constant for c in sweep[:5]] == list(study.time_constants)
    assert 0.05 in study.time_constants
    # every run on explicit rollers, of the table and of the sweep, runs again perturbed
    on_rollers = [c for c in configs + sweep if c.plant.wheels == "rollers"]
    assert len(runs) == len(configs) + len(sweep) + study.spread_runs * len(on_rollers)
    for options, message in (({"cases": ("case3",)}, "case must be one of case1, case2"),
                             ({"roller_counts": (40,)}, r"rollers must be an integer in \[3, 30\]"),
                             ({"duration": 2.0}, "duration must be longer than the tail"),
                             ({"laws": (("explicit", "pid"),)}, "observer must be one of"),
                             ({"laws": ()}, "laws must not be empty"),
                             ({"time_constants": (0.005,)},
                              "time_constants must be >= the sampling period"),
                             ({"contact_approximation": "bullet"}, "contact_approximation")):
        with pytest.raises(ValueError, match=message):
            RealWheelStudy(**options)


def _summary(b, law, tv=(10.0, 10.0, 10.0), peak=0.5, settled=None):
    """A made-up run summary of band ``b``; it settles to 1e-3 and 1e-4 if the band is
    below them, or to 1e-4 at ``settled``."""
    return RollerRunSummary(
        band_e=(b / 10, b / 10, b), band_z2=(b,) * 3, tail_max_abs_tau_bar=(0.01,) * 3,
        settling_eta_bands=(3.5 if b < 1e-3 else None,
                            settled or (3.8 if b < 1e-4 else None), None),
        tv_tau_bar=tuple(tv), max_abs_wheel_torque=peak,
        tail_mean_d_hat=(0.0, 0.0, 0.1) if law[1] == "dob" else None, max_slip_speed=0.0,
        max_slip_speed_across=0.0, slip_fraction=0.0, tail_mean_slip_speed=0.0, wall_time=1.0)


def _effects(bands, sweep_settling=(), laws=REAL_WHEEL_LAWS, spread=()):
    """Real-wheel effects with made-up summaries: Case 1 on the ideal wheel and on 12
    rollers, each law's band max |e_i| from ``bands[wheel][law]``; the T_f sweep at
    0.05, 0.1 and 0.2 s settles to 1e-4 at ``sweep_settling`` (none if empty); the
    plain law's run on 12 rollers has the perturbed runs of bands ``spread``."""
    times = (0.05, 0.1, 0.2) if sweep_settling else ()
    study = RealWheelStudy(cases=("case1",), roller_counts=(12,), time_constants=times,
                           laws=laws)
    runs = grid([_summary(bands[w][k], law) for w in range(2)
                 for k, law in enumerate(study.laws)], (1, 2, len(study.laws)))
    runs_spread = grid([()] * (2 * len(study.laws)), (1, 2, len(study.laws)))
    runs_spread[0, 1, 0] = tuple(_summary(b, study.laws[0]) for b in spread)
    sweep = grid([_summary(1e-8, ("implicit", "dob"), settled=s) for s in sweep_settling],
                 (1, len(times)))
    return RealWheelEffects(study, runs, [DETENT], sweep,
                            runs_spread, grid([()] * len(times), (1, len(times))))


IDEAL = [1e-7, 1e-12, 1e-9]


def test_the_real_wheel_findings_are_the_data_s_verdicts():
    cancelled = _effects([IDEAL, [2e-3, 1e-2, 6e-8]])
    kept = _effects([IDEAL, [2e-3, 1e-2, 1e-4]])
    assert observer_cancels_the_detent(cancelled).holds
    assert not observer_cancels_the_detent(kept).holds
    assert "12 rollers: 2.0e-03 against 1.0e-04" in observer_cancels_the_detent(kept).evidence
    assert paper_law_stalls_in_the_detent(cancelled).holds
    settled = _effects([IDEAL, [1e-5, 1e-2, 6e-8]])
    assert not paper_law_stalls_in_the_detent(settled).holds
    assert observer_leaves_the_ideal_wheel_alone(cancelled).holds
    assert observer_keeps_the_peak_torque(cancelled).holds
    assert observer_effort_on_rollers(cancelled).holds
    costly = dataclasses.replace(cancelled, runs=cancelled.runs.copy())
    costly.runs[0, 1, 2] = _summary(6e-8, ("implicit", "dob"), tv=(50.0,) * 3)
    assert not observer_effort_on_rollers(costly).holds
    torque = dataclasses.replace(cancelled, runs=cancelled.runs.copy())
    torque.runs[0, 0, 2] = _summary(1e-9, ("implicit", "dob"), peak=0.6)
    assert not observer_keeps_the_peak_torque(torque).holds
    # Without the laws a finding compares, it is left out.
    narrow = _effects([[1e-7], [2e-3]], laws=(("explicit", "none"),))
    assert observer_cancels_the_detent(narrow) is None
    assert observer_leaves_the_ideal_wheel_alone(narrow) is None
    assert [f.claim for f in narrow.findings()] == [
        paper_law_stalls_in_the_detent(narrow).claim]


def test_a_moving_band_shows_its_spread_in_the_table_and_the_evidence():
    effects = _effects([IDEAL, [2e-3, 1e-2, 6e-8]], spread=(5e-3, 4e-4))
    assert ("12 rollers: 2.0e-03 [4.0e-04, 5.0e-03] against 6.0e-08"
            in observer_cancels_the_detent(effects).evidence)
    text = "\n".join(effects.section({}))
    assert "/ 2.0e-03 [4.0e-04, 5.0e-03], - [3.50, -], - |" in text   # 4e-4 reaches 1e-3
    assert "plain (today's law), prototype | 9e-08, 3.50, 3.80 / 1e-02, -, - |" in text
    assert PROTOTYPE[("case2", 12, ("explicit", "none"))].text(False) == "1e-03"


def test_the_time_constant_the_detent_allows_is_read_off_the_sweep():
    def finding(settling):
        return detent_limits_the_time_constant(_effects([IDEAL, [2e-3, 1e-2, 6e-8]],
                                                        settling))
    allowed = finding((4.0, 4.3, 9.0))   # 0.1 s 7.5% later, 0.2 s 125%
    assert allowed.holds and "longest within 10%: 0.1 s" in allowed.evidence
    assert not finding((4.0, 4.5, 9.0)).holds   # 0.1 s already 12.5% later
    assert not finding((4.0, 4.1, 4.2)).holds   # 0.2 s still on time
    assert longest_time_constant(_effects([[1e-7] * 3, [1e-3] * 3], (4.0, 4.5, 9.0))) == [0.05]
    assert finding(()) is None


def test_the_section_weighs_the_detent_s_t_f_against_the_noise_study_s():
    from fwmr_drake.studies.observer_noise import ObserverNoiseStudy, ObserverNoiseTradeoff
    effects = _effects([IDEAL, [2e-3, 1e-2, 6e-8]], (4.0, 4.3, 9.0))
    study = ObserverNoiseStudy(noise_levels=(1e-3,), time_constants=(0.05, 0.1, 0.2),
                               discretizations=("implicit",))
    shape = (1, 1, 5)
    tv = np.array([[[100.0, 50.0, 140.0, 130.0, 110.0]]])
    noise = ObserverNoiseTradeoff(study, np.ones(shape), np.ones(shape), tv, np.ones(shape),
                                  np.ones((1, 1, 3, 3)))
    text = "\n".join(effects.section({}, observer_noise=noise))
    assert ("0.001 m/s: no T_f meets both (the noise asks for 0.2 s, the detent allows up "
            "to 0.1 s); at 0.1 s the TV is 1.30 times the noise floor's") in text
    assert "the velocity noise allows" not in "\n".join(effects.section({}))
