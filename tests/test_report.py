"""The one-command report and the study commands of the CLI."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from fwmr_drake.app import report
from fwmr_drake.app.cli import main
from fwmr_drake.app.execution import Execution
from fwmr_drake.studies.alpha import AlphaStudy
from fwmr_drake.studies.benchmark import BenchmarkStudy
from fwmr_drake.studies.cases import CasesStudy
from fwmr_drake.studies.discretization import DiscretizationStudy
from fwmr_drake.studies.gains import GainStudy
from fwmr_drake.studies.observer_noise import ObserverNoiseStudy
from fwmr_drake.studies.real_wheels import RealWheelStudy
from fwmr_drake.studies.robustness import RobustnessStudy
from fwmr_drake.studies.rollers import RollerStudy
from fwmr_drake.studies.sampling import SamplingStudy
from fwmr_drake.studies.tuning import TuningStudy

ROOT = Path(__file__).parent.parent
LOCAL = Execution(workers=1, cache_dir=None, progress=False)

SHORT_STUDIES = {
    "cases": CasesStudy(cases=("case1", "case2", "case1-realisable"),
                        plants=("planar", "gazebo", "multibody"), duration=6.0,
                        spread_runs=2),
    "gains": GainStudy(lambdas_eta=(1.0, 2.0), lambdas_z=(1.0, 2.0)),
    "alpha": AlphaStudy(alphas=(0.6, 0.75, 1.0)),
    "robustness": RobustnessStudy(samples=4, mass_factors=(1.0, 1.2),
                                  inertia_factors=(1.0, 1.2)),
    "sampling": SamplingStudy(periods=(0.0, 0.01), alphas=(0.75,), duration=6.0),
    "rollers": RollerStudy(cases=("case1-realisable",), alphas=(0.75,), roller_counts=(12,),
                           duration=3.0, spread_runs=0),
    "discretization": DiscretizationStudy(
        alphas=(0.75, 1.0), periods=(0.01,), cases=("case1",), period_duration=4.0,
        disturbance_samples=1, mass_factors=(1.2,), inertia_factors=(1.0,)),
    "real_wheels": RealWheelStudy(cases=("case1",), roller_counts=(12,),
                                  laws=(("explicit", "none"), ("implicit", "dob")),
                                  duration=3.0, tail_seconds=1.0,
                                  time_constants=(0.05, 0.2), spread_runs=1),
    "observer_noise": ObserverNoiseStudy(noise_levels=(1e-3,), time_constants=(0.05,),
                                         discretizations=("implicit",)),
    "tuning": TuningStudy(duration=4.0),
    "benchmark": BenchmarkStudy(controllers=("finite-time", "pid"), references=("point",),
                                conditions=("nominal",), duration=3.0)}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A shortened ``run.py paper --rollers``: Cases 1 and 2 for 6 s on three plants,
    small studies; its report, findings page and studies.json."""
    out = tmp_path_factory.mktemp("paper")
    report.write_report(out, LOCAL, studies=SHORT_STUDIES)
    return out


@pytest.mark.slow
def test_report_puts_the_paper_numbers_beside_ours(written):
    text = (written / "report.md").read_text()
    for number in ("6.4031 s", "5.2357 s", "4.24 s", "56.11", "116.76", "14.50 s", "36.19",
                   "4.35 s", "11.54 s"):
        assert number in text
    assert "5.4350 s" in text and "V0 = 5.8084" in text   # Case 2's bound and its reason
    assert "## Headline findings" in text and "the corollary" in text
    _assert_tables_are_rectangular(text)
    images = [line[line.index("(") + 1:-1] for line in text.splitlines()
              if line.startswith("![")]
    assert images and all((written / image).is_file() for image in images)
    # Which multibody runs slip, the realisable Case 1, real rollers.
    assert "## Wheel slip on the MultibodyPlant" in text
    assert "Case 1 with alpha = 1 is not realisable on the robot" in text
    assert "The realisable Case 1 (Case 1's e(0) scaled by 0.06" in text
    assert "limited motors, MultibodyPlant) does not slip" in text
    assert "## Finite time on real rollers" in text and "multibody-rollers12" in text
    assert "## Implicit discretization at the paper's 0.01 s" in text
    assert "end inside N with the observer" in text
    # The real-wheel table beside the prototype's, and the observer under noise.
    assert "## Finite time on real wheels" in text
    assert "plain (today's law), prototype | 9e-08, 3.50, 3.80 / 1e-02, -, - |" in text
    assert "## The disturbance observer under velocity-measurement noise" in text
    assert "Recommended T_f" in text
    # The report names the paper's figures and equations by number, and refers to no
    # tracker issue and no file outside the repository.
    assert "the paper's Figs. 13 and 14" in text and "eq. (29)" in text
    # The paper's central figure, the two laws overlaid, for each case; the dwell rule.
    for case in ("case1", "case2"):
        assert f"![{case}_ft_vs_asymptotic](report/{case}_ft_vs_asymptotic.png)" in text
    assert "\"never\" means not within 1e-06 throughout the run's last 1 s" in text
    assert not re.search(r"issue \d|DESIGN\.md|fig:|eq\. normbound|\(time\)", text)
    # The spread of the figures that move with the rounding, from the perturbed runs.
    assert "e(0) scaled by 1 + k 1e-12 (k = 1 .. 2)" in text


