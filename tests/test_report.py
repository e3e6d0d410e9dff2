"""The one-command report and the study commands of the CLI."""

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fwmr_drake.studies import findings

from fwmr_drake.app import report
from fwmr_drake.app.cli import main
from fwmr_drake.app.execution import Execution
from fwmr_drake.core.cases import case_config
from fwmr_drake.core.config import PLANTS
from fwmr_drake.studies.base import (AlphaStudy, DiscretizationStudy, DisturbanceStudy,
                                     GainStudy, MismatchStudy, ObserverNoiseStudy,
                                     RealWheelEffects, RealWheelStudy, RollerRun,
                                     RollerStudy, SamplingStudy)

ROOT = Path(__file__).parent.parent


def test_case_configs_cover_every_case_controller_and_plant():
    configs = report.case_configs()
    keys = {(c.case, c.plant.name, c.gains.alpha) for c in configs}
    assert ("case1", "planar", 0.75) in keys and ("case2", "gazebo", 1.0) in keys
    assert ("case1", "multibody", 1.0) in keys
    assert {c.plant.name for c in configs if c.case == "case3"} == {"multibody"}
    assert len(keys) == len(configs)


SHORT_STUDIES = {
    "gains": GainStudy(lambdas_eta=(1.0, 2.0), lambdas_z=(1.0, 2.0)),
    "alpha": AlphaStudy(alphas=(0.6, 0.75, 1.0)),
    "disturbance": DisturbanceStudy(samples=4),
    "disturbance_common": DisturbanceStudy(samples=4, bound_alpha=1.0),
    "disturbance_observer": DisturbanceStudy(samples=4, observer="dob"),
    "mismatch": MismatchStudy(mass_factors=(1.0, 1.2), inertia_factors=(1.0, 1.2)),
    "sampling": SamplingStudy(periods=(0.0, 0.01), alphas=(0.75,), duration=6.0),
    "rollers": RollerStudy(cases=("case1-realisable",), alphas=(0.75,), roller_counts=(12,),
                           duration=3.0),
    "real_wheels": RealWheelStudy(cases=("case1",), roller_counts=(12,),
                                  laws=(("explicit", "none"), ("implicit", "dob")),
                                  duration=3.0, tail_seconds=1.0,
                                  time_constants=(5.0, 20.0)),
    "observer_noise": ObserverNoiseStudy(noise_levels=(1e-3,), time_constants=(5.0,),
                                         discretizations=("implicit",)),
    "discretization": DiscretizationStudy(
        alphas=(0.75, 1.0), periods=(0.01,), cases=("case1",), period_duration=4.0,
        disturbance_samples=1, mass_factors=(1.2,), inertia_factors=(1.0,))}


@pytest.fixture(scope="module")
def reproduction():
    """A shortened ``run.py paper``: Cases 1 and 2 for 6 s on two plants, small studies."""
    short = [case_config(case, alpha=alpha, plant=PLANTS[plant]).with_changes(duration=6.0)
             for case in ("case1", "case2") for plant in ("planar", "gazebo")
             for alpha in (0.75, 1.0)]
    short += [case_config(case, alpha=alpha, plant=PLANTS["multibody"], duration=6.0)
              for case in ("case1", "case1-realisable") for alpha in (0.75, 1.0)]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(report, "case_configs", lambda: short)
        patch.setattr(report, "report_studies", lambda: SHORT_STUDIES)
        yield report.reproduce(Execution(workers=1, cache_dir=None, progress=False))


