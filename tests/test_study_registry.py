"""The one registry of studies: a study is one file, and ``study NAME``, ``paper`` and
the study writer find it there.

The proof: a trivial study defined here, and nowhere else, runs as ``study trivial``,
appears in ``paper``'s report and findings page, and is written by ``write_study``.
"""

import json
from dataclasses import dataclass

import numpy as np
import pytest
from matplotlib.figure import Figure

from fwmr_drake.app import report
from fwmr_drake.app.cli import build_parser, main
from fwmr_drake.app.execution import Execution
from fwmr_drake.core.cases import case_config
from fwmr_drake.studies import base
from fwmr_drake.studies.base import (Finding, Study, StudyResult, command_name, register,
                                     registered)
from fwmr_drake.studies.runs import RunSummary, run_study

LOCAL = Execution(workers=1, cache_dir=None, progress=False)
SHIPPED = ("cases", "gains", "alpha", "robustness", "sampling", "rollers", "discretization",
           "real_wheels", "observer_noise")


@pytest.fixture
def trivial(monkeypatch):
    """A study registered for this test only: Case 1 for ``duration`` seconds at each
    alpha, its finding whether every run ends with ||e|| below ``limit``."""
    monkeypatch.setattr(base, "_REGISTRY", dict(base._REGISTRY))

    @register("trivial", help="a trivial study of the test", order=95,
              title="A trivial study")
    @dataclass(frozen=True)
    class TrivialStudy(Study):
        alphas: tuple[float, ...] = (0.75, 1.0)
        duration: float = 0.5
        limit: float = 10.0

        def configs(self):
            return [case_config("case1", alpha=a, duration=self.duration)
                    for a in self.alphas]

        def assemble(self, summaries: list[RunSummary]):
            return TrivialResult(self, np.array([s.final_norm_e for s in summaries]))

        @classmethod
        def add_arguments(cls, parser):
            parser.add_argument("--limit", type=float, default=cls.limit)

        @classmethod
        def from_arguments(cls, args):
            return cls(limit=args.limit)

    @dataclass
    class TrivialResult(StudyResult):
        study: TrivialStudy
        final_norm_e: np.ndarray

        def findings(self):
            return [Finding(f"Every run ends with ||e|| below {self.study.limit:g}",
                            bool(np.all(self.final_norm_e < self.study.limit)),
                            f"Largest {self.final_norm_e.max():.3f}.", headline=True)]

        def figures(self):
            figure = Figure()
            figure.subplots().plot(self.study.alphas, self.final_norm_e)
            yield "trivial_final_error", figure

        def section(self, figure_paths):
            return [f"## {self.study.title}", "",
                    f"Final ||e|| by alpha: {self.final_norm_e.round(3).tolist()}.",
                    *(f"![final error]({path})" for path in figure_paths.values()
                      if path.endswith("trivial_final_error.png")), ""]

        def record(self):
            return {"alphas": list(self.study.alphas), "final_norm_e": self.final_norm_e}

    return TrivialStudy


def test_the_registry_holds_every_shipped_study_in_report_order():
    names = list(registered())
    assert [name for name in names if name in SHIPPED] == list(SHIPPED)
    orders = [study.order for study in registered().values()]
    assert orders == sorted(orders)
    for name, study in registered().items():
        assert study.name == name and study.help and study.title
    assert {name for name, study in registered().items() if study.long_running} == {
        "rollers", "real_wheels"}
    assert registered()["cases"].uses == ("sampling",)
    assert registered()["real_wheels"].uses == ("observer_noise",)


def test_a_name_is_registered_once(trivial):
    with pytest.raises(ValueError, match="a study named 'gains' is registered already"):
        register("gains", help="another")(type("OtherGains", (Study,), {}))


def test_a_verdict_is_a_bool():
    assert Finding("claim", np.bool_(True), "evidence").holds is True
    with pytest.raises(TypeError, match="verdict must be a bool"):
        Finding("claim", None, "evidence")
    assert Finding("c", False, "e.").markdown() == "c: **does not hold**. e."


def test_study_name_runs_a_study_defined_in_one_file(trivial, tmp_path, capsys):
    """``study trivial`` exists (with its options) without an edit anywhere else."""
    with pytest.raises(SystemExit):
        main(["study", "--help"])
    assert "a trivial study of the test" in capsys.readouterr().out
    study_parser = build_parser().parse_args(["study", "trivial", "--limit", "3"])
    assert study_parser.study_name == "trivial" and study_parser.limit == 3.0
    assert main(["study", "trivial", "--limit", "1e-9", "--workers", "1", "--no-cache",
                 "--out", str(tmp_path)]) == 0
    folder = tmp_path / "studies" / "trivial_limit-1e-09"   # named by its option
    written = json.loads((folder / "trivial.json").read_text())
    assert written["alphas"] == [0.75, 1.0] and len(written["final_norm_e"]) == 2
    assert (folder / "trivial_final_error.png").is_file()
    section = (folder / "trivial.md").read_text()
    assert "## A trivial study" in section and "**does not hold**" in section
    assert "![final error](trivial_final_error.png)" in section


def test_paper_runs_every_registered_study_and_renders_its_section(trivial, tmp_path):
    studies = {name: study for name, study in report.report_studies().items()
               if name == "trivial"}
    assert set(report.report_studies()) >= {"trivial", *SHIPPED} - {"rollers", "real_wheels"}
    path = report.write_report(tmp_path, LOCAL, studies=studies)
    text = path.read_text()
    assert "## A trivial study" in text and "![final error](report/trivial_final_error.png)" \
        in text
    assert "- Every run ends with ||e|| below 10: **holds**." in text   # a headline finding
    assert "## Finite time on real rollers" in text and "Not run in this report" in text
    assert json.loads((tmp_path / "report" / "studies.json").read_text()).keys() == {
        "trivial"}
    findings = (tmp_path / "findings.md").read_text()
    assert "## A trivial study" in findings and "1 of 1 hold." in findings


def test_write_study_writes_a_study_defined_in_one_file(trivial, tmp_path):
    folder = report.write_study("trivial", trivial(alphas=(0.75,)), tmp_path, LOCAL)
    assert sorted(p.name for p in folder.iterdir() if not p.name.startswith(".")) == [
        "trivial.json", "trivial.md", "trivial_final_error.png"]


def test_a_study_command_is_its_name_with_dashes():
    assert command_name("real_wheels") == "real-wheels"
    parser = build_parser()
    for name in SHIPPED:
        args = parser.parse_args(["study", command_name(name)])
        assert args.study_name == name


def test_two_studies_cannot_name_a_figure_alike(trivial, tmp_path):
    first, second = trivial(alphas=(0.75,)), trivial(alphas=(1.0,))
    reproduction = report.Reproduction({"a": run_study(first, LOCAL),
                                        "b": run_study(second, LOCAL)}, {}, 0.0, {})
    with pytest.raises(ValueError, match="names a figure 'trivial_final_error'"):
        report.write_figures(reproduction, tmp_path)


def test_every_study_s_options_default_to_the_study_s_defaults():
    parser = build_parser()
    for name, study in registered().items():
        args = parser.parse_args(["study", command_name(name)])
        assert study.from_arguments(args) == study(), name