@pytest.mark.slow
def test_every_section_and_headline_finding_comes_from_a_result(written):
    text = (written / "report.md").read_text()
    headings = [line for line in text.splitlines() if line.startswith("## ")]
    assert headings[:4] == ["## Headline findings",
                            "## Case 1: point stabilization: the paper's Table 1",
                            "## Case 2: S-curve tracking: the paper's Table 2", "## Case 3"]
    order = [SHORT_STUDIES[name].title for name in ("gains", "alpha", "robustness",
                                                    "sampling", "rollers", "discretization",
                                                    "real_wheels", "observer_noise")]
    assert [h[3:] for h in headings if h[3:] in order] == order
    headline = text.split("## Headline findings")[1].split("\n## ")[0]
    findings = (written / "findings.md").read_text()
    listed = [line for line in headline.splitlines() if line.startswith("- ")]
    assert len(listed) >= 15 and all(line in findings for line in listed)
    assert all(re.search(r": \*\*(holds|does not hold)\*\*\. ", line)
               for line in findings.splitlines() if line.startswith("- "))
    assert findings.count("\n- ") > len(listed)   # the sections' findings too
    studies = json.loads((written / "report" / "studies.json").read_text())
    assert list(studies) == list(SHORT_STUDIES)
    assert studies["gains"]["bound_T"][1][1] == pytest.approx(6.4031, abs=5e-5)
    cases = {(r["case"], r["plant"], r["alpha"]): r for r in studies["cases"]["runs"]}
    assert cases[("case1", "planar", 0.75)]["metrics"]["bound_T"] == pytest.approx(
        6.4031, abs=5e-5)
    assert len(studies["cases"]["spread"][0]["metrics"]) == 2


@pytest.mark.slow
def test_paper_without_rollers_leaves_the_long_studies_out(tmp_path, capsys):
    studies = {name: study for name, study in report.report_studies().items()}
    long_running = {"rollers", "real_wheels", "sensing"}
    assert not long_running & set(studies)
    assert set(report.report_studies(rollers=True)) == set(studies) | long_running
    path = report.write_report(tmp_path, LOCAL, studies={
        "cases": CasesStudy(cases=("case1",), plants=("planar",), duration=2.0,
                            spread_runs=0),
        "alpha": AlphaStudy(alphas=(0.75,))})
    text = path.read_text()
    said = capsys.readouterr().out.splitlines()   # each study's size, then its time
    assert [line.split(":")[0] for line in said] == ["cases", "cases", "alpha", "alpha",
                                                     "findings"]
    assert re.fullmatch(r"cases: \d+ (runs|tasks)", said[0])
    assert re.fullmatch(r"alpha: done in \d+ s", said[3])
    findings = (tmp_path / "findings.md").read_text()   # the last line: the verdicts' sum
    held = sum(int(n) for n in re.findall(r"^(\d+) of \d+ hold\.$", findings, re.M))
    total = sum(int(n) for n in re.findall(r"^\d+ of (\d+) hold\.$", findings, re.M))
    assert total > 0 and said[4] == f"findings: {held} of {total} hold " \
                                    f"({tmp_path / 'findings.md'})"
    _assert_tables_are_rectangular(text)
    for title in (RollerStudy.title, RealWheelStudy.title):
        assert f"## {title}\n\nNot run in this report (minutes of runs): `python run.py " \
               "paper --rollers` adds" in text
    assert "## Gain surface" not in text   # a study that did not run has no section
    assert "python run.py paper --rollers" in (tmp_path / "findings.md").read_text()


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


def test_study_command_writes_its_results(tmp_path, capsys):
    assert main(["study", "alpha", "--alphas", "0.75", "1", "--workers", "1",
                 "--out", str(tmp_path), "--cache", str(tmp_path / "private")]) == 0
    # its size up front, and a one-line result at the end
    said = capsys.readouterr().out.splitlines()
    assert said[0] == "alpha: 2 runs" and said[1].endswith("findings hold")
    # the folder names the option that differs from the study's default
    folder = tmp_path / "studies" / "alpha_alphas-0.75,1"
    written = json.loads((folder / "alpha.json").read_text())
    assert written["settling_eta"] == pytest.approx([4.04, 13.0], abs=0.02)
    assert (folder / "alpha_tv.png").is_file()
    section = (folder / "alpha.md").read_text()
    assert "## alpha (the paper's Figs. 15, 16 and 17)" in section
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
    (["study", "real-wheels", "--spread-runs", "-1"], "--spread-runs must be a whole number"),
    (["study", "rollers", "--rollers", "31"], "--rollers must be an integer in [3, 30]"),
    (["study", "cases", "--duration", "0"], "--duration must be finite and > 0"),
    (["study", "observer-noise", "--time-constants", "0.005"],
     "--time-constants must be >= the sampling period 0.01 s"),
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
    assert not (tmp_path / "studies").exists()   # nothing written for bad input


@pytest.mark.slow
def test_the_study_commands_document_their_options_without_tracker_numbers():
    for name, options in (("real-wheels", ("--rollers", "--duration", "--contact",
                                           "--spread-runs")),
                          ("observer-noise", ("--noise-levels", "--time-constants", "--seed",
                                              "filter times T_f [s]")),
                          ("cases", ("--duration", "--spread-runs"))):
        completed = subprocess.run([sys.executable, "run.py", "study", name, "--help"],
                                   cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert completed.returncode == 0
        help_text = " ".join(completed.stdout.split())
        assert all(option in help_text for option in options), help_text
        assert not re.search(r"issue \d|DESIGN", help_text)


def test_the_real_wheel_study_refuses_a_contact_this_drake_lacks(tmp_path, capsys):
    from fwmr_drake.drake.multibody.contact import available_contact_approximations
    if "tamsi" in available_contact_approximations():
        pytest.skip("this Drake still has TAMSI")
    with pytest.raises(SystemExit) as exit_:
        main(["study", "real-wheels", "--contact", "tamsi", "--out", str(tmp_path)])
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "--contact must be one of sap, similar, lagged" in error[0]