@pytest.mark.slow
def test_report_puts_the_paper_numbers_beside_ours(reproduction, tmp_path):
    figures = report._write_figures(reproduction, tmp_path / "report")
    text = "\n".join(report.render_report(reproduction, figures))
    for number in ("6.4031 s", "5.2357 s", "4.24 s", "56.11", "116.76", "14.50 s", "36.19",
                   "4.35 s", "11.54 s"):
        assert number in text
    assert "5.4350 s" in text and "V0 = 5.8084" in text   # Case 2's bound and its reason
    assert "## Headline findings" in text and "the corollary" in text
    _assert_tables_are_rectangular(text)
    images = [line[line.index("(") + 1:-1] for line in text.splitlines()
              if line.startswith("![")]
    assert images and all((tmp_path / image).is_file() for image in images)
    # Issue 12: which multibody runs slip, the realisable Case 1, real rollers.
    assert "## Wheel slip on the MultibodyPlant" in text
    assert "Case 1 with alpha = 1 is not realisable on the robot" in text
    assert "The realisable Case 1 (Case 1's e(0) scaled by 0.06" in text
    assert "limited motors, MultibodyPlant) does not slip" in text
    assert "## Finite time on real rollers" in text and "multibody-rollers12" in text
    assert "## Implicit discretization at the paper's 0.01 s (issue 8)" in text
    assert "end inside N with the observer" in text
    # Issue 14: the real-wheel table beside the prototype's, and the observer under noise.
    assert "## Finite time on real wheels" in text
    assert "plain (today's law), prototype | 9e-08, 3.50, 3.80 / 1e-02, -, - |" in text
    assert "## The disturbance observer under velocity-measurement noise" in text
    assert "Recommended T_f" in text


@pytest.mark.slow
def test_write_report_writes_the_report_and_the_studies(tmp_path, monkeypatch):
    monkeypatch.setattr(report, "case_configs", lambda: [
        case_config(case, alpha=alpha).with_changes(duration=2.0)
        for case in ("case1", "case2") for alpha in (0.75, 1.0)])
    monkeypatch.setattr(report, "report_studies", lambda: {
        "gains": GainStudy(lambdas_eta=(2.0,), lambdas_z=(2.0,)),
        "alpha": AlphaStudy(alphas=(0.75,)), "disturbance": DisturbanceStudy(samples=1),
        "disturbance_common": DisturbanceStudy(samples=1, bound_alpha=1.0),
        "mismatch": MismatchStudy(mass_factors=(1.0,), inertia_factors=(1.0,)),
        "sampling": SamplingStudy(periods=(0.01,), alphas=(0.75,), duration=2.0)})
    path = report.write_report(tmp_path, Execution(workers=1, cache_dir=None,
                                                   progress=False))
    _assert_tables_are_rectangular(path.read_text())
    studies = json.loads((tmp_path / "report" / "studies.json").read_text())
    assert set(studies) == {"gains", "alpha", "disturbance", "disturbance_common",
                            "mismatch", "sampling"}
    assert studies["gains"]["bound_T"] == [[pytest.approx(6.4031, abs=5e-5)]]


@pytest.mark.slow
def test_the_findings_are_the_data_s_verdicts(reproduction):
    """Each finding's verdict, recomputed here from the runs and studies."""
    run = reproduction.run
    c1, c1_as = run("case1", "planar", 0.75).metrics, run("case1", "planar", 1.0).metrics
    c2 = run("case2", "planar", 0.75).metrics
    sweep, rob = reproduction.studies["alpha"], reproduction.studies["disturbance"]
    expected = {
        findings.bound_of_case1: abs(c1.bound_T - 6.4031) < 5e-5,
        findings.bound_of_case2: abs(c2.bound_T - 5.2357) < 5e-5,
        findings.settles_within_bound: c1.settling_time_eta <= c1.bound_T,
        findings.finite_time_is_faster: (c1_as.settling_time_eta is None
                                         or c1.settling_time_eta < c1_as.settling_time_eta),
        findings.z2_settles_under_sampling: c1.settling_time_z2 is not None
                                            and c2.settling_time_z2 is not None,
        findings.bound_grows_with_alpha: bool(np.all(np.diff(sweep.bound_T[:2]) > 0)),
        findings.corollary_holds: bool(rob.inside.all()),
    }
    for predicate, verdict in expected.items():
        assert predicate(reproduction).holds == verdict, predicate.__name__
    # What the 6 s runs show, as the full report does.
    assert findings.bound_of_case1(reproduction).holds
    assert not findings.bound_of_case2(reproduction).holds
    assert not findings.z2_settles_under_sampling(reproduction).holds
    predicates = findings.HEADLINE + findings.GAIN_SURFACE + findings.ALPHA_SWEEP
    every = findings.evaluate(reproduction, predicates)
    assert len(every) == len(predicates)   # this reproduction has the data of each
    assert all(f.claim and f.evidence and isinstance(f.holds, bool) for f in every)


