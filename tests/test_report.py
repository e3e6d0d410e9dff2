"""The one-command report and the study commands of the CLI."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from fwmr_drake import report
from fwmr_drake.execution import Execution
from fwmr_drake.studies import (AlphaStudy, DiscretizationStudy, DisturbanceStudy,
                                GainStudy, MismatchStudy, RollerStudy, SamplingStudy)
from fwmr_drake.cases import case_config
from fwmr_drake.config import PLANTS
from fwmr_drake.cli import main

ROOT = Path(__file__).parent.parent


def test_case_configs_cover_every_case_controller_and_plant():
    configs = report.case_configs()
    keys = {(c.case, c.plant.name, c.gains.alpha) for c in configs}
    assert ("case1", "planar", 0.75) in keys and ("case2", "gazebo", 1.0) in keys
    assert ("case1", "multibody", 1.0) in keys
    assert {c.plant.name for c in configs if c.case == "case3"} == {"multibody"}
    assert len(keys) == len(configs)


def test_report_puts_the_paper_numbers_beside_ours(tmp_path, monkeypatch):
    short = [case_config(case, alpha=alpha, plant=PLANTS[plant]).with_changes(duration=6.0)
             for case in ("case1", "case2") for plant in ("planar", "gazebo")
             for alpha in (0.75, 1.0)]
    short += [case_config(case, alpha=alpha, plant=PLANTS["multibody"], duration=6.0)
              for case in ("case1", "case1-realisable") for alpha in (0.75, 1.0)]
    monkeypatch.setattr(report, "case_configs", lambda: short)
    monkeypatch.setattr(report, "report_studies", lambda: {
        "gains": GainStudy(lambdas_eta=(1.0, 2.0), lambdas_z=(1.0, 2.0)),
        "alpha": AlphaStudy(alphas=(0.75, 1.0)),
        "disturbance": DisturbanceStudy(samples=4),
        "disturbance_common": DisturbanceStudy(samples=4, bound_alpha=1.0),
        "mismatch": MismatchStudy(mass_factors=(1.0, 1.2), inertia_factors=(1.0,)),
        "sampling": SamplingStudy(periods=(0.0, 0.01), alphas=(0.75,), duration=6.0),
        "rollers": RollerStudy(cases=("case1-realisable",), alphas=(0.75,),
                               roller_counts=(12,), duration=3.0),
        "discretization": DiscretizationStudy(
            alphas=(0.75, 1.0), periods=(0.01,), cases=("case1",), period_duration=4.0,
            disturbance_samples=1, mass_factors=(1.2,), inertia_factors=(1.0,))})
    path = report.write_report(tmp_path, Execution(workers=1, cache_dir=None,
                                                   progress=False))
    text = path.read_text()
    for number in ("6.4031 s", "5.2357 s", "4.24 s", "56.11", "116.76", "14.50 s", "36.19",
                   "4.35 s", "11.54 s"):
        assert number in text
    assert "5.4350 s" in text and "V0 = 5.8084" in text   # Case 2's bound and its reason
    assert "## Headline findings" in text and "Corollary" in text
    _assert_tables_are_rectangular(text)
    images = [line[line.index("(") + 1:-1] for line in text.splitlines()
              if line.startswith("![")]
    assert images and all((tmp_path / image).is_file() for image in images)
    studies = json.loads((tmp_path / "report" / "studies.json").read_text())
    assert set(studies) == {"gains", "alpha", "disturbance", "disturbance_common",
                            "mismatch", "sampling", "rollers", "discretization"}
    # Issue 12: which multibody runs slip, the realisable Case 1, real rollers.
    assert "## Wheel slip on the MultibodyPlant" in text
    assert "Case 1 with alpha = 1 is not realisable on the robot" in text
    assert "The realisable Case 1 (Case 1's e(0) scaled by 0.06" in text
    assert "limited motors, MultibodyPlant) does not slip" in text
    assert "## Finite time on real rollers" in text and "multibody-rollers12" in text
    assert studies["rollers"]["wheels"] == ["multibody", "multibody-rollers12"]
    assert "## Implicit discretization at the paper's 0.01 s (issue 8)" in text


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
    assert written["settling_eta"] == pytest.approx([4.04, 13.0])
    assert (tmp_path / "studies" / "alpha" / "alpha_tv.png").is_file()
    assert list((tmp_path / "private").rglob("*.npz"))   # cached under --cache


@pytest.mark.parametrize("arguments, message", [
    (["study", "gains", "--lambdas", "0.5", "5", "0"], "must not be empty"),
    (["study", "gains", "--alpha", "0.5"], "alpha must lie in (0.5, 1]"),
    (["study", "alpha", "--alphas"], "alphas must not be empty"),
    (["study", "sampling", "--alphas", "1.5"], "alpha must lie in (0.5, 1]"),
    (["study", "robustness", "--samples", "0"], "samples"),
    (["study", "discretization", "--periods", "0"], "periods"),
    (["study", "discretization", "--alphas", "0.4"], "alpha must lie in (0.5, 1]"),
    (["study", "nonsense"], "invalid choice"),
])
def test_bad_study_input_exits_2_with_one_line(arguments, message, tmp_path):
    completed = subprocess.run([sys.executable, "run.py", *arguments, "--out", str(tmp_path)]
                               if arguments[1] != "nonsense" else
                               [sys.executable, "run.py", *arguments],
                               cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert completed.returncode == 2
    error = completed.stderr.strip().splitlines()
    assert len(error) == 1 and message in error[0]