@pytest.mark.slow
def test_a_finding_flips_when_its_data_do(reproduction):
    sweep = reproduction.studies["alpha"]
    assert findings.bound_grows_with_alpha(reproduction).holds
    reversed_bound = dataclasses.replace(sweep, bound_T=sweep.bound_T[::-1].copy())
    altered = dataclasses.replace(reproduction,
                                  studies={**reproduction.studies, "alpha": reversed_bound})
    assert not findings.bound_grows_with_alpha(altered).holds

    rob = reproduction.studies["disturbance"]
    for inside in (np.ones_like(rob.inside), np.zeros_like(rob.inside)):
        altered = dataclasses.replace(reproduction, studies={
            **reproduction.studies, "disturbance": dataclasses.replace(rob, inside=inside)})
        assert findings.corollary_holds(altered).holds == bool(inside.all())

    c1 = reproduction.run("case1", "planar", 0.75)
    never = dataclasses.replace(c1, e=np.ones_like(c1.e))   # e never settles
    altered = dataclasses.replace(reproduction, runs={
        **reproduction.runs, ("case1", "planar", 0.75): never})
    assert findings.settles_within_bound(reproduction).holds
    assert not findings.settles_within_bound(altered).holds
    assert "never" in findings.settles_within_bound(altered).evidence


@pytest.mark.slow
def test_a_finding_without_its_data_is_left_out(reproduction):
    bare = dataclasses.replace(reproduction, runs={}, studies={})
    assert findings.evaluate(bare, findings.HEADLINE + findings.GAIN_SURFACE
                             + findings.ALPHA_SWEEP) == []
    no_settling = dataclasses.replace(reproduction.studies["alpha"],
                                      settling_eta=np.full(3, np.nan))
    finding = findings.recommended_alphas_settle(dataclasses.replace(
        reproduction, studies={**reproduction.studies, "alpha": no_settling}))
    assert not finding.holds and "none settle" in finding.evidence


def _assert_tables_are_rectangular(text):
    """Every row of every Markdown table has its header's number of cells (pipes inside
    cells, as in ||e||, are escaped)."""
    width = None
    for line in text.splitlines():
        if not line.startswith("|"):
            width = None
            continue
        cells = len(re.split(r"(?<!\\)\|", line)) - 2
        if width is None:
            width = cells
        assert cells == width, line


def test_study_command_writes_its_results(tmp_path):
    assert main(["study", "alpha", "--alphas", "0.75", "1", "--workers", "1",
                 "--out", str(tmp_path), "--cache", str(tmp_path / "private")]) == 0
    written = json.loads((tmp_path / "studies" / "alpha" / "alpha.json").read_text())
    assert written["settling_eta"] == pytest.approx([4.04, 13.0], abs=0.02)
    assert (tmp_path / "studies" / "alpha" / "alpha_tv.png").is_file()
    assert list((tmp_path / "private").rglob("*.npz"))   # cached under --cache


@pytest.mark.parametrize("arguments, message", [
    (["study", "gains", "--lambdas", "0.5", "5", "0"], "--lambdas N must be a whole number"),
    (["study", "gains", "--alpha", "0.5"], "alpha must lie in (0.5, 1]"),
    (["study", "alpha", "--alphas"], "alphas must not be empty"),
    (["study", "sampling", "--alphas", "1.5"], "--alphas must lie in (0.5, 1]"),
    (["study", "robustness", "--samples", "0"], "samples"),
    (["study", "discretization", "--periods", "0"], "periods"),
    (["study", "discretization", "--alphas", "0.4"], "--alphas must lie in (0.5, 1]"),
    (["study", "nonsense"], "invalid choice"),
    (["study", "real-wheels", "--rollers", "2"], "--rollers must be an integer in [3, 30]"),
    (["study", "real-wheels", "--duration", "2"],
     "--duration must be longer than the tail of 2.5 s"),
    (["study", "real-wheels", "--contact", "bullet"], "invalid choice"),
    (["study", "observer-noise", "--time-constants", "0.5"],
     "--time-constants must be >= 1 sampling period"),
    (["study", "observer-noise", "--noise-levels", "-1"], "--noise-levels must be finite and > 0"),
    (["study", "observer-noise", "--seed", "-1"], "--seed must be a whole number"),
])
def test_bad_study_input_exits_2_with_one_line(arguments, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([*arguments, "--out", str(tmp_path)] if arguments[1] != "nonsense"
             else arguments)
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and message in error[0], error


def _summary(b, law, tv=(10.0, 10.0, 10.0), peak=0.5, settled=None):
    """A made-up :class:`RollerRun` summary of band ``b``; it settles to 1e-3 and 1e-4
    if the band is below them, or to 1e-4 at ``settled``."""
    return dict.fromkeys(RollerRun.KEYS) | {
        "failed_at": None, "band_e": [b / 10, b / 10, b], "band_z2": [b] * 3,
        "tail_max_abs_tau_bar": [0.01, 0.01, 0.01],
        "settling_eta_bands": [3.5 if b < 1e-3 else None,
                               settled or (3.8 if b < 1e-4 else None), None],
        "tv_tau_bar": list(tv), "max_abs_wheel_torque": peak,
        "tail_mean_d_hat": [0.0, 0.0, 0.1] if law[1] == "dob" else None}


def _real_wheel_effects(bands, sweep_settling=()):
    """Real-wheel effects with made-up summaries: Case 1 on the ideal wheel and on 12
    rollers, each law's band max |e_i| from ``bands[wheel][law]``; the T_f sweep at
    5, 10 and 20 h settles to 1e-4 at ``sweep_settling`` (none if empty)."""
    times = (5.0, 10.0, 20.0) if sweep_settling else ()
    study = RealWheelStudy(cases=("case1",), roller_counts=(12,), time_constants=times)
    runs = np.empty((1, 2, len(study.laws)), dtype=object)
    for w in range(2):
        for k, law in enumerate(study.laws):
            runs[0, w, k] = _summary(bands[w][k], law)
    sweep = np.empty((1, len(times)), dtype=object)
    for j, settled in enumerate(sweep_settling):
        sweep[0, j] = _summary(1e-8, ("implicit", "dob"), settled=settled)
    detent = {"ripple": 8e-5, "sideways_deficit": 0.01,
              "breakaway_predicted": [0.2, 0.2, 1.4], "breakaway_measured": [0.2, 1.4]}
    return RealWheelEffects(study, runs, [detent], sweep)


@pytest.mark.slow
def test_the_real_wheel_findings_are_the_data_s_verdicts(reproduction):
    ideal = [1e-7, 1e-12, 1e-9]
    cancelled = dataclasses.replace(reproduction, studies={
        "real_wheels": _real_wheel_effects([ideal, [2e-3, 1e-2, 6e-8]])})
    kept = dataclasses.replace(reproduction, studies={
        "real_wheels": _real_wheel_effects([ideal, [2e-3, 1e-2, 1e-4]])})
    assert findings.observer_cancels_the_detent(cancelled).holds
    assert not findings.observer_cancels_the_detent(kept).holds
    assert "12 rollers: 2.0e-03 against 1.0e-04" in findings.observer_cancels_the_detent(
        kept).evidence
    assert findings.paper_law_stalls_in_the_detent(cancelled).holds
    settled = dataclasses.replace(reproduction, studies={
        "real_wheels": _real_wheel_effects([ideal, [1e-5, 1e-2, 6e-8]])})
    assert not findings.paper_law_stalls_in_the_detent(settled).holds
    assert findings.observer_leaves_the_ideal_wheel_alone(cancelled).holds
    assert findings.observer_keeps_the_peak_torque(cancelled).holds
    assert findings.observer_effort_on_rollers(cancelled).holds
    # Without the study, or without the laws a finding compares, it is left out.
    assert findings.evaluate(dataclasses.replace(reproduction, studies={}),
                             findings.REAL_WHEELS) == []
    narrow = dataclasses.replace(reproduction, studies={"real_wheels": dataclasses.replace(
        _real_wheel_effects([ideal, [2e-3, 1e-2, 6e-8]]),
        study=RealWheelStudy(cases=("case1",), roller_counts=(12,),
                             laws=(("explicit", "none"),)))})
    assert findings.observer_cancels_the_detent(narrow) is None


@pytest.mark.slow
def test_the_time_constant_the_detent_allows_is_read_off_the_sweep(reproduction):
    def finding(settling):
        return findings.detent_limits_the_time_constant(dataclasses.replace(
            reproduction, studies={"real_wheels": _real_wheel_effects(
                [[1e-7, 1e-12, 1e-9], [2e-3, 1e-2, 6e-8]], settling)}))
    allowed = finding((4.0, 4.3, 9.0))   # 10 h 7.5% later, 20 h 125%
    assert allowed.holds and "longest within 10%: 10 h" in allowed.evidence
    assert not finding((4.0, 4.5, 9.0)).holds   # 10 h already 12.5% later
    assert not finding((4.0, 4.1, 4.2)).holds   # 20 h still on time
    assert findings.longest_time_constant(_real_wheel_effects(
        [[1e-7] * 3, [1e-3] * 3], (4.0, 4.5, 9.0))) == [5.0]
    assert finding(()) is None


@pytest.mark.slow
def test_the_observer_noise_findings_are_computed_from_the_study(reproduction):
    trade = reproduction.studies["observer_noise"]
    found = findings.evaluate(reproduction, findings.OBSERVER_NOISE)
    assert len(found) == len(findings.OBSERVER_NOISE)
    assert found[0].holds == bool(np.all(trade.band_ratio[..., 2:] <= 1.5))
    wide = dataclasses.replace(trade, band_e=trade.band_e * np.array([1.0, 1.0, 3.0]))
    altered = dataclasses.replace(reproduction, studies={"observer_noise": wide})
    assert not findings.observer_recovers_the_noise_floor(altered).holds
    noisy = dataclasses.replace(trade, estimate_noise=2.0 * trade.estimate_noise)
    altered = dataclasses.replace(reproduction, studies={"observer_noise": noisy})
    assert not findings.estimate_noise_follows_the_filter(altered).holds


def test_the_issue_14_study_commands_document_their_options():
    for name, options in (("real-wheels", ("--rollers", "--duration", "--contact")),
                          ("observer-noise", ("--noise-levels", "--time-constants", "--seed"))):
        completed = subprocess.run([sys.executable, "run.py", "study", name, "--help"],
                                   cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert completed.returncode == 0
        assert all(option in completed.stdout for option in options)


def test_the_real_wheel_study_refuses_a_contact_this_drake_lacks(tmp_path, capsys):
    from fwmr_drake.drake.multibody.contact import available_contact_approximations
    if "tamsi" in available_contact_approximations():
        pytest.skip("this Drake still has TAMSI")
    with pytest.raises(SystemExit) as exit_:
        main(["study", "real-wheels", "--contact", "tamsi", "--out", str(tmp_path)])
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "--contact must be one of sap, similar, lagged" in error[0]
